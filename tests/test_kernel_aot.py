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


# -- issue 26: the module covers every kernel a default run calls --------------------------------
def _fresh_module():
    mod = aot.load()
    if mod is None:
        _missing(f"ahead-of-time module missing or stale next to {aot.HERE} "
                 "(pip install . or python -m inslab._kernels.aot builds it)")
    return mod


@pytest.mark.parametrize("platform", ["small_angle", "exact"])
def test_aot_error_columns_equal_jit_bit_for_bit(platform):
    """The module's error_columns (compiled serially) against numba's parallel JIT kernel on
    the raw states of a run with all 13 factors: every one of the ten columns the same bits.
    The exact platform passes its rotation vectors (a_off = 0), the small-angle model its
    states (a_off = 8)."""
    from inslab._kernels import columns
    from inslab.mechanization import orthodromic as orth
    from inslab.mechanization.common import earth_vectors
    from inslab.scenario import ComputerModel

    mod = _fresh_module()
    sc = cruise_with_turns(duration=2500.0, step=0.2, out=50.0).replace(errors=ALL_FACTORS)
    if platform == "exact":
        sc = sc.replace(model=ComputerModel(platform="exact"), run=sc.run.__class__(2500.0, 0.2, 50.0, "rk4"))
    st = run_direct(sc)
    E_true, E_comp = earth_vectors(sc)
    sh = st.shared
    h = np.ascontiguousarray(sh[:, 7])
    ideal = np.ascontiguousarray(sh[None, :, 10:18])
    real = np.ascontiguousarray(st.members[:1])
    if platform == "exact":
        from inslab._kernels import exact_platform as kx

        alpha, a_off = np.ascontiguousarray(kx.rotation_vector_from_quaternion(real[..., 8:12])), 0
    else:
        alpha, a_off = real, 8
    rng = np.random.default_rng(26)
    m_r = 6.4e6 + rng.uniform(0.0, 1e4, h.size)   # any metres: the same in both kernels
    n_r = 3.6e6 + rng.uniform(0.0, 1e4, h.size)
    outs = []
    for fn in (mod.error_columns, columns.error_columns):
        out = np.full((1, columns.N_ERROR_COLUMNS, h.size), np.nan)
        fn(E_true, E_comp, h, ideal, m_r, n_r, real, alpha, a_off, out)
        outs.append(out)
    np.testing.assert_array_equal(outs[0], outs[1])
    assert np.all(np.isfinite(outs[0])) and np.min(np.max(np.abs(outs[0]), axis=2)) > 0  # every column moves
    assert orth.ERROR_COLUMN_BACKENDS["kernel"] is orth._error_columns_kernel


def test_every_aot_kernel_is_stamped_with_all_its_files():
    """A stale module must never run: for every kernel of AOT_KERNELS, each file its code and
    its callees' code come from is hashed into the stamp (aot.SOURCES)."""
    from test_kernel_blocks import _kernel_files

    here = aot.HERE.resolve()
    assert set(aot.AOT_KERNELS) >= {"twin_chunk_rect", "error_columns"}
    for name in aot.AOT_KERNELS:
        files = _kernel_files(aot._jit(name))
        inside = {p.name for p in files if p.parent == here}
        assert "geodesy.py" in inside, (name, inside)   # the walk reaches the callees
        assert inside <= set(aot.SOURCES), (name, sorted(inside - set(aot.SOURCES)))
        assert all(p.parent == here for p in files), sorted(str(p) for p in files if p.parent != here)


_NO_JIT_PROBE = r"""
import sys
from inslab.cli import run_cli
code = run_cli(sys.argv[1:])
import numba.core.registry as r
# numba's CPU target is set up (its ~150 implementation modules imported) only for a JIT call
print(code, 'numba.np.arraymath' in sys.modules, 'numba.np.linalg' in sys.modules)
"""


@pytest.mark.parametrize("command", ["demo", "run"])
def test_a_default_run_calls_only_ahead_of_time_kernels(tmp_path, command):
    """`inslab demo` / `inslab run` of the default scenario with an empty numba cache compiles
    nothing: no compile notice, no file written into the cache (a JIT kernel, compiled or
    loaded, would write or need its index there) and numba's compiler never set up."""
    _fresh_module()
    cache = tmp_path / "numba-cache"
    cache.mkdir()
    args = [command] + ([str(ROOT / "src" / "inslab" / "data" / "default.toml")] if command == "run" else [])
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), MPLBACKEND="Agg", INSLAB_UNIT_CACHE=str(tmp_path / "units"))
    env.pop("INSLAB_NO_AOT", None)
    p = subprocess.run([sys.executable, "-c", _NO_JIT_PROBE, *args, "--out", str(tmp_path / "o")],
                       env=env, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    assert p.stdout.split()[-3:] == ["0", "False", "False"], p.stdout
    assert "compiling" not in p.stderr, p.stderr
    assert sorted(str(f.relative_to(cache)) for f in cache.rglob("*") if f.is_file()) == []
    assert (tmp_path / "o" / "plots" / "angles.png").exists()
