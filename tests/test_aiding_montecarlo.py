"""``inslab montecarlo`` with ``[aiding]``: the filter's consistency over the members, the direct
(nonlinear) model's errors as the truth (docs/aiding.md, "Monte Carlo").

Members draw their constants from the sigma file, which equals the filter's prior, and every
drawn factor is estimated; so a consistent filter gives, at each checked time,
M * dof * NEES/dof ~ chi^2(M dof), M * 2 * NIS/dof ~ chi^2(2 M) and the count inside 2 sigma
~ Binomial(M, 0.9545). Parked with small angles (1 arcmin tilt, 20 arcmin azimuth) the direct
model's second-order terms are below 1e-3 of the errors, far inside the bands. Each check is at
1 - 1e-6 two-sided; there are 5 NEES + 5 NIS + 5 x 10 coverage checks = 60, so a correct
implementation fails < 1e-4 in all (Bonferroni).
"""
from __future__ import annotations

import numpy as np
from scipy.stats import binom, chi2

from _aiding import read_csv as _csv
from conftest import run_cli, write_file
from inslab.errormodel.models import COLUMNS

M = 300
ALPHA = 1e-6
SCENARIO = """
[run]
duration = "1 h"
step = "0.1 s"
output_interval = "30 s"
integrator = "rk4"

[start]
latitude = "50 deg"

[aiding]
estimate = ["gyro_drift", "accel_bias"]
seed = 7

[aiding.prior]
tilt = "1 arcmin"
azimuth = "20 arcmin"
gyro_drift = "0.01 deg/h"
accel_bias = "50 ug"

[aiding.position_fix]
interval = "2 min"
sigma = "30 m"
"""
SIGMAS = """
[errors]
tilt = ["1 arcmin", "1 arcmin"]
azimuth = "20 arcmin"
gyro_drift = ["0.01 deg/h", "0.01 deg/h", "0.01 deg/h"]
accel_bias = ["50 ug", "50 ug"]
"""


def _band(dof):
    return chi2.ppf(ALPHA / 2, dof), chi2.ppf(1 - ALPHA / 2, dof)


def test_montecarlo_writes_consistent_aided_statistics(tmp_path, capsys):
    cfg = write_file(tmp_path, SCENARIO)
    sig = write_file(tmp_path, SIGMAS, "sig.toml")
    out = tmp_path / "mc"
    code, stdout, err = run_cli(["montecarlo", str(cfg), "--members", str(M), "--sigma-file", str(sig),
                                 "--seed", "5", "--out", str(out)], capsys)
    assert code == 0, err
    assert "aided filter over 300 members" in stdout and "aided_stats.csv" in stdout
    assert (out / "stats.csv").exists()                          # next to the free Monte Carlo's output
    st = _csv(out / "aided_stats.csv")
    t = st["t_s"]
    assert t.size == 121
    # NEES of (north, east, vn, ve, alpha x/y/z): full rank 7 once the position error has variance
    assert st["nees_dof"][0] < 7 and np.all(st["nees_dof"][1:] == 7)
    checks = np.array([10, 40, 70, 100, 120])                     # 5 min .. 1 h
    for k in checks:
        tot = M * st["nees_dof"][k] * st["nees_per_dof"][k]
        lo, hi = _band(M * st["nees_dof"][k])
        assert lo <= tot <= hi, (t[k], st["nees_per_dof"][k])
    # NIS of the fixes at their update times (every 4th sample from t = 0), NaN elsewhere
    nis = st["position_fix.nis_per_dof"]
    upd = np.isfinite(nis)
    np.testing.assert_array_equal(np.flatnonzero(upd), np.arange(0, 121, 4))
    lo, hi = _band(2 * M)
    for k in (4, 40, 80, 100, 120):
        assert lo <= 2 * M * nis[k] <= hi, (t[k], nis[k])
    # the fraction of members inside the filter's 2 sigma per column
    blo = binom.ppf(ALPHA / 2, M, 0.9545) / M
    bhi = binom.isf(ALPHA / 2, M, 0.9545) / M
    for c in COLUMNS:
        f = st[f"{c}.inside_two_sigma"]
        for k in checks:
            assert blo <= f[k] <= bhi, (c, t[k], f[k])


def test_montecarlo_without_aiding_writes_no_aided_statistics(tmp_path, capsys):
    head = SCENARIO.split("[aiding]")[0]
    cfg = write_file(tmp_path, head)
    sig = write_file(tmp_path, SIGMAS, "sig.toml")
    out = tmp_path / "mc"
    code, stdout, err = run_cli(["montecarlo", str(cfg), "--members", "4", "--sigma-file", str(sig),
                                 "--seed", "5", "--out", str(out)], capsys)
    assert code == 0, err
    assert not (out / "aided_stats.csv").exists() and "aided filter" not in stdout


def test_nees_of_a_state_without_variance_has_no_dof():
    """A time where nothing is uncertain (no prior at t = 0) gives NEES 0 on 0 dof, not an error;
    a 2-state case gives the closed form e^T P^-1 e on 2 dof."""
    from inslab.aiding.filter import nees

    P = np.zeros((2, 2, 2))
    P[1] = [[4.0, 1.0], [1.0, 2.0]]
    e = np.array([[[0.0, 0.0], [1.0, -1.0]]])
    out, dof = nees(e, P)
    assert dof.tolist() == [0, 2] and out[0, 0] == 0.0
    assert abs(out[0, 1] - (1 * 2 + 1 * 4 + 2 * 1) / 7.0) < 1e-12      # [1,-1] adj(P) [1,-1]^T / det P
