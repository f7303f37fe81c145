"""The ahead-of-time compiled single-run kernel (python -m inslab._kernels.aot) against the
numba JIT kernel it is compiled from: the same results bit for bit (no fast-math; the fused
multiply-adds are explicit), a stale module is not used, and the package build (setup.py)
compiles it into the build tree.

With INSLAB_REQUIRE_AOT=1 (CI, after ``pip install .``) a missing or stale module, or a build
hook that cannot compile it, is a failure instead of a skip."""
import os
import subprocess
import sys
from pathlib import Path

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


REQUIRE_AOT = os.environ.get("INSLAB_REQUIRE_AOT") == "1"
ROOT = Path(__file__).resolve().parents[1]


def _missing(reason: str) -> None:
    """Skip, or fail when INSLAB_REQUIRE_AOT=1."""
    if REQUIRE_AOT:
        pytest.fail(f"{reason} (INSLAB_REQUIRE_AOT=1)")
    pytest.skip(reason)


def test_aot_kernel_equals_jit_kernel_bit_for_bit(monkeypatch):
    if aot.load() is None:
        _missing(f"ahead-of-time module missing or stale next to {aot.HERE} "
                 "(pip install . or python -m inslab._kernels.aot builds it)")
    sc = cruise_with_turns(duration=2500.0, step=0.2, out=50.0).replace(errors=ALL_FACTORS)
    monkeypatch.setattr(aot, "_KERNELS", {"twin_chunk_rect": aot.load().twin_chunk_rect})
    a = run_direct(sc)
    monkeypatch.setattr(aot, "_KERNELS", {"twin_chunk_rect": twin.twin_chunk_rect})
    j = run_direct(sc)
    np.testing.assert_array_equal(a.shared, j.shared)
    np.testing.assert_array_equal(a.members, j.members)
    assert np.max(np.abs(a.members[0, :, 8:11] - a.members[0, 0, 8:11])) > 1e-7  # not vacuous


@pytest.mark.slow
def test_package_build_compiles_the_module_into_the_build_tree(tmp_path):
    """setup.py's build_py hook writes _aot*.so and a stamp into the build lib (not the source
    tree), and the built copy loads it: the stamp computed at build time is the one load()
    computes at run time from the copied sources (same Python, numba, NumPy, CPU)."""
    if not (ROOT / "setup.py").exists():
        pytest.skip("not a source checkout")
    pytest.importorskip("setuptools")  # the build hook runs under setuptools
    src_kernels = ROOT / "src" / "inslab" / "_kernels"
    before = sorted(p.name for p in src_kernels.iterdir())
    env = dict(os.environ)
    env.pop("INSLAB_NO_AOT_BUILD", None)
    build = subprocess.run([sys.executable, "setup.py", "-q", "build_py", "--build-lib", str(tmp_path)],
                           cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
    assert build.returncode == 0, build.stderr  # a failed compilation must not fail the build
    kernels = tmp_path / "inslab" / "_kernels"
    if "ahead-of-time kernel not built" in build.stderr:
        _missing(build.stderr.strip().splitlines()[-1])
    assert sorted(kernels.glob("_aot*.so")) or sorted(kernels.glob("_aot*.pyd"))
    assert sorted(p.name for p in src_kernels.iterdir()) == before  # source tree untouched
    probe = ("import inslab._kernels.aot as a; m = a.load(); "
             "print(a.HERE, m is not None and hasattr(m, 'twin_chunk_rect'))")
    run = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, capture_output=True, text=True,
                         env=dict(env, PYTHONPATH=str(tmp_path), INSLAB_NO_AOT=""), timeout=300)
    assert run.returncode == 0, run.stderr
    here, loaded = run.stdout.split()
    assert Path(here) == kernels.resolve() and loaded == "True"
