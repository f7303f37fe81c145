"""The fit of the IEEE Allan-variance model: its solver, its simulator, a round trip from
inslab.noise, and the coverage of its intervals over many seeded series."""
import math

import numpy as np
import pytest
from scipy.optimize import least_squares
from scipy.stats import binom

from conftest import FULL
from inslab.noise import NoiseSettings, member_keys, sequence
from inslab.noise.allan import allan_deviation
from inslab.noise.allan_fit import TERMS, _solve, allan_points, design, fit_allan, flicker_psd, log_bias, simulate
from inslab.noise.datasheet import FLICKER_FLOOR


@pytest.mark.parametrize("seed", range(4))
def test_solver_matches_scipy_least_squares(seed):
    # the projected Gauss-Newton/NNLS solver reaches the optimum SciPy's bounded trust-region
    # solver finds on the same objective (to 1e-9 of the objective)
    y = simulate([1e-4, 1e-6, 1e-8, 4e-12, 1e-16], 0.1, 2 ** 15, np.random.default_rng(seed))[0]
    pts = allan_points(y, 0.1)
    mask = np.ones(len(TERMS), bool)
    p = _solve(pts.tau, pts.adev ** 2, pts.edf, mask)
    a, w = design(pts.tau), np.sqrt(pts.edf / 2)
    t = np.log(pts.adev ** 2) - log_bias(pts.edf)
    sc = np.maximum(p, 1e-30) + 1e-3 * np.max(pts.adev[:, None] ** 2 / a, axis=0) * (p == 0)
    sol = least_squares(lambda x: w * (np.log(a @ (x * sc)) - t), np.ones(5), bounds=(0, np.inf),
                        xtol=1e-15, ftol=1e-15, gtol=1e-15)
    ours = float(np.sum((w * (np.log(a @ p) - t)) ** 2))
    assert ours <= 2 * sol.cost + 1e-9


@pytest.mark.parametrize("seed", range(3))
def test_signed_solver_matches_scipy_least_squares(seed):
    # the signed fit (no bound on p, the intervals' estimator) reaches the optimum of SciPy's
    # unbounded trust-region solver on the same objective (to 1e-9 of the objective), and a
    # term absent from the data may come out negative
    y = simulate([0.0, 1e-6, 1e-8, 4e-12, 0.0], 0.1, 2 ** 13, np.random.default_rng(seed))[0]
    pts = allan_points(y, 0.1)
    mask = np.ones(len(TERMS), bool)
    p0 = _solve(pts.tau, pts.adev ** 2, pts.edf, mask)
    p = _solve(pts.tau, pts.adev ** 2, pts.edf, mask, p0, signed=True)
    a, w = design(pts.tau), np.sqrt(pts.edf / 2)
    t = np.log(pts.adev ** 2) - log_bias(pts.edf)
    sc = np.max(pts.adev[:, None] ** 2 / a, axis=0)
    res = lambda x: w * (np.log(np.maximum(a @ (x * sc), 1e-300)) - t)  # noqa: E731
    sol = least_squares(res, p0 / sc, xtol=1e-15, ftol=1e-15, gtol=1e-15)
    ours = float(np.sum((w * (np.log(a @ p) - t)) ** 2))
    assert ours <= 2 * sol.cost + 1e-9
    assert ours <= float(np.sum((w * (np.log(a @ p0) - t)) ** 2)) + 1e-12  # never worse than the bounded fit


def test_flicker_psd_is_the_aliased_average_of_flicker():
    # the PSD of flicker averaged over tau0, written here as the alias sum itself: sum over k of
    # S(f + k/tau0) sinc^2((f + k/tau0) tau0), S = B^2 / (2 pi |f|), 2 * 10^5 aliases each side
    # and the tail beyond by its integral (terms ~ k^-3: the tail's error ~ K^-4, 1e-21)
    tau0, b = 0.1, 1.7
    x = np.array([1e-4, 0.01, 0.1, 0.25, 0.4, 0.5])
    kk = np.arange(-200000, 200001)
    direct = []
    for xi in x:
        fk = (xi + kk) / tau0
        terms = b * b / (2 * math.pi * np.abs(fk)) * np.sinc(fk * tau0) ** 2
        tail = 2 * b * b / (2 * math.pi) * np.sin(math.pi * xi) ** 2 / math.pi ** 2 * tau0 * 0.5 / 200000.5 ** 2
        direct.append(terms.sum() + tail)
    np.testing.assert_allclose(flicker_psd(x, b, tau0), direct, rtol=1e-9)
    # and at low frequency it is the flicker PSD itself
    assert flicker_psd(1e-6, b, tau0) == pytest.approx(b * b / (2 * math.pi * 1e-6 / tau0), rel=1e-6)


def test_simulated_flicker_has_the_flat_allan_variance_at_every_tau():
    # the expected overlapping Allan variance of the simulator's flicker, exactly: its FFT bins
    # are independent with the variance 2 P(f_j) / (n tau0) of each (one-sided PSD over the
    # bin's width 1/(n tau0)), and ybar_(k+m) - ybar_k filters bin f by |H|^2 = 4 sin^4(pi f m
    # tau0) / (m^2 sin^2(pi f tau0)): flat at (2 ln 2 / pi) B^2 within 0.5 % from m = 1 (point
    # samples of the band-limited process: 1.19 at m = 1) to n / 64, where the record's missing
    # frequencies below 1/(n tau0) start to show
    n, tau0 = 4096, 0.1
    f = np.arange(1, n // 2 + 1) / (n * tau0)
    var = 2 * flicker_psd(f * tau0, 1.0, tau0) / (n * tau0)
    var[-1] /= 2  # the Nyquist bin is one real coefficient
    for m in 2 ** np.arange(0, 7):
        h2 = 4 * np.sin(np.pi * f * m * tau0) ** 4 / (m * m * np.sin(np.pi * f * tau0) ** 2)
        assert 0.5 * np.sum(var * h2) == pytest.approx(FLICKER_FLOOR ** 2, rel=5e-3), m


def test_simulated_terms_have_their_closed_forms():
    # the bootstrap's simulator: each term's Allan variance (mean of 24 series) against the
    # IEEE closed form at every tau from tau0 (the samples are averages over tau0, so even m = 1
    # has it); the sd of the mean of 24 estimates at the longest tau kept (>= 64 clusters) is
    # < 4 %: 15 % tolerance
    rng = np.random.default_rng(9)
    n, tau0 = 2 ** 14, 0.1
    for i, name in enumerate(TERMS):
        if name == "rate_ramp":
            continue
        p = np.zeros(5)
        p[i] = 1.0
        y = simulate(p, tau0, n, rng, 24)
        a = allan_deviation(y[0], tau0)
        keep = a.m * 64 <= n
        avar = np.mean([allan_deviation(r, tau0).adev ** 2 for r in y], axis=0)[keep]
        theory = design(a.tau[keep])[:, i]
        np.testing.assert_allclose(avar, theory, rtol=0.15, err_msg=name)
        # m = 1, 2: 24 x 2^14 samples, sd of the mean < 0.5 %: 3 % (a point-sampled flicker is
        # 19 % and 9 % high there, a point-sampled random walk 50 % and 12 %)
        np.testing.assert_allclose(avar[:2], theory[:2], rtol=0.03, err_msg=name)
    assert design([1.0])[0, 2] == pytest.approx(FLICKER_FLOOR ** 2)
    # a ramp R t has the Allan variance R^2 tau^2 / 2 exactly
    y = simulate([0, 0, 0, 0, 4.0], tau0, 1024, rng)[0]
    a = allan_deviation(y, tau0)
    np.testing.assert_allclose(a.adev ** 2, 4.0 * a.tau ** 2 / 2, rtol=1e-9)


#: the round trip: white rate and rate random walk drawn by inslab.noise (the kernels'
#: generator), fitted with all five terms as ``inslab allan`` does
N_TRUE, K_TRUE, TAU, STEPS, SEEDS = 1e-3, 2e-6, 0.1, 2 ** 14, 40


@pytest.fixture(scope="module")
def round_trip():
    noise = NoiseSettings(gyro_arw=(N_TRUE,) * 3, gyro_rrw=(K_TRUE,) * 3)
    fits = {}
    for level in (0.95, 0.9999):
        fits[level] = []
    for j, key in enumerate(member_keys(2024, SEEDS)):
        y = sequence(noise, TAU, key, STEPS)[:, 0]
        for level in fits:
            fits[level].append(fit_allan(y, TAU, bootstrap=50, seed=j, level=level)[1])
    return fits


def test_round_trip_arw_inside_interval(round_trip):
    # N inside its 99.99 % interval for >= 38 of 40 seeds (95 %): with that coverage the
    # chance of 3 or more misses is < 1e-7; a nominal 95 % interval misses <= 10 of 40
    # (P(Bin(40, 0.05) >= 11) = 2.6e-5)
    inside = [f.lo["random_walk"] <= N_TRUE <= f.hi["random_walk"] for f in round_trip[0.9999]]
    assert sum(inside) >= 38, sum(inside)
    misses95 = sum(not (f.lo["random_walk"] <= N_TRUE <= f.hi["random_walk"]) for f in round_trip[0.95])
    assert misses95 <= 10, misses95


def test_round_trip_values(round_trip):
    # the mean of 40 fitted N within 1 % (sd of one fit ~1.5 %, of the mean 0.25 %: 4 sd); the
    # rate random walk (ADEV 1.6e-5 at the longest tau against the white 7e-5) is below what
    # 27 min of data resolve: only its 99.99 % interval is checked, to hold the truth
    fits = round_trip[0.95]
    assert np.mean([f.values["random_walk"] for f in fits]) == pytest.approx(N_TRUE, rel=0.01)
    inside = [f.lo["rate_random_walk"] <= K_TRUE <= f.hi["rate_random_walk"] for f in round_trip[0.9999]]
    assert sum(inside) >= 38, sum(inside)


def test_allan_variance_along_the_last_axis_is_the_deviation_of_each_row():
    """The bootstrap's rows and a single series use one estimator: bit-identical."""
    from inslab.noise.allan import allan_variance, octave_factors

    rng = np.random.default_rng(7)
    for n in (64, 1001, 2 ** 14):
        ys = simulate([1e-8, 1e-6, 1e-9, 1e-12, 0.0], 0.1, n, rng, 4) + 2.0
        m = octave_factors(n)
        rows = allan_variance(ys, m)
        assert rows.shape == (4, m.size)
        for y, av in zip(ys, rows):
            assert np.array_equal(np.sqrt(av), allan_deviation(y, 0.1, m).adev)
    with pytest.raises(ValueError, match="m = 64"):
        allan_variance(ys[0, :100], [64])


def test_log_header_units_in_brackets_or_parentheses(tmp_path):
    """A log's header takes a unit as a track file's does: "gx [deg/h]" or "gx (deg/h)"."""
    from inslab.noise.allan_log import read_log

    body = "".join(f"{i * 0.1:.1f},{math.sin(i)}\n" for i in range(100))
    (tmp_path / "b.csv").write_text("# a comment\ntime [s],gx [deg/h]\n" + body)
    (tmp_path / "p.csv").write_text("time (s), gx (deg/h)\n" + body)
    b, p = read_log(tmp_path / "b.csv"), read_log(tmp_path / "p.csv")
    assert p.names == b.names == ["gx"] and p.units == b.units == ["deg/h"]
    assert p.tau0 == b.tau0 and np.array_equal(p.rates, b.rates)


# -- coverage: noise simulated from known parameters is fitted back inside its interval ----------
#: white rate, flicker and rate random walk, each the largest term over some octaves of 4096
#: samples of 0.1 s (N^2/tau = floor at 1 s, K crosses the floor at 5 s); quantisation and ramp
#: absent (their truth is 0: covered when the term is reported not determined, lo = 0)
COVER_AMP = (0.0, 1.0, 1.5, 0.775, 0.0)
#: all five present: quantisation the largest term at the first octave, the ramp at the last
COVER_AMP_ALL = (0.316, 1.0, 1.5, 0.775, 0.2)
COVER_N, COVER_TAU0 = 4096, 0.1
#: a correct implementation fails the coverage assertion of one term with probability below
#: FAIL_P / 5 (five terms: below FAIL_P in all)
FAIL_P = 1e-4


def _coverage(amp, series, bootstrap, first_seed=0):
    """Per term: how many of ``series`` logs (simulated from ``amp``, seeds [24, s]) have the
    truth inside the fit's 95 % interval, how many have it determined; the fitted values and
    the interval widths, (series, 5) each."""
    amp = np.asarray(amp)
    inside = np.zeros((series, 5), bool)
    det = np.zeros((series, 5), bool)
    values, width = np.zeros((series, 5)), np.zeros((series, 5))
    for j in range(series):
        s = first_seed + j
        y = simulate(amp ** 2, COVER_TAU0, COVER_N, np.random.default_rng([24, s]))[0]
        fit = fit_allan(y, COVER_TAU0, bootstrap=bootstrap, seed=s)[1]
        for i, k in enumerate(TERMS):
            inside[j, i] = fit.lo[k] <= amp[i] <= fit.hi[k]
            det[j, i] = fit.determined[k]
            values[j, i], width[j, i] = fit.values[k], fit.hi[k] - fit.lo[k]
    return inside, det, values, width


def _assert_coverage(amp, inside, det, values, width, report, informative=(1, 2)):
    """Each term's count inside >= the fewest that a 95 % coverage reaches with probability
    > 1 - FAIL_P / 5."""
    n = inside.shape[0]
    for i, k in enumerate(TERMS):
        c = inside[:, i].mean()
        report.append(f"{k}: coverage {c:.3f} +- {math.sqrt(c * (1 - c) / n):.3f} (n = {n}, determined "
                      f"{det[:, i].mean():.2f})")
    for i, k in enumerate(TERMS):
        least = int(binom.ppf(FAIL_P / 5, n, 0.95))
        assert binom.cdf(least - 1, n, 0.95) < FAIL_P / 5
        assert inside[:, i].sum() >= least, (k, inside[:, i].sum(), least, report)
    # the intervals are informative, not [0, inf): the terms ``informative`` determined in >= 90 %
    # of logs, their median width within a factor 2 of the width 2 x 1.96 sd of the fitted
    # values over the logs (the Monte Carlo spread of the printed, bounded values; the intervals
    # come from each log's own bootstrap of the signed fit, whose spread is larger, and are
    # the union of two scales' intervals: N 1.64 and B 1.57 in the first setting, Q 1.11 and
    # N 1.18 with all five, measured)
    for i in informative:
        name = list(TERMS)[i]
        assert det[:, i].mean() >= 0.9, name  # measured: N 100 %, B 98-100 %; Q 100 % with all five
        ratio = np.median(width[:, i]) / (2 * 1.96 * np.std(values[:, i]))
        report.append(f"{name}: median width / (3.92 sd of the values) = {ratio:.3f}")
        assert 1 / 2 < ratio < 2, (name, ratio)
    print("\n".join(report))


def test_intervals_cover_the_truth_in_95_percent_of_logs():
    # 240 logs, 100 bootstrap series each (~30 s): per term the count inside >= 212 (88.3 %;
    # a correct 95 % interval falls below with probability 1.2e-5, the exact binomial tail,
    # 6e-5 for the five terms); an interval half as wide (coverage ~70 %: P(pass) 1e-11) fails
    inside, det, values, width = _coverage(COVER_AMP, 240, 100)
    _assert_coverage(COVER_AMP, inside, det, values, width, [f"absent Q, R: {COVER_AMP}"])
    # the absent terms are reported not determined in (nearly) every log
    assert det[:, 0].mean() <= 0.1 and det[:, 4].mean() <= 0.1


@pytest.mark.slow
def test_intervals_cover_the_truth_with_all_five_terms():
    # quantisation and ramp present and identifiable, every term held to 95 % (the exact
    # binomial tail, as above): 1000 logs with INSLAB_FULL=1, >= 919 inside per term (a correct
    # 95 % interval fails with probability 1.2e-5; a true 0.90 passes with probability 2 %, 0.92
    # with 58 %, 0.93 with 92 %); 300 logs otherwise, >= 267 (9e-6; 0.85 passes with 3 %, 0.88
    # with 34 %, 0.90 with 75 %: it catches a gross loss only). (B is determined in 89 % of
    # these logs, so Q and N are the informative ones here.) The previous intervals (one scale
    # per term, not the union of basic_intervals) had the ramp inside for 913 of these 1000 logs,
    # failing the full form, 271 of the first 300, passing the short one; the union is checked
    # exactly by test_intervals_are_the_union_of_both_scales
    series = 1000 if FULL else 300
    inside, det, values, width = _coverage(COVER_AMP_ALL, series, 100, first_seed=10 ** 6)
    _assert_coverage(COVER_AMP_ALL, inside, det, values, width, [f"all five: {COVER_AMP_ALL}"], informative=(0, 1))


def test_intervals_are_the_union_of_both_scales():
    # basic_intervals against the basic intervals written out: with B = 39 draws the order
    # statistics (B + 1) 0.025 and (B + 1) 0.975 are the smallest and the largest draw; per
    # term (signed estimate; smallest, largest draw) and the interval by hand
    from inslab.noise.allan_fit import basic_intervals

    signed = np.array([1.0, 0.01, -0.04, 0.0, 4.0])
    ends = np.array([[0.64, 1.44], [-0.5, 0.6], [-0.09, 0.16], [0.0, 0.0], [2.25, 6.25]])
    frac = np.linspace(0.0, 1.0, 39)[:, None]
    boot = ends[:, 0] + frac * (ends[:, 1] - ends[:, 0])
    mask = np.array([True, True, True, False, True])
    lo, hi, det = basic_intervals(signed, boot, mask, 0.95)
    # 0: p scale [1 - 0.44, 1 + 0.36] -> sqrt [0.748, 1.166]; amplitude 1 -+ 0.2: [0.8, 1.2];
    #    the union [sqrt 0.56, 1.2]
    # 1: p [<0, 0.01 + 0.51]; amplitude 0.1 - (-sqrt 0.5 - 0.1) = 0.907: not determined
    # 2: p~ = 0: p [<0, -0.04 + 0.09] -> sqrt 0.05; amplitude -0.2 + 0.3 = 0.1: [0, sqrt 0.05]
    # 3: not fitted: [0, 0]
    # 4: p [4 - 2.25, 4 + 1.75] -> [1.323, 2.398]; amplitude 2 -+ 0.5: the union [sqrt 1.75, 2.5]
    np.testing.assert_allclose(lo, [math.sqrt(0.56), 0, 0, 0, math.sqrt(1.75)], rtol=1e-12)
    np.testing.assert_allclose(hi, [1.2, 0.1 + math.sqrt(0.5) + 0.1, math.sqrt(0.05), 0, 2.5], rtol=1e-12)
    assert det.tolist() == [True, False, False, False, True]
    # a level that takes the second draws from the ends: (B + 1)(1 - level) / 2 = 2
    lo90, hi90, _ = basic_intervals(signed, boot, mask, 0.9)
    step = (ends[0, 1] - ends[0, 0]) / 38
    assert lo90[0] == pytest.approx(math.sqrt(1.0 - (ends[0, 1] - step - 1.0)), rel=1e-12)


def test_a_term_the_log_cannot_resolve_is_not_determined():
    # a ramp in 2^12 samples of white noise and flicker (the ramp's ADEV R tau / sqrt 2 at the
    # longest tau 51 s is 1e-3 of the floor): not determined, lo = 0, an upper bound above the
    # truth and finite; N and B determined with intervals holding their truth
    amp = np.array([0.0, 1.0, 1.5, 0.0, 3e-5])
    y = simulate(amp ** 2, 0.1, 4096, np.random.default_rng(5))[0]
    fit = fit_allan(y, 0.1, bootstrap=60, seed=1)[1]
    assert not fit.determined["rate_ramp"] and fit.lo["rate_ramp"] == 0.0
    assert 3e-5 < fit.hi["rate_ramp"] < math.inf
    for i, k in ((1, "random_walk"), (2, "bias_instability")):
        assert fit.determined[k] and fit.lo[k] <= amp[i] <= fit.hi[k]
