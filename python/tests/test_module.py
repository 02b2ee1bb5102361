"""The module's surface: every public name is typed in the stubs (package/iivs/__init__.pyi,
and nothing the stubs name is missing), every call documents what it computes, and `import
iivs` needs no MuJoCo."""

import ast
import inspect
import subprocess
import sys

import iivs
from conftest import ROOT

STUB = ROOT / "python" / "package" / "iivs" / "__init__.pyi"
ALIASES = {"ArrayLike", "Vector", "Matrix", "Frame", "ReferenceFrame", "Scenario", "_Controller"}


def stub_names():
    tree = ast.parse(STUB.read_text())
    names = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            names.update(t.id for t in targets if isinstance(t, ast.Name))
    return names


def test_stub_matches_the_module():
    # (maturin's package re-exports the extension module `iivs.iivs`.)
    public = {n for n in dir(iivs)
              if not n.startswith("_") and not inspect.ismodule(getattr(iivs, n))}
    public.add("__version__")
    typed = stub_names() - ALIASES
    assert public == typed, (sorted(public - typed), sorted(typed - public))


def test_every_public_object_documents_itself():
    for name in dir(iivs):
        obj = getattr(iivs, name)
        if name.startswith("_") or inspect.ismodule(obj):
            continue
        assert obj.__doc__ and len(obj.__doc__.strip()) > 10, name
        if inspect.isclass(obj):
            for attr, member in vars(obj).items():
                if not attr.startswith("_"):
                    assert member.__doc__, f"{name}.{attr}"
    assert "tau = M(q) a + C(q, v) v + G(q)" in iivs.rnea.__doc__
    assert inspect.signature(iivs.rnea).parameters.keys() == {"model", "data", "q", "v", "a"}
    assert list(inspect.signature(iivs.frame_jacobian).parameters) == [
        "model", "data", "q", "frame", "reference_frame"]
    assert "summary" in iivs.simulate.__doc__ and "GIL" in iivs.simulate.__doc__


def test_import_iivs_does_not_import_mujoco():
    """iivs.mujoco (pure Python in the package) is imported on its own: `import iivs` works
    without the mujoco package."""
    code = "import sys, iivs; print('mujoco' in sys.modules, 'iivs.mujoco' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["False", "False"]
