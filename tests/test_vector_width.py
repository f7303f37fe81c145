"""The kernels' vector width (inslab._kernels.target): 512-bit vectors where the CPU has
AVX-512, otherwise (or with INSLAB_VECTOR_WIDTH=256) LLVM's default; the same bits either way."""
import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import child_env, run_cli

from inslab._kernels import target

HOST = "+sse2,+avx,+avx2,+fma,+avx512f,+avx512dq,+avx512bw,+avx512vl,+prefer-256-bit,-amx-tile"

PROBE = ("import json, os, inslab; from inslab._kernels import target; "
         "print(json.dumps([target.status, os.environ.get('NUMBA_CPU_FEATURES')]))")


def host_has_avx512() -> bool:
    from llvmlite import binding as llvm

    return target.features_512(llvm.get_host_cpu_features().flatten()) is not None


def probe(code=PROBE, **env):
    e = {k: v for k, v in child_env().items() if k not in ("NUMBA_CPU_FEATURES", target.ENV)}
    e.update(env)
    r = subprocess.run([sys.executable, "-c", code], env=e, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_features_512_drops_the_preference_and_keeps_every_other_feature():
    f = target.features_512(HOST).split(",")
    assert f[-1] == "-prefer-256-bit" and "+prefer-256-bit" not in f
    assert set(HOST.split(",")) - {"+prefer-256-bit"} == set(f) - {"-prefer-256-bit"}


@pytest.mark.parametrize("name", target.AVX512)
def test_features_512_needs_every_avx512_subset(name):
    assert target.features_512(HOST.replace(f"+{name},", "")) is None
    assert target.features_512(HOST.replace(f"+{name},", f"-{name},")) is None


def test_width_256_keeps_llvms_default():
    status, feats = probe(INSLAB_VECTOR_WIDTH="256")
    assert "256" in status and feats is None


def test_the_users_numba_features_win():
    status, feats = probe(NUMBA_CPU_FEATURES="+sse2")
    assert feats == "+sse2" and "left as it is" in status


def test_too_late_after_numba_built_its_code_generator_changes_nothing():
    code = "import numba; numba.njit(lambda x: x + 1)(1); " + PROBE
    status, feats = probe(code)
    assert feats is None and "before inslab was imported" in status


def test_default_asks_for_512_bit_vectors_exactly_on_avx512_hosts():
    status, feats = probe()
    if host_has_avx512():
        assert feats is not None and feats.endswith(",-prefer-256-bit") and "512-bit" in status
    else:
        assert feats is None and "no AVX-512" in status


def test_cli_refuses_a_bad_width(monkeypatch, capsys, tmp_path):
    monkeypatch.setenv(target.ENV, "1024")
    code, _, err = run_cli(["run", str(tmp_path / "missing.toml")], capsys)
    assert code == 2
    assert "INSLAB_VECTOR_WIDTH='1024'" in err and "expected 256 or 512" in err
    assert "Traceback" not in err


# a batch with every noise channel (11 members: a full block and a partial one) and a single
# run: the kernels that the width changes most (the blocked member kernel and its noise
# generator; the single-run kernel)
RUN = """
import hashlib, json, sys
import numpy as np
import inslab
from inslab._kernels import target
from inslab.batch import monte_carlo_errors, run_batch
from inslab.errors import ErrorFactors
from inslab.noise import member_keys
from inslab.scenario import NoiseSettings, RunSettings, Scenario
DEG_H = np.radians(1.0) / 3600.0
noise = NoiseSettings(gyro_arw=(3e-6,) * 3, gyro_bias_instability=(0.01 * DEG_H,) * 3,
                      gyro_correlation_time=(300.0,) * 3, gyro_rrw=(1e-9,) * 3,
                      accel_vrw=(2e-4,) * 2, accel_bias_instability=(2e-4,) * 2,
                      accel_correlation_time=(200.0, 200.0))
sc = Scenario(run=RunSettings(600.0, 0.1, 10.0), noise=noise)
sig = ErrorFactors(gyro_drift=(0.01 * DEG_H,) * 3, accel_bias=(1e-4, 1e-4))
b = run_batch(sc, monte_carlo_errors(sig, 11, 3), noise_keys=member_keys(5, 11))
one = inslab.simulate(inslab.load_scenario({"errors": {"gyro_drift": ["0.01 deg/h", "0.02 deg/h", "0 deg/h"]}}))
arrays = [np.asarray(b.columns[c], dtype=float) for c in sorted(b.columns)]
"""


def test_the_kernels_give_the_same_bits_at_both_widths(tmp_path):
    if not host_has_avx512():
        pytest.skip("no AVX-512 on this CPU: one width only")
    outs = {}
    for width in ("256", "512"):
        path = tmp_path / f"w{width}.npz"
        code = RUN + f"np.savez({str(path)!r}, status=target.status, " \
                     "**{f'a{i}': a for i, a in enumerate(arrays)}, " \
                     "single=np.column_stack([one[c] for c in one.columns]))\nprint('[0, 0]')"
        probe(code, INSLAB_VECTOR_WIDTH=width)
        outs[width] = np.load(path)
    assert "256" in str(outs["256"]["status"]) and "512-bit" in str(outs["512"]["status"])
    keys = sorted(k for k in outs["256"].files if k != "status")
    assert keys == sorted(k for k in outs["512"].files if k != "status") and len(keys) > 1
    for k in keys:
        a, b = outs["256"][k], outs["512"][k]
        assert a.shape == b.shape and np.isfinite(a).all()
        np.testing.assert_array_equal(a, b, err_msg=k)
