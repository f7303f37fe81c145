"""Allan deviation of a static log with confidence intervals, and the fit of the IEEE noise terms.

The Allan variance model of IEEE Std 952 (independent terms add), for rate data:

    avar(tau) = 3 Q^2 / tau^2 + N^2 / tau + (2 ln 2 / pi) B^2 + K^2 tau / 3 + R^2 tau^2 / 2

Q quantisation [unit s], N angle/velocity random walk [unit s^0.5], B flicker (bias
instability) coefficient [unit], its ADEV floor F = 0.664 B, K rate random walk [unit s^-0.5],
R rate ramp [unit / s]. The model is linear in p = (Q^2, N^2, B^2, K^2, R^2) >= 0; the fit is
the weighted least squares of log avar (bounded, SciPy ``least_squares``): the residual at a
point is (log model - log avar_i + b_i) / sqrt(2 / edf_i), since var(log avar_i) ~ 2 / edf_i
for a chi-squared estimate with edf_i degrees of freedom, whose log is biased by b_i =
psi(edf_i / 2) - log(edf_i / 2) (:func:`log_bias`). The uncertainties of p are the
Gauss-Newton covariance (J^T J)^-1 of the weighted problem at the optimum; the octave points
are treated as independent.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from inslab.noise.allan import allan_deviation, allan_edf, octave_factors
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
#: two-sided normal quantile of the reported intervals (95 %)
Z95 = 1.959963984540054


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

    values: sqrt(p) of each :data:`TERMS` name [unit of the data times the term's unit];
    sigma: their 1-sigma uncertainty (delta method; where the estimate is 0, the bound
    sqrt(sigma_p)); lo, hi: 95 % intervals (from p +- 1.96 sigma_p, clipped at 0); floor: the
    ADEV floor F = 0.664 B [unit]; floor_time: where the fitted curve is lowest [s]; gm_sigma,
    gm_time: the Gauss-Markov equivalent (docs/stochastic.md) [unit], [s]."""

    values: dict
    sigma: dict
    lo: dict
    hi: dict
    floor: float
    floor_time: float
    gm_sigma: float
    gm_time: float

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


def _solve(tau, avar, edf, terms, start=None, *, iterations: int = 60) -> np.ndarray:
    """Bounded weighted least squares of log avar over the terms ``terms`` (a bool mask), from
    ``start`` (p of those terms; None: relative linear least squares): projected Gauss-Newton,
    each step the non-negative least squares (SciPy ``nnls``) of the model linearised about the
    current p, halved while the objective grows; stops when it changes by < 1e-12 relative."""
    from scipy.optimize import nnls

    a = design(tau)[:, terms]
    w = np.sqrt(edf / 2.0)
    target = np.log(avar) - log_bias(edf)
    if start is None:
        start, _ = nnls(a / avar[:, None], np.ones_like(avar))
    p = np.asarray(start, dtype=float).copy()
    if not np.any(a @ p > 0):
        p = np.max(avar[:, None] / a, axis=0) * 1e-3
    cost = _objective(a, w, target, p)
    for _ in range(iterations):
        model = a @ p
        # log(A q) ~ log(A p) + A (q - p) / (A p): minimise |w (A q / (A p) - 1 - (t - log A p))|^2, q >= 0
        jq = (w / model)[:, None] * a
        rhs = w * (1.0 + target - np.log(model))
        q, _ = nnls(jq, rhs)
        step = q - p
        for _h in range(30):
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
    from scipy.stats import chi2

    a = allan_deviation(rate, tau0, m)
    edf = allan_edf(a.n, a.m, "white") if p is None else _edf(a.n, a.m, p, a.tau)
    edf = np.maximum(edf, 1.0)
    lo = a.adev * np.sqrt(edf / chi2.ppf(0.975, edf))
    hi = a.adev * np.sqrt(edf / chi2.ppf(0.025, edf))
    return AllanPoints(a.tau, a.adev, lo, hi, edf)


def simulate(p, tau0: float, n: int, rng, size: int = 1) -> np.ndarray:
    """(size, n) rate series [unit] of the IEEE model p = (Q^2, N^2, B^2, K^2, R^2) sampled
    every ``tau0`` [s] (the bootstrap's twin of a log): quantisation the differences of white
    angle noise of variance Q^2 over tau0; white rate N / sqrt(tau0) w; flicker by shaping white
    noise's spectrum to the two-sided PSD B^2 / (2 pi f) of IEEE Std 952 (one-sided B^2 / (pi f);
    every PSD of the standard is two-sided, as N^2 of the white rate); rate random walk the sum
    of K sqrt(tau0) w; rate ramp R t."""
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
        s1[1:] = b * b / (math.pi * f[1:])  # one-sided
        amp = np.sqrt(n * s1 / (4.0 * tau0))
        c = (rng.standard_normal((size, f.size)) + 1j * rng.standard_normal((size, f.size))) * amp
        if n % 2 == 0:  # the Nyquist coefficient is real: its whole variance in the real part
            c[:, -1] = c[:, -1].real * math.sqrt(2.0)
        y += np.fft.irfft(c, n, axis=1)
    if k:
        y += np.cumsum(rng.standard_normal((size, n)) * (k * math.sqrt(tau0)), axis=1)
    if r:
        y += r * tau0 * np.arange(n)
    return y


def _adev_rows(y, tau0: float, m) -> np.ndarray:
    """The overlapping Allan variance of each row of y (rows, n) at factors m (the estimator of
    :func:`inslab.noise.allan.allan_deviation`, on whole arrays)."""
    n = y.shape[1]
    c = np.concatenate([np.zeros((y.shape[0], 1)), np.cumsum(y - y.mean(axis=1, keepdims=True), axis=1)], axis=1)
    out = np.empty((y.shape[0], len(m)))
    for j, mm in enumerate(m):
        d = (c[:, 2 * mm:] - 2.0 * c[:, mm:n - mm + 1] + c[:, :n - 2 * mm + 1]) / mm
        out[:, j] = 0.5 * np.mean(d * d, axis=1)
    return out


def _fit_p(tau, avar, edf, mask, start=None) -> np.ndarray:
    p = np.zeros(len(TERMS))
    p[mask] = _solve(tau, avar, edf, mask, None if start is None else start[mask])
    return p


def fit_allan(rate, tau0: float, terms=tuple(TERMS), *, bootstrap: int = 200, seed: int = 0,
              level: float = 0.95) -> tuple[AllanPoints, AllanFit]:
    """The Allan deviation of one axis and the fit of the ``terms`` (names of :data:`TERMS`).

    Two passes: a fit with white-FM edf everywhere, then the edf chosen by that fit and the
    fit again. The uncertainties come from a parametric bootstrap: ``bootstrap`` series of the
    same length simulated from the fitted model (:func:`simulate`, seeded by ``seed``), each
    fitted with the same edf; sigma is the bootstrap standard deviation of each coefficient,
    z the two-sided normal quantile of ``level``. The interval of a term present in >= 99 % of
    the bootstrap fits is the bias-corrected normal interval of its log, exp(2 log v - mean
    log v* +- z sd log v*) (the spread of a coefficient scales with it, and the long-tau
    points are skewed); of any other term v +- z sigma, clipped at 0.
    (The Gauss-Newton covariance of the fit treats the octave points as independent; they are
    not, and it understates the spread by a factor 1.5-2, measured.) Returns (points, fit)."""
    from scipy.stats import norm

    unknown = [t for t in terms if t not in TERMS]
    if unknown:
        raise ValueError(f"fit_allan: unknown terms {unknown}; expected some of {list(TERMS)}")
    if bootstrap < 20:
        raise ValueError(f"fit_allan: bootstrap = {bootstrap}; expected at least 20 series")
    rate = np.asarray(rate, dtype=float)
    m = octave_factors(rate.size)
    mask = np.array([k in terms for k in TERMS])
    pts = allan_points(rate, tau0, m)
    for _ in range(2):
        p = _fit_p(pts.tau, pts.adev ** 2, pts.edf, mask)
        pts = allan_points(rate, tau0, m, p)
    p = _fit_p(pts.tau, pts.adev ** 2, pts.edf, mask)
    rng = np.random.default_rng(seed)
    boot = []
    chunk = max(1, min(bootstrap, int(2 ** 24 // rate.size)))
    while len(boot) < bootstrap:
        ys = simulate(p, tau0, rate.size, rng, min(chunk, bootstrap - len(boot)))
        for av in _adev_rows(ys, tau0, m):
            boot.append(np.sqrt(_fit_p(pts.tau, av, pts.edf, mask, p)))
    boot = np.array(boot)
    z = float(norm.ppf(0.5 + level / 2.0))
    values, sigma, lo, hi = {}, {}, {}, {}
    for i, k in enumerate(TERMS):
        values[k] = v = math.sqrt(p[i])
        b = boot[:, i]
        sigma[k] = float(np.std(b, ddof=1))
        if v > 0 and np.mean(b > 0) >= 0.99:  # a term clearly present: on log scale, bias-corrected
            lb = np.log(b[b > 0])
            centre, half = 2.0 * math.log(v) - float(np.mean(lb)), z * float(np.std(lb, ddof=1))
            lo[k], hi[k] = math.exp(centre - half), math.exp(centre + half)
        else:
            lo[k], hi[k] = max(v - z * sigma[k], 0.0), v + z * sigma[k]
    grid = np.geomspace(pts.tau[0], pts.tau[-1], 2001)
    floor_time = float(grid[np.argmin(model_avar(grid, p))])
    floor = FLICKER_FLOOR * values["bias_instability"]
    gm_sigma, gm_time = gm_from_floor(floor, floor_time)
    return pts, AllanFit(values, sigma, lo, hi, floor, floor_time, gm_sigma, gm_time)
