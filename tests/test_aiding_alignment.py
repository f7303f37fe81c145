"""The aided filter's prior with ``[alignment]``: the alignment covariance's hand-off
(docs/aiding.md, "Prior from the alignment").

1. The platform-angle block of the prior equals the alignment covariance's end state, summed
   here from :func:`inslab.alignment.covariance.alignment_covariance`'s own pieces (the
   constants' sensitivity times the prior's variances plus each noise group's end covariance).
2. Without measurements the filter is the covariance analysis: its 2 sigma of every column
   equals ``inslab.errormodel.covariance.covariance`` with the same ``[alignment]`` (which starts
   navigation from the joint state), parked, to 1e-6 of the column's peak (the documented
   agreement of the two discretisations parked), for double gyrocompassing with the drift
   compensation (the compensation's constant states mapped onto the gyro-drift states) and
   for normal gyrocompassing.
"""
from __future__ import annotations

import numpy as np
import pytest

from inslab._exceptions import ConfigError
from inslab.aiding import build_aiding
from inslab.aiding.filter import covariance_pass
from inslab.aiding.measurements import streams
from inslab.aiding.system import aided_system, build_track
from inslab.errormodel.covariance import COLUMNS, covariance

PRIOR = {"gyro_drift": "0.01 deg/h", "accel_bias": "50 ug", "tilt": "1 arcmin", "azimuth": "5 deg"}
NOISE = {"gyro_arw": "0.0059 deg/h**0.5", "gyro_bias_instability": "0.0077 deg/h", "gyro_correlation_time": "1 h"}


def _scenario(mode, system="orthodromic"):
    from inslab.config import load_scenario

    return load_scenario({"run": {"duration": "2 h", "output_interval": "60 s"},
                          "start": {"latitude": "45 deg"}, "system": {"kind": system},
                          "alignment": {"mode": mode}, "noise": NOISE})


@pytest.mark.parametrize("mode", ["double_gyrocompassing", "normal_15"])
def test_prior_is_the_alignment_hand_off(mode):
    from inslab.alignment.covariance import alignment_covariance
    from inslab.alignment.run import platform_track
    from dataclasses import replace

    sc = _scenario(mode)
    ai = build_aiding({"prior": PRIOR, "estimate": ["gyro_drift", "accel_bias"]})
    system = aided_system(sc, ai)
    track = build_track(sc, system, 60.0)
    P0 = system.initial_covariance(track.G)
    acov = alignment_covariance(sc.replace(start=replace(sc.start, track=platform_track(sc))), ai.prior)
    sig2 = ai.prior.packed() ** 2
    A = (acov.sensitivity[:3] * sig2) @ acov.sensitivity[:3].T
    for name, E in acov.end_covariance.items():
        A = A + E[:3, :3]
    rows = list(system.model.gyro_rows)
    np.testing.assert_allclose(P0[np.ix_(rows, rows)], A, rtol=1e-12, atol=1e-12 * np.max(np.abs(A)))
    # the tilt/azimuth priors are not used: the alignment's angles replace them (5 deg >> what it leaves)
    assert np.sqrt(P0[rows[2], rows[2]]) < np.radians(1.0)


@pytest.mark.parametrize("mode,system", [("double_gyrocompassing", "orthodromic"), ("normal_15", "orthodromic"),
                                         ("double_gyrocompassing", "geographic")])
def test_filter_without_measurements_is_the_aligned_covariance(mode, system):
    sc = _scenario(mode, system)
    ai = build_aiding({"prior": PRIOR, "estimate": ["gyro_drift", "accel_bias"]})
    sysm = aided_system(sc, ai)
    track = build_track(sc, sysm, 60.0)
    cov = covariance_pass(sysm, track, streams(sysm, track, ai))
    ref = covariance(sc, ai.prior)
    from inslab.errormodel.models import ROWS

    np.testing.assert_allclose(track.t, ref.t_s, atol=1e-9)
    for c in COLUMNS:
        mine = 2.0 * np.sqrt(cov.out_var[:, ROWS.index(c)])
        theirs = ref.two_sigma(c)
        assert np.max(np.abs(mine - theirs)) <= 1e-6 * np.max(theirs), (c, np.max(np.abs(mine - theirs)) / np.max(theirs))


def test_compensation_needs_the_gyro_drift_states():
    sc = _scenario("double_gyrocompassing")
    ai = build_aiding({"prior": PRIOR, "estimate": ["accel_bias"]})
    with pytest.raises(ConfigError, match="aiding.estimate.*gyro_drift") as exc:
        aided_system(sc, ai)
    assert exc.value.exit_code == 2


RUN_ALIGNED = """
[run]
duration = "30 min"
step = "0.1 s"
output_interval = "30 s"
integrator = "rk4"

[start]
latitude = "45 deg"

[alignment]
mode = "normal_15"

[errors]
gyro_drift = ["0.01 deg/h", "-0.01 deg/h", "0.01 deg/h"]
accel_bias = ["50 ug", "-30 ug"]

[aiding]
estimate = ["gyro_drift", "accel_bias"]

[aiding.prior]
gyro_drift = "0.01 deg/h"
accel_bias = "50 ug"

[aiding.position_fix]
interval = "2 min"
sigma = "30 m"
"""


def test_run_with_alignment_starts_the_filter_from_the_hand_off(tmp_path, capsys):
    """``inslab run`` with [aiding] and [alignment]: the run's scenario is the navigation's (the
    alignment removed), yet the filter's 2 sigma of the azimuth at t = 0 is the alignment's
    (from its covariance's pieces, not the prior's absent tilt/azimuth, which would give 0)."""
    from dataclasses import replace

    from conftest import run_cli, write_file
    from inslab.alignment.covariance import alignment_covariance
    from inslab.alignment.run import platform_track
    from inslab.config import load_scenario

    cfg = write_file(tmp_path, RUN_ALIGNED)
    code, _, err = run_cli(["run", str(cfg), "--out", str(tmp_path / "res")], capsys)
    assert code == 0, err
    with open(tmp_path / "res" / "aided.csv") as f:
        head = f.readline().strip().split(",")
        row0 = [float(x) for x in f.readline().strip().split(",")]
    got = dict(zip(head, row0))
    sc = load_scenario(cfg)
    acov = alignment_covariance(sc.replace(start=replace(sc.start, track=platform_track(sc))), sc.aiding.prior)
    s = acov.sensitivity[2]
    var = float((s * sc.aiding.prior.packed() ** 2) @ s)         # no [noise]: the constants only
    want = 2.0 * np.sqrt(var) * 180 / np.pi * 60                  # arcmin
    assert abs(got["alpha_z_arcmin.filter_two_sigma"] - want) <= 1e-9 * want, (got["alpha_z_arcmin.filter_two_sigma"], want)
    assert abs(got["alpha_z_arcmin"]) <= got["alpha_z_arcmin.filter_two_sigma"]   # the drawn drift is 1 sigma


def test_montecarlo_through_the_alignment_is_consistent(tmp_path, capsys):
    """``inslab montecarlo`` with [aiding] and [alignment] (normal 15 min in the direct model,
    members drawn from the prior, no [errors] offset): the NEES of the aided error against the
    filter started from the hand-off lies in its chi^2 band (3 times, each at 1 - 1e-6 two-sided),
    and the fixes' NIS too. With the tilt/azimuth prior instead (zero here) the azimuth would be
    far outside."""
    from scipy.stats import chi2

    from conftest import run_cli, write_file

    m = 200
    text = RUN_ALIGNED.split("[errors]")[0] + "[aiding]" + RUN_ALIGNED.split("[aiding]", 1)[1]
    cfg = write_file(tmp_path, text)
    sig = write_file(tmp_path, '[errors]\ngyro_drift = ["0.01 deg/h", "0.01 deg/h", "0.01 deg/h"]\n'
                               'accel_bias = ["50 ug", "50 ug"]\n', "sig.toml")
    code, _, err = run_cli(["montecarlo", str(cfg), "--members", str(m), "--sigma-file", str(sig), "--seed", "3",
                            "--out", str(tmp_path / "mc")], capsys)
    assert code == 0, err
    data = np.genfromtxt(tmp_path / "mc" / "aided_stats.csv", delimiter=",", names=True)
    for k in (12, 40, 60):                                        # update times (every 4th sample)
        dof = m * data["nees_dof"][k]
        tot = dof * data["nees_per_dof"][k]
        assert chi2.ppf(5e-7, dof) <= tot <= chi2.ppf(1 - 5e-7, dof), (k, data["nees_per_dof"][k])
        nis = 2 * m * data["position_fixnis_per_dof"][k]
        assert chi2.ppf(5e-7, 2 * m) <= nis <= chi2.ppf(1 - 5e-7, 2 * m), (k, nis / (2 * m))
