"""Shared fixtures of the iivs Python tests: the repository's files and the `iivs` CLI binary
(the independent reference the bindings are compared with)."""

import math
import os
import pathlib
import shutil

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
ROBOTS = ROOT / "robots"


def urdf(name):
    return str(ROBOTS / f"{name}.urdf")


@pytest.fixture(scope="session")
def iivs_bin():
    """The `iivs` command-line binary built by cargo from the same sources: $IIVS_BIN, else
    target/debug/iivs or target/release/iivs, else `iivs` on PATH."""
    candidates = [os.environ.get("IIVS_BIN")]
    candidates += [str(ROOT / "target" / p / "iivs") for p in ("debug", "release")]
    candidates.append(shutil.which("iivs"))
    for c in candidates:
        if c and os.path.isfile(c) and os.access(c, os.X_OK):
            return c
    pytest.fail("no iivs binary: run `cargo build` at the repository root or set IIVS_BIN")


def sample_states(model, rng, n):
    """n random (q, v, a) with q inside the joint limits ([-pi, pi] where a limit is
    missing), v and a uniform in [-2, 2]."""
    lo = np.where(np.isfinite(model.lower_limits), model.lower_limits, -math.pi)
    hi = np.where(np.isfinite(model.upper_limits), model.upper_limits, math.pi)
    q = rng.uniform(lo, hi, size=(n, model.nv))
    v = rng.uniform(-2.0, 2.0, size=(n, model.nv))
    a = rng.uniform(-2.0, 2.0, size=(n, model.nv))
    return q, v, a
