"""Task 5: the effect of neglecting the transport and Coriolis accelerations W.

The real computer omits W = (omega_eta V_zeta - omega_zeta V_eta, omega_zeta V_xi - omega_xi
V_zeta) (``ComputerModel(coriolis=False)``), the truth and the ideal computer keep it. In level
flight W = U sin(phi) (-V_eta, V_xi) with V the *absolute* velocity, which includes the
Earth-rotation velocity U R_E cos(phi) to the east: so the omission is felt even parked, where
W equals the gravitation projection g' it would cancel. Omitting it acts like an
accelerometer bias of +W; the Schuler loop answers with a position error of peak about
2 |W| / nu^2.

Cases: parked and cruise along the orthodrome at 100, 250 and 500 m/s towards N and E.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from inslab.errors import ErrorFactors
from inslab.scenario import Motion, StartPoint
from inslab.simulation import simulate, true_earth
from inslab.studies._base import Context, Study, StudyResult, register
from inslab.studies import _common as C

SPEEDS = (0.0, 100.0, 250.0, 500.0)
DIRECTIONS = {"N": 0.0, "E": 90.0}
DIRECTIONS_RU = {"N": "С", "E": "В", "-": "—"}
PARTIAL = "transport_only"  # ComputerModel(coriolis=...): omit only 2U x v'


def default_scenario(quick: bool):
    """Parked at Moscow (55.75 N, 37.62 E), WGS-84, 1 h, rectangle scheme, step 0.1 s
    (quick 0.5 s), output every 10 s (quick 30 s)."""
    return C.parked(55.75, 37.62, 0.0, hours=1.0, step=0.5 if quick else 0.1,
                    out=30.0 if quick else 10.0, integrator="rectangle")


def run(base, ctx: Context) -> StudyResult:
    res = StudyResult("coriolis")
    d_en, d_ru = C.describe(base)
    lat = base.start.latitude
    res.method(f"Base scenario: {d_en}. The study sets the motion (parked; cruise at 100, 250, 500 m/s towards N and "
               "E along the orthodrome) and removes W from the real computer; no instrument errors.",
               f"Базовый сценарий: {d_ru}. Исследование задаёт движение (стоянка; полёт по ортодромии со скоростями "
               "100, 250, 500 м/с на С и В) и исключает W в вычислителе; инструментальных погрешностей нет.")
    res.method("Two variants: the computer omits all of W (ComputerModel(coriolis=False)), and it omits only "
               "the Coriolis part 2U × v' and keeps the transport part (ComputerModel(coriolis=\"transport_only\")).",
               "Два варианта: вычислитель исключает W целиком (вариант «без W») и только "
               "кориолисову часть 2U × v', сохраняя переносную (вариант «без кориолисовой части»).")
    variants = [("all", False), ("coriolis_part", PARTIAL)]
    rows = {k: [] for k in ("variant", "speed_mps", "direction", "W_mg", "radial_1h_m", "radial_max_m",
                            "speed_err_max_mps", "tilt_max_arcmin", "estimate_peak_m")}
    series = {}
    ell = true_earth(base)
    g = float(ell.normal_gravity(lat, base.start.altitude))
    re = float(ell.prime_vertical_radius(lat)) + base.start.altitude
    cases = [(0.0, "-")] + [(v, d) for v in SPEEDS if v > 0 for d in DIRECTIONS]
    for vname, cflag in variants:
        for v, dname in cases:
            trk = DIRECTIONS.get(dname, 0.0)
            st = StartPoint(lat, base.start.longitude, math.radians(trk), base.start.altitude)
            motion = Motion("parked") if v == 0 else Motion("cruise", speed=v)
            sc = base.replace(start=st, motion=motion, errors=ErrorFactors(),
                              model=replace(base.model, coriolis=cflag))
            r = simulate(sc)
            cols = r.columns
            t = r.t_s
            rad = C.radial_m(cols)
            # |W| at the start: U sin(phi) |V_abs|, V_abs = ground velocity + U R_E cos(phi) east
            ve = v * math.sin(math.radians(trk)) + C.U * re * math.cos(lat)
            vn = v * math.cos(math.radians(trk))
            w = C.U * math.sin(lat) * math.hypot(ve, vn)
            nu2 = g / re
            rows["variant"].append(vname)
            rows["speed_mps"].append(v)
            rows["direction"].append(dname)
            rows["W_mg"].append(w / 9.80665e-3)
            rows["radial_1h_m"].append(C.at_time(t, rad, min(C.HOUR, t[-1])))
            rows["radial_max_m"].append(float(np.max(rad)))
            rows["speed_err_max_mps"].append(float(np.max(C.speed_err_mps(cols))))
            rows["tilt_max_arcmin"].append(float(np.max(C.tilt_arcmin(cols))))
            rows["estimate_peak_m"].append(2.0 * w / nu2)
            series[(vname, v, dname)] = (t, cols)
    res.add_table("coriolis_cases", rows, "Errors when the computer omits W (position error after 1 h and the largest)",
                  "Ошибки при исключении W в вычислителе (ошибка положения через 1 ч и наибольшая)",
                  {"variant": "вариант", "speed_mps": "скорость, м/с", "direction": "направление",
                   "W_mg": "|W|, mg", "radial_1h_m": "|δr|(1 ч), м", "radial_max_m": "max |δr|, м",
                   "speed_err_max_mps": "max |δv|, м/с", "tilt_max_arcmin": "max |α_x|,|α_y|, угл. мин",
                   "estimate_peak_m": "оценка 2|W|/ν², м"})
    _figures(res, ctx, series, cases, variants)
    _conclude(res, rows, lat)
    res.data = {"latitude_deg": math.degrees(lat), "cases": rows,
                "scenario": base.to_dict()}
    return res


def _figures(res, ctx, series, cases, variants):
    plt = C.plt()
    fig, axes = plt.subplots(2, 1, figsize=(8.5, 7), layout="constrained", sharex=True)
    cmap = plt.get_cmap("viridis")
    for k, (v, dname) in enumerate(cases):
        t, cols = series[("all", v, dname)]
        color = cmap(k / max(len(cases) - 1, 1))
        ls = "-" if dname != "E" else "--"
        lab = ctx.t("parked", "стоянка") if v == 0 else f"{v:g} {ctx.t('m/s', 'м/с')} {ctx.t(dname, DIRECTIONS_RU[dname])}"
        axes[0].plot(t / 60.0, C.radial_m(cols) / 1e3, color=color, ls=ls, lw=1.4, label=lab)
        axes[1].plot(t / 60.0, C.speed_err_mps(cols), color=color, ls=ls, lw=1.4, label=lab)
    axes[0].set_ylabel(ctx.t("radial position error [km]", "радиальная ошибка [км]"))
    axes[1].set_ylabel(ctx.t("ground-speed error [m/s]", "ошибка скорости [м/с]"))
    axes[1].set_xlabel(ctx.t("time [min]", "время [мин]"))
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend(ncol=2, fontsize=8)
    fig.suptitle(ctx.t("Computer omits the transport/Coriolis correction W",
                       "Вычислитель не учитывает переносные и кориолисовы ускорения W"), fontsize=11)
    p = C.save(fig, ctx.outdir, "coriolis_errors.png")
    res.add_figure(p, "Radial position and ground-speed errors when W is omitted: parked and cruise at 100, 250, 500 m/s "
                      "towards N (solid) and E (dashed).",
                   "Радиальная ошибка положения и ошибка скорости при исключении W: стоянка и полёт со скоростями "
                   "100, 250, 500 м/с на С (сплошные) и В (штриховые).")


def _conclude(res, rows, lat):
    n = len(rows["speed_mps"])
    idx = [i for i in range(n) if rows["variant"][i] == "all"]
    p = idx[0]
    res.conclude(
        f"Even parked the omission matters: at {math.degrees(lat):.2f}° the Earth-rotation velocity makes "
        f"|W| = U sin φ · U R_E cos φ = {C.en(rows['W_mg'][p])} mg, and the position error reaches "
        f"{C.en(rows['radial_max_m'][p] / 1e3)} km within the run ({C.en(rows['radial_1h_m'][p] / 1e3)} km after 1 h; "
        f"the step-bias estimate 2|W|/ν² is {C.en(rows['estimate_peak_m'][p] / 1e3)} km).",
        f"Даже на стоянке исключение W существенно: на широте {math.degrees(lat):.2f}° из-за скорости вращения Земли "
        f"|W| = U sin φ · U R_E cos φ = {C.ru(rows['W_mg'][p])} mg, ошибка положения достигает "
        f"{C.ru(rows['radial_max_m'][p] / 1e3)} км ({C.ru(rows['radial_1h_m'][p] / 1e3)} км через 1 ч; оценка "
        f"2|W|/ν² для постоянной ошибки ускорения {C.ru(rows['estimate_peak_m'][p] / 1e3)} км).")
    worst = max(idx, key=lambda i: rows["radial_max_m"][i])
    res.conclude(
        f"The error grows with the absolute velocity: the largest is {C.en(rows['radial_max_m'][worst] / 1e3)} km at "
        f"{rows['speed_mps'][worst]:g} m/s towards {rows['direction'][worst]} (|W| = {C.en(rows['W_mg'][worst])} mg), "
        f"with a ground-speed error up to {C.en(rows['speed_err_max_mps'][worst])} m/s.",
        f"Ошибка растёт с абсолютной скоростью: наибольшая {C.ru(rows['radial_max_m'][worst] / 1e3)} км при "
        f"{rows['speed_mps'][worst]:g} м/с на {DIRECTIONS_RU[rows['direction'][worst]]} (|W| = "
        f"{C.ru(rows['W_mg'][worst])} mg), ошибка скорости до {C.ru(rows['speed_err_max_mps'][worst])} м/с.")
    east = [i for i in idx if rows["direction"][i] == "E"]
    north = [i for i in idx if rows["direction"][i] == "N"]
    if east and north:
        e5, n5 = east[-1], north[-1]
        res.conclude(
            f"At {rows['speed_mps'][e5]:g} m/s the eastbound case ({C.en(rows['radial_max_m'][e5] / 1e3)} km) and the "
            f"northbound one ({C.en(rows['radial_max_m'][n5] / 1e3)} km) differ because eastward motion adds to the "
            "Earth-rotation velocity in V while northward motion adds at right angles.",
            f"При {rows['speed_mps'][e5]:g} м/с полёт на восток ({C.ru(rows['radial_max_m'][e5] / 1e3)} км) и на "
            f"север ({C.ru(rows['radial_max_m'][n5] / 1e3)} км) различаются: движение на восток складывается со "
            "скоростью вращения Земли в V, движение на север — под прямым углом к ней.")
    ratios = [rows["radial_max_m"][i] / rows["estimate_peak_m"][i] for i in idx if rows["estimate_peak_m"][i] > 0]
    res.conclude(
        f"The largest simulated errors are {C.en(min(ratios), 2)}–{C.en(max(ratios), 2)} of the estimate 2|W|/ν² "
        "(W omitted = an accelerometer bias of |W| felt through the Schuler loop; the run may be shorter than the "
        "half Schuler period at which the peak occurs). W must be compensated.",
        f"Наибольшие ошибки составляют {C.ru(min(ratios), 2)}–{C.ru(max(ratios), 2)} от оценки 2|W|/ν² "
        "(исключение W равносильно смещению нуля акселерометра величиной |W| в контуре Шулера; прогон может быть "
        "короче половины периода Шулера, на которую приходится максимум). Компенсация W обязательна.")
    # the Coriolis part alone
    pi = [i for i in range(n) if rows["variant"][i] == "coriolis_part"]
    w = max(pi, key=lambda i: rows["radial_max_m"][i])
    res.conclude(
        f"Omitting only the Coriolis part 2U × v gives at most {C.en(rows['radial_max_m'][w] / 1e3)} km "
        f"({rows['speed_mps'][w]:g} m/s {rows['direction'][w]}).",
        f"Исключение только кориолисовой части 2U × v даёт не более {C.ru(rows['radial_max_m'][w] / 1e3)} км "
        f"({rows['speed_mps'][w]:g} м/с, {DIRECTIONS_RU[rows['direction'][w]]}).")


STUDY = register(Study(
    name="coriolis", task=(5,),
    title_en="Neglecting the transport and Coriolis accelerations W",
    title_ru="Влияние пренебрежения переносными и кориолисовыми ускорениями W",
    summary_en="The computer omits W; parked and cruise at 100, 250, 500 m/s towards N and E.",
    summary_ru="Вычислитель не учитывает W; стоянка и полёт со скоростями 100, 250, 500 м/с на С и В.",
    make_default=default_scenario, runner=run))
