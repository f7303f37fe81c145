"""Task 3: the effect of neglecting the Earth's non-sphericity.

The vehicle moves on the WGS-84 ellipsoid (the truth and the ideal computer use it); the real
computer's equations use a sphere of radius R~ (``ComputerModel(earth="sphere")``). Three
radii are compared: the mean radius R1 = (2a + b)/3, the semi-major axis a, and the local
Gaussian mean radius sqrt(M N) at the start latitude. Cases: parked, and cruise at 250 m/s
towards N, E and NE (initial track 0, 90, 45 deg along the orthodrome), at latitudes 0, 45
and 70 deg, for 1 h; no instrument errors, so every error comes from the sphere.

Parked, the sphere cancels exactly: at rest the computer's velocity is the Earth-rotation
velocity U R~ (u21, -u11) built with its own radius, the rates V~/R~ = U u do not depend on
R~, and the Coriolis term W~ = U^2 R~ u11 u31 equals the computed gravitation projection g~'.
In motion the platform is torqued at V~/R~ instead of V/R; the error behaves like a drift of
both the platform and the computed trihedron, which the Schuler loop keeps bounded: position
error amplitude about (v/nu) |R/R~ - 1|, ground-speed error about v |R~/R - 1| (1 - cos nu t),
R the true radius of curvature in the direction of motion.
"""
from __future__ import annotations

import math

import numpy as np

from inslab.earth import earth_model
from inslab.errors import ErrorFactors
from inslab.scenario import ComputerModel, Motion, StartPoint
from inslab.simulation import simulate
from inslab.studies._base import Context, Study, StudyResult, register
from inslab.studies import _common as C

LATITUDES = (0.0, 45.0, 70.0)
#: motion cases: name -> (track [deg] or None for parked)
MOTIONS = {"parked": None, "N": 0.0, "E": 90.0, "NE": 45.0}
MOTIONS_RU = {"parked": "стоянка", "N": "С", "E": "В", "NE": "СВ"}
SPEED = 250.0
RADII = ("R1", "a", "sqrt(MN)")
RADII_RU = {"R1": "R1 (средний)", "a": "a", "sqrt(MN)": "√(MN)"}


def default_scenario(quick: bool):
    """Parked at 0 deg latitude, 37.62 E, WGS-84, 1 h, rectangle scheme, step 0.1 s
    (quick: 0.5 s), output every 10 s (quick 30 s); the study varies latitude, motion and
    the computer's radius."""
    return C.parked(0.0, 37.62, 0.0, hours=1.0, step=0.5 if quick else 0.1,
                    out=30.0 if quick else 10.0, integrator="rectangle")


def radius_of(name: str, ell, lat: float) -> float:
    m = float(ell.meridian_radius(lat))
    n = float(ell.prime_vertical_radius(lat))
    values = {"R1": ell.mean_radius, "a": ell.a, "sqrt(MN)": math.sqrt(m * n)}
    return values[name]


def schuler_estimate(ell, lat: float, track_deg: float, r_comp: float, speed: float) -> float:
    """Amplitude of the position error [m] when the rate command uses R~ instead of the
    ellipsoid's radii: the ground velocity v along xi gives the rate error
    v sqrt((1/R~ - 1/R_xi)^2 + (1/R_xieta)^2), which acts like a drift of both platform and
    computed trihedron; the Schuler loop bounds the position error at R~ |delta omega| / nu."""
    n = float(ell.prime_vertical_radius(lat))
    ep2 = ell.ep2
    u11 = math.cos(lat) * math.cos(math.radians(track_deg))
    u21 = math.cos(lat) * math.sin(math.radians(track_deg))
    inv_rx = (1.0 + ep2 * u11 * u11) / n
    inv_rxy = ep2 * u11 * u21 / n
    nu = math.sqrt(float(ell.normal_gravity(lat)) / r_comp)
    dw = speed * math.hypot(1.0 / r_comp - inv_rx, inv_rxy)
    return r_comp * dw / nu


def run(base, ctx: Context) -> StudyResult:
    res = StudyResult("sphere")
    ell = earth_model(base.earth.model, base.earth.radius)
    speed = base.motion.speed if base.motion.kind in ("cruise", "route") and base.motion.speed > 0 else SPEED
    d_en, d_ru = C.describe(base)
    res.method(f"Base scenario: {d_en}. The study sets the latitude (0°, 45°, 70°), the motion (parked; "
               f"cruise at {C.en(speed)} m/s towards N, E, NE along the orthodrome) and the computer's sphere; "
               "no instrument errors.",
               f"Базовый сценарий: {d_ru}. Исследование задаёт широту (0°, 45°, 70°), движение (стоянка; "
               f"полёт со скоростью {C.ru(speed)} м/с на С, В, СВ по ортодромии) и сферу вычислителя; "
               "инструментальных погрешностей нет.")
    res.method(f"True Earth {ell.name} (a = {C.en(ell.a / 1e3, 7)} km, b = {C.en(ell.b / 1e3, 7)} km); computer: "
               "a sphere of radius R1 = (2a + b)/3, a, or the Gaussian mean radius √(MN) of the start latitude.",
               f"Истинная Земля {ell.name} (a = {C.ru(ell.a / 1e3, 7)} км, b = {C.ru(ell.b / 1e3, 7)} км); "
               "вычислитель: сфера радиуса R1 = (2a + b)/3, a или средний гауссов радиус √(MN) на начальной широте.")
    if ell.is_sphere:
        res.method("The true Earth of the scenario is itself a sphere: the study's effect is then only the "
                   "radius difference.", "Истинная Земля сценария — сфера: эффект сводится к различию радиусов.")
    lon = math.degrees(base.start.longitude)
    rows = {k: [] for k in ("latitude_deg", "motion", "radius", "R_km", "err_north_1h_m", "err_east_1h_m",
                            "radial_1h_m", "radial_max_m", "speed_err_1h_mps", "speed_err_max_mps",
                            "tilt_max_arcmin", "estimate_amp_m")}
    series = {}
    for lat in LATITUDES:
        for mname, trk in MOTIONS.items():
            for rname in RADII:
                rr = radius_of(rname, ell, math.radians(lat))
                st = StartPoint(math.radians(lat), math.radians(lon), math.radians(trk or 0.0),
                                          base.start.altitude)
                motion = Motion("parked") if trk is None else Motion("cruise", speed=speed)
                sc = base.replace(start=st, motion=motion, errors=ErrorFactors(),
                                  model=ComputerModel(earth="sphere", sphere_radius=rr))
                r = simulate(sc)
                cols = r.columns
                t = r.t_s
                rad = C.radial_m(cols)
                spd = C.speed_err_mps(cols)
                if trk is None:
                    est = 0.0
                else:
                    est = schuler_estimate(ell, math.radians(lat), trk, rr, speed)
                t1 = min(C.HOUR, t[-1])
                rows["latitude_deg"].append(lat)
                rows["motion"].append(mname)
                rows["radius"].append(rname)
                rows["R_km"].append(rr / 1e3)
                rows["err_north_1h_m"].append(C.at_time(t, cols["err_north_m"], t1))
                rows["err_east_1h_m"].append(C.at_time(t, cols["err_east_m"], t1))
                rows["radial_1h_m"].append(C.at_time(t, rad, t1))
                rows["radial_max_m"].append(float(np.max(rad)))
                rows["speed_err_1h_mps"].append(C.at_time(t, spd, t1))
                rows["speed_err_max_mps"].append(float(np.max(spd)))
                rows["tilt_max_arcmin"].append(float(np.max(C.tilt_arcmin(cols))))
                rows["estimate_amp_m"].append(est)
                series[(lat, mname, rname)] = (t, rad, spd)
    res.add_table("sphere_cases", rows, "Position error after 1 h with a spherical computer (every case and radius)",
                  "Ошибка положения через 1 ч при сферической модели в вычислителе (все случаи и радиусы)",
                  {"latitude_deg": "широта, °", "motion": "движение", "radius": "радиус", "R_km": "R, км",
                   "err_north_1h_m": "δN(1 ч), м", "err_east_1h_m": "δE(1 ч), м", "radial_1h_m": "|δr|(1 ч), м",
                   "radial_max_m": "max |δr|, м", "speed_err_1h_mps": "|δv|(1 ч), м/с",
                   "speed_err_max_mps": "max |δv|, м/с", "tilt_max_arcmin": "max |α_x|,|α_y|, угл. мин",
                   "estimate_amp_m": "оценка амплитуды, м"})
    # pivot: radial error after 1 h, columns per radius
    piv = {"latitude_deg": [], "motion": []}
    for rname in RADII:
        piv[f"radial_1h_m ({rname})"] = []
    for lat in LATITUDES:
        for mname in MOTIONS:
            piv["latitude_deg"].append(lat)
            piv["motion"].append(mname)
            for rname in RADII:
                i = _row(rows, lat, mname, rname)
                piv[f"radial_1h_m ({rname})"].append(rows["radial_1h_m"][i])
    res.add_table("sphere_1h", piv, "Radial position error after 1 h [m] by the computer's sphere radius",
                  "Радиальная ошибка положения через 1 ч [м] в зависимости от радиуса сферы вычислителя",
                  {"latitude_deg": "широта, °", "motion": "движение",
                   **{f"radial_1h_m ({r})": f"|δr|(1 ч), м ({RADII_RU[r]})" for r in RADII}})
    _figures(res, ctx, series, rows)
    _conclude(res, rows, speed)
    res.data = {"true_earth": ell.name, "speed_mps": speed, "latitudes_deg": list(LATITUDES),
                "radii_m": {f"{r}@{lat:g}": radius_of(r, ell, math.radians(lat)) for r in RADII for lat in LATITUDES},
                "cases": rows, "scenario": base.to_dict()}
    return res


def _row(rows, lat, mname, rname) -> int:
    for i in range(len(rows["motion"])):
        if rows["latitude_deg"][i] == lat and rows["motion"][i] == mname and rows["radius"][i] == rname:
            return i
    raise KeyError((lat, mname, rname))


def _figures(res, ctx, series, rows):
    plt = C.plt()
    fig, axes = plt.subplots(len(LATITUDES), 1, figsize=(8.5, 9), layout="constrained", sharex=True)
    styles = {"R1": "-", "a": "--", "sqrt(MN)": ":"}
    colors = {"parked": "0.4", "N": "C0", "E": "C1", "NE": "C2"}
    for ax, lat in zip(axes, LATITUDES):
        for mname in MOTIONS:
            for rname in RADII:
                t, rad, _ = series[(lat, mname, rname)]
                if mname == "parked" and rname != "R1":
                    continue
                ax.plot(t / 60.0, rad / 1e3, ls=styles[rname], color=colors[mname], lw=1.4,
                        label=f"{ctx.t(mname, MOTIONS_RU[mname])}, {ctx.t(rname, RADII_RU[rname])}")
        ax.set_ylabel(ctx.t("radial position error [km]", "радиальная ошибка [км]"))
        ax.set_title(ctx.t(f"latitude {lat:g}°", f"широта {lat:g}°"))
        ax.grid(True, alpha=0.3)
    axes[0].legend(ncol=4, fontsize=7)
    axes[-1].set_xlabel(ctx.t("time [min]", "время [мин]"))
    fig.suptitle(ctx.t("Computer uses a sphere, Earth is WGS-84: position error",
                       "Сфера в вычислителе, Земля WGS-84: ошибка положения"), fontsize=11)
    p = C.save(fig, ctx.outdir, "sphere_position.png")
    res.add_figure(p, "Radial position error with a spherical computer model, by latitude, motion and sphere radius "
                      "(solid R1, dashed a, dotted √(MN)); parked cases lie on zero.",
                   "Радиальная ошибка положения при сферической модели в вычислителе по широтам, направлениям "
                   "движения и радиусам (сплошная R1, штрих a, пунктир √(MN)); стоянка — на нуле.")
    # speed error
    fig, axes = plt.subplots(len(LATITUDES), 1, figsize=(8.5, 8), layout="constrained", sharex=True)
    for ax, lat in zip(axes, LATITUDES):
        for mname in ("N", "E", "NE"):
            for rname in RADII:
                t, _, spd = series[(lat, mname, rname)]
                ax.plot(t / 60.0, spd, ls=styles[rname], color=colors[mname], lw=1.3,
                        label=f"{ctx.t(mname, MOTIONS_RU[mname])}, {ctx.t(rname, RADII_RU[rname])}")
        ax.set_ylabel(ctx.t("ground-speed error [m/s]", "ошибка скорости [м/с]"))
        ax.set_title(ctx.t(f"latitude {lat:g}°", f"широта {lat:g}°"))
        ax.grid(True, alpha=0.3)
    axes[0].legend(ncol=3, fontsize=7)
    axes[-1].set_xlabel(ctx.t("time [min]", "время [мин]"))
    fig.suptitle(ctx.t("Computer uses a sphere: ground-speed error |δv|", "Сфера в вычислителе: ошибка скорости |δv|"),
                 fontsize=11)
    p = C.save(fig, ctx.outdir, "sphere_speed.png")
    res.add_figure(p, "Ground-speed error magnitude with a spherical computer model (cruise cases).",
                   "Модуль ошибки путевой скорости при сферической модели (полёт).")
    # bars: 1 h error per case and radius
    fig, ax = plt.subplots(figsize=(9, 4.2), layout="constrained")
    cases = [(lat, m) for lat in LATITUDES for m in ("N", "E", "NE")]
    x = np.arange(len(cases))
    w = 0.27
    for k, rname in enumerate(RADII):
        vals = [rows["radial_1h_m"][_row(rows, lat, m, rname)] for lat, m in cases]
        ax.bar(x + (k - 1) * w, np.maximum(vals, 1e-3), w, label=ctx.t(rname, RADII_RU[rname]))
    ax.set_xticks(x, [f"{lat:g}°\n{ctx.t(m, MOTIONS_RU[m])}" for lat, m in cases])
    ax.set_yscale("log")
    ax.set_ylabel(ctx.t("radial error after 1 h [m]", "радиальная ошибка через 1 ч [м]"))
    ax.set_title(ctx.t("Position error after 1 h by the computer's sphere radius (cruise, 250 m/s)",
                       "Ошибка положения через 1 ч по радиусу сферы вычислителя (полёт, 250 м/с)"))
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend()
    p = C.save(fig, ctx.outdir, "sphere_bars.png")
    res.add_figure(p, "Radial position error after 1 h for each cruise case and sphere radius (log scale).",
                   "Радиальная ошибка через 1 ч для каждого случая полёта и радиуса сферы (лог. шкала).")


def _conclude(res, rows, speed):
    parked = [rows["radial_max_m"][i] for i in range(len(rows["motion"])) if rows["motion"][i] == "parked"]
    pmax = max(parked)
    res.conclude(
        f"Parked, the spherical computer makes no error: the largest position error over all parked cases and radii "
        f"is {C.en(pmax, 2)} m, rounding only. At rest R~ enters only through the Earth-rotation velocity "
        "U R~ (u21, −u11), whose rates V~/R~ = U u do not depend on R~, and W~ equals g~' exactly.",
        f"На стоянке сферическая модель не даёт ошибки: наибольшая ошибка положения по всем случаям стоянки "
        f"и радиусам {C.ru(pmax, 2)} м — ошибки округления. В покое R~ входит только в скорость вращения Земли "
        "U R~ (u21, −u11), угловые скорости V~/R~ = U u от R~ не зависят, а W~ в точности равно g~'.")
    cruise = [i for i in range(len(rows["motion"])) if rows["motion"][i] != "parked"]
    worst = max(cruise, key=lambda i: rows["radial_1h_m"][i])
    res.conclude(
        f"In cruise at {C.en(speed)} m/s the error is not zero: the largest 1-h radial error is "
        f"{C.en(rows['radial_1h_m'][worst])} m (latitude {rows['latitude_deg'][worst]:g}°, towards "
        f"{rows['motion'][worst]}, radius {rows['radius'][worst]}); the largest ground-speed error over 1 h is "
        f"{C.en(max(rows['speed_err_max_mps'][i] for i in cruise))} m/s.",
        f"В полёте со скоростью {C.ru(speed)} м/с ошибка не равна нулю: наибольшая радиальная ошибка через 1 ч "
        f"{C.ru(rows['radial_1h_m'][worst])} м (широта {rows['latitude_deg'][worst]:g}°, направление "
        f"{MOTIONS_RU[rows['motion'][worst]]}, радиус {RADII_RU[rows['radius'][worst]]}); наибольшая ошибка "
        f"скорости за 1 ч {C.ru(max(rows['speed_err_max_mps'][i] for i in cruise))} м/с.")
    means = {}
    for rname in RADII:
        v = [rows["radial_max_m"][i] for i in cruise if rows["radius"][i] == rname]
        means[rname] = (float(np.mean(v)), float(np.max(v)))
    best = min(RADII, key=lambda r: means[r][1])
    res.conclude(
        "Over the cruise cases, the largest error within 1 h is " +
        ", ".join(f"{C.en(means[r][1])} m for {r} (mean {C.en(means[r][0])} m)" for r in RADII) +
        f"; the best single choice is {best}.",
        "По всем случаям полёта наибольшая ошибка за 1 ч: " +
        ", ".join(f"{C.ru(means[r][1])} м для {RADII_RU[r]} (среднее {C.ru(means[r][0])} м)" for r in RADII) +
        f"; лучший единый выбор — {RADII_RU[best]}.")
    eq = _row(rows, 0.0, "E", "a")
    eq1 = _row(rows, 0.0, "E", "R1")
    res.conclude(
        f"Along the equator towards E the orthodrome's radius of curvature is a: with R~ = a the 1-h error is "
        f"{C.en(rows['radial_max_m'][eq], 2)} m against {C.en(rows['radial_max_m'][eq1])} m with R1.",
        f"Вдоль экватора на восток радиус кривизны ортодромии равен a: при R~ = a ошибка за 1 ч "
        f"{C.ru(rows['radial_max_m'][eq], 2)} м против {C.ru(rows['radial_max_m'][eq1])} м при R1.")
    ratios = [rows["radial_max_m"][i] / rows["estimate_amp_m"][i] for i in cruise
              if rows["estimate_amp_m"][i] > 20.0]
    if ratios:
        res.conclude(
            "The Schuler loop keeps the error bounded: the simulated largest error over 1 h is "
            f"{C.en(min(ratios), 2)}–{C.en(max(ratios), 2)} times the estimate R~|δω|/ν, δω = v √((1/R~ − 1/R_ξ)² + "
            "(1/R_ξη)²) the rate error of the command (cases where the estimate exceeds 20 m); it does not grow "
            "with the distance flown.",
            "Контур Шулера ограничивает ошибку: наибольшая ошибка за 1 ч составляет "
            f"{C.ru(min(ratios), 2)}–{C.ru(max(ratios), 2)} от оценки R~|δω|/ν, где δω = v √((1/R~ − 1/R_ξ)² + "
            "(1/R_ξη)²) — ошибка командной угловой скорости (случаи с оценкой больше 20 м); с пройденным путём "
            "она не растёт.")


STUDY = register(Study(
    name="sphere", task=(3,),
    title_en="Neglecting the Earth's non-sphericity", title_ru="Влияние пренебрежения несферичностью Земли",
    summary_en="The computer uses a sphere (R1, a or √(MN)) while the Earth is WGS-84; parked and cruise towards "
               "N, E, NE at latitudes 0°, 45°, 70°; position error after 1 h.",
    summary_ru="Вычислитель использует сферу (R1, a или √(MN)), Земля — эллипсоид WGS-84; стоянка и полёт на С, В, "
               "СВ на широтах 0°, 45°, 70°; ошибка положения через 1 ч.",
    make_default=default_scenario, runner=run))
