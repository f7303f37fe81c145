"""Task 6: the horizontal projections g' of gravitational acceleration, and omitting them.

The accelerometers measure apparent acceleration; the computer adds back the horizontal
projections of the gravitational (not gravity) acceleration, g'_xi = U^2 R_E u11 u31,
g'_eta = U^2 R_E u21 u31, i.e. U^2 R_E cos(phi) sin(phi) (cos chi, sin chi): the part of the
centripetal acceleration of the Earth's rotation that normal gravity does not contain in the
trihedron's horizontal plane. Its size is largest at 45 deg, U^2 R_E / 2 = 1.7 mg.

The study plots g' against latitude for several track angles and runs the system parked at
several latitudes with ``ComputerModel(gravity_projection=False)``. Omitting g' at rest acts
exactly as an accelerometer bias of -g' (checked by a run with that bias).
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from inslab import frames
from inslab.earth import STANDARD_GRAVITY
from inslab.errors import ErrorFactors
from inslab.scenario import Motion, StartPoint
from inslab.simulation import simulate, true_earth
from inslab.studies._base import Context, Study, StudyResult, register
from inslab.studies import _common as C

TRACKS = (0.0, 45.0, 90.0, 135.0)
LATITUDES = (0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 89.0)
MG = 1e-3 * STANDARD_GRAVITY


def default_scenario(quick: bool):
    """Parked at 37.62 E, track 0, WGS-84, 1 h, rectangle scheme, step 0.1 s (quick 0.5 s),
    output every 10 s (quick 30 s); the study sets the latitude."""
    return C.parked(45.0, 37.62, 0.0, hours=1.0, step=0.5 if quick else 0.1,
                    out=30.0 if quick else 10.0, integrator="rectangle")


def g_projection(ell, lat, track, h=0.0):
    """(g'_xi, g'_eta) [m/s^2] from the direction cosines u11, u21, u31 of the trihedron."""
    u = frames.mat_tg(lat, 0.0, track)
    re = ell.prime_vertical_radius(lat) + h
    k = ell.omega ** 2 * re
    return k * u[..., 0, 0] * u[..., 2, 0], k * u[..., 1, 0] * u[..., 2, 0]


def run(base, ctx: Context) -> StudyResult:
    res = StudyResult("gravity")
    ell = true_earth(base)
    d_en, d_ru = C.describe(base)
    res.method(f"Base scenario: {d_en}. g' is computed from the direction cosines, g'_ξ = U² R_E u11 u31, "
               "g'_η = U² R_E u21 u31; the error runs are parked with the computer's g' switched off, no instrument "
               "errors, at latitudes " + ", ".join(f"{x:g}°" for x in LATITUDES) + ".",
               f"Базовый сценарий: {d_ru}. g' вычисляется по направляющим косинусам, g'_ξ = U² R_E u11 u31, "
               "g'_η = U² R_E u21 u31; расчёты ошибок — стоянка без учёта g' в вычислителе, без инструментальных "
               "погрешностей, на широтах " + ", ".join(f"{x:g}°" for x in LATITUDES) + ".")
    lat_grid = np.linspace(-90.0, 90.0, 361)
    curves = {}
    for trk in TRACKS:
        gx, gy = g_projection(ell, np.radians(lat_grid), math.radians(trk), base.start.altitude)
        curves[trk] = (gx, gy)
    # table of g' on a coarse grid
    tab = {"latitude_deg": [], "track_deg": [], "g_xi_mg": [], "g_eta_mg": [], "g_abs_mg": []}
    for lat in (0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 90.0):
        for trk in TRACKS:
            gx, gy = g_projection(ell, math.radians(lat), math.radians(trk), base.start.altitude)
            tab["latitude_deg"].append(lat)
            tab["track_deg"].append(trk)
            tab["g_xi_mg"].append(float(gx) / MG)
            tab["g_eta_mg"].append(float(gy) / MG)
            tab["g_abs_mg"].append(float(math.hypot(gx, gy)) / MG)
    res.add_table("gravity_projection", tab, "Horizontal projections g' of gravitational acceleration [mg]",
                  "Горизонтальные проекции гравитационного ускорения g' [mg]",
                  {"latitude_deg": "широта, °", "track_deg": "путевой угол, °", "g_xi_mg": "g'_ξ, mg",
                   "g_eta_mg": "g'_η, mg", "g_abs_mg": "|g'|, mg"})
    # error runs
    rows = {k: [] for k in ("latitude_deg", "g_abs_mg", "radial_1h_m", "radial_max_m", "speed_err_max_mps",
                            "tilt_max_arcmin", "estimate_peak_m", "bias_equivalence_diff_m")}
    series = {}
    for lat in LATITUDES:
        st = StartPoint(math.radians(lat), base.start.longitude, base.start.track, base.start.altitude)
        sc = base.replace(start=st, motion=Motion("parked"), errors=ErrorFactors(),
                          model=replace(base.model, gravity_projection=False))
        r = simulate(sc)
        gx, gy = g_projection(ell, math.radians(lat), base.start.track, base.start.altitude)
        eq = simulate(sc.replace(model=base.model, errors=ErrorFactors(accel_bias=(-float(gx), -float(gy)))))
        rad = C.radial_m(r.columns)
        g = float(ell.normal_gravity(math.radians(lat), base.start.altitude))
        re = float(ell.prime_vertical_radius(math.radians(lat))) + base.start.altitude
        gabs = float(math.hypot(gx, gy))
        rows["latitude_deg"].append(lat)
        rows["g_abs_mg"].append(gabs / MG)
        rows["radial_1h_m"].append(C.at_time(r.t_s, rad, min(C.HOUR, r.t_s[-1])))
        rows["radial_max_m"].append(float(np.max(rad)))
        rows["speed_err_max_mps"].append(float(np.max(C.speed_err_mps(r.columns))))
        rows["tilt_max_arcmin"].append(float(np.max(C.tilt_arcmin(r.columns))))
        rows["estimate_peak_m"].append(2.0 * gabs * re / g)
        d = np.hypot(r["err_north_m"] - eq["err_north_m"], r["err_east_m"] - eq["err_east_m"])
        rows["bias_equivalence_diff_m"].append(float(np.max(d)))
        series[lat] = (r.t_s, r.columns)
    res.add_table("gravity_errors", rows, "Errors when the computer omits g' (parked)",
                  "Ошибки при неучёте g' в вычислителе (стоянка)",
                  {"latitude_deg": "широта, °", "g_abs_mg": "|g'|, mg", "radial_1h_m": "|δr|(1 ч), м",
                   "radial_max_m": "max |δr|, м", "speed_err_max_mps": "max |δv|, м/с",
                   "tilt_max_arcmin": "max |α_x|,|α_y|, угл. мин", "estimate_peak_m": "оценка 2|g'|/ν², м",
                   "bias_equivalence_diff_m": "отличие от Δa = −g', м"})
    _figures(res, ctx, lat_grid, curves, series, rows)
    _conclude(res, ell, tab, rows, base)
    res.data = {"earth": ell.name, "tracks_deg": list(TRACKS), "projection": tab, "errors": rows,
                "U2R_half_mg": ell.omega ** 2 * ell.a / 2 / MG, "scenario": base.to_dict()}
    return res


def _figures(res, ctx, lat_grid, curves, series, rows):
    plt = C.plt()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2), layout="constrained", sharey=True)
    for k, trk in enumerate(TRACKS):
        gx, gy = curves[trk]
        axes[0].plot(lat_grid, gx / MG, color=f"C{k}", lw=1.5, label=f"χ = {trk:g}°")
        axes[1].plot(lat_grid, gy / MG, color=f"C{k}", lw=1.5, label=f"χ = {trk:g}°")
    for ax, name in zip(axes, ("g'_ξ", "g'_η")):
        ax.set_xlabel(ctx.t("latitude φ [deg]", "широта φ [град]"))
        ax.set_title(name + ctx.t(" against latitude", " в зависимости от широты"))
        ax.grid(True, alpha=0.3)
        ax.axvline(45.0, color="0.5", lw=0.8, ls=":")
        ax.set_xlim(-90, 90)
    axes[0].set_ylabel(ctx.t("projection [mg]", "проекция [mg]"))
    axes[0].legend()
    fig.suptitle(ctx.t("Horizontal projections of gravitational acceleration, g' = U² R_E cos φ sin φ (cos χ, sin χ)",
                       "Горизонтальные проекции гравитационного ускорения, g' = U² R_E cos φ sin φ (cos χ, sin χ)"),
                 fontsize=10)
    p = C.save(fig, ctx.outdir, "gravity_projection.png")
    res.add_figure(p, "g'_ξ and g'_η against latitude for track angles 0°, 45°, 90°, 135° (the magnitude is largest at "
                      "45°).",
                   "g'_ξ и g'_η в зависимости от широты для путевых углов 0°, 45°, 90°, 135° (модуль наибольший на 45°).")
    fig, axes = plt.subplots(2, 1, figsize=(8.5, 7), layout="constrained", sharex=True)
    cmap = plt.get_cmap("plasma")
    for k, lat in enumerate(LATITUDES):
        t, cols = series[lat]
        color = cmap(k / (len(LATITUDES)))
        axes[0].plot(t / 60.0, C.radial_m(cols) / 1e3, color=color, lw=1.4, label=f"φ = {lat:g}°")
        axes[1].plot(t / 60.0, C.speed_err_mps(cols), color=color, lw=1.4, label=f"φ = {lat:g}°")
    axes[0].set_ylabel(ctx.t("radial position error [km]", "радиальная ошибка [км]"))
    axes[1].set_ylabel(ctx.t("ground-speed error [m/s]", "ошибка скорости [м/с]"))
    axes[1].set_xlabel(ctx.t("time [min]", "время [мин]"))
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend(ncol=4)
    fig.suptitle(ctx.t("Computer omits g' (parked)", "Вычислитель не учитывает g' (стоянка)"), fontsize=11)
    p = C.save(fig, ctx.outdir, "gravity_errors.png")
    res.add_figure(p, "Position and ground-speed errors, parked, when the computer omits g', by latitude.",
                   "Ошибки положения и скорости на стоянке при неучёте g' в вычислителе, по широтам.")


def _conclude(res, ell, tab, rows, base):
    i45 = [i for i in range(len(tab["latitude_deg"])) if tab["latitude_deg"][i] == 45.0]
    gmax = max(tab["g_abs_mg"][i] for i in i45)
    res.conclude(
        f"|g'| = U² R_E cos φ sin φ does not depend on the track angle; it is zero at the equator and the poles and "
        f"largest at 45°: {C.en(gmax)} mg ({C.en(gmax * MG, 3)} m/s²), as large as a poor accelerometer's bias.",
        f"|g'| = U² R_E cos φ sin φ не зависит от путевого угла; равна нулю на экваторе и полюсах и наибольшая на 45°: "
        f"{C.ru(gmax)} mg ({C.ru(gmax * MG, 3)} м/с²) — как смещение нуля грубого акселерометра.")
    n = len(rows["latitude_deg"])
    worst = max(range(n), key=lambda i: rows["radial_max_m"][i])
    res.conclude(
        f"Omitting g' parked gives position errors up to {C.en(rows['radial_max_m'][worst] / 1e3)} km at "
        f"{rows['latitude_deg'][worst]:g}° (after 1 h: {C.en(rows['radial_1h_m'][worst] / 1e3)} km; ground-speed "
        f"error up to {C.en(rows['speed_err_max_mps'][worst])} m/s); at 0° the error is "
        f"{C.en(rows['radial_max_m'][0], 2)} m.",
        f"Неучёт g' на стоянке даёт ошибки положения до {C.ru(rows['radial_max_m'][worst] / 1e3)} км на широте "
        f"{rows['latitude_deg'][worst]:g}° (через 1 ч {C.ru(rows['radial_1h_m'][worst] / 1e3)} км; ошибка скорости до "
        f"{C.ru(rows['speed_err_max_mps'][worst])} м/с); на экваторе ошибка {C.ru(rows['radial_max_m'][0], 2)} м.")
    dmax = max(rows["bias_equivalence_diff_m"])
    res.conclude(
        f"Omitting g' at rest is an accelerometer bias of −g': runs with that bias differ from the omission runs by at "
        f"most {C.en(dmax, 2)} m; the peak follows 2|g'|/ν² (e.g. {C.en(rows['estimate_peak_m'][worst] / 1e3)} km at "
        f"{rows['latitude_deg'][worst]:g}°). g' must be computed.",
        f"Неучёт g' на стоянке равносилен смещению нуля акселерометров −g': расчёты с таким смещением отличаются от "
        f"расчётов без g' не более чем на {C.ru(dmax, 2)} м; максимум следует оценке 2|g'|/ν² (например, "
        f"{C.ru(rows['estimate_peak_m'][worst] / 1e3)} км на широте {rows['latitude_deg'][worst]:g}°). Учёт g' "
        "обязателен.")


STUDY = register(Study(
    name="gravity", task=(6,),
    title_en="Horizontal projections g' of gravitational acceleration",
    title_ru="Горизонтальные проекции гравитационного ускорения g'",
    summary_en="g' against latitude for several track angles, and the errors when the computer omits g' (parked).",
    summary_ru="g' в зависимости от широты для нескольких путевых углов и ошибки при неучёте g' (стоянка).",
    make_default=default_scenario, runner=run))
