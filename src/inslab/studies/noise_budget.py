"""Requirements on the random sensor errors from the covariance analysis (task 2, faster):
what the noise *alone* allows. The study of the whole budget, every error at once (constants,
noise, pick-offs, one allocation), is :mod:`.requirements` with :mod:`.budget`.

For an accuracy specification (:mod:`.requirements`, the built-in 802M by default) the 2σ of
each figure follows from the covariance of the linear error model
(:mod:`inslab.errormodel.covariance`) instead of Monte Carlo: 2DRMS = 2 sqrt(var_N + var_E)
for the position and speed vectors, 2σ of each component for the tilts and the heading error
H = δχ + α_z, and of H(t) − H(0) with the cross-covariance of the two (with [alignment] the
noise acts in the alignment: H(0) is not zero), the figure definitions of :mod:`.budget`. A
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
from inslab.studies.requirements import SPEC_802M, Spec

ARCMIN = math.radians(1.0 / 60.0)

#: the noise kinds a budget can hold: name -> the NoiseSettings field of its intensity
NOISE_KINDS = ("gyro_arw", "gyro_bias_instability", "gyro_rrw", "accel_vrw", "accel_bias_instability")


def figure_two_sigma(res, fig, tr=None) -> np.ndarray:
    """2σ of a figure's quantity (SI, n_out,) from a covariance result (all its sources), the
    definitions of :func:`inslab.studies.budget.figure_components` (the heading drift with the
    cross-covariance of H(t) and H(0); the attitude output without pick-offs); ``tr`` the
    navigation's :class:`inslab.studies.budget.Truth` (computed when None)."""
    from inslab.studies import budget as B

    tr = B.truth(res.scenario) if tr is None else tr
    out = np.zeros(res.t_s.size)
    for comp in B.figure_components(fig, res, tr):
        v = sum(np.sum(x, axis=1) for x in res.row_variance(comp.rows, comp.start_rows).values())
        out = np.maximum(out, 2.0 * np.sqrt(np.asarray(v) + 0.0))
    return out


def figure_ratios(res, spec: Spec) -> dict:
    """Per figure, max over its window of 2σ / limit."""
    from inslab.studies import budget as B

    t = res.t_s
    tr = B.truth(res.scenario)
    out = {}
    for fig in spec.figures:
        w = fig.window(t)
        if not np.any(w):
            continue
        out[fig.key] = float(np.max(figure_two_sigma(res, fig, tr)[w] / fig.limit_at(t[w])))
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


# -- the study (task 2: the noise terms of the budget, for the report) --------------------------
def _run(base, ctx):
    from inslab.batch import monte_carlo
    from inslab.errors import ErrorFactors
    from inslab.studies import _common as C
    from inslab.studies._base import StudyResult
    from inslab.studies.requirements import load_spec, mc_ratio_series

    spec = load_spec(ctx.options.get("spec"))
    res = StudyResult("noise_budget")
    # with the requirements' [alignment]: every member aligns with its own noise stream
    sc = C.with_duration(base.replace(errors=ErrorFactors(), noise=NoiseSettings()), spec.duration)
    d_en, d_ru = C.describe(sc)
    res.method(f"Scenario: {d_en}. Covariance analysis of the linear error model with the noise states "
               "(docs/stochastic.md); Gauss-Markov correlation time 1 h; every gyro axis alike.",
               f"Сценарий: {d_ru}. Ковариационный анализ линейной модели ошибок с состояниями шумов "
               "(docs/stochastic.md); время корреляции гаусс-марковского процесса 1 ч; все оси гироскопов одинаковы.")
    a = allowable_noise(sc, spec)
    deg_sqrt_h = math.radians(1.0) / 60.0
    deg_h = math.radians(1.0) / 3600.0
    units = {"gyro_arw": (deg_sqrt_h, "deg/h^0.5"), "gyro_bias_instability": (deg_h, "deg/h")}
    kinds = list(a.allowable)
    res.add_table("noise_allowable", {
        "kind": kinds, "unit": [units[k][1] for k in kinds],
        "allowable_alone": [a.allowable[k] / units[k][0] for k in kinds],
        "binding_figure": [a.binding[k] for k in kinds],
        "budget": [a.budget[k] / units[k][0] for k in kinds]},
        f"Allowable gyro noise for {spec.name} (2σ), from the covariance analysis",
        f"Допустимые шумы гироскопов для {spec.name} (2σ) по ковариационному анализу")
    # Monte Carlo of the direct model at the budget
    noise = budget_noise(a)
    run = sc.replace(noise=noise)
    cov = covariance(run)
    members = 100 if ctx.quick else 1000
    with ctx.members_progress("noise_budget: Monte Carlo with the budget's noise", members) as bar:
        mc = monte_carlo(run, ErrorFactors(), members, seed=2, executor=ctx.executor, progress=bar)
    t = cov.t_s
    ratio_cov = figure_ratios(cov, spec)
    from inslab.studies.requirements import figure_columns

    mcols = figure_columns(run, mc.t_s, mc.columns)
    ratio_mc = {}
    for fig in spec.figures:
        if fig.key in ratio_cov:
            _, r = mc_ratio_series(fig, mc.t_s, mcols)
            ratio_mc[fig.key] = float(np.nanmax(r)) if np.any(np.isfinite(r)) else 0.0
    res.data = {"allowable": a.allowable, "binding": a.binding, "budget": a.budget,
                "budget_ratio_covariance": ratio_cov, "budget_ratio_monte_carlo": ratio_mc, "members": members}
    # the budget chart: each figure's 2σ/limit at the budget, split into the kinds' shares
    plt = C.plt()
    fig_, ax = plt.subplots(figsize=(8.5, 4.2), layout="constrained")
    keys = [k for k in ratio_cov if ratio_cov[k] > 0]
    bottom = np.zeros(len(keys))
    for i, kind in enumerate(kinds):
        share = []
        for k in keys:
            f = next(f for f in spec.figures if f.key == k)
            w = f.window(t)
            j = np.flatnonzero(w)[np.argmax(figure_two_sigma(cov, f)[w] / f.limit_at(t[w]))]
            tot, mine = 0.0, 0.0
            from inslab.studies import budget as B
            for comp in B.figure_components(f, cov, B.truth(cov.scenario))[:1]:
                rv = cov.row_variance(comp.rows, comp.start_rows)
                tot = sum(float(np.sum(x[j])) for x in rv.values())
                mine = float(np.sum(rv[kind][j])) if kind in rv else 0.0
            share.append(mine / tot if tot > 0 else 0.0)
        part = np.asarray(share) * np.array([ratio_cov[k] for k in keys])
        ax.bar(keys, part, bottom=bottom, color=f"C{i}", label=kind)
        bottom += part
    ax.plot(keys, [ratio_mc[k] for k in keys], "kD", label=ctx.t(f"Monte Carlo ({members} members)",
                                                             f"Монте-Карло ({members} реализаций)"))
    ax.axhline(1.0, color="0.4", lw=0.8)
    ax.set_ylabel(ctx.t("2σ / limit (largest over the window)", "2σ / допуск (наибольшее в окне)"))
    ax.set_title(ctx.t(f"Noise budget for {spec.name}: each figure's 2σ split by source",
                       f"Бюджет шумов для {spec.name}: 2σ каждой характеристики по источникам"), fontsize=10)
    ax.legend(fontsize=8)
    ax.tick_params(axis="x", labelsize=8, rotation=15)
    p = C.save(fig_, ctx.outdir, "noise_budget.png")
    res.add_figure(p, "The equal-share budget of gyro ARW and bias instability: the covariance's 2σ of each figure "
                   "relative to its limit, stacked by source (share of the variance at the worst time), and the Monte "
                   "Carlo value of the direct model.",
                   "Бюджет с равными долями ARW и нестабильности дрейфа: 2σ каждой характеристики по ковариационному "
                   "анализу относительно допуска, по источникам (доля дисперсии в худший момент), и значение "
                   "Монте-Карло прямой модели.")
    arw, bi = a.allowable["gyro_arw"] / deg_sqrt_h, a.allowable["gyro_bias_instability"] / deg_h
    res.conclude(f"{spec.name} allows, alone, a gyro angle random walk of {C.en(arw)} deg/√h and a bias instability "
                 f"of {C.en(bi)} deg/h (Gauss-Markov, T = 1 h); both are limited by the {a.binding['gyro_arw']} figure.",
                 f"{spec.name} допускает в отдельности случайное блуждание угла {C.ru(arw)} град/√ч и нестабильность "
                 f"дрейфа {C.ru(bi)} град/ч (гаусс-марковский процесс, T = 1 ч); обе ограничены характеристикой "
                 f"{a.binding['gyro_arw']}.")
    worst = max(ratio_mc, key=ratio_mc.get)
    res.conclude(f"With both at 1/√2 of these values the covariance puts the {worst} figure at "
                 f"{C.pct(ratio_cov[worst])} of its limit; the Monte Carlo of the direct model ({members} members) "
                 f"gives {C.pct(ratio_mc[worst])}.",
                 f"При обоих значениях, уменьшенных в √2 раз, ковариационный анализ даёт для характеристики {worst} "
                 f"{C.pct(ratio_cov[worst], 'ru')} допуска; Монте-Карло прямой модели ({members} реализаций) — "
                 f"{C.pct(ratio_mc[worst], 'ru')}.")
    return res


def _default(quick: bool):
    from inslab.studies.requirements import default_scenario

    return default_scenario(True)


def _register():
    from inslab.studies._base import Study, register

    return register(Study(
        name="noise_budget", task=(2,),
        title_en="Requirements on the gyro noise (covariance analysis)",
        title_ru="Требования к шумам гироскопов (ковариационный анализ)",
        summary_en="For an accuracy specification (802M by default): the allowable gyro angle random walk and bias "
                   "instability alone and an equal-share budget, from the covariance of the linear error model, "
                   "verified by Monte Carlo of the direct model.",
        summary_ru="Для заданных характеристик точности (по умолчанию 802М): допустимые случайное блуждание угла и "
                   "нестабильность дрейфа гироскопов в отдельности и бюджет с равными долями по ковариации линейной "
                   "модели ошибок с проверкой методом Монте-Карло прямой модели.",
        make_default=_default, runner=_run))


STUDY = _register()
