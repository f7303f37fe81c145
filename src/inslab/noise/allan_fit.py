"""Allan deviation of a static log with confidence intervals, and the fit of the IEEE noise terms.

The Allan variance model of IEEE Std 952 (independent terms add), for rate data:

    avar(tau) = 3 Q^2 / tau^2 + N^2 / tau + (2 ln 2 / pi) B^2 + K^2 tau / 3 + R^2 tau^2 / 2

Q quantisation [unit s], N angle/velocity random walk [unit s^0.5], B flicker (bias
instability) coefficient [unit], its ADEV floor F = 0.664 B, K rate random walk [unit s^-0.5],
R rate ramp [unit / s]. The model is linear in p = (Q^2, N^2, B^2, K^2, R^2) >= 0; the fit is
the weighted least squares of log avar (projected Gauss-Newton, :func:`_solve`): the residual
at a point is (log model - log avar_i + b_i) / sqrt(2 / edf_i), since var(log avar_i) ~
2 / edf_i for a chi-squared estimate with edf_i degrees of freedom, whose log is biased by
b_i = psi(edf_i / 2) - log(edf_i / 2) (:func:`log_bias`). The intervals are a parametric
bootstrap of the fit without the bound p >= 0 (:func:`fit_allan`): series simulated from the
fitted model and fitted again, so that the octave points' correlation and the fit's bias are
in them, with basic (pivotal) intervals on the scales of p and of sqrt(p), reported as their
union (:func:`basic_intervals`); a term whose interval reaches 0 is reported as not
determined, with its upper bound. The Gauss-Newton covariance of the weighted problem treats
the octave points as independent and understates the spread, so it is not used; a bounded
fit's bootstrap (the term absent from the data fitted > 0 half the time, pushing the others)
and percentile intervals covered 85-92 % (docs/stochastic.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from inslab.noise.allan import allan_deviation, allan_edf, allan_variance, octave_factors
from inslab.noise.datasheet import FLICKER_FLOOR, gm_from_floor

#: the fitted terms: name -> (Allan-variance coefficient of p at tau, SI unit of sqrt(p) per
#: unit of the data, description)
TERMS = {
    "quantisation": (lambda t: 3.0 / t ** 2, "s", "quantisation Q"),
    "random_walk": (lambda t: 1.0 / t, "s^0.5", "angle / velocity random walk N"),
    "bias_instability": (lambda t: FLICKER_FLOOR ** 2 + 0.0 * t, "", "flicker coefficient B"),
    "rate_random_walk": (lambda t: t / 3.0, "s^-0.5", "rate random walk K"),
    "rate_ramp": (lambda t: t ** 2 / 2.0, "s^-1", "rate ramp R"),
}


@dataclass
class AllanPoints:
    """The overlapping Allan deviation of one axis with its confidence intervals.

    tau [s], adev [unit], lo, hi [unit]: the 95 % interval from chi-squared with edf degrees
    of freedom; edf: equivalent degrees of freedom (white-FM formula where the random walk
    dominates the fitted curve or below it, random-walk FM where the rate random walk or ramp
    does; a first fit chooses)."""

    tau: np.ndarray
    adev: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    edf: np.ndarray


@dataclass
class AllanFit:
    """The fitted noise terms of one axis.

    values: sqrt(p) of each :data:`TERMS` name [unit of the data times the term's unit] (0 for
    a term not fitted); sigma: the bootstrap standard deviation of each [same unit]; lo, hi:
    the interval at the fit's level [same unit] (:func:`fit_allan`; lo = 0 for a term not
    determined, hi then its upper bound; both 0 for a term not fitted); determined: term ->
    bool, the interval excludes 0; floor: the ADEV floor
    F = 0.664 B [unit]; floor_time: where the fitted curve is lowest [s]; gm_sigma, gm_time:
    the Gauss-Markov equivalent (docs/stochastic.md) [unit], [s]."""

    values: dict
    sigma: dict
    lo: dict
    hi: dict
    floor: float
    floor_time: float
    gm_sigma: float
    gm_time: float
    determined: dict

    def curve(self, tau) -> np.ndarray:
        """The fitted Allan deviation at tau [s] [unit]."""
        return np.sqrt(model_avar(np.asarray(tau, dtype=float), np.array([self.values[k] ** 2 for k in TERMS])))


def design(tau) -> np.ndarray:
    """(len(tau), 5) matrix A with avar = A p."""
    tau = np.asarray(tau, dtype=float)
    return np.stack([f(tau) for f, _u, _d in TERMS.values()], axis=1)


def model_avar(tau, p) -> np.ndarray:
    """The model's Allan variance at tau [s] for p = (Q^2, N^2, B^2, K^2, R^2)."""
    return design(tau) @ np.asarray(p, dtype=float)


def _edf(n: int, m, p, tau) -> np.ndarray:
    """edf per point: random-walk FM where the K or R term is the largest, else white FM."""
    a = design(tau) * p
    rw = np.argmax(a, axis=1) >= 3
    return np.where(rw, allan_edf(n, m, "rw"), allan_edf(n, m, "white"))


def log_bias(edf) -> np.ndarray:
    """E log(avar_hat / avar) of a chi-squared estimate with edf degrees of freedom:
    psi(edf/2) - log(edf/2) (-0.37 at edf 3; the log-scale fit subtracts it)."""
    from scipy.special import digamma

    edf = np.asarray(edf, dtype=float)
    return digamma(edf / 2.0) - np.log(edf / 2.0)


def _objective(a, w, target, p) -> float:
    r = w * (np.log(a @ p) - target)
    return float(r @ r)


def _solve(tau, avar, edf, terms, start=None, *, signed: bool = False, iterations: int = 60) -> np.ndarray:
    """Weighted least squares of log avar over the terms ``terms`` (a bool mask), from ``start``
    (p of those terms; None: relative linear least squares): Gauss-Newton, each step the least
    squares of the model linearised about the current p, non-negative (SciPy ``nnls``) or, with
    ``signed``, unconstrained (the columns scaled to unit norm), halved while the objective grows
    or the model is not positive at every point; stops when it changes by < 1e-12 relative."""
    from scipy.optimize import nnls

    a = design(tau)[:, terms]
    w = np.sqrt(edf / 2.0)
    target = np.log(avar) - log_bias(edf)
    if start is None:
        start, _ = nnls(a / avar[:, None], np.ones_like(avar))
    p = np.asarray(start, dtype=float).copy()
    if not np.all(a @ p > 0):
        p = np.maximum(p, np.max(avar[:, None] / a, axis=0) * 1e-3)
    cost = _objective(a, w, target, p)
    for _ in range(iterations):
        model = a @ p
        # log(A q) ~ log(A p) + A (q - p) / (A p): minimise |w (A q / (A p) - 1 - (t - log A p))|^2
        jq = (w / model)[:, None] * a
        rhs = w * (1.0 + target - np.log(model))
        if signed:
            scale = np.sqrt(np.sum(jq * jq, axis=0))
            q = np.linalg.lstsq(jq / scale, rhs, rcond=None)[0] / scale
        else:
            q, _ = nnls(jq, rhs)
        step = q - p
        for _h in range(40):
            trial = p + step
            if np.all(a @ trial > 0):
                c = _objective(a, w, target, trial)
                if c <= cost:
                    break
            step = step * 0.5
        else:
            break
        done = cost - c <= 1e-12 * max(cost, 1e-300)
        p, cost = trial, c
        if done:
            break
    return p


def allan_points(rate, tau0: float, m=None, p=None) -> AllanPoints:
    """Overlapping ADEV of ``rate`` [unit] sampled every ``tau0`` [s] at octave factors (at least
    8 clusters), with 95 % chi-squared intervals; ``p`` a fitted model choosing the edf
    formula per point (None: white FM)."""
    return _with_intervals(allan_deviation(rate, tau0, m), p)


def _with_intervals(a, p=None) -> AllanPoints:
    """:func:`allan_points` of an :class:`inslab.noise.allan.AllanDeviation` already computed
    (the fit re-chooses the edf from its model without recomputing the deviation)."""
    from scipy.stats import chi2

    edf = allan_edf(a.n, a.m, "white") if p is None else _edf(a.n, a.m, p, a.tau)
    edf = np.maximum(edf, 1.0)
    lo = a.adev * np.sqrt(edf / chi2.ppf(0.975, edf))
    hi = a.adev * np.sqrt(edf / chi2.ppf(0.025, edf))
    return AllanPoints(a.tau, a.adev, lo, hi, edf)


def flicker_psd(x, b: float, tau0: float) -> np.ndarray:
    """Two-sided PSD [unit^2 / Hz] at the frequencies f = x / tau0 (0 < x <= 1/2) of the samples
    of flicker rate noise (two-sided PSD B^2 / (2 pi f), IEEE Std 952) averaged over each sample
    interval tau0, as an integrating sensor's rate samples are: the averaging's sinc^2 times the
    flicker PSD, folded from every alias f + k / tau0 onto the band,

        P(f) = B^2 tau0 sin^2(pi x) (zeta(3, x) + zeta(3, 1 - x)) / (2 pi^3)

    (Hurwitz zeta: sum_k |x + k|^-3 over all integers k), -> B^2 / (2 pi f) as x -> 0. The
    Allan variance of such samples is the continuous one, flat at (2 ln 2 / pi) B^2, at every
    tau = m tau0 (point samples of the band-limited process have 1.19 times it at m = 1)."""
    from scipy.special import zeta

    x = np.asarray(x, dtype=float)
    return b * b * tau0 * np.sin(np.pi * x) ** 2 * (zeta(3.0, x) + zeta(3.0, 1.0 - x)) / (2.0 * math.pi ** 3)


def simulate(p, tau0: float, n: int, rng, size: int = 1) -> np.ndarray:
    """(size, n) rate series [unit] of the IEEE model p = (Q^2, N^2, B^2, K^2, R^2) sampled
    every ``tau0`` [s] (the bootstrap's twin of a log), each sample the average of the
    continuous process over its interval (what an integrating sensor's increment / tau0 is),
    so that every term has its model Allan variance at every m (flicker up to the finite
    record's missing lowest frequencies: -2 % at m = n / 8): quantisation the differences of
    white angle noise of variance Q^2 over tau0; white rate N / sqrt(tau0) w; flicker by
    shaping white noise's spectrum to :func:`flicker_psd`; rate random walk the mean over each
    interval of the Brownian motion of intensity K^2 (the mean of its ends plus the bridge's
    own part, variance K^2 tau0 / 12); rate ramp R t."""
    q, nw, b, k, r = np.sqrt(np.maximum(np.asarray(p, dtype=float), 0.0))
    y = np.zeros((size, n))
    if q:
        e = rng.standard_normal((size, n + 1)) * q
        y += np.diff(e, axis=1) / tau0
    if nw:
        y += rng.standard_normal((size, n)) * (nw / math.sqrt(tau0))
    if b:
        f = np.fft.rfftfreq(n, tau0)
        s1 = np.zeros_like(f)
        s1[1:] = 2.0 * flicker_psd(f[1:] * tau0, b, tau0)  # one-sided
        amp = np.sqrt(n * s1 / (4.0 * tau0))
        c = (rng.standard_normal((size, f.size)) + 1j * rng.standard_normal((size, f.size))) * amp
        if n % 2 == 0:  # the Nyquist coefficient is real: its whole variance in the real part
            c[:, -1] = c[:, -1].real * math.sqrt(2.0)
        y += np.fft.irfft(c, n, axis=1)
    if k:
        ends = np.concatenate([np.zeros((size, 1)), np.cumsum(rng.standard_normal((size, n)) * (k * math.sqrt(tau0)),
                                                           axis=1)], axis=1)
        y += 0.5 * (ends[:, 1:] + ends[:, :-1]) + rng.standard_normal((size, n)) * (k * math.sqrt(tau0 / 12.0))
    if r:
        y += r * tau0 * np.arange(n)
    return y


def _fit_p(tau, avar, edf, mask, start=None, signed: bool = False) -> np.ndarray:
    p = np.zeros(len(TERMS))
    p[mask] = _solve(tau, avar, edf, mask, None if start is None else start[mask], signed=signed)
    return p


def _bootstrap(p, pts: AllanPoints, m, mask, n: int, tau0: float, count: int, rng) -> np.ndarray:
    """(count, 5) signed coefficients p (:func:`_solve`) of the fits of ``count`` series of n
    samples simulated from p >= 0."""
    out = []
    chunk = max(1, min(count, int(2 ** 24 // n)))
    while len(out) < count:
        ys = simulate(p, tau0, n, rng, min(chunk, count - len(out)))
        for av in allan_variance(ys, m):
            out.append(_fit_p(pts.tau, av, pts.edf, mask, p, signed=True))
    return np.array(out)


def basic_intervals(signed, boot, mask, level: float = 0.95) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The intervals of the amplitudes sqrt(p) [unit of the data times the term's unit] from the
    signed estimate ``signed`` (5,) and the signed fits ``boot`` (B, 5) of series simulated from
    p~ = max(signed, 0): the basic (pivotal) interval on each of two scales, g(x) = x (the
    coefficients p) and g(x) = sign(x) sqrt|x| (the amplitudes),

        [g(signed) - (q_hi - g(p~)), g(signed) - (q_lo - g(p~))], clipped at 0,

    with q_lo, q_hi the order statistics (B + 1)(1 -+ level) / 2 of g(``boot``) (interpolated),
    the p-scale ends mapped to amplitudes by sqrt. A term of ``mask`` is determined when the lower end
    is above 0 on both scales; its interval is then the union of the two, [min of the lower ends,
    max of the upper ends], any other term's [0, max of the upper ends] (a term not in ``mask``:
    [0, 0]). The union, because neither scale is pivotal for a term that shares its octaves with
    another: the spread of the fitted p grows with p (the p-scale interval is too short when the
    estimate is low) and that of sqrt(p) shrinks with it (too short when it is high). A rate
    ramp next to a rate random walk: 0.922 of 2100 logs inside with one scale per term, 0.962
    with the union (0.857 and 0.897 with a ramp twice as large, docs/stochastic.md). Returns
    (lo, hi, determined), (5,) each."""
    signed, boot = np.asarray(signed, dtype=float), np.asarray(boot, dtype=float)
    sim = np.maximum(signed, 0.0)
    levels = [0.5 - level / 2.0, 0.5 + level / 2.0]
    ends = []
    for g, back in ((lambda x: x, lambda x: np.sqrt(x)), (lambda x: np.sign(x) * np.sqrt(np.abs(x)), lambda x: x)):
        q_lo, q_hi = np.quantile(g(boot), levels, axis=0, method="weibull")  # order statistics (B + 1) alpha / 2, ...
        lo_g = np.maximum(g(signed) - (q_hi - g(sim)), 0.0)
        hi_g = np.maximum(g(signed) - (q_lo - g(sim)), 0.0)
        ends.append((back(lo_g), back(hi_g)))
    (p_lo, p_hi), (v_lo, v_hi) = ends
    mask = np.asarray(mask, dtype=bool)
    determined = mask & (p_lo > 0.0) & (v_lo > 0.0)
    lo = np.where(determined, np.minimum(p_lo, v_lo), 0.0)
    hi = np.where(mask, np.maximum(p_hi, v_hi), 0.0)
    return lo, hi, determined


def fit_allan(rate, tau0: float, terms=tuple(TERMS), *, bootstrap: int = 200, seed: int = 0,
              level: float = 0.95) -> tuple[AllanPoints, AllanFit]:
    """The Allan deviation of one axis and the fit of the ``terms`` (names of :data:`TERMS`).

    Two passes: a fit with white-FM edf everywhere, then the edf chosen by that fit and the
    fit again; its p >= 0 are the values. The intervals are those of the *signed* fit (the
    same objective with no bound on p, from the values; an absent term's p scatters about 0
    instead of pushing the others off, and the fit is nearly unbiased): a parametric
    bootstrap of ``bootstrap`` series simulated from p~ = max(p_signed, 0) (:func:`simulate`,
    seeded by ``seed``), each fitted signed with the same edf, so that the octave points'
    correlation is in them. The intervals are :func:`basic_intervals`: the basic (pivotal)
    interval of p and that of the amplitudes sqrt(p) (signed), from the order statistics
    (B + 1)(1 -+ level) / 2 of the bootstrap fits; a term is determined when both lower ends
    are above 0, its interval then the union of the two, any other term's [0, the larger of
    the two upper ends]: the data bound it from above only. sigma is the bootstrap standard
    deviation of sqrt(max(p, 0)).
    Returns (points, fit)."""
    unknown = [t for t in terms if t not in TERMS]
    if unknown:
        raise ValueError(f"fit_allan: unknown terms {unknown}; expected some of {list(TERMS)}")
    if bootstrap < 20:
        raise ValueError(f"fit_allan: bootstrap = {bootstrap}; expected at least 20 series")
    if not 0.0 < level < 1.0:
        raise ValueError(f"fit_allan: level = {level}; expected a probability between 0 and 1")
    rate = np.asarray(rate, dtype=float)
    m = octave_factors(rate.size)
    mask = np.array([k in terms for k in TERMS])
    a = allan_deviation(rate, tau0, m)
    pts = _with_intervals(a)
    for _ in range(2):
        p = _fit_p(pts.tau, pts.adev ** 2, pts.edf, mask)
        pts = _with_intervals(a, p)
    p = _fit_p(pts.tau, pts.adev ** 2, pts.edf, mask)
    signed = _fit_p(pts.tau, pts.adev ** 2, pts.edf, mask, p, signed=True)
    sim = np.maximum(signed, 0.0)
    boot = _bootstrap(sim, pts, m, mask, rate.size, tau0, bootstrap, np.random.default_rng(seed))
    lo_a, hi_a, det_a = basic_intervals(signed, boot, mask, level)
    sd = np.std(np.sqrt(np.maximum(boot, 0.0)), axis=0, ddof=1)
    values, sigma, lo, hi, determined = {}, {}, {}, {}, {}
    for i, k in enumerate(TERMS):
        values[k] = math.sqrt(p[i])
        sigma[k] = float(sd[i])
        determined[k] = bool(det_a[i])
        lo[k], hi[k] = float(lo_a[i]), float(hi_a[i])
    grid = np.geomspace(pts.tau[0], pts.tau[-1], 2001)
    floor_time = float(grid[np.argmin(model_avar(grid, p))])
    floor = FLICKER_FLOOR * values["bias_instability"]
    gm_sigma, gm_time = gm_from_floor(floor, floor_time)
    return pts, AllanFit(values, sigma, lo, hi, floor, floor_time, gm_sigma, gm_time, determined)
