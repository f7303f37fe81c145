"""Allan deviation: overlapping estimate, the models' theoretical curves, equivalent degrees of freedom."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


# -- Allan deviation --------------------------------------------------------------------------
@dataclass
class AllanDeviation:
    """An overlapping Allan deviation.

    Attributes
    ----------
    tau : numpy.ndarray
        Averaging times [s].
    m : numpy.ndarray
        Averaging factors (samples per cluster).
    adev : numpy.ndarray
        Allan deviation at ``tau`` [the unit of the data].
    n : int
        Number of samples of the data.
    """

    tau: np.ndarray
    m: np.ndarray
    adev: np.ndarray
    n: int


def octave_factors(n: int, min_clusters: int = 8) -> np.ndarray:
    """Averaging factors 1, 2, 4, ... with at least ``min_clusters`` clusters in n samples."""
    m = [1]
    while 2 * m[-1] * min_clusters <= n:
        m.append(2 * m[-1])
    return np.asarray(m, dtype=np.int64)


def allan_deviation(rate, tau0: float, m=None) -> AllanDeviation:
    """Overlapping Allan deviation of a rate sequence sampled every ``tau0`` [s].

    sigma^2(m tau0) = 1 / (2 (n - 2m + 1)) sum_k (ybar_(k+m) - ybar_k)^2, ybar_k the mean of
    samples k .. k+m-1 (IEEE Std 952, overlapping estimator), from cumulative sums
    (:func:`allan_variance`).
    """
    y = np.asarray(rate, dtype=float)
    n = y.size
    if m is None:
        m = octave_factors(n)
    m = np.asarray(m, dtype=np.int64)
    return AllanDeviation(m * tau0, m, np.sqrt(allan_variance(y, m)), n)


def allan_variance(y, m) -> np.ndarray:
    """The overlapping Allan variance (:func:`allan_deviation`) along the last axis of ``y``
    at the averaging factors ``m``: shape y.shape[:-1] + (len(m),) (one series, or the rows of
    the bootstrap's simulated series at once)."""
    y = np.asarray(y, dtype=float)
    m = np.asarray(m, dtype=np.int64)
    n = y.shape[-1]
    c = np.concatenate([np.zeros(y.shape[:-1] + (1,)), np.cumsum(y - y.mean(axis=-1, keepdims=True), axis=-1)],
                       axis=-1)
    out = np.empty(y.shape[:-1] + (m.size,))
    for j, mm in enumerate(m):
        if 2 * mm > n:
            raise ValueError(f"allan_deviation: m = {mm} needs at least {2 * mm} samples, got {n}")
        # ybar_(k+m) - ybar_k = (c[k+2m] - 2 c[k+m] + c[k]) / m
        d = (c[..., 2 * mm:] - 2.0 * c[..., mm:n - mm + 1] + c[..., :n - 2 * mm + 1]) / mm
        out[..., j] = 0.5 * np.mean(d * d, axis=-1)
    return out


def allan_variance_theory(tau, *, arw=0.0, bias_instability=0.0, correlation_time=1.0, rrw=0.0):
    """Allan variance of the continuous models at averaging time tau [s] (independent terms
    add): N^2 / tau, Gauss-Markov 2 sigma^2 T^2 / tau^2 (tau/T - 3/2 + 2 e^(-tau/T) -
    e^(-2 tau/T) / 2), rate random walk K^2 tau / 3."""
    tau = np.asarray(tau, dtype=float)
    x = tau / correlation_time
    gm = 2.0 * bias_instability ** 2 / x ** 2 * (x - 1.5 + 2.0 * np.exp(-x) - 0.5 * np.exp(-2.0 * x))
    return arw ** 2 / tau + gm + rrw ** 2 * tau / 3.0


def allan_edf(n: int, m, kind: str) -> np.ndarray:
    """Equivalent degrees of freedom of the overlapping Allan variance of n samples at
    averaging factors m, for white FM ("white") or random-walk FM ("rw") noise (Howe, Allan
    and Barnes 1981, the approximations of IEEE Std 1139 / NIST SP 1065 table 5)."""
    m = np.asarray(m, dtype=float)
    N = float(n)
    if kind == "white":
        return (3.0 * (N - 1.0) / (2.0 * m) - 2.0 * (N - 2.0) / N) * 4.0 * m * m / (4.0 * m * m + 5.0)
    if kind == "rw":
        return (N - 2.0) / m * ((N - 1.0) ** 2 - 3.0 * m * (N - 1.0) + 4.0 * m * m) / (N - 3.0) ** 2
    raise ValueError(f"allan_edf: kind must be 'white' or 'rw', got {kind!r}")
