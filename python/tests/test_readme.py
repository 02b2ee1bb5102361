"""The README's Python example runs as written and its controller tracks the ellipse.

The example imports matplotlib, which `.ci/run` installs (the README names it): it then runs with
the real library (the non-interactive Agg backend) and must write its figure. Where matplotlib is
absent (a user's venv without it), a recorder stands in so that the controller is still tested."""

import importlib.util
import re
import sys
import types

import numpy as np

from conftest import ROOT


def readme_example():
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## Python"):]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def _recorder(monkeypatch, calls):
    plt = types.SimpleNamespace(**{
        name: (lambda name: lambda *a, **k: calls.append(name))(name)
        for name in ("plot", "xlabel", "legend", "savefig")})
    mpl = types.ModuleType("matplotlib")
    mpl.pyplot = plt
    monkeypatch.setitem(sys.modules, "matplotlib", mpl)
    monkeypatch.setitem(sys.modules, "matplotlib.pyplot", plt)


def test_readme_example(tmp_path, monkeypatch):
    real = importlib.util.find_spec("matplotlib") is not None
    calls = []
    if real:
        monkeypatch.setenv("MPLBACKEND", "Agg")
    else:
        _recorder(monkeypatch, calls)
    # The example reads robots/ relative to the working directory and writes its figure there:
    # a scratch folder with the repository's robots beside it keeps the checkout clean.
    (tmp_path / "robots").symlink_to(ROOT / "robots")
    monkeypatch.chdir(tmp_path)
    env = {}
    exec(compile(readme_example(), "README.md", "exec"), env)
    if real:
        figure = tmp_path / "image_error.png"
        assert figure.is_file() and figure.stat().st_size > 1000, "the example's figure"
        assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    else:
        assert calls == ["plot", "plot", "xlabel", "legend", "savefig"]
    e = np.hypot(env["e1"], env["e2"])
    t = env["t"]
    assert t[-1] > 4.9
    # The measured image error over the last second is below a tenth of the radius (0.01),
    # from 1e-2 at the start (the arm at the ellipse's centre, y*_c(0) on the ellipse).
    assert e[0] > 5e-3, e[0]
    assert e[t >= 4.0].max() < 1e-3, e[t >= 4.0].max()
