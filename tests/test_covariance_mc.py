"""The covariance analysis against Monte Carlo of the nonlinear direct model.

For the random constants alone, the sensor noise alone and both, parked and in cruise, the
sample standard deviation of 2000 members of the direct simulation (errors real - ideal) must
lie within its sampling band around the covariance sigma at every output time and for every
error column. With Gaussian members, (n - 1) s^2 / sigma^2 follows chi^2(n - 1); the band of
each comparison is its central (1 - ALPHA / m) interval, m the number of comparisons
(Bonferroni), so a correct implementation fails a test with probability < ALPHA = 1e-5 (well
below the project's 1e-4) whatever the correlation between times and columns. The band is
about +-8 % of sigma for 2000 members; the linearisation and discretisation errors of the
covariance model are far smaller (the expm and RK4 propagations agree to 1e-8,
tests/test_covariance.py). A sigma scaled by 1.25 must fail.
"""
import math

import numpy as np
import pytest
from scipy.stats import chi2

from inslab.batch import monte_carlo
from inslab.errormodel.covariance import COLUMNS, covariance
from inslab.errors import ErrorFactors
from inslab.scenario import Motion, NoiseSettings, RunSettings, Scenario

from conftest import ARCMIN, DEG_H, UG

ALPHA = 1e-5
MEMBERS = 2000
#: entries whose covariance sigma is below this fraction of the column's largest are not
#: compared (e.g. alpha_z driven only through second-order couplings)
REL_FLOOR = 1e-6

SIGMAS = ErrorFactors(
    tilt=(1 * ARCMIN, 1 * ARCMIN), azimuth=5 * ARCMIN, track_input=2 * ARCMIN, velocity=(0.1, 0.1),
    position=(ARCMIN / 60, ARCMIN / 60), gyro_drift=(0.01 * DEG_H, 0.01 * DEG_H, 0.03 * DEG_H),
    accel_bias=(50 * UG, 50 * UG), integrator1_offset=(20 * UG, 20 * UG),
    integrator2_offset=(0.005 * DEG_H, 0.005 * DEG_H), accel_scale=(100e-6, 100e-6),
    integrator1_gain=(50e-6, 50e-6), integrator2_gain=(50e-6, 50e-6),
    correction_gain=(100e-6, 100e-6, 100e-6),
)
ARW = math.radians(0.003) / 60.0          # 0.003 deg/sqrt(h) [rad/s^0.5]
NOISE = NoiseSettings(
    gyro_arw=(ARW, ARW, 2 * ARW), gyro_bias_instability=(0.005 * DEG_H,) * 3,
    gyro_correlation_time=(1800.0, 1800.0, 900.0), gyro_rrw=(0.002 * DEG_H / 60.0,) * 3,
    accel_vrw=(30 * UG, 30 * UG), accel_bias_instability=(20 * UG, 20 * UG),
    accel_correlation_time=(600.0, 300.0),
)
PARKED = Motion()
CRUISE = Motion("cruise", speed=250.0)


def _scenario(motion, noise):
    return Scenario(run=RunSettings(3600.0, 0.1, 60.0), motion=motion, noise=noise)


def band_check(samples: dict, sigma: dict, alpha: float = ALPHA):
    """Whether every sample std lies in its chi-square band around sigma.

    samples: column -> (members, n_out); sigma: column -> (n_out,). Returns (ok, worst, m):
    worst the (column, index, s / sigma) farthest outside relative to its band (or the
    closest to its edge), m the number of comparisons.
    """
    entries = []
    for c in COLUMNS:
        sig = np.asarray(sigma[c])
        keep = sig > REL_FLOOR * max(np.max(sig), 1e-300)
        x = samples[c]
        s = x.std(axis=0, ddof=1)
        for j in np.flatnonzero(keep):
            entries.append((c, j, s[j] / sig[j]))
    m = len(entries)
    n = samples[COLUMNS[0]].shape[0]
    lo = math.sqrt(chi2.ppf(alpha / (2 * m), n - 1) / (n - 1))
    hi = math.sqrt(chi2.isf(alpha / (2 * m), n - 1) / (n - 1))
    # distance in units of the band's half-width on the side of the deviation
    worst = max(entries, key=lambda e: (e[2] - 1) / (hi - 1) if e[2] > 1 else (1 - e[2]) / (1 - lo))
    ok = all(lo <= r <= hi for _, _, r in entries)
    return ok, worst, m, (lo, hi)


@pytest.fixture(scope="module")
def runs():
    return {}


CASES = [
    ("parked", "constants"), ("parked", "noise"), ("parked", "both"),
    ("cruise", "constants"), ("cruise", "noise"), ("cruise", "both"),
]


@pytest.mark.parametrize("motion,sources", CASES)
def test_monte_carlo_std_within_band_of_covariance_sigma(motion, sources):
    sc = _scenario(PARKED if motion == "parked" else CRUISE, NOISE if sources != "constants" else NoiseSettings())
    sig = SIGMAS if sources != "noise" else ErrorFactors()
    cov = covariance(sc, sig)
    seed = 1000 + CASES.index((motion, sources))
    mc = monte_carlo(sc, sig, MEMBERS, seed)
    np.testing.assert_allclose(mc.t_s, cov.t_s)
    sigma = {c: cov.std(c) for c in COLUMNS}
    ok, worst, m, band = band_check(mc.columns, sigma)
    assert m > 300  # every column at (nearly) every output time is compared
    assert ok, f"{motion}/{sources}: {worst} outside the band {band} ({m} comparisons)"
    # a deliberately wrong sigma (25 % too large or too small) fails
    for k in (1.25, 0.8):
        bad, _, _, _ = band_check(mc.columns, {c: k * s for c, s in sigma.items()})
        assert not bad
