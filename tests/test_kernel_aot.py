"""The ahead-of-time compiled single-run kernel (python -m inslab._kernels.aot) against the
numba JIT kernel it is compiled from: the same results bit for bit (no fast-math; the fused
multiply-adds are explicit), and a stale module is not used."""
import numpy as np
import pytest

from inslab._kernels import aot, twin
from inslab.simulation import run_direct

from conftest import cruise_with_turns
from test_kernel_vs_numpy import ALL_FACTORS


def test_stale_module_is_not_used(tmp_path, monkeypatch):
    """A module whose stamp does not match the sources is ignored (the JIT kernel runs)."""
    stamp = tmp_path / "stamp.txt"
    stamp.write_text("0" * 64 + "\n")
    monkeypatch.setattr(aot, "STAMP", stamp)
    assert aot.load() is None
    monkeypatch.setattr(aot, "_KERNELS", {})
    assert aot.kernel("twin_chunk_rect") is twin.twin_chunk_rect


@pytest.mark.skipif(aot.load() is None, reason="ahead-of-time module not built (python -m inslab._kernels.aot)")
def test_aot_kernel_equals_jit_kernel_bit_for_bit(monkeypatch):
    sc = cruise_with_turns(duration=2500.0, step=0.2, out=50.0).replace(errors=ALL_FACTORS)
    monkeypatch.setattr(aot, "_KERNELS", {"twin_chunk_rect": aot.load().twin_chunk_rect})
    a = run_direct(sc)
    monkeypatch.setattr(aot, "_KERNELS", {"twin_chunk_rect": twin.twin_chunk_rect})
    j = run_direct(sc)
    np.testing.assert_array_equal(a.shared, j.shared)
    np.testing.assert_array_equal(a.members, j.members)
    assert np.max(np.abs(a.members[0, :, 8:11] - a.members[0, 0, 8:11])) > 1e-7  # not vacuous
