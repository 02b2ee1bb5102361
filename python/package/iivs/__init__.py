"""Immersion-and-Invariance adaptive visual servoing of URDF manipulators (Rust, via PyO3).

The extension module `iivs.iivs` holds the API (re-exported here: `iivs.rnea`,
`iivs.PlanarTask`, `iivs.CascadeController`, ...); `iivs.mujoco` (pure Python, imported on its
own, needs the `mujoco` package) makes a MuJoCo simulation of the same URDF the plant of a
controller.
"""

from .iivs import *  # noqa: F401,F403
from .iivs import __version__  # noqa: F401
