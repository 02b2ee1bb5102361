"""Allocations sized by the caller end in a Python exception, never a dead interpreter (issue
31, item 2): an array above the 1 GiB limit of one buffer is a ValueError naming the limit, and
a buffer within it that the allocator cannot give is a MemoryError."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest

import iivs
from conftest import urdf

LIMIT = 1 << 30  # bytes of float64 in one array (python/src/arrays.rs, MAX_ARRAY_BYTES)


@pytest.fixture(scope="module")
def ur5():
    return iivs.Model.from_urdf(urdf("ur5"))


def huge(rows, nv=6):
    """rows x nv zeros that take no memory (every row is the same one)."""
    return np.broadcast_to(np.zeros(nv), (rows, nv))


def test_the_reported_batch_is_a_value_error_naming_the_limit(ur5):
    q = huge(200_000_000)
    with pytest.raises(ValueError, match=r"q has 1200000000 elements, above .*1073741824 bytes"):
        iivs.rnea_batch(ur5, q, q, q)


@pytest.mark.parametrize("call", [
    lambda m, x: iivs.rnea_batch(m, x, x, x), lambda m, x: iivs.crba_batch(m, x),
    lambda m, x: iivs.coriolis_matrix_batch(m, x, x),
    lambda m, x: iivs.generalized_gravity_batch(m, x),
    lambda m, x: iivs.nonlinear_effects_batch(m, x, x), lambda m, x: iivs.aba_batch(m, x, x, x),
    lambda m, x: iivs.frame_jacobian_batch(m, x, "tool0"),
], ids=["rnea", "crba", "coriolis", "gravity", "nle", "aba", "jacobian"])
def test_every_batch_refuses_inputs_above_the_limit(ur5, call):
    rows = LIMIT // (8 * 6) + 1  # one row more than the limit allows
    with pytest.raises(ValueError, match="1 GiB"):
        call(ur5, huge(rows))


@pytest.mark.parametrize("call,per_row", [
    (lambda m, x: iivs.crba_batch(m, x), 36),
    (lambda m, x: iivs.coriolis_matrix_batch(m, x, x), 36),
    (lambda m, x: iivs.frame_jacobian_batch(m, x, "tool0"), 36),
], ids=["crba", "coriolis", "jacobian"])
def test_an_output_above_the_limit_is_refused_before_the_inputs_are_copied(ur5, call, per_row):
    """Inputs within the limit whose (N, 6, 6) output is not."""
    rows = LIMIT // (8 * per_row) + 1
    assert rows * 6 * 8 <= LIMIT
    with pytest.raises(ValueError, match="the batch's output needs .* above .*1 GiB"):
        call(ur5, huge(rows))


def test_other_dtypes_are_refused_before_numpy_converts_them(ur5):
    """int arrays are converted to float64 by NumPy, which would allocate the whole copy."""
    q = np.broadcast_to(np.zeros(6, dtype=np.int32), (200_000_000, 6))
    with pytest.raises(ValueError, match="above iivs's limit"):
        iivs.rnea_batch(ur5, q, q, q)


def test_an_allocation_the_system_cannot_give_is_a_memory_error(tmp_path):
    """Under an address-space limit of 400 MiB more than the interpreter uses, a batch of 700
    MB (within the 1 GiB limit) cannot be allocated: MemoryError, and the process lives on."""
    script = textwrap.dedent(f"""
        import resource, numpy as np, iivs
        m = iivs.Model.from_urdf({urdf("ur5")!r})
        with open("/proc/self/statm") as f:
            used = int(f.read().split()[0]) * resource.getpagesize()
        resource.setrlimit(resource.RLIMIT_AS, (used + (400 << 20), resource.RLIM_INFINITY))
        q = np.broadcast_to(np.zeros(6), (14_000_000, 6))
        try:
            iivs.rnea_batch(m, q, q, q)
        except MemoryError as e:
            print("MemoryError:", e)
        print("alive")
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert "MemoryError: " in out.stdout and "cannot allocate" in out.stdout, out.stdout
    assert out.stdout.rstrip().endswith("alive")
