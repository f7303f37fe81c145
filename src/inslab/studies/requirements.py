"""Task 2: requirements on the INS elements that meet a given accuracy specification.

A specification is a set of *figures*, each a limit on one output quantity over a time
window, all at the same confidence (2 sigma for the built-in 802M of docs/specification.md §8,
where the table of the definitions and their reasons is). How each figure of 802M maps to the
outputs (t the navigation time, from the end of the alignment):

==================  ================================================================================
figure              quantity (Monte Carlo: per member; covariance: the 2 sigma of the same quantity)
==================  ================================================================================
coordinates         radial position error |(dN, dE)| <= 3.7 km * max(t, 1 h)/1 h (2DRMS)
ground_speed        along-track ground-speed error W~ - W = |v + dv| - |v| (v the true ground
                    velocity; at rest, |v| < 1 m/s, |dv|) <= 4 m/s over the first hour; the
                    covariance's is u.dv, u = v/|v| (2DRMS of dv at rest)
vertical            deviation of the vertical sqrt(alpha_x^2 + alpha_y^2) <= 0.1 deg (2DRMS)
heading_drift       |H(t) - H(0)| <= 0.1 deg * max(t, 1 h)/1 h, H = d_chi + alpha_z the heading of the
                    platform's azimuth reference against true north (with [alignment] H(0) is not
                    zero and correlates with H(t): Var H(t) + Var H(0) - 2 Cov(H(t), H(0)))
parking_heading     |H(0)| <= 0.25 deg: the result of the alignment (double gyrocompassing)
attitude_output     roll, pitch, heading output errors of the gimbal model (J (alpha, d_chi)) plus
                    each channel's pick-off error, analogue (e_a) and digital (e_a + e_d): each of
                    the six channels <= 0.5 deg
==================  ================================================================================

The study (``run``): a flight of 8 h from Moscow (take-off, climb, cruise, descent, landing)
after double gyrocompassing; one budget for every error (:mod:`.budget`: the factor
components, the noise kinds, the pick-offs, allocated by a convex program against every figure
at every time of its window), beside the equal split; verified by a Monte Carlo of the whole
chain (each member aligned with its own factors and noise, then the flight, pick-offs drawn per
member) against the covariance's 2 sigma inside a chi-square band.

The old nonlinear search of each factor's allowable value alone (:func:`find_allowable`) and
its equal-share budget (:func:`budget`, 2 sigma_i = A_i / sqrt(N), navigating from the budget's
initial errors without an alignment) stay for their callers (the alignment study).

A user's specification is a TOML file (or dict)::

    name = "my INS"
    duration = "8 h"
    [figures.coordinates]
    quantity = "position"        # position | speed | velocity | tilt | heading | heading_drift | attitude
    limit = "3.7 km"
    growth = "per_hour"          # or "constant" (default)
    [figures.ground_speed]
    quantity = "speed"           # the along-track ground-speed error ("velocity": |dv|)
    limit = "4 m/s"
    until = "1 h"                # window end (default: the whole run); "from" sets its start
    [figures.parking_heading]
    quantity = "heading"
    limit = "0.25 deg"
    at_start = true              # only at t = 0
"""
from __future__ import annotations

import math

import numpy as np

from inslab import lang as L
from inslab.batch import monte_carlo, run_batch  # noqa: F401  (re-exported)
from inslab.errors import FACTORS, N_ERROR_PARAMS, ErrorFactors, flat_index  # noqa: F401
from inslab.scenario import NoiseSettings, Scenario
from inslab.studies._base import Context, Study, StudyResult, register
from inslab.studies import _common as C
from inslab.studies.requirements_spec import (  # noqa: F401  (re-exported)
    cruise_scenario,
    default_scenario,
    TARGET_LO,
    TARGET_HI,
    TARGET,
    MAX_ITER,
    QUANTITIES,
    REST_SPEED,
    CAPS,
    Figure,
    Spec,
    SPEC_802M,
    load_spec,
    components,
    ground_speed_error,
    figure_columns,
    figure_ratio,
    quantity_value,
    mc_ratio_series,
    evaluate,
)
from inslab.studies.requirements_search import (  # noqa: F401  (re-exported)
    _Search,
    _batch_ratios,
    find_allowable,
    equal_share_sigma,
    budget,
    MEMBERS,
    SEED,
    ALPHA,
    mc_band,
    verify,
)
from inslab.units import from_si, parse_quantity  # noqa: F401


def run(base, ctx: Context) -> StudyResult:
    from inslab.studies import budget as B
    from inslab.errormodel.covariance import covariance

    spec = load_spec(ctx.options.get("spec"))
    res = StudyResult("requirements")
    sc = C.with_duration(base.replace(errors=ErrorFactors(), noise=NoiseSettings()), spec.duration)
    if sc.alignment is not None and sc.alignment.model != "small_angle":
        # the budget allots the accelerometer errors freely: members beyond the exact platform's
        # tilt limit of gyrocompassing (docs/alignment.md) would leave the linear budget's
        # domain; the members align with the small-angle model, whose linearisation the
        # covariance is (the exact model agrees with it below that limit)
        from dataclasses import replace as _replace

        sc = sc.replace(alignment=_replace(sc.alignment, model="small_angle"))
    quick = ctx.quick
    d_en, d_ru = C.describe(sc)
    al_en = (f"; alignment {sc.alignment.mode} ({sc.alignment.model} platform model, step {sc.alignment.step:g} s) "
             "before the navigation") if sc.alignment is not None else "; no alignment"
    al_ru = (f"; выставка {sc.alignment.mode} (модель платформы {sc.alignment.model}, шаг {sc.alignment.step:g} с) "
             "перед навигацией") if sc.alignment is not None else "; без выставки"
    res.method(f"Scenario: {d_en}{al_en}; the scenario's own errors and noise are not used (the study sets them).",
               f"Сценарий: {d_ru}{al_ru}; собственные погрешности и шумы сценария не используются (их задаёт "
               "исследование).")
    res.method(f"Specification {spec.name} ({spec.sigma:g}σ), checked over {C.en(spec.duration / C.HOUR)} h of "
               "navigation. Figures: " + "; ".join(f"{f.key}: {f.mapping_en}" for f in spec.figures) + ".",
               f"Требования {spec.name} ({spec.sigma:g}σ), проверка на интервале {C.ru(spec.duration / C.HOUR)} ч "
               "навигации. Характеристики: " + "; ".join(f"{L.cell(f.key, 'ru')}: {f.mapping_ru}"
                                                        for f in spec.figures) + ".")
    for a, b in zip(spec.notes_en, spec.notes_ru):
        res.method(a[0].upper() + a[1:] + ".", b[0].upper() + b[1:] + ".")
    res.method("One budget for every error (inslab.studies.budget): the factor components (with the alignment not "
               "the tilt and azimuth: it sets them), the noise kinds (gyro ARW, gyro bias instability T = 1 h, "
               "accelerometer VRW and bias instability, every axis alike) and the attitude pick-offs (analogue e_a "
               "and digital converter e_d per channel). One covariance run at reference values gives each source's "
               "unit contribution to every figure's variance at every time; the allocation maximises Σ log σ_i "
               "(the geometric mean of the allowed values, weights 1) subject to every figure's 2σ ≤ its limit at "
               "every time of its window (SLSQP, analytic gradients, KKT checked). The equal split (σ_i = alone-"
               "allowable/√K) is shown beside it.",
               "Единый бюджет для всех погрешностей (inslab.studies.budget): составляющие факторов (при выставке — "
               "без наклонов и азимута: их задаёт выставка), виды шумов (ARW гироскопов, нестабильность дрейфа "
               "T = 1 ч, VRW и нестабильность смещения акселерометров, все оси одинаково) и ошибки датчиков "
               "выдачи углов (аналоговый e_a и цифровой преобразователь e_d каждого канала). Один ковариационный "
               "расчёт при опорных значениях даёт единичный вклад каждого источника в дисперсию каждой "
               "характеристики в каждый момент; распределение максимизирует Σ log σ_i (среднее геометрическое "
               "допустимых значений, веса 1) при 2σ каждой характеристики ≤ нормы в каждый момент её интервала "
               "(SLSQP, аналитические градиенты, проверка условий ККТ). Для сравнения — равное распределение "
               "(σ_i = допустимое в отдельности/√K).")
    weights = ctx.options.get("weights")
    bud = B.solve(spec, sc, weights)
    al = bud.allocation
    srcs = bud.sources
    # a fresh covariance run at the allocation (the linearity of the unit contributions)
    sig = al.sigma
    cov = covariance(B.budget_scenario(sc, srcs, sig), B.constant_sigmas(srcs, sig))
    r_alloc = bud.contributions.ratios(sig)
    r_equal = bud.contributions.ratios(al.equal)
    members = MEMBERS[0] if quick else MEMBERS[1]
    with ctx.members_progress("requirements: Monte Carlo of the whole chain (alignment, flight)", members) as bar:
        ver = verify(bud, members, SEED, ctx.executor, bar)
    binding = bud.binding()
    # tables
    rows = {k: [] for k in ("source", "kind", "unit", "sigma", "two_sigma", "equal_split_sigma", "alone_two_sigma",
                            "to_equal_split", "at_cap")}
    for i, s in enumerate(srcs):
        rows["source"].append(s.name)
        rows["kind"].append(s.kind)
        rows["unit"].append(s.unit)
        rows["sigma"].append(sig[i] / s.scale)
        rows["two_sigma"].append(spec.sigma * sig[i] / s.scale)
        rows["equal_split_sigma"].append(al.equal[i] / s.scale)
        rows["alone_two_sigma"].append(spec.sigma * al.alone[i] / s.scale if np.isfinite(al.alone[i]) else float("inf"))
        rows["to_equal_split"].append(sig[i] / al.equal[i])
        rows["at_cap"].append(bool(al.capped[i]))
    res.add_table("allocation", rows, f"One budget for every error ({spec.name}): the allocated 1σ of every source "
                  "beside the equal split",
                  f"Единый бюджет погрешностей ({spec.name}): распределённые 1σ всех источников и равное распределение",
                  {"source": "источник", "kind": "вид", "unit": "ед.", "sigma": "σ", "two_sigma": "2σ",
                   "equal_split_sigma": "σ (равные доли)", "alone_two_sigma": "2σ в отдельности",
                   "to_equal_split": "σ / σ равных долей", "at_cap": "на пределе"})
    vrows = {k: [] for k in ("figure", "limit", "unit", "covariance_two_sigma", "mc_two_sigma", "cov_ratio",
                             "mc_ratio", "margin", "mc_over_cov", "within_band", "equal_split_ratio", "binding_sources")}
    for f in spec.figures:
        v = ver["figures"][f.key]
        j = int(np.argmin(np.abs(ver["t_s"] - v["critical_time_s"])))
        u = from_si(1.0, f.unit)
        vrows["figure"].append(f.key)
        vrows["limit"].append(from_si(f.limit, f.unit))
        vrows["unit"].append(f.unit + ("/h" if f.growth == "per_hour" else ""))
        vrows["covariance_two_sigma"].append(float(v["cov_two_sigma"][j] * u))
        vrows["mc_two_sigma"].append(float(v["mc_two_sigma"][j] * u))
        vrows["cov_ratio"].append(v["cov_ratio"])
        vrows["mc_ratio"].append(v["mc_ratio"])
        vrows["margin"].append(1.0 - v["mc_ratio"])
        vrows["mc_over_cov"].append(v["mc_over_cov"])
        vrows["within_band"].append(v["agrees"])
        vrows["equal_split_ratio"].append(r_equal[f.key])
        top = sorted(binding.get(f.key, {}).items(), key=lambda kv: -kv[1])[:4]
        vrows["binding_sources"].append(", ".join(f"{k} {100 * x:.0f}%" for k, x in top) if top else "—")
    lo, hi = ver["band"]
    res.add_table("verification", vrows,
                  f"The {spec.name} figures at the allocation: covariance and Monte Carlo ({members} members, seed "
                  f"{SEED}) 2σ at the covariance's critical time, largest ratio to the limit over the window, margin, "
                  f"MC/covariance (band [{lo:.3f}, {hi:.3f}]), the equal split's ratio, the binding sources' shares",
                  f"Характеристики {spec.name} при распределённом бюджете: 2σ по ковариации и Монте-Карло ({members} "
                  f"реализаций, начальное число {SEED}) в критический момент, наибольшее отношение к норме, запас, "
                  f"Монте-Карло/ковариация (полоса [{lo:.3f}, {hi:.3f}]), отношение при равных долях, доли "
                  "определяющих источников",
                  {"figure": "характеристика", "limit": "норма", "unit": "ед.", "covariance_two_sigma": "2σ ковариация",
                   "mc_two_sigma": "2σ Монте-Карло", "cov_ratio": "ковариация / норма", "mc_ratio": "Монте-Карло / норма",
                   "margin": "запас", "mc_over_cov": "Монте-Карло / ковариация", "within_band": "в полосе",
                   "equal_split_ratio": "равные доли / норма", "binding_sources": "определяющие источники"})
    res.data = {
        "spec": spec.as_dict(), "scenario": sc.to_dict(),
        "allocation": {s.name: {"sigma": float(sig[i] / s.scale), "unit": s.unit, "kind": s.kind,
                                "equal_split": float(al.equal[i] / s.scale), "at_cap": bool(al.capped[i]),
                                "feeds": bool(al.feeds[i])} for i, s in enumerate(srcs)},
        "solver": {"success": al.success, "message": al.message, "iterations": al.iterations,
                   "kkt_residual": al.kkt_residual, "active_constraints": int(al.active.size),
                   "weights": "1 each" if weights is None else dict(weights)},
        "binding": binding,
        "covariance_ratio": r_alloc, "equal_split_ratio": r_equal,
        "covariance_ratio_rerun": _rerun_ratios(spec, cov, bud),
        "verification": {"members": members, "seed": SEED, "alpha": ALPHA, "band": [lo, hi],
                         "figures": {k: {kk: vv for kk, vv in v.items() if kk not in ("mc_two_sigma", "cov_two_sigma")}
                                     for k, v in ver["figures"].items()},
                         "within_spec": all(v["mc_ratio"] <= hi for v in ver["figures"].values()),
                         "agrees": all(v["agrees"] for v in ver["figures"].values())},
    }
    _plots(res, ctx, spec, bud, ver, members)
    _conclusions(res, spec, bud, ver, r_alloc, r_equal, binding, members)
    return res


def _rerun_ratios(spec, cov, bud) -> dict:
    """The figures' ratios from a fresh covariance run at the allocation (every source at its
    allocated value at once), pick-offs added: equal to the unit contributions' by linearity."""
    from inslab.studies import budget as B

    srcs, sig = bud.sources, bud.allocation.sigma
    pk = B.pickoff_sigmas(srcs, sig)
    out = {}
    t = cov.t_s
    for f in spec.figures:
        w = f.window(t)
        best = 0.0
        for comp in B.figure_components(f, cov, bud.truth):
            v = sum(np.sum(x, axis=1) for x in cov.row_variance(comp.rows, comp.start_rows).values())
            v = v + sum(pk[d, c] ** 2 for d, c in comp.pickoffs)
            best = max(best, float(np.max(spec.sigma * np.sqrt(v[w]) / f.limit_at(t[w]))))
        out[f.key] = best
    return out


def _plots(res, ctx, spec, bud, ver, members):
    plt = C.plt()
    al, srcs = bud.allocation, bud.sources
    fig, ax = plt.subplots(figsize=(10, 7.5), layout="constrained")
    y = np.arange(len(srcs))
    ratio = al.sigma / np.where(np.isfinite(al.alone), al.alone, al.sigma)
    eq = al.equal / np.where(np.isfinite(al.alone), al.alone, al.equal)
    ax.barh(y - 0.2, ratio, height=0.4, color=["0.6" if c else "C0" for c in al.capped],
            label=ctx.t("allocated (grey: at its cap)", "распределённое (серым — на пределе)"))
    ax.barh(y + 0.2, eq, height=0.4, color="C1", label=ctx.t("equal split", "равные доли"))
    ax.set_yticks(y, [s.name for s in srcs], fontsize=7)
    ax.invert_yaxis()
    ax.set_xscale("log")
    ax.set_xlabel(ctx.t("1σ / the source's largest 1σ alone", "1σ / наибольшее 1σ источника в отдельности"))
    ax.set_title(ctx.t(f"One budget for every error, {spec.name}", f"Единый бюджет погрешностей, {spec.name}"))
    ax.grid(True, axis="x", alpha=0.3)
    ax.legend(fontsize=8)
    p = C.save(fig, ctx.outdir, "requirements_allocation.png")
    res.add_figure(p, "Each source's allocated 1σ and its equal-split 1σ relative to the largest 1σ it may have alone "
                      "(the budget favours the sources that feed only loose figures).",
                   "Распределённое 1σ каждого источника и 1σ при равных долях относительно наибольшего 1σ в "
                   "отдельности (бюджет даёт больше источникам, влияющим только на нежёсткие характеристики).")
    nf = len(spec.figures)
    nrow = math.ceil(nf / 2)
    fig, axes = plt.subplots(nrow, 2, figsize=(10, 2.6 * nrow + 0.6), layout="constrained", sharex=True,
                             squeeze=False)
    t = ver["t_s"]
    th = t / C.HOUR
    for ax, f in zip(axes.flat, spec.figures):
        v = ver["figures"][f.key]
        sc_ = from_si(1.0, f.unit)
        w = f.window(t)
        if f.t_to == 0.0:
            ax.plot([0], [v["mc_two_sigma"][0] * sc_], "o", color="C0", label=ctx.t("Monte Carlo 2σ", "2σ Монте-Карло"))
            ax.plot([0], [v["cov_two_sigma"][0] * sc_], "x", color="C2", label=ctx.t("covariance 2σ", "2σ ковариация"))
            ax.plot([0], [f.limit * sc_], "rv", label=ctx.t("limit (t = 0)", "норма (t = 0)"))
        else:
            ax.plot(th, np.where(w, v["mc_two_sigma"], np.nan) * sc_, color="C0", lw=1.5,
                    label=ctx.t("Monte Carlo 2σ", "2σ Монте-Карло"))
            ax.plot(th, np.where(w, v["cov_two_sigma"], np.nan) * sc_, color="C2", lw=1.0, ls=":",
                    label=ctx.t("covariance 2σ", "2σ ковариация"))
            ax.plot(th[w], f.limit_at(t[w]) * sc_, color="C3", ls="--", lw=1.3, label=ctx.t("limit", "норма"))
        ax.set_title(ctx.t(f"{f.key}: {f.title_en}", f.title_ru), fontsize=8)
        ax.set_ylabel(f"[{L.unit(f.unit, ctx.lang)}]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    for ax in axes.flat[nf:]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel(ctx.t("navigation time [h]", "время навигации [ч]"))
    fig.suptitle(ctx.t(f"The budget's figures: Monte Carlo ({members} members) and covariance 2σ, {spec.name} limits",
                       f"Характеристики бюджета: 2σ по Монте-Карло ({members} реализаций) и ковариации, нормы "
                       f"{spec.name}"), fontsize=10)
    p = C.save(fig, ctx.outdir, "requirements_montecarlo.png")
    res.add_figure(p, "Each figure's 2σ at the allocated budget: the Monte Carlo of the whole chain (alignment with "
                      "noise, the flight, pick-offs) and the covariance, against the limit over the figure's window.",
                   "2σ каждой характеристики при распределённом бюджете: Монте-Карло всей цепочки (выставка с шумами, "
                   "полёт, ошибки датчиков) и ковариационный анализ, и норма на интервале характеристики.")


def _conclusions(res, spec, bud, ver, r_alloc, r_equal, binding, members):
    al, srcs = bud.allocation, bud.sources
    names = {s.name: i for i, s in enumerate(srcs)}

    def val(n, lang="en"):
        s = srcs[names[n]]
        f = C.en if lang == "en" else C.ru
        return (f"{n if lang == 'en' else L.cell(n, 'ru')} {f(al.sigma[names[n]] / s.scale)} "
                f"{s.unit if lang == 'en' else L.unit(s.unit, 'ru')}")

    main = [n for n in ("gyro_drift[0]", "gyro_drift[2]", "accel_bias[0]", "gyro_arw", "gyro_bias_instability",
                        "accel_bias_instability", "heading_pickoff_analogue", "heading_pickoff_digital") if n in names]
    bf = sorted(binding)
    res.conclude(f"{spec.name} allows at once (1σ): " + "; ".join(val(n) for n in main) + " (all sources: the "
                 "allocation table). Binding figures: " + (", ".join(bf) or "none") + f"; the KKT gradient balance "
                 f"holds to {al.kkt_residual:.1e}.",
                 f"{spec.name} допускает одновременно (1σ): " + "; ".join(val(n, "ru") for n in main) + " (все "
                 "источники — в таблице распределения). Определяющие характеристики: "
                 + (", ".join(L.cell(k, "ru") for k in bf) or "нет") + f"; баланс градиентов ККТ выполнен с "
                 f"точностью {al.kkt_residual:.1e}.")
    capped = [s.name for s, c, fd in zip(srcs, al.capped, al.feeds) if c]
    if capped:
        res.conclude("At their caps (they feed no figure, or too little to bind on this flight): " + ", ".join(capped)
                     + ".", "На пределе диапазона (не влияют на характеристики или влияют слишком слабо в этом полёте): "
                     + ", ".join(L.cell(n, "ru") for n in capped) + ".")
    ok = all(v["mc_ratio"] <= ver["band"][1] for v in ver["figures"].values())
    res.conclude(
        f"Monte Carlo of the whole chain ({members} members): " + ", ".join(
            f"{k} {C.en(100 * v['mc_ratio'])}% (covariance {C.en(100 * v['cov_ratio'])}%)"
            for k, v in ver["figures"].items()) + " of the limits; " + (
            "every figure within its limit inside the sampling band." if ok else "a figure exceeds the band."),
        f"Монте-Карло всей цепочки ({members} реализаций): " + ", ".join(
            f"{L.cell(k, 'ru')} {C.ru(100 * v['mc_ratio'])} % (ковариация {C.ru(100 * v['cov_ratio'])} %)"
            for k, v in ver["figures"].items()) + " норм; " + (
            "все характеристики в норме с учётом выборочной полосы." if ok else "характеристика выходит за полосу."))
    res.conclude("The equal split (the previous budget) uses " + ", ".join(
        f"{k} {C.en(100 * v)}%" for k, v in r_equal.items()) + " of the limits: it leaves every figure below its "
        "limit and so asks more of every source than needed.",
        "Равное распределение (прежний бюджет) использует " + ", ".join(
            f"{L.cell(k, 'ru')} {C.ru(100 * v)} %" for k, v in r_equal.items()) + " норм: все характеристики ниже "
        "норм, требования ко всем источникам жёстче необходимого.")


STUDY = register(Study(
    name="requirements", task=(2,),
    title_en="Requirements on the INS elements for a given accuracy",
    title_ru="Требования к элементам ИНС по заданной точности",
    summary_en="For an accuracy specification (built-in 802M, or the user's TOML), on a flight of 8 h after double "
               "gyrocompassing: one error budget for every source (factor components, sensor noise, attitude "
               "pick-offs) from a convex allocation on the covariance, beside the equal split, verified by a Monte "
               "Carlo of the whole chain.",
    summary_ru="Для заданных характеристик точности (встроенные 802М или TOML пользователя), в полёте 8 ч после "
               "двойного гирокомпасирования: единый бюджет всех источников погрешностей (составляющие факторов, "
               "шумы датчиков, датчики выдачи углов) по выпуклой задаче распределения на ковариации, рядом — равное "
               "распределение, с проверкой методом Монте-Карло всей цепочки.",
    make_default=default_scenario, runner=run))
