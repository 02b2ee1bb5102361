"""The README's Python example runs as written (matplotlib replaced by a recorder when it is
not installed) and its controller tracks the ellipse."""

import os
import re
import sys
import types

import numpy as np

from conftest import ROOT


def readme_example():
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## Python"):]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_readme_example(tmp_path, monkeypatch):
    calls = []
    plt = types.SimpleNamespace(**{
        name: (lambda name: lambda *a, **k: calls.append(name))(name)
        for name in ("plot", "xlabel", "legend", "savefig")})
    mpl = types.ModuleType("matplotlib")
    mpl.pyplot = plt
    monkeypatch.setitem(sys.modules, "matplotlib", mpl)
    monkeypatch.setitem(sys.modules, "matplotlib.pyplot", plt)
    monkeypatch.chdir(ROOT)
    env = {}
    exec(compile(readme_example(), "README.md", "exec"), env)
    assert calls == ["plot", "plot", "xlabel", "legend", "savefig"]
    e = np.hypot(env["e1"], env["e2"])
    t = env["t"]
    assert t[-1] > 4.9
    # The measured image error over the last second is below a tenth of the radius (0.01),
    # from 1e-2 at the start (the arm at the ellipse's centre, y*_c(0) on the ellipse).
    assert e[0] > 5e-3, e[0]
    assert e[t >= 4.0].max() < 1e-3, e[t >= 4.0].max()
