"""The covariance-based requirements on the sensor noise alone (802M, the requirements' flight
after double gyrocompassing), verified by Monte Carlo of the direct model (alignment and flight): at the allowable ARW (alone) and for the equal-share budget of ARW and bias
instability, the members' 2σ of every figure lies within its sampling band around the
covariance's, and the covariance puts the binding figure exactly at its limit."""
import math

import numpy as np
import pytest
from scipy.stats import chi2

from inslab.batch import monte_carlo
from inslab.errormodel.covariance import covariance
from inslab.errors import ErrorFactors
from inslab.studies import noise_budget as nb
from inslab.studies.requirements import SPEC_802M, default_scenario, figure_columns, mc_ratio_series

ALPHA = 1e-5
MEMBERS = 600


@pytest.fixture(scope="module")
def allowance():
    sc = default_scenario(quick=True)
    return sc, nb.allowable_noise(sc)


def test_allowable_values_are_plausible_and_binding(allowance):
    sc, a = allowance
    deg_sqrt_h = math.radians(1.0) / 60.0
    deg_h = math.radians(1.0) / 3600.0
    # a navigation-grade 802M: ARW of thousandths of a deg/sqrt(h), bias instability of
    # thousandths to hundredths of a deg/h
    assert 1e-4 < a.allowable["gyro_arw"] / deg_sqrt_h < 0.1
    assert 1e-4 < a.allowable["gyro_bias_instability"] / deg_h < 0.1
    for k in a.allowable:
        assert a.ratios[k][a.binding[k]] == pytest.approx(1.0, rel=1e-12)
        assert max(a.ratios[k].values()) == pytest.approx(1.0, rel=1e-12)
    assert a.budget["gyro_arw"] == pytest.approx(a.allowable["gyro_arw"] / math.sqrt(2))


@pytest.mark.parametrize("case", ["arw_alone", "budget"])
def test_monte_carlo_verifies_the_covariance_figures(allowance, case):
    sc, a = allowance
    noise = nb._with(nb.NoiseSettings(gyro_correlation_time=(3600.0,) * 3), "gyro_arw", a.allowable["gyro_arw"]) \
        if case == "arw_alone" else nb.budget_noise(a)
    run = sc.replace(noise=noise)
    cov = covariance(run)
    mc = monte_carlo(run, ErrorFactors(), MEMBERS, seed=31 if case == "arw_alone" else 32)
    t = cov.t_s
    cols = figure_columns(run, mc.t_s, mc.columns)
    checks = []
    for fig in SPEC_802M.figures:
        # with [alignment] the noise acts in the alignment: the parking heading is compared too
        q2_mc, _ = mc_ratio_series(fig, mc.t_s, cols)
        q2_cov = nb.figure_two_sigma(cov, fig)
        w = fig.window(t) & (q2_cov > 0)
        checks += [(fig.key, j, q2_mc[j] / q2_cov[j]) for j in np.flatnonzero(w)]
    m = len(checks)
    # (2 sigma)^2 from n members: chi^2(n) / n for a single zero-mean component; a 2DRMS of
    # two components has at least n degrees of freedom: the one-component band is wider
    lo = math.sqrt(chi2.ppf(ALPHA / (2 * m), MEMBERS) / MEMBERS)
    hi = math.sqrt(chi2.isf(ALPHA / (2 * m), MEMBERS) / MEMBERS)
    bad = [c for c in checks if not lo <= c[2] <= hi]
    assert not bad, (bad[:5], lo, hi)
    ratios = nb.figure_ratios(cov, SPEC_802M)
    assert max(ratios.values()) <= 1.0 + 1e-9
