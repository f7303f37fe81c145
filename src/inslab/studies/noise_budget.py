"""Requirements on the random sensor errors from the covariance analysis (task 2, faster).

For an accuracy specification (:mod:`.requirements`, the built-in 802M by default) the 2σ of
each figure follows from the covariance of the linear error model
(:mod:`inslab.errormodel.covariance`) instead of Monte Carlo: 2DRMS = 2 sqrt(var_N + var_E)
for the position and speed vectors, 2σ of each component for the tilts and the heading error
H = δχ + α_z (the noise does not act at t = 0, so the 2σ of H(t) − H(0) is that of H(t)). A
noise kind's variances scale with the square of its intensity, so one covariance run at a
reference intensity gives the largest value that alone keeps every figure within its limit:
x_allow = x_ref / max_figures max_t (2σ / limit). The budget gives each of K kinds an equal
share of every figure's variance: x_i = x_allow,i / sqrt(K).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from inslab.errormodel.covariance import covariance
from inslab.scenario import NoiseSettings, Scenario
from inslab.studies.requirements import QUANTITIES, SPEC_802M, Spec

ARCMIN = math.radians(1.0 / 60.0)
#: per figure component: the covariance row and its factor to SI
_ROW = {"err_north_m": ("err_north_m", 1.0), "err_east_m": ("err_east_m", 1.0),
        "err_vn_mps": ("err_vn_mps", 1.0), "err_ve_mps": ("err_ve_mps", 1.0),
        "alpha_x": ("alpha_x_arcmin", ARCMIN), "alpha_y": ("alpha_y_arcmin", ARCMIN),
        "heading": ("err_heading_arcmin", ARCMIN), "heading_change": ("err_heading_arcmin", ARCMIN)}

#: the noise kinds a budget can hold: name -> the NoiseSettings field of its intensity
NOISE_KINDS = ("gyro_arw", "gyro_bias_instability", "gyro_rrw", "accel_vrw", "accel_bias_instability")


def figure_two_sigma(res, fig) -> np.ndarray:
    """2σ of a figure's quantity (SI, n_out,) from a covariance result (all its sources)."""
    names, combine, _, _ = QUANTITIES[fig.quantity]
    var = []
    for n in names:
        row, k = _ROW[n]
        v = res.total_variance(row) * k * k
        if n == "heading_change":
            noise = [s for s in res.sources if s in NOISE_KINDS]
            if len(noise) != len(res.sources):
                raise ValueError("figure_two_sigma: the heading change needs noise sources only")
        var.append(v)
    if combine == "norm":
        return 2.0 * np.sqrt(sum(var))
    return np.max(2.0 * np.sqrt(np.stack(var)), axis=0)


def figure_ratios(res, spec: Spec) -> dict:
    """Per figure, max over its window of 2σ / limit."""
    t = res.t_s
    out = {}
    for fig in spec.figures:
        w = fig.window(t)
        if not np.any(w):
            continue
        out[fig.key] = float(np.max(figure_two_sigma(res, fig)[w] / fig.limit_at(t[w])))
    return out


@dataclass
class NoiseAllowance:
    """The allowable noise intensities.

    allowable: kind -> the largest intensity (SI, every axis alike) that alone meets every
    figure; binding: kind -> the figure that limits it; budget: kind -> its value in the
    equal-share budget of all the kinds; ratios: kind -> {figure: 2σ/limit at the allowable
    value} (the binding figure's is 1).
    """

    allowable: dict
    binding: dict
    budget: dict
    ratios: dict


def _with(noise: NoiseSettings, kind: str, value: float) -> NoiseSettings:
    n = len(getattr(noise, kind))
    return replace(noise, **{kind: (value,) * n})


def allowable_noise(scenario: Scenario, spec: Spec = SPEC_802M, kinds=("gyro_arw", "gyro_bias_instability"),
                    reference: dict | None = None, correlation_time: float = 3600.0) -> NoiseAllowance:
    """The largest value of each noise kind alone that meets ``spec`` (2σ), and an
    equal-share budget of the kinds, from the covariance analysis of ``scenario`` (its own
    errors and noise are ignored; the run lasts the specification's duration; Gauss-Markov
    kinds use ``correlation_time`` [s])."""
    ref = {"gyro_arw": 1e-6, "gyro_bias_instability": 1e-8, "gyro_rrw": 1e-10, "accel_vrw": 1e-4,
           "accel_bias_instability": 1e-4} | (reference or {})
    sc = scenario.replace(run=replace(scenario.run, duration=spec.duration))
    base = NoiseSettings(gyro_correlation_time=(correlation_time,) * 3, accel_correlation_time=(correlation_time,) * 2)
    allow, binding, ratios = {}, {}, {}
    for kind in kinds:
        r = figure_ratios(covariance(sc.replace(noise=_with(base, kind, ref[kind]))), spec)
        worst = max(r, key=r.get)
        allow[kind] = ref[kind] / r[worst]
        binding[kind] = worst
        ratios[kind] = {k: v / r[worst] for k, v in r.items()}
    budget = {k: v / math.sqrt(len(kinds)) for k, v in allow.items()}
    return NoiseAllowance(allow, binding, budget, ratios)


def budget_noise(allowance: NoiseAllowance, correlation_time: float = 3600.0) -> NoiseSettings:
    """The budget's noise settings (every axis alike)."""
    n = NoiseSettings(gyro_correlation_time=(correlation_time,) * 3, accel_correlation_time=(correlation_time,) * 2)
    for k, v in allowance.budget.items():
        n = _with(n, k, v)
    return n
