"""One budget for every error (inslab.studies.budget, issue 22): the convex allocation against a
problem solved by hand, its KKT conditions on the 802M flight, the figure definitions (each a
test the previous definition fails), the covariance's Var(H(t) - H(0)) with the alignment, and
the whole chain's Monte Carlo at the allocation inside its chi-square band."""
import math

import numpy as np
import pytest

from inslab.config import load_scenario
from inslab.errormodel.covariance import ROWS, covariance
from inslab.errors import ErrorFactors
from inslab.studies import budget as B
from inslab.studies import requirements as R

pytestmark = pytest.mark.slow
ARCMIN = math.radians(1.0 / 60.0)
DEG_H = math.radians(1.0) / 3600.0


# -- the allocation -----------------------------------------------------------------------------
def test_two_sources_two_figures_closed_form():
    """max log s1 + log s2 s.t. s1^2 + s2^2 <= 1, s1^2 <= 0.25: the first alone would give
    s1^2 = s2^2 = 1/2, which breaks the second; both bind: s1^2 = 1/4, s2^2 = 3/4 (Lagrange:
    1/(2 x2) = l1, 1/(2 x1) = l1 + l2 -> l1 = 2/3, l2 = 4/3)."""
    al = B.allocate([[1.0, 1.0], [1.0, 0.0]], [1.0, 0.25], [10.0, 10.0])
    assert al.sigma ** 2 == pytest.approx([0.25, 0.75], rel=1e-7)
    assert set(al.active) == {0, 1}
    assert al.kkt_residual < 1e-6
    # only the first binds when the second is loose: the equal share of it
    al = B.allocate([[1.0, 1.0], [1.0, 0.0]], [1.0, 0.9], [10.0, 10.0])
    assert al.sigma ** 2 == pytest.approx([0.5, 0.5], rel=1e-7)
    # weights: max 2 log s1 + log s2 s.t. x1 + x2 <= 1 -> x1 = 2/3
    al = B.allocate([[1.0, 1.0]], [1.0], [10.0, 10.0], weights=[2.0, 1.0])
    assert al.sigma ** 2 == pytest.approx([2 / 3, 1 / 3], rel=1e-7)
    # a source that feeds nothing goes to its cap; a cap below the optimum holds
    al = B.allocate([[1.0, 0.0]], [1.0], [10.0, 3.0])
    assert al.sigma == pytest.approx([1.0, 3.0]) and al.capped[1] and not al.feeds[1]
    al = B.allocate([[1.0, 1.0]], [1.0], [0.1, 10.0])
    assert al.sigma == pytest.approx([0.1, math.sqrt(0.99)], rel=1e-7)


@pytest.fixture(scope="module")
def flight():
    sc = R.default_scenario(True)
    return sc, B.solve(R.SPEC_802M, sc)


def test_kkt_of_the_802m_allocation(flight):
    """Every constraint holds, the active ones have non-negative multipliers that balance the
    objective's gradient of every free source (to 1e-5 of w/2: SLSQP's tolerance), and a capped
    source's multiplier of its bound is non-negative."""
    _, bud = flight
    al = bud.allocation
    assert al.success
    assert np.max(al.load) <= 1.0 + 1e-9
    assert al.active.size >= 1 and np.all(al.multipliers >= 0)
    assert al.kkt_residual < 1e-5
    x = al.sigma ** 2
    D = (np.asarray(bud.contributions.constraints()[0])[al.active] /
         np.asarray(bud.contributions.constraints()[1])[al.active, None]) * x / al.load[al.active, None]
    grad = D.T @ al.multipliers
    for i in np.flatnonzero(al.capped & al.feeds):
        assert 0.5 - grad[i] >= -1e-5
    # the allocation beats the equal split in the objective and meets the figures exactly where they bind
    assert np.sum(np.log(al.sigma[al.feeds])) > np.sum(np.log(al.equal[al.feeds]))
    r = bud.contributions.ratios(al.sigma)
    for f in bud.binding():
        assert r[f] == pytest.approx(1.0, abs=1e-6)
    # the tilt and azimuth are the alignment's: not sources
    assert not {"tilt[0]", "tilt[1]", "azimuth"} & {s.name for s in bud.sources}


# -- the figure definitions (each failed by the previous definition) -------------------------------
def test_ground_speed_is_along_the_track():
    """A velocity error at right angles to the track changes the ground speed by second order
    only: 1 m/s across a 230 m/s track is 2.2 mm/s along it; |dv| (the old figure) said 1 m/s."""
    cols = {"vn_mps": np.array([230.0, 0.0]), "ve_mps": np.array([0.0, 0.0]),
            "err_vn_mps": np.array([0.0, 0.3]), "err_ve_mps": np.array([1.0, 0.4])}
    g = R.components(cols, "speed")[0]
    assert g[0] == pytest.approx(math.hypot(230.0, 1.0) - 230.0, rel=1e-12) and g[0] < 3e-3
    assert g[1] == pytest.approx(0.5)                  # at rest: |dv|
    assert np.hypot(*R.components(cols, "velocity"))[0] == pytest.approx(1.0)


def test_vertical_is_the_deviation_of_the_vertical():
    """(alpha, alpha) deviates the vertical by sqrt(2) alpha, not alpha (the old max)."""
    a = 3.0
    cols = {"alpha_x_arcmin": np.array([[a]]), "alpha_y_arcmin": np.array([[a]])}
    fig = next(f for f in R.SPEC_802M.figures if f.key == "vertical")
    r = R.figure_ratio(fig, np.array([0.0]), cols)[0]
    assert r * fig.limit == pytest.approx(math.sqrt(2) * a * ARCMIN, rel=1e-12)


def test_attitude_output_is_the_output_channels():
    """The attitude figure reads the six output channels (pick-offs included), not the platform
    angles: a 0.4 deg digital converter error alone is 0.4 deg of that channel's figure."""
    z = np.zeros((1, 1))
    cols = {n: z for n in ("err_roll_arcmin", "err_pitch_arcmin", "err_heading_output_arcmin",
                           "err_roll_digital_arcmin", "err_pitch_digital_arcmin")}
    cols["err_heading_output_digital_arcmin"] = np.full((1, 1), 24.0)
    cols.update({"alpha_x_arcmin": z, "alpha_y_arcmin": z, "alpha_z_arcmin": z, "err_track_arcmin": z})
    fig = next(f for f in R.SPEC_802M.figures if f.key == "attitude_output")
    assert R.figure_ratio(fig, np.array([0.0]), cols)[0] == pytest.approx(0.4 / 0.5, rel=1e-12)


def test_covariance_ground_speed_and_vertical_definitions(flight):
    """The covariance's ground-speed variance is u^T P u of the velocity error (u from the true
    velocity; the sum of both at rest) and the vertical's var_x + var_y."""
    sc, bud = flight
    res = B.reference_covariance(sc, bud.sources)
    fig = {f.key: f for f in R.SPEC_802M.figures}
    comp = B.figure_components(fig["ground_speed"], res, bud.truth)[0]
    v = sum(np.sum(x, axis=1) for x in res.row_variance(comp.rows).values())
    vn, ve = ROWS.index("err_vn_mps"), ROWS.index("err_ve_mps")
    rows = res.output_rows[:, [vn, ve]]
    full = {k: x for k, x in res.row_variance(rows).items()}
    j = int(np.argmax(np.hypot(*bud.truth.v.T)))
    u = bud.truth.v[j] / np.hypot(*bud.truth.v[j])
    # from the per-source 2x2 covariance at time j: the constants' S and the noise P
    HS = res.row_sensitivity(rows)[j]
    P = sum(np.outer(HS[:, k], HS[:, k]) * s ** 2 for k, s in enumerate(res.sigmas.packed()))
    for name, Pn in res.dx_covariance.items():
        P = P + rows[j] @ Pn[j] @ rows[j].T
    assert v[j] == pytest.approx(u @ P @ u, rel=1e-9)
    assert v[0] == pytest.approx(sum(x[0].sum() for x in full.values()), rel=1e-9)   # at rest
    comp = B.figure_components(fig["vertical"], res, bud.truth)[0]
    vv = sum(np.sum(x, axis=1) for x in res.row_variance(comp.rows).values())
    tv = res.total_variance("alpha_x_arcmin") + res.total_variance("alpha_y_arcmin")
    assert vv == pytest.approx(tv * ARCMIN ** 2, rel=1e-9)


# -- Var(H(t) - H(0)) with the alignment ----------------------------------------------------------
def test_heading_change_variance_against_monte_carlo_and_the_sensitivity():
    """Parked 2 h after double gyrocompassing with gyro ARW and bias instability and a drift:
    (1) the constants' Var(H(t) - H(0)) is exactly (dH(t)/de - dH(0)/de)^2 sigma^2; (2) the noise
    cross term of the exact (expm) and the RK4 propagation agree to 1e-6; (3) a Monte Carlo of
    1500 members of the direct chain has the mean square of H(t) - H(0) inside the chi-square
    band of the covariance (central 1 - 1e-5 over the 3 times compared); the covariance that
    forgets the cross term (Var H(t) + Var H(0)) lies outside it."""
    from scipy.stats import chi2

    from inslab.batch import monte_carlo

    sc = load_scenario({
        "run": {"duration": "2 h", "step": "1 s", "output_interval": "600 s"},
        "start": {"latitude": "55.75 deg", "longitude": "37.62 deg", "track": "45 deg"},
        "alignment": {"mode": "double_gyrocompassing", "model": "small_angle", "step": "0.2 s",
                      "output_interval": "30 s"},
        "noise": {"gyro_arw": ["0.003 deg/h^0.5"] * 3, "gyro_bias_instability": ["0.004 deg/h"] * 3,
                  "gyro_correlation_time": ["1 h"] * 3}})
    sig = ErrorFactors(gyro_drift=(0.004 * DEG_H,) * 3)
    a, b = covariance(sc, sig, method="expm"), covariance(sc, sig, method="rk4")
    h = ROWS.index("err_heading_arcmin")
    H = a.output_rows[:, h:h + 1]
    dS = a.row_sensitivity(H, H[0])[:, 0]
    exact = (dS * sig.packed()) ** 2
    va = a.row_variance(H, H[0])
    assert va["gyro_drift"][:, 0] == pytest.approx(exact.sum(axis=1), rel=1e-12, abs=1e-30)
    vb = b.row_variance(b.output_rows[:, h:h + 1], b.output_rows[0, h:h + 1])
    for k in ("gyro_arw", "gyro_bias_instability"):
        assert vb[k][1:, 0] == pytest.approx(va[k][1:, 0], rel=1e-6)
    n = 1500
    mc = monte_carlo(sc, sig, n, seed=2201)
    Hm = np.asarray(mc.columns["err_track_arcmin"]) + np.asarray(mc.columns["alpha_z_arcmin"])
    d = Hm - Hm[:, :1]
    js = [3, 6, 12]
    lo, hi = chi2.ppf([1e-5 / 6, 1 - 1e-5 / 6], n) / n
    tot = sum(v[:, 0] for v in va.values())
    indep = sum(a.row_variance(H)[k][:, 0] + a.row_variance(H)[k][0, 0] for k in va)
    for j in js:
        ratio = np.mean(d[:, j] ** 2) / tot[j]
        assert lo <= ratio <= hi, (j, ratio, lo, hi)
    assert any(not lo <= np.mean(d[:, j] ** 2) / indep[j] <= hi for j in js)


# -- the study ------------------------------------------------------------------------------------
def test_the_verification_monte_carlo_at_the_allocation(flight):
    """The whole chain (alignment with noise, the flight, pick-offs) at the allocated sigmas:
    every figure's MC 2 sigma over the covariance's at its critical time inside the band (the
    central 1 - 1e-4/6 of chi-square(n)/n for each of the 6 figures: a correct implementation
    fails < 1e-4), every figure within its limit up to the band, and the binding ones within the
    band of their limit."""
    _, bud = flight
    ver = R.verify(bud, 2000)
    lo, hi = ver["band"]
    assert 0.9 < lo < hi < 1.1
    for k, v in ver["figures"].items():
        assert v["agrees"], (k, v["mc_over_cov"], lo, hi)
        assert v["mc_ratio"] <= hi
        if k in bud.binding():
            assert v["cov_ratio"] == pytest.approx(1.0, abs=1e-6)
            assert lo <= v["mc_ratio"] <= hi
