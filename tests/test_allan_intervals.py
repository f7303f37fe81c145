"""The printed numbers of ``inslab allan`` against formulas written here, not against each other:
the floor time (the fitted model's minimum, in closed form), its Gauss-Markov equivalent (the
peak of the Gauss-Markov Allan deviation, found here by a scalar maximisation) and the 95 %
intervals of ``allan.csv`` (scipy.stats.chi2 with the equivalent degrees of freedom of NIST SP
1065 table 5, written here)."""
import json
import math
import tomllib

import numpy as np
import pytest
from scipy.optimize import minimize_scalar
from scipy.stats import chi2

from inslab.cli import run_cli
from inslab.noise.allan_fit import fit_allan, simulate

DEG_H = math.pi / 180 / 3600
TAU0 = 0.1
N_SAMPLES = 2 ** 14
#: white rate 0.002 deg/sqrt(h) [rad/s^0.5] and a rate random walk [rad/s^1.5] whose crossing
#: with it (sqrt(3) N / K ~ 100 s) is inside the octave taus (0.1 .. 204.8 s)
ARW = 0.002 * math.pi / 180 / 60
RRW = 1e-8
#: the log of the CLI's run: a rate random walk 3 times larger (the crossing ~30 s), the
#: largest term at the longest taus, so that both edf formulas are used
RRW_CLI = 3e-8
#: the flicker floor's coefficient, IEEE Std 952: avar = (2 ln 2 / pi) B^2
FLOOR_COEF = math.sqrt(2.0 * math.log(2.0) / math.pi)
#: the floor time is the minimum of the fitted curve on a geometric grid of 2001 points from the
#: first to the last tau: within half a grid step of the exact minimum
GRID_RTOL = (2 ** 11) ** (1 / 2000) - 1.0


def _gm_peak():
    """(x*, ratio): the Gauss-Markov Allan deviation sigma * sqrt(2/x^2 (x - 3/2 + 2 e^-x -
    e^-2x / 2)), x = tau / T, is largest at x* where it is ratio * sigma."""
    g = lambda x: 2.0 / x ** 2 * (x - 1.5 + 2.0 * math.exp(-x) - 0.5 * math.exp(-2.0 * x))  # noqa: E731
    r = minimize_scalar(lambda x: -g(x), bounds=(0.5, 5.0), method="bounded", options={"xatol": 1e-10})
    return r.x, math.sqrt(g(r.x))


def _model_minimum(q, n, k, r, tau_lo, tau_hi):
    """Where 3 Q^2/tau^2 + N^2/tau + c B^2 + K^2 tau/3 + R^2 tau^2/2 is lowest on [tau_lo,
    tau_hi]: its derivative times tau^3 is R^2 tau^4 + K^2/3 tau^3 - N^2 tau - 6 Q^2 (B drops
    out), whose one positive root (Descartes) is the minimum; tau_hi when there is none (K = R
    = 0: the curve falls all the way). Q = R = 0: sqrt(3) N / K."""
    if q == 0.0 and r == 0.0:
        t = math.sqrt(3.0) * n / k if k > 0 else math.inf
    else:
        roots = np.roots([r * r, k * k / 3.0, 0.0, -n * n, -6.0 * q * q])
        pos = [x.real for x in roots if abs(x.imag) < 1e-9 * abs(x) and x.real > 0]
        t = pos[0] if pos else math.inf
    return min(max(t, tau_lo), tau_hi)


def _edf_nist(n_phase, m, kind):
    """NIST SP 1065 table 5 (overlapping Allan variance), N the number of phase points."""
    N, m = float(n_phase), np.asarray(m, dtype=float)
    if kind == "white":
        return (3.0 * (N - 1.0) / (2.0 * m) - 2.0 * (N - 2.0) / N) * 4.0 * m * m / (4.0 * m * m + 5.0)
    return (N - 2.0) / (m * (N - 3.0) ** 2) * ((N - 1.0) ** 2 - 3.0 * m * (N - 1.0) + 4.0 * m * m)


def test_gm_peak_and_edf_formulas():
    from inslab.noise.datasheet import FLICKER_FLOOR, GM_PEAK_RATIO, GM_PEAK_TAU

    x, ratio = _gm_peak()
    assert x == pytest.approx(GM_PEAK_TAU, rel=1e-7) and ratio == pytest.approx(GM_PEAK_RATIO, rel=1e-8)
    assert FLICKER_FLOOR == pytest.approx(FLOOR_COEF, rel=1e-15)
    allantools = pytest.importorskip("allantools")
    for m in (1, 2, 64, 1024):
        assert _edf_nist(N_SAMPLES + 1, m, "white") == pytest.approx(allantools.edf_simple(N_SAMPLES + 1, m, 0), rel=1e-12)
        assert _edf_nist(N_SAMPLES + 1, m, "rw") == pytest.approx(allantools.edf_simple(N_SAMPLES + 1, m, -2), rel=1e-12)


@pytest.mark.parametrize("terms,k", [
    (("random_walk", "bias_instability", "rate_random_walk"), RRW),   # a minimum inside
    (("random_walk", "bias_instability"), 0.0),                        # K = 0: the longest tau
])
def test_floor_time_is_the_closed_form_minimum(terms, k):
    y = simulate([0.0, ARW ** 2, 0.0, k * k, 0.0], TAU0, N_SAMPLES, np.random.default_rng(0))[0]
    pts, fit = fit_allan(y, TAU0, terms, bootstrap=20)
    v = fit.values
    assert v["quantisation"] == 0.0 and v["rate_ramp"] == 0.0
    want = _model_minimum(0.0, v["random_walk"], v["rate_random_walk"], 0.0, pts.tau[0], pts.tau[-1])
    if k:
        assert pts.tau[0] < want < pts.tau[-1]
        assert want == pytest.approx(math.sqrt(3.0) * v["random_walk"] / v["rate_random_walk"], rel=1e-12)
        assert fit.floor_time == pytest.approx(want, rel=GRID_RTOL)
    else:
        assert fit.floor_time == pts.tau[-1] == want
    x, ratio = _gm_peak()
    assert fit.floor == pytest.approx(FLOOR_COEF * v["bias_instability"], rel=1e-12)
    assert fit.gm_sigma == pytest.approx(fit.floor / ratio, rel=1e-7)
    assert fit.gm_time == pytest.approx(fit.floor_time / x, rel=1e-7)


@pytest.fixture(scope="module")
def cli_out(tmp_path_factory):
    d = tmp_path_factory.mktemp("allan_intervals")
    y = simulate([0.0, ARW ** 2, 0.0, RRW_CLI ** 2, 0.0], TAU0, N_SAMPLES, np.random.default_rng(0))[0]
    t = np.arange(N_SAMPLES) * TAU0
    (d / "log.csv").write_text("time [s],gx [deg/h]\n" + "".join(f"{a:.4f},{b / DEG_H:.12g}\n" for a, b in zip(t, y)))
    assert run_cli(["allan", str(d / "log.csv"), "--out", str(d / "out"), "--bootstrap", "20"]) == 0
    fit = json.loads((d / "out" / "fit.json").read_text())["axes"]["gx"]
    rows = np.loadtxt(d / "out" / "allan.csv", delimiter=",", skiprows=1)
    return d / "out", fit, rows


def test_printed_floor_time_and_gauss_markov(cli_out):
    out, fit, rows = cli_out
    si = {k: t["si"] for k, t in fit["terms"].items()}
    want = _model_minimum(si["quantisation"], si["random_walk"], si["rate_random_walk"], si["rate_ramp"],
                          rows[0, 0], rows[-1, 0])
    assert rows[0, 0] < want < rows[-1, 0]  # the minimum inside: the crossing, not an end
    assert fit["floor"]["tau_s"] == pytest.approx(want, rel=GRID_RTOL)
    x, ratio = _gm_peak()
    floor = FLOOR_COEF * si["bias_instability"] / DEG_H
    assert fit["floor"]["value"] == pytest.approx(floor, rel=1e-9)
    assert fit["gauss_markov"]["sigma"] == pytest.approx(floor / ratio, rel=1e-7)
    assert fit["gauss_markov"]["correlation_time_s"] == pytest.approx(fit["floor"]["tau_s"] / x, rel=1e-7)
    noise = tomllib.loads((out / "noise.toml").read_text())["noise"]
    assert float(noise["gyro_floor_time"].split()[0]) == pytest.approx(want, rel=GRID_RTOL + 1e-6)
    assert float(noise["gyro_bias_instability_floor"].split()[0]) == pytest.approx(floor, rel=1e-5)


def test_printed_intervals_are_chi_squared(cli_out):
    _out, fit, rows = cli_out
    tau, adev, lo, hi, edf = rows.T
    si = {k: t["si"] for k, t in fit["terms"].items()}
    # the random-walk FM formula where the fitted K or R term is the largest at tau, else white FM
    terms = np.stack([3 * si["quantisation"] ** 2 / tau ** 2, si["random_walk"] ** 2 / tau,
                      FLOOR_COEF ** 2 * si["bias_instability"] ** 2 + 0 * tau,
                      si["rate_random_walk"] ** 2 * tau / 3, si["rate_ramp"] ** 2 * tau ** 2 / 2], axis=1)
    rw = np.argmax(terms, axis=1) >= 3
    assert rw.any() and not rw.all()  # both formulas are exercised
    m = np.rint(tau / TAU0)

    def intervals(n_phase):
        e = np.maximum(np.where(rw, _edf_nist(n_phase, m, "rw"), _edf_nist(n_phase, m, "white")), 1.0)
        return e, adev * np.sqrt(e / chi2.ppf(0.975, e)), adev * np.sqrt(e / chi2.ppf(0.025, e))

    # inslab's N is the number of rate samples, the standard's the phase points (one more):
    # with the same N the intervals agree to the CSV's 10 digits ...
    e, lo_n, hi_n = intervals(N_SAMPLES)
    np.testing.assert_allclose(edf, e, rtol=1e-5)
    np.testing.assert_allclose(lo, lo_n, rtol=1e-9)
    np.testing.assert_allclose(hi, hi_n, rtol=1e-9)
    # ... and with the standard's N + 1 to 1e-4 (measured: 1.5e-5 for lo, 4.9e-5 for hi, at the
    # longest tau, random-walk FM, m = N/8; the edf is a little smaller: the intervals a hair wider)
    _e, lo_p, hi_p = intervals(N_SAMPLES + 1)
    np.testing.assert_allclose(lo, lo_p, rtol=1e-4)
    np.testing.assert_allclose(hi, hi_p, rtol=1e-4)
    assert np.all(lo <= lo_p) and np.all(hi >= hi_p)
