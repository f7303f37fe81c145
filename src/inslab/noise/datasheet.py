"""Datasheet figures -> the ``[noise]`` models (``docs/stochastic.md``, "Datasheet figures").

Pure arithmetic (no numba, no config): the relations between what a sensor's datasheet or an
Allan plot quotes and the parameters of :class:`inslab.scenario.NoiseSettings`.

* **White noise from a PSD.** The model's white rate noise n(t) has E n(t) n(s) = N^2 delta(t -
  s): its *two-sided* PSD is N^2 (and its Allan variance N^2 / tau). A *one-sided* PSD (the
  density over f >= 0 only, what most spectrum analysers and many datasheets give) is twice
  that: N = sqrt(S_two) = sqrt(S_one / 2). :data:`PSD_SIDES` holds the factor.
* **Bias instability from the Allan floor.** A datasheet's "bias instability" is the floor
  (the minimum) of the Allan deviation curve, F. The IEEE model behind it is flicker rate noise
  of PSD B^2 / (2 pi f), whose Allan deviation is flat at F = sqrt(2 ln 2 / pi) B = 0.664 B
  (:data:`FLICKER_FLOOR`). The model here is a first-order Gauss-Markov drift (sigma, T); the
  one used for a floor is the Gauss-Markov process whose Allan-deviation *peak* equals F, at
  the averaging time where the floor is read: the peak of sqrt(avar_GM) is
  :data:`GM_PEAK_RATIO` sigma (0.6174) at tau = :data:`GM_PEAK_TAU` T (1.893 T), both found
  numerically from :func:`inslab.noise.allan.allan_variance_theory` by :func:`gm_peak`. So
  sigma = F / 0.6174 and T = tau_floor / 1.893.
"""
from __future__ import annotations

import math

#: the Allan-deviation floor of flicker rate noise of PSD B^2/(2 pi f) is FLICKER_FLOOR * B
FLICKER_FLOOR = math.sqrt(2.0 * math.log(2.0) / math.pi)

#: two-sided PSD = factor * the PSD as given, for each ``psd_sided`` value
PSD_SIDES = {"two": 1.0, "one": 0.5}


def gm_peak() -> tuple[float, float]:
    """(x*, r*): the Allan deviation of a Gauss-Markov process of 1-sigma sigma and correlation
    time T peaks at tau = x* T [s] with the value r* sigma (Brent's method on the closed form,
    to 1e-12 in x)."""
    from scipy.optimize import minimize_scalar

    from inslab.noise.allan import allan_variance_theory

    res = minimize_scalar(lambda x: -float(allan_variance_theory(x, bias_instability=1.0, correlation_time=1.0)),
                          bounds=(0.5, 5.0), method="bounded", options={"xatol": 1e-12})
    return float(res.x), math.sqrt(-float(res.fun))


#: tau of the Gauss-Markov ADEV peak / T, and the peak / sigma (the values of :func:`gm_peak`,
#: rounded to 1e-9; ``tests/test_noise_datasheet.py`` recomputes them)
GM_PEAK_TAU = 1.892617861
GM_PEAK_RATIO = 0.617364283


def white_density(psd: float, sided: str) -> float:
    """The random-walk coefficient N [unit/s^0.5] of white noise of PSD ``psd`` [unit^2/Hz],
    one- or two-sided (``sided`` a key of :data:`PSD_SIDES`)."""
    return math.sqrt(PSD_SIDES[sided] * psd)


def gm_from_floor(floor: float, floor_time: float) -> tuple[float, float]:
    """(sigma, T): the Gauss-Markov process whose Allan-deviation peak is ``floor`` [unit] at
    averaging time ``floor_time`` [s]."""
    return floor / GM_PEAK_RATIO, floor_time / GM_PEAK_TAU


def floor_from_gm(sigma: float, correlation_time: float) -> tuple[float, float]:
    """(floor [unit], tau [s]): the peak of a Gauss-Markov process's Allan deviation (the
    inverse of :func:`gm_from_floor`)."""
    return GM_PEAK_RATIO * sigma, GM_PEAK_TAU * correlation_time
