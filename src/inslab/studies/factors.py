"""Task 1: the 13 error factors one by one: direct modelling vs the error equations vs the
closed form.

Each factor of the manual (plus the error of the initial track angle given to the computer,
listed as 2b) is set alone at its typical magnitude (tilt 1', azimuth 5', velocity 0.1 m/s,
position 1', horizontal drift 0.01 deg/h, azimuth drift 0.05 deg/h, accelerometer bias
1e-4 g, integrator-1 offset 1e-4 g, integrator-2 offset 0.01 deg/h, scale factors and gains
100 ppm), every component of it at once. Factors 1-9 are run parked; the scale-factor and
gain errors (10-13) need accelerations and rates, so they are run on a cruise with turns
(and, to show it, parked as well). Where :mod:`inslab.errormodel` is present each run is also
solved with the linear error equations and, parked, with the closed form
(:func:`inslab.errormodel.comparison.compare`); otherwise only the direct model is run and the
study says so.
"""
from __future__ import annotations

import math

import numpy as np

from inslab.batch import run_batch
from inslab.errors import ErrorFactors
from inslab.simulation import simulate
from inslab.studies._base import Context, Study, StudyResult, register
from inslab.studies import _common as C

HORIZON_H = 24.0
POS_Q = ("err_north_m", "err_east_m")


def default_scenario(quick: bool):
    """Parked at Moscow (55.75 N, 37.62 E), track 0 (xi north, eta west: platform x north,
    y west), WGS-84, 24 h, rk4 with step 1 s (quick 5 s), output every 60 s (quick 120 s);
    factors 10-13 on the cruise-with-turns of :func:`inslab.studies._common.cruise_with_turns`
    (10 km, 250 m/s, track 45 deg, zig-zag turns) with the same run settings."""
    return C.parked(55.75, 37.62, 0.0, hours=HORIZON_H, step=5.0 if quick else 1.0,
                    out=120.0 if quick else 60.0, integrator="rk4")


def _cruise_for(base):
    if base.motion.kind != "parked":
        return base
    cw = C.cruise_with_turns(HORIZON_H, step=base.run.step, out=base.run.output_interval,
                             integrator=base.run.integrator)
    return cw


def _solve(sc, cmp_fn):
    """(direct columns, linear columns or None, closed columns or None)."""
    if cmp_fn is None:
        r = simulate(sc)
        return r.t_s, r.columns, None, None, None
    c = cmp_fn(sc)
    cols = c.columns
    t = cols["t_s"]
    d = {q.split(".")[0]: cols[q] for q in cols if q.endswith(".direct")}
    lin = {q.split(".")[0]: cols[q] for q in cols if q.endswith(".linear")}
    clo = {q.split(".")[0]: cols[q] for q in cols if q.endswith(".closed")}
    has_closed = any(np.any(np.isfinite(v)) for v in clo.values())
    return t, d, lin, (clo if has_closed else None), c


def _rel(a, ref):
    """max|a - ref| / max|ref| (NaN when ref is zero or a missing)."""
    if a is None:
        return float("nan")
    peak = float(np.max(np.abs(ref)))
    if peak == 0.0 or not np.all(np.isfinite(a)):
        return float("nan")
    return float(np.max(np.abs(a - ref)) / peak)


def run(base, ctx: Context) -> StudyResult:
    res = StudyResult("factors")
    # each factor alone: no [alignment] (it would replace the tilt and azimuth factors)
    base = C.with_duration(base.replace(errors=ErrorFactors(), alignment=None), HORIZON_H * C.HOUR)
    cruise = C.with_duration(_cruise_for(base).replace(errors=ErrorFactors()), HORIZON_H * C.HOUR)
    cmp_fn, why = C.optional("inslab.errormodel.comparison", "compare")
    d_en, d_ru = C.describe(base)
    c_en, c_ru = C.describe(cruise)
    res.method(f"Factors 1–9 (and 2b): {d_en}. Factors 10–13 (scale factors and gains, which need accelerations and "
               f"angular rates): {c_en}; they are also run parked to show it.",
               f"Факторы 1–9 (и 2б): {d_ru}. Факторы 10–13 (масштабные коэффициенты и коэффициенты передачи, которым "
               f"нужны ускорения и угловые скорости): {c_ru}; для наглядности они рассчитаны и на стоянке.")
    res.method("Each factor alone at its typical magnitude, every component at once: " +
               "; ".join(f"{f.number} {f.key} {f.text}" for f in C.MANUAL_FACTORS) + ".",
               "Каждый фактор отдельно при типовом значении, все составляющие одновременно: " +
               "; ".join(f"{f.number} {f.title_ru} {f.text_in('ru')}" for f in C.MANUAL_FACTORS) + ".")
    if cmp_fn is not None:
        res.method("Each run is solved three ways: direct modelling (nonlinear ideal vs real equations), the linear "
                   "error equations along the same trajectory, and, parked, the closed form (exact solution of the "
                   "linear equations at rest on a sphere of radius R_E, 'foucault' kind); there is no closed form in "
                   "motion.",
                   "Каждый расчёт выполнен тремя способами: прямое моделирование (нелинейные уравнения идеальной и "
                   "реальной работы), линейные уравнения ошибок вдоль той же траектории и, на стоянке, аналитическое "
                   "решение (точное решение линейных уравнений в покое на сфере радиуса R_E, вид «Фуко»); для "
                   "движения аналитического решения нет.")
    else:
        res.method(f"The error model (inslab.errormodel) is not available ({why}); only the direct model is run.",
                   f"Модель ошибок (inslab.errormodel) недоступна ({why}); выполнено только прямое моделирование.")
    rows = {k: [] for k in ("number", "factor", "magnitude", "motion", "radial_1h_km", "radial_24h_km",
                            "radial_max_km", "speed_1h_mps", "speed_max_mps", "tilt_max_arcmin",
                            "heading_24h_arcmin", "linear_rel_diff", "closed_rel_diff")}
    runs = {}
    for f in C.MANUAL_FACTORS:
        sc = (cruise if f.needs_motion else base).replace(errors=f.errors())
        t, d, lin, clo, _ = _solve(sc, cmp_fn)
        runs[f.number] = (t, d, lin, clo, "cruise" if f.needs_motion else "parked")
        rad = C.radial_m(d)
        spd = C.speed_err_mps(d)
        rows["number"].append(f.number)
        rows["factor"].append(f.title_en)
        rows["magnitude"].append(f.text)
        rows["motion"].append("cruise with turns" if f.needs_motion else "parked")
        rows["radial_1h_km"].append(C.at_time(t, rad, C.HOUR) / 1e3)
        rows["radial_24h_km"].append(float(rad[-1]) / 1e3)
        rows["radial_max_km"].append(float(np.max(rad)) / 1e3)
        rows["speed_1h_mps"].append(C.at_time(t, spd, C.HOUR))
        rows["speed_max_mps"].append(float(np.max(spd)))
        rows["tilt_max_arcmin"].append(float(np.max(C.tilt_arcmin(d))))
        rows["heading_24h_arcmin"].append(float(C.heading_err_arcmin(d)[-1]))
        rows["linear_rel_diff"].append(max((_rel(lin[q], d[q]) for q in POS_Q), default=float("nan"))
                                       if lin is not None else float("nan"))
        rows["closed_rel_diff"].append(max((_rel(clo[q], d[q]) for q in POS_Q), default=float("nan"))
                                       if clo is not None else float("nan"))
    res.add_table("factors_errors", rows, "Errors from each factor alone after 1 h and 24 h",
                  "Ошибки от каждого фактора в отдельности через 1 ч и 24 ч",
                  {"number": "№", "factor": "фактор", "magnitude": "величина", "motion": "движение",
                   "radial_1h_km": "|δr|(1 ч), км", "radial_24h_km": "|δr|(24 ч), км", "radial_max_km": "max |δr|, км",
                   "speed_1h_mps": "|δv|(1 ч), м/с", "speed_max_mps": "max |δv|, м/с",
                   "tilt_max_arcmin": "max |α_x|,|α_y|, угл. мин", "heading_24h_arcmin": "ошибка курса (24 ч), угл. мин",
                   "linear_rel_diff": "линейная модель: отн. отличие", "closed_rel_diff": "аналит. решение: отн. отличие"})
    # scale factors and gains parked; equivalence of accelerometer bias and integrator-1 offset
    motion_f = [f for f in C.MANUAL_FACTORS if f.needs_motion]
    b = run_batch(base, np.array([f.errors().packed() for f in motion_f]))
    parked_motion = {f.number: float(np.max(np.hypot(b.columns["err_north_m"][k], b.columns["err_east_m"][k])))
                     for k, f in enumerate(motion_f)}
    eq_rows = {"number": [f.number for f in motion_f], "factor": [f.key for f in motion_f],
               "radial_max_parked_km": [parked_motion[f.number] / 1e3 for f in motion_f],
               "radial_max_cruise_km": [rows["radial_max_km"][rows["number"].index(f.number)] for f in motion_f]}
    res.add_table("factors_motion", eq_rows, "Scale-factor and gain errors parked and in cruise (largest radial error "
                  "over 24 h)", "Ошибки масштабных коэффициентов и коэффициентов передачи на стоянке и в полёте "
                  "(наибольшая радиальная ошибка за 24 ч)",
                  {"number": "№", "factor": "фактор", "radial_max_parked_km": "стоянка, км",
                   "radial_max_cruise_km": "полёт, км"})
    d7, d8 = runs["7"][1], runs["8"][1]
    equiv = float(np.max(np.hypot(d7["err_north_m"] - d8["err_north_m"], d7["err_east_m"] - d8["err_east_m"])))
    _figures(res, ctx, runs)
    _conclude(res, rows, parked_motion, equiv, cmp_fn is not None, base, cmp_fn)
    res.data = {"horizon_h": HORIZON_H, "errormodel_available": cmp_fn is not None,
                "errormodel_unavailable_reason": why, "factors": rows, "scale_gain_parked_max_m": parked_motion,
                "accel_bias_vs_integrator1_offset_max_diff_m": equiv,
                "scenario_parked": base.to_dict(), "scenario_cruise": cruise.to_dict()}
    return res


def _figures(res, ctx, runs):
    plt = C.plt()
    for tag, hours in (("24h", HORIZON_H), ("1h", 1.0)):
        n = len(C.MANUAL_FACTORS)
        ncol = 4
        nrow = math.ceil(n / ncol)
        fig, axes = plt.subplots(nrow, ncol, figsize=(13, 2.5 * nrow + 0.8), layout="constrained")
        for ax, f in zip(axes.flat, C.MANUAL_FACTORS):
            t, d, lin, clo, motion = runs[f.number]
            w = t <= hours * C.HOUR + 1e-6
            tx = t[w] / (C.HOUR if hours > 2 else 60.0)
            for q, color, name in (("err_north_m", "C0", ctx.t("north", "север")),
                                   ("err_east_m", "C1", ctx.t("east", "восток"))):
                ax.plot(tx, d[q][w] / 1e3, color=color, lw=1.5, label=name)
                if lin is not None:
                    ax.plot(tx, lin[q][w] / 1e3, color="k", lw=0.7, ls=(0, (4, 3)), alpha=0.8)
                if clo is not None:
                    ax.plot(tx, clo[q][w] / 1e3, color="C3", lw=1.0, ls=":")
            ax.set_title(C.wrap(f"{f.number}. {ctx.t(f.title_en, f.title_ru)} ({f.text})"
                                + ("" if motion == "parked" else ctx.t(", cruise", ", полёт")), 50), fontsize=7.5)
            ax.grid(True, alpha=0.3)
            ax.tick_params(labelsize=7)
            ax.set_ylabel(ctx.t("position error [km]", "ошибка [км]"), fontsize=7)
            ax.set_xlabel(ctx.t("time [h]", "время [ч]") if hours > 2 else ctx.t("time [min]", "время [мин]"),
                          fontsize=7)
        for ax in axes.flat[n:]:
            ax.set_visible(False)
        h = axes.flat[0]
        h.plot([], [], color="k", ls=(0, (4, 3)), lw=0.7, label=ctx.t("linear equations", "линейные уравнения"))
        h.plot([], [], color="C3", ls=":", lw=0.9, label=ctx.t("closed form", "аналит. решение"))
        h.legend(fontsize=6.5)
        fig.suptitle(ctx.t(f"Position errors from each factor alone over {hours:g} h: direct (solid), linear error "
                           "equations (dashed), closed form (dotted)",
                           f"Ошибки положения от каждого фактора за {hours:g} ч: прямое моделирование (сплошные), "
                           "линейные уравнения ошибок (штрих), аналитическое решение (пунктир)"), fontsize=10)
        p = C.save(fig, ctx.outdir, f"factors_position_{tag}.png")
        res.add_figure(p, f"North and east position errors from each factor alone over {hours:g} h: direct model "
                          "(solid), linear error equations (dashed), closed form where it exists (dotted).",
                       f"Ошибки положения по северу и востоку от каждого фактора за {hours:g} ч: прямое моделирование "
                       "(сплошные), линейные уравнения ошибок (штрих), аналитическое решение, где оно есть (пунктир).")
    fig, ax = plt.subplots(figsize=(10, 4.2), layout="constrained")
    labels = [f.number for f in C.MANUAL_FACTORS]
    x = np.arange(len(labels))
    r1, r24 = [], []
    for f in C.MANUAL_FACTORS:
        t, d, *_ = runs[f.number]
        rad = C.radial_m(d)
        r1.append(max(C.at_time(t, rad, C.HOUR), 1e-3))
        r24.append(max(float(rad[-1]), 1e-3))
    ax.bar(x - 0.2, np.array(r1) / 1e3, 0.4, label=ctx.t("after 1 h", "через 1 ч"))
    ax.bar(x + 0.2, np.array(r24) / 1e3, 0.4, label=ctx.t("after 24 h", "через 24 ч"))
    ax.set_xticks(x, labels)
    ax.set_yscale("log")
    ax.set_xlabel(ctx.t("factor (manual's number)", "фактор (номер по методическим указаниям)"))
    ax.set_ylabel(ctx.t("radial position error [km]", "радиальная ошибка [км]"))
    ax.set_title(ctx.t("Radial position error from each factor at its typical magnitude",
                       "Радиальная ошибка положения от каждого фактора при типовом значении"))
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend()
    p = C.save(fig, ctx.outdir, "factors_bars.png")
    res.add_figure(p, "Radial position error after 1 h and after 24 h for each factor (log scale).",
                   "Радиальная ошибка положения через 1 ч и через 24 ч для каждого фактора (лог. шкала).")


def _ru_title(number: str) -> str:
    return next(f.title_ru for f in C.MANUAL_FACTORS if f.number == number)


def _sphere_check(base, number, cmp_fn):
    """closed-vs-direct difference of one parked factor when the true Earth is a sphere of
    radius R_E(start) (the closed form's own assumption)."""
    from inslab.earth import earth_model
    from inslab.scenario import EarthSettings

    f = next(f for f in C.MANUAL_FACTORS if f.number == number)
    ell = earth_model(base.earth.model, base.earth.radius)
    r = float(ell.prime_vertical_radius(base.start.latitude)) + base.start.altitude
    sc = base.replace(earth=EarthSettings("sphere", r, None), errors=f.errors())
    _, d, _, clo, _ = _solve(sc, cmp_fn)
    if clo is None:
        return float("nan")
    return max(_rel(clo[q], d[q]) for q in POS_Q)


def _conclude(res, rows, parked_motion, equiv, have_model, base=None, cmp_fn=None):
    n = len(rows["number"])
    i1 = max(range(n), key=lambda i: rows["radial_1h_km"][i])
    i24 = max(range(n), key=lambda i: rows["radial_24h_km"][i])
    lo = min(range(n), key=lambda i: rows["radial_max_km"][i])
    res.conclude(
        f"At the typical magnitudes the largest 1-h position error comes from factor {rows['number'][i1]} "
        f"({rows['factor'][i1]}, {C.en(rows['radial_1h_km'][i1])} km) and the largest 24-h error from factor "
        f"{rows['number'][i24]} ({rows['factor'][i24]}, {C.en(rows['radial_24h_km'][i24])} km); the smallest over "
        f"the day is factor {rows['number'][lo]} ({C.en(rows['radial_max_km'][lo] * 1e3)} m at most).",
        f"При типовых значениях наибольшую ошибку положения через 1 ч даёт фактор {rows['number'][i1]} "
        f"({_ru_title(rows['number'][i1])}, {C.ru(rows['radial_1h_km'][i1])} км), через 24 ч — фактор "
        f"{rows['number'][i24]} ({_ru_title(rows['number'][i24])}, {C.ru(rows['radial_24h_km'][i24])} км); наименьшую за сутки — фактор {rows['number'][lo]} (не более "
        f"{C.ru(rows['radial_max_km'][lo] * 1e3)} м).")
    grow = [i for i in range(n) if rows["radial_max_km"][i] > 3.0 * rows["radial_1h_km"][i]]
    bounded = [i for i in range(n) if i not in grow]
    res.conclude(
        "Errors that keep growing over the day (largest error more than 3 × the 1-h error): factors " +
        ", ".join(rows["number"][i] for i in grow) + "; bounded (Schuler and 24-h oscillations about a constant): " +
        ", ".join(rows["number"][i] for i in bounded) + ".",
        "Ошибки, продолжающие расти в течение суток (наибольшая более чем в 3 раза больше ошибки через 1 ч): "
        "факторы " + ", ".join(rows["number"][i] for i in grow) + "; ограниченные (колебания Шулера и суточные "
        "около постоянного значения): " + ", ".join(rows["number"][i] for i in bounded) + ".")
    i7 = rows["number"].index("7")
    res.conclude(
        f"Accelerometer bias (7) and first-integrator offset (8) of the same size are equivalent: their position errors "
        f"differ by at most {C.en(equiv, 2)} m over 24 h (largest error {C.en(rows['radial_max_km'][i7])} km). Both "
        "are a constant at the input of the velocity integrator.",
        f"Смещение нуля акселерометра (7) и смещение нуля первого интегратора (8) одинаковой величины эквивалентны: "
        f"их ошибки положения различаются не более чем на {C.ru(equiv, 2)} м за 24 ч (наибольшая ошибка "
        f"{C.ru(rows['radial_max_km'][i7])} км). Оба — постоянная величина на входе интегратора скорости.")
    pm = parked_motion
    res.conclude(
        f"Parked, the scale-factor and gain errors 10, 11, 12 give no error (at most {C.en(max(pm['10'], pm['11'], pm['12']), 2)} "
        f"m): their inputs (horizontal apparent acceleration, its integral, the relative rates) are zero at rest. "
        f"The correction-loop gain (13) acts parked too ({C.en(pm['13'])} m): the torquing commands contain the Earth "
        "rate, so its error is a drift k·U.",
        f"На стоянке ошибки масштабных коэффициентов и коэффициентов передачи 10, 11, 12 ошибок не дают (не более "
        f"{C.ru(max(pm['10'], pm['11'], pm['12']), 2)} м): их входные сигналы (горизонтальные кажущиеся ускорения, их "
        f"интеграл, относительные угловые скорости) в покое равны нулю. Коэффициент передачи контура коррекции (13) "
        f"действует и на стоянке ({C.ru(pm['13'])} м): сигналы управления содержат угловую скорость Земли, и его "
        "ошибка равносильна дрейфу k·U.")
    if have_model:
        lin = [v for v in rows["linear_rel_diff"] if math.isfinite(v)]
        clo = [(rows["number"][i], v) for i, v in enumerate(rows["closed_rel_diff"]) if math.isfinite(v)]
        if lin:
            res.conclude(
                f"The linear error equations reproduce the direct model: the largest difference of the position errors "
                f"is {C.en(100 * max(lin), 2)}% of the peak over all factors (median {C.en(100 * float(np.median(lin)), 2)}%).",
                f"Линейные уравнения ошибок воспроизводят прямое моделирование: наибольшее отличие ошибок положения "
                f"{C.ru(100 * max(lin), 2)} % от максимума по всем факторам (медиана "
                f"{C.ru(100 * float(np.median(lin)), 2)} %).")
        if clo:
            wn, wv = max(clo, key=lambda x: x[1])
            sv = _sphere_check(base, wn, cmp_fn) if base is not None else float("nan")
            res.conclude(
                f"The closed forms (parked, sphere of radius R_E) agree with the direct model over 24 h to "
                f"{C.en(100 * min(v for _, v in clo), 2)}–{C.en(100 * wv, 2)}% of the peak. The largest difference "
                f"(factor {wn}) is {C.en(100 * sv, 2)}% when the true Earth is itself that sphere: " +
                ("it comes from the flattening neglected by the closed form, which shifts the Schuler frequency and "
                 "so the phase over many periods." if sv < 0.3 * wv else
                 "the flattening is not its main cause."),
                f"Аналитические решения (стоянка, сфера радиуса R_E) совпадают с прямым моделированием за 24 ч с "
                f"точностью {C.ru(100 * min(v for _, v in clo), 2)}–{C.ru(100 * wv, 2)} % от максимума. Наибольшее "
                f"отличие (фактор {wn}) составляет {C.ru(100 * sv, 2)} %, если истинная Земля — та же сфера: " +
                ("оно вызвано пренебрежением сжатием Земли в аналитическом решении, которое смещает частоту Шулера и "
                 "накапливает сдвиг фазы." if sv < 0.3 * wv else "сжатие Земли не главная его причина."))


STUDY = register(Study(
    name="factors", task=(1,),
    title_en="The error factors: direct modelling, error equations and closed forms",
    title_ru="Влияние возмущающих факторов: прямое моделирование, уравнения ошибок и аналитические решения",
    summary_en="Each of the 13 factors alone at its typical magnitude; errors after 1 h and 24 h; direct model against "
               "the linear error equations and the closed forms.",
    summary_ru="Каждый из 13 факторов отдельно при типовом значении; ошибки через 1 ч и 24 ч; прямое моделирование "
               "в сравнении с линейными уравнениями ошибок и аналитическими решениями.",
    make_default=default_scenario, runner=run))
