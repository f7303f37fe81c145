"""Tasks 8-9: refined error equations for the factor of task 1, and their numerical model.

When :mod:`inslab.errormodel` has refined (higher-order) error equations (a module
``inslab.errormodel.refined`` with ``solve_refined(scenario)``, ``solve(scenario)`` or
``refined(scenario)`` returning columns like the linear solution), the study plots them with
the linear equations and the direct model. Otherwise it does what motivates them: it compares
the *linear* error equations with direct modelling for growing magnitudes of one factor
(azimuth 5', 1 deg, 5 deg, 10 deg by default) and shows where, and how fast, linearisation
breaks down: the difference grows in proportion to the magnitude (the neglected terms are
products of errors, second order), so the relative error of the linear model reaches 1 % and
10 % at magnitudes the study finds. Which of the two was done is stated in the results.
"""
from __future__ import annotations

import math

import numpy as np

from inslab import lang as L
from inslab.errors import FACTORS, ErrorFactors
from inslab.simulation import simulate
from inslab.studies._base import Context, Study, StudyResult, StudyUnavailable, register
from inslab.studies import _common as C
from inslab.units import from_si

DEFAULT_FACTOR = ("azimuth", None)
DEFAULT_MAGNITUDES = (5 * C.ARCMIN, math.radians(1.0), math.radians(5.0), math.radians(10.0))
QUANTS = ("err_north_m", "err_east_m")


def default_scenario(quick: bool):
    """Parked at Moscow (55.75 N, 37.62 E), track 0, WGS-84, 6 h, rk4 with step 1 s (quick
    5 s), output every 60 s; the factor is set by the study (azimuth by default)."""
    return C.parked(55.75, 37.62, 0.0, hours=6.0, step=5.0 if quick else 1.0, out=60.0,
                    integrator="rk4")


def _refined_solver():
    """(callable, None) when the error model has refined equations, else (None, reason)."""
    mod, why = C.optional("inslab.errormodel.refined")
    if mod is None:
        return None, why
    for name in ("solve_refined", "solve", "refined"):
        fn = getattr(mod, name, None)
        if callable(fn):
            return fn, None
    return None, "inslab.errormodel.refined has no solve_refined/solve/refined"


def run(base, ctx: Context) -> StudyResult:
    res = StudyResult("refined")
    key, index = ctx.options.get("factor", DEFAULT_FACTOR)
    mags = tuple(ctx.options.get("magnitudes", DEFAULT_MAGNITUDES))
    unit = FACTORS[key].display_unit
    if unit == "arcmin" and max(mags) >= C.DEG:
        unit = "deg"
    name = C.component_name(key, index)
    sc0 = base.replace(errors=ErrorFactors())
    lin_fn, why_lin = C.optional("inslab.errormodel.linear", "solve_linear")
    ref_fn, why_ref = _refined_solver()
    d_en, d_ru = C.describe(sc0)
    res.method(f"Scenario: {d_en}. Factor {name} alone at " + ", ".join(f"{C.en(from_si(m, unit))} {unit}" for m in mags)
               + ".", f"Сценарий: {d_ru}. Фактор {L.cell(name, 'ru')} отдельно при значениях " +
               ", ".join(f"{C.ru(from_si(m, unit))} {L.unit(unit, 'ru')}" for m in mags) + ".")
    if ref_fn is not None:
        res.method("Refined error equations (inslab.errormodel.refined) are available: they are solved alongside the "
                   "linear equations and the direct model.",
                   "Уточнённые уравнения ошибок (второго порядка) доступны: они решены вместе с линейными "
                   "уравнениями и прямым моделированием.")
    else:
        res.method("Refined error equations are not available in inslab.errormodel" +
                   (f" ({why_ref})" if why_ref else "") + ". What was done instead: the linear error equations are "
                   "compared with the direct (nonlinear) model for growing magnitudes of the factor, to show where "
                   "linearisation breaks down — the motivation of the refined equations.",
                   "Уточнённые уравнения ошибок в inslab.errormodel отсутствуют. Вместо этого линейные уравнения "
                   "ошибок сравниваются с прямым (нелинейным) моделированием при возрастающих значениях фактора, "
                   "чтобы показать, где линеаризация перестаёт быть верной, — это и есть мотив уточнения уравнений.")
    if lin_fn is None:
        raise StudyUnavailable(f"the refined study needs the linear error equations: {why_lin}")
    rows = {k: [] for k in ("magnitude", "unit", "peak_direct_km", "peak_linear_km", "linear_rel_diff",
                            "refined_rel_diff")}
    series = []
    for m in mags:
        errs = ErrorFactors().with_component(key, index, m)
        sc = sc0.replace(errors=errs)
        d = simulate(sc)
        lin = lin_fn(d.scenario)
        ref = None
        if ref_fn is not None:
            try:
                ref = ref_fn(d.scenario)
            except Exception as exc:  # reported, not hidden
                res.method(f"The refined solver failed at {C.en(from_si(m, unit))} {unit}: {exc}",
                           f"Уточнённое решение не получено при {C.ru(from_si(m, unit))} {L.unit(unit, 'ru')}: {exc}")
        peak_d = max(float(np.max(np.abs(d[q]))) for q in QUANTS)
        rel = max(float(np.max(np.abs(np.asarray(lin[q]) - d[q]))) for q in QUANTS) / peak_d
        rrel = (max(float(np.max(np.abs(np.asarray(ref[q]) - d[q]))) for q in QUANTS) / peak_d
                if ref is not None else float("nan"))
        rows["magnitude"].append(from_si(m, unit))
        rows["unit"].append(unit)
        rows["peak_direct_km"].append(peak_d / 1e3)
        rows["peak_linear_km"].append(max(float(np.max(np.abs(lin[q]))) for q in QUANTS) / 1e3)
        rows["linear_rel_diff"].append(rel)
        rows["refined_rel_diff"].append(rrel)
        series.append((m, d.t_s, d.columns, lin.columns, None if ref is None else ref))
    res.add_table("refined_magnitudes", rows, f"Linear error equations against the direct model for growing {name}",
                  f"Линейные уравнения ошибок и прямое моделирование при возрастающем {L.cell(name, 'ru')}",
                  {"magnitude": "величина", "unit": "ед.", "peak_direct_km": "max ошибки (прямое), км",
                   "peak_linear_km": "max ошибки (линейные), км", "linear_rel_diff": "линейные: отн. отличие",
                   "refined_rel_diff": "уточнённые: отн. отличие"})
    x = np.array(mags)
    y = np.array(rows["linear_rel_diff"])
    ok = (y > 0) & np.isfinite(y)
    slope, icpt = np.polyfit(np.log(x[ok]), np.log(y[ok]), 1) if ok.sum() >= 2 else (float("nan"), float("nan"))
    at = {lvl: float(math.exp((math.log(lvl) - icpt) / slope)) if math.isfinite(slope) and slope > 0 else float("nan")
          for lvl in (0.01, 0.1)}
    _figures(res, ctx, series, name, unit, rows, slope, icpt)
    _conclude(res, rows, name, unit, slope, at, ref_fn is not None)
    res.data = {"factor": name, "unit": unit, "magnitudes": rows["magnitude"], "rows": rows,
                "refined_available": ref_fn is not None, "refined_unavailable_reason": why_ref,
                "what_was_done": "refined equations" if ref_fn is not None else
                "linear vs direct for growing magnitudes (refined equations not available)",
                "loglog_slope": slope, "magnitude_at_rel_diff": {f"{k:g}": from_si(v, unit) for k, v in at.items()},
                "scenario": sc0.to_dict()}
    return res


def _figures(res, ctx, series, name, unit, rows, slope, icpt):
    plt = C.plt()
    fig, axes = plt.subplots(2, 1, figsize=(9, 7.5), layout="constrained", sharex=True)
    cmap = plt.get_cmap("viridis")
    for k, (m, t, d, lin, ref) in enumerate(series):
        color = cmap(k / max(len(series) - 1, 1))
        mv = from_si(m, unit)
        for ax, q in zip(axes, QUANTS):
            ax.plot(t / C.HOUR, np.asarray(d[q]) / mv / 1e3, color=color, lw=1.6,
                    label=f"{C.num(mv, 3, ctx.lang)} {L.unit(unit, ctx.lang)}")
            ax.plot(t / C.HOUR, np.asarray(lin[q]) / mv / 1e3, color=color, lw=0.9, ls="--")
            if ref is not None:
                ax.plot(t / C.HOUR, np.asarray(ref[q]) / mv / 1e3, color=color, lw=0.9, ls=":")
    for ax, q in zip(axes, QUANTS):
        lab = ctx.t("north", "север") if q == "err_north_m" else ctx.t("east", "восток")
        ax.set_ylabel(ctx.t(f"{lab} error per unit [km/{unit}]", f"ошибка ({lab}) на единицу [км/{L.unit(unit, 'ru')}]"))
        ax.grid(True, alpha=0.3)
    axes[0].plot([], [], color="k", ls="--", lw=0.9, label=ctx.t("linear equations", "линейные уравнения"))
    axes[0].legend(ncol=3, fontsize=7)
    axes[-1].set_xlabel(ctx.t("time [h]", "время [ч]"))
    fig.suptitle(C.wrap(ctx.t(f"Position error per unit of {name}: the linear solutions (dashed) coincide, the direct "
                              "model (solid) departs as the magnitude grows",
                              f"Ошибка положения на единицу фактора «{L.cell(name, 'ru')}»: линейные решения (штрих) совпадают, прямое "
                              "моделирование (сплошные) расходится с ростом величины"), 100), fontsize=10)
    p = C.save(fig, ctx.outdir, "refined_scaled.png")
    res.add_figure(p, f"Position errors divided by the magnitude of {name}: the linear model scales exactly, the direct "
                      "model does not.",
                   f"Ошибки положения, делённые на величину {L.cell(name, 'ru')}: линейная модель масштабируется точно, прямое "
                   "моделирование — нет.")
    fig, ax = plt.subplots(figsize=(7, 4.5), layout="constrained")
    x = np.array(rows["magnitude"])
    y = np.array(rows["linear_rel_diff"])
    ax.loglog(x, 100 * y, "o-", color="C0", label=ctx.t("linear vs direct", "линейные и прямое"))
    ry = np.array(rows["refined_rel_diff"])
    if np.any(np.isfinite(ry)):
        ax.loglog(x, 100 * ry, "s-", color="C2", label=ctx.t("refined vs direct", "уточнённые и прямое"))
    if math.isfinite(slope):
        xx = np.geomspace(x.min(), x.max(), 50)
        # the fit is in SI; plot in display units
        scale = x[0] / series[0][0]
        ax.loglog(xx, 100 * np.exp(icpt) * (xx / scale) ** slope, color="0.5", ls="--",
                  label=ctx.t(f"fit ∝ magnitude^{slope:.2f}", f"аппроксимация ∝ величина^{C.ru(slope, 3)}"))
    ax.axhline(1.0, color="C3", lw=0.8, ls=":")
    ax.axhline(10.0, color="C3", lw=0.8, ls=":")
    ax.set_xlabel(f"{L.cell(name, ctx.lang)} [{L.unit(unit, ctx.lang)}]")
    ax.set_ylabel(ctx.t("max |model − direct| / max |direct| [%]", "max |модель − прямое| / max |прямое| [%]"))
    ax.set_title(ctx.t("Where linearisation breaks down", "Где линеаризация перестаёт быть верной"))
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    p = C.save(fig, ctx.outdir, "refined_breakdown.png")
    res.add_figure(p, "Relative difference of the linear error equations from the direct model against the factor's "
                      "magnitude (log–log), with the 1 % and 10 % levels.",
                   "Относительное отличие линейных уравнений ошибок от прямого моделирования в зависимости от величины "
                   "фактора (лог. шкалы), уровни 1 % и 10 %.")


def _conclude(res, rows, name, unit, slope, at, have_refined):
    pairs_en = ", ".join(f"{C.en(100 * r, 2)}% at {C.en(m)} {unit}" for m, r in zip(rows["magnitude"],
                                                                                    rows["linear_rel_diff"]))
    pairs_ru = ", ".join(f"{C.ru(100 * r, 2)} % при {C.ru(m)} {L.unit(unit, 'ru')}" for m, r in zip(rows["magnitude"],
                                                                                      rows["linear_rel_diff"]))
    res.conclude(f"The linear error equations differ from the direct model by {pairs_en} (largest difference of the "
                 "position errors relative to their peak).",
                 f"Линейные уравнения ошибок отличаются от прямого моделирования на {pairs_ru} (наибольшее отличие "
                 "ошибок положения относительно их максимума).")
    if math.isfinite(slope):
        top = max(rows["magnitude"])
        beyond = [k for k in (0.01, 0.1) if from_si(at[k], unit) > top]
        ex_en = (" (" + " and ".join(f"{k:.0%}" for k in beyond) + " extrapolated beyond the largest magnitude run)"
                 if beyond else "")
        ex_ru = (" (" + " и ".join(f"{100 * k:.0f} %" for k in beyond) + " — экстраполяция за наибольшее "
                 "рассчитанное значение)" if beyond else "")
        res.conclude(
            f"The difference grows as the magnitude to the power {C.en(slope, 3)}: the terms the linear equations drop "
            f"are products of errors (second order). It reaches 1% at about {C.en(from_si(at[0.01], unit))} {unit} and "
            f"10% at about {C.en(from_si(at[0.1], unit))} {unit}{ex_en}; beyond that the refined (second-order) error "
            "equations, or direct modelling, are needed.",
            f"Отличие растёт как величина в степени {C.ru(slope, 3)}: отброшенные в линейных уравнениях члены — "
            f"произведения ошибок (второй порядок). Оно достигает 1 % примерно при {C.ru(from_si(at[0.01], unit))} "
            f"{L.unit(unit, 'ru')} и 10 % — при {C.ru(from_si(at[0.1], unit))} {L.unit(unit, 'ru')}{ex_ru}; дальше нужны уточнённые (второго порядка) "
            "уравнения ошибок или прямое моделирование.")
    if have_refined:
        pairs = [(m, r, l) for m, r, l in zip(rows["magnitude"], rows["refined_rel_diff"], rows["linear_rel_diff"])
                 if math.isfinite(r) and r > 0]
        if pairs:
            m_top, r_top, l_top = pairs[-1]
            res.conclude(
                f"The refined (second-order) error equations differ from the direct model by at most "
                f"{C.en(100 * max(p[1] for p in pairs), 2)}% ({C.en(100 * r_top, 2)}% at {C.en(m_top)} {unit}, where "
                f"the linear ones are off by {C.en(100 * l_top, 2)}%: {C.en(l_top / r_top)} times better).",
                f"Уточнённые (второго порядка) уравнения ошибок отличаются от прямого моделирования не более чем на "
                f"{C.ru(100 * max(p[1] for p in pairs), 2)} % ({C.ru(100 * r_top, 2)} % при {C.ru(m_top)} {L.unit(unit, 'ru')}, где "
                f"линейные дают {C.ru(100 * l_top, 2)} %: в {C.ru(l_top / r_top)} раз точнее).")
            if len(pairs) >= 2:
                p2 = float(np.polyfit(np.log([p[0] for p in pairs]), np.log([p[1] for p in pairs]), 1)[0])
                res.conclude(
                    f"What the refined equations leave grows as the magnitude to the power {C.en(p2, 3)}: the "
                    "remaining terms are of third order.",
                    f"Остаток уточнённых уравнений растёт как величина в степени {C.ru(p2, 3)}: оставшиеся члены — "
                    "третьего порядка.")


STUDY = register(Study(
    name="refined", task=(8, 9),
    title_en="Refined error equations: where linearisation breaks down",
    title_ru="Уточнение уравнений ошибок: границы применимости линеаризации",
    summary_en="The linear error equations against the direct model for growing magnitudes of one factor (azimuth "
               "5′, 1°, 5°, 10°), or the refined equations when the error model has them.",
    summary_ru="Линейные уравнения ошибок и прямое моделирование при возрастающей величине одного фактора (азимут "
               "5′, 1°, 5°, 10°) или уточнённые уравнения, если они есть в модели ошибок.",
    make_default=default_scenario, runner=run))
