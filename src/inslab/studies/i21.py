"""Task 7: comparison with an INS of the I-21 type (a platform INS with a geographic trihedron).

The I-21-type model is the registered system ``"geographic"``
(:mod:`inslab.mechanization.geographic`), run through :func:`inslab.simulation.simulate` like
the orthodromic one (``[system] kind``): the
platform follows the geographic trihedron (x east, y north, z up) with the full azimuth
correction U sin(phi) + V_E tg(phi)/(N + h); the computer integrates the ground velocity and
phi, lambda. Both systems are driven by the same truth (same scenario, same motion).

1. Factor by factor (each at its task-1 magnitude) on the same motion: parked with xi north
   (chi = 0), and cruising east along the orthodrome at 250 m/s (chi(0) = 90 deg). The
   factors are given to the geographic system in its own axes so that both start from the
   same physical error: at chi = 0 by :func:`~inslab.mechanization.geographic.errors_from_orthodromic`,
   at chi = 90 deg the axes coincide at the start (x = xi = east, y = eta = north).
   ``track_input`` has no meaning in the geographic system (no track angle is given to it);
   the second-integrator offsets map only parked at the equator (they are still run and so marked).
2. Routes that pass near the pole (vertices 85 deg N and 89 deg N), both systems error-free
   (their method errors) and with a set of typical errors, the vector factors rotated into the
   geographic axes by the route's initial track; the geographic azimuth command
   U sin(phi) + V_E tg(phi)/(N + h) is shown growing near the pole.

If the module is absent the study is registered but raises ``StudyUnavailable("the I-21 model
is not available")`` (a RuntimeError).
"""
from __future__ import annotations

import math

import numpy as np

from inslab import lang as L
from inslab.errors import ErrorFactors
from inslab.scenario import Motion, RunSettings, StartPoint
from inslab.simulation import on_system, simulate
from inslab.studies._base import Context, Study, StudyResult, StudyUnavailable, register
from inslab.studies import _common as C

UNAVAILABLE = "the I-21 model is not available"
VERTICES = (85.0, 89.0)
ROUTE_LAT0 = 70.0
SPEED = 250.0
#: factors whose geographic meaning differs (marked in the table)
CAVEATS = {"track_input": "ignored by the geographic system", "integrator2_offset": "maps exactly only at the equator"}
CAVEATS_RU = {"track_input": "геогр. система не использует", "integrator2_offset": "соответствие точно только на экваторе"}


def _geo():
    mod, why = C.optional("inslab.mechanization.geographic")
    if mod is None or not hasattr(mod, "SYSTEM"):
        return None, why or "inslab.mechanization.geographic has no SYSTEM"
    return mod, None


def available() -> bool:
    return _geo()[0] is not None


def default_scenario(quick: bool):
    """Parked at Moscow (55.75 N, 37.62 E), track 0, WGS-84, 4 h, rk4 with step 1 s (quick
    5 s), output every 60 s; the study sets the motion (parked, cruise east, near-pole routes)."""
    return C.parked(55.75, 37.62, 0.0, hours=4.0, step=5.0 if quick else 1.0, out=60.0, integrator="rk4")


def rotate_to_geographic(errors: ErrorFactors, chi0: float) -> ErrorFactors:
    """Orthodromic factors to geographic axes at an initial track chi0 [rad]: the (xi, eta) pairs of
    the vector factors rotated to (east, north) = (a sin chi - b cos chi, a cos chi + b sin chi);
    scalars unchanged; gains only at chi0 = 0 (colleague's mapping) or 90 deg (identical
    axes, the second-integrator gains swapped: xi -> phi, eta -> lambda), else set to zero;
    second-integrator offsets only at chi0 = 0; track_input dropped."""
    from inslab.mechanization.geographic import errors_from_orthodromic

    if abs(chi0) < 1e-12:
        return errors_from_orthodromic(errors)
    s, c = math.sin(chi0), math.cos(chi0)

    def rot(p):
        a, b = p[0], p[1]
        return (a * s - b * c, a * c + b * s)

    right = abs(chi0 - math.pi / 2) < 1e-12
    zero2 = (0.0, 0.0)
    return ErrorFactors(
        tilt=rot(errors.tilt), azimuth=errors.azimuth, track_input=0.0, velocity=rot(errors.velocity),
        position=errors.position, gyro_drift=rot(errors.gyro_drift[:2]) + (errors.gyro_drift[2],),
        accel_bias=rot(errors.accel_bias), integrator1_offset=rot(errors.integrator1_offset),
        integrator2_offset=zero2, accel_scale=errors.accel_scale if right else zero2,
        integrator1_gain=errors.integrator1_gain if right else zero2,
        # at 90 deg the orthodromic second-integrator channels swap: omega'_xi = -phi' (xi east)
        # and omega'_eta = lambda' cos(phi) (eta north) feed the geographic (lambda, phi)
        # integrators as (eta, xi) (tests/test_geographic_motion.py)
        integrator2_gain=(errors.integrator2_gain[1], errors.integrator2_gain[0]) if right else zero2,
        correction_gain=errors.correction_gain if right else (0.0, 0.0, errors.correction_gain[2]))


def _metrics(cols_o, cols_g, geo_mod, ro, rg):
    po = geo_mod.horizontal_position_error(ro)
    pg = np.asarray(cols_g["err_pos_m"])
    ho = np.abs(C.heading_err_arcmin(cols_o))
    hg = np.abs(np.asarray(cols_g["err_track_arcmin"]))
    return {"pos_orth_km": float(np.max(po)) / 1e3, "pos_geo_km": float(np.max(pg)) / 1e3,
            "speed_orth_mps": float(np.max(C.speed_err_mps(cols_o))), "speed_geo_mps": float(np.max(C.speed_err_mps(cols_g))),
            "heading_orth_arcmin": float(np.max(ho)), "heading_geo_arcmin": float(np.max(hg))}, po, pg


def run(base, ctx: Context) -> StudyResult:
    geo, why = _geo()
    if geo is None:
        raise StudyUnavailable(f"{UNAVAILABLE} ({why})")
    res = StudyResult("i21")
    sc0 = base.replace(errors=ErrorFactors())
    d_en, d_ru = C.describe(sc0)
    res.method(f"Base scenario: {d_en}. Both systems run on the same truth. Heading error: orthodromic δχ + α_z, "
               "geographic α_z; position error: the distance between the real and ideal positions (regular at the "
               "pole).",
               f"Базовый сценарий: {d_ru}. Обе системы работают на одной и той же истинной траектории. Ошибка курса: "
               "ортодромическая δχ + α_z, географическая α_z; ошибка положения — расстояние между реальным и "
               "идеальным местом (без особенности на полюсе).")
    res.method("Factor by factor: parked with ξ north (χ = 0; factors mapped to the geographic axes x east, y north) "
               f"and cruising east along the orthodrome at {SPEED:g} m/s (χ(0) = 90°, the axes coincide at the start).",
               "По факторам: стоянка с осью ξ на север (χ = 0; факторы пересчитаны в оси географической системы x — "
               f"восток, y — север) и полёт на восток по ортодромии со скоростью {SPEED:g} м/с (χ(0) = 90°, оси "
               "совпадают в начальный момент).")
    lat = sc0.start.latitude
    lon = sc0.start.longitude
    cases = {
        "parked": (sc0.replace(start=StartPoint(lat, lon, 0.0, sc0.start.altitude), motion=Motion("parked")), 0.0),
        "cruise_E": (sc0.replace(start=StartPoint(lat, lon, math.pi / 2, sc0.start.altitude),
                                 motion=Motion("cruise", speed=SPEED)), math.pi / 2),
    }
    rows = {k: [] for k in ("case", "number", "factor", "pos_orth_km", "pos_geo_km", "geo_to_orth", "speed_orth_mps",
                            "speed_geo_mps", "heading_orth_arcmin", "heading_geo_arcmin", "note")}
    series = {}
    for cname, (sc, chi0) in cases.items():
        for f in C.MANUAL_FACTORS:
            e = f.errors()
            ro = simulate(on_system(sc.replace(errors=e), "orthodromic"))
            rg = simulate(on_system(sc.replace(errors=rotate_to_geographic(e, chi0)), "geographic"))
            m, po, pg = _metrics(ro.columns, rg.columns, geo, ro, rg)
            rows["case"].append(cname)
            rows["number"].append(f.number)
            rows["factor"].append(f.key)
            for k, v in m.items():
                rows[k].append(v)
            rows["geo_to_orth"].append(m["pos_geo_km"] / m["pos_orth_km"] if m["pos_orth_km"] > 0 else float("nan"))
            note = CAVEATS.get(f.key, "")
            if f.key == "integrator2_offset" and chi0 != 0.0:
                note = "not mapped at chi = 90 deg (zero in the I-21 run)"
            rows["note"].append(note)
            series[(cname, f.number)] = (ro.t_s, po, pg)
    res.add_table("i21_factors", rows, "Orthodromic system against the I-21 type, factor by factor (largest errors over "
                  "the run)", "Ортодромическая система и система типа И-21 по факторам (наибольшие ошибки за расчёт)",
                  {"case": "случай", "number": "№", "factor": "фактор", "pos_orth_km": "ошибка места (ортодр.), км",
                   "pos_geo_km": "ошибка места (И-21), км", "geo_to_orth": "И-21 / ортодр.",
                   "speed_orth_mps": "ошибка скорости (ортодр.), м/с", "speed_geo_mps": "ошибка скорости (И-21), м/с",
                   "heading_orth_arcmin": "ошибка курса (ортодр.), угл. мин",
                   "heading_geo_arcmin": "ошибка курса (И-21), угл. мин", "note": "примечание"})
    # near-pole routes
    typical = ErrorFactors(tilt=(C.ARCMIN, C.ARCMIN), azimuth=5 * C.ARCMIN,
                           gyro_drift=(0.01 * C.DEG_H, 0.01 * C.DEG_H, 0.05 * C.DEG_H),
                           accel_bias=(1e-4 * 9.80665, 1e-4 * 9.80665))
    prow = {k: [] for k in ("vertex_deg", "errors", "max_lat_deg", "duration_h", "pos_orth_km", "pos_geo_km",
                            "method_orth_m", "method_geo_m", "max_azimuth_command_degph", "heading_orth_arcmin",
                            "heading_geo_arcmin")}
    pseries = {}
    for vtx in VERTICES:
        dl = 2 * math.degrees(math.acos(math.tan(math.radians(ROUTE_LAT0)) / math.tan(math.radians(vtx))))
        sc = sc0.replace(start=StartPoint(math.radians(ROUTE_LAT0), 0.0, 0.0, sc0.start.altitude),
                         motion=Motion("route", speed=SPEED, destination=(math.radians(ROUTE_LAT0), math.radians(dl))),
                         run=RunSettings(None, sc0.run.step, sc0.run.output_interval, sc0.run.integrator))
        for ename, e in (("none", ErrorFactors()), ("typical", typical)):
            ro = simulate(on_system(sc.replace(errors=e), "orthodromic"))
            chi0 = math.radians(float(ro.columns["track_deg"][0]))
            rg = simulate(on_system(sc.replace(errors=rotate_to_geographic(e, chi0)), "geographic"))
            m, po, pg = _metrics(ro.columns, rg.columns, geo, ro, rg)
            mo = np.hypot(ro["method_north_m"], ro["method_east_m"])
            mg = np.hypot(rg["method_north_m"], rg["method_east_m"])
            prow["vertex_deg"].append(vtx)
            prow["errors"].append(ename)
            prow["max_lat_deg"].append(float(np.max(ro["lat_deg"])))
            prow["duration_h"].append(float(ro.t_s[-1]) / C.HOUR)
            prow["pos_orth_km"].append(m["pos_orth_km"])
            prow["pos_geo_km"].append(m["pos_geo_km"])
            prow["method_orth_m"].append(float(np.max(mo)))
            prow["method_geo_m"].append(float(np.max(mg)))
            prow["max_azimuth_command_degph"].append(float(np.max(np.abs(rg["cmd_up_degph"]))))
            prow["heading_orth_arcmin"].append(m["heading_orth_arcmin"])
            prow["heading_geo_arcmin"].append(m["heading_geo_arcmin"])
            pseries[(vtx, ename)] = (ro.t_s, ro["lat_deg"], po, pg, rg["cmd_up_degph"], mo, mg)
    res.method(f"Near-pole routes: geodesics from {ROUTE_LAT0:g}° N, 0° E to {ROUTE_LAT0:g}° N at the longitude that "
               "puts the vertex at " + ", ".join(f"{v:g}°" for v in VERTICES) + f" N, {SPEED:g} m/s; error-free and "
               "with tilts 1′, azimuth 5′, drifts 0.01/0.01/0.05 °/h, accelerometer biases 1e-4 g (vector factors "
               "rotated into the geographic axes by the route's initial track).",
               f"Маршруты вблизи полюса: геодезические линии от {ROUTE_LAT0:g}° с. ш., 0° в. д. до {ROUTE_LAT0:g}° "
               "с. ш. на долготе, при которой вершина находится на " + ", ".join(f"{v:g}°" for v in VERTICES) +
               f" с. ш., {SPEED:g} м/с; без погрешностей и с наклонами 1′, азимутом 5′, дрейфами 0,01/0,01/0,05 °/ч, "
               "смещениями нуля акселерометров 1e-4 g (векторные факторы повёрнуты в оси географической системы на "
               "начальный путевой угол).")
    res.add_table("i21_polar", prow, "Routes near the pole: orthodromic against the I-21 type",
                  "Маршруты вблизи полюса: ортодромическая система и система типа И-21",
                  {"vertex_deg": "вершина, °", "errors": "погрешности", "max_lat_deg": "max широта, °",
                   "duration_h": "длительность, ч", "pos_orth_km": "ошибка места (ортодр.), км",
                   "pos_geo_km": "ошибка места (И-21), км", "method_orth_m": "методич. ошибка (ортодр.), м",
                   "method_geo_m": "методич. ошибка (И-21), м",
                   "max_azimuth_command_degph": "max азимут. команда И-21, °/ч",
                   "heading_orth_arcmin": "ошибка курса (ортодр.), угл. мин",
                   "heading_geo_arcmin": "ошибка курса (И-21), угл. мин"})
    _figures(res, ctx, series, pseries)
    _conclude(res, rows, prow)
    res.data = {"factors": rows, "polar": prow, "route_start_lat_deg": ROUTE_LAT0, "speed_mps": SPEED,
                "scenario": sc0.to_dict()}
    return res


def _figures(res, ctx, series, pseries):
    plt = C.plt()
    sel = ("1", "2", "5", "6", "7", "13")
    for cname, title_en, title_ru in (("parked", "parked, χ = 0", "стоянка, χ = 0"),
                                      ("cruise_E", "cruise east at 250 m/s", "полёт на восток, 250 м/с")):
        fig, axes = plt.subplots(2, 3, figsize=(12, 6.5), layout="constrained", sharex=True)
        for ax, num in zip(axes.flat, sel):
            t, po, pg = series[(cname, num)]
            f = next(x for x in C.MANUAL_FACTORS if x.number == num)
            ax.plot(t / C.HOUR, po / 1e3, color="C0", lw=1.5, label=ctx.t("orthodromic", "ортодромическая"))
            ax.plot(t / C.HOUR, pg / 1e3, color="C3", lw=1.2, ls="--", label=ctx.t("I-21 type", "типа И-21"))
            ax.set_title(C.wrap(f"{num}. {ctx.t(f.title_en, f.title_ru)} ({f.text})", 45), fontsize=8)
            ax.set_ylabel(ctx.t("position error [km]", "ошибка места [км]"), fontsize=8)
            ax.grid(True, alpha=0.3)
        for ax in axes[-1]:
            ax.set_xlabel(ctx.t("time [h]", "время [ч]"))
        axes[0, 0].legend(fontsize=7)
        fig.suptitle(ctx.t(f"Orthodromic system and I-21 type, {title_en}: position error",
                           f"Ортодромическая система и система типа И-21, {title_ru}: ошибка места"), fontsize=11)
        p = C.save(fig, ctx.outdir, f"i21_{cname}.png")
        res.add_figure(p, f"Position error (distance from the ideal position) of the orthodromic system (solid) and the "
                          f"I-21 type (dashed), {title_en}, for a selection of factors.",
                       f"Ошибка места (расстояние от идеального места) ортодромической системы (сплошные) и системы "
                       f"типа И-21 (штрих), {title_ru}, для ряда факторов.")
    fig, axes = plt.subplots(3, 1, figsize=(9, 9), layout="constrained", sharex=True)
    for k, vtx in enumerate(VERTICES):
        t, lat, po, pg, cmd, mo, mg = pseries[(vtx, "typical")]
        th = t / C.HOUR
        axes[0].plot(th, po / 1e3, color=f"C{k}", lw=1.5, label=ctx.t(f"orthodromic, vertex {vtx:g}°",
                                                                       f"ортодромическая, вершина {vtx:g}°"))
        axes[0].plot(th, pg / 1e3, color=f"C{k}", lw=1.2, ls="--", label=ctx.t(f"I-21 type, vertex {vtx:g}°",
                                                                              f"типа И-21, вершина {vtx:g}°"))
        axes[1].semilogy(th, np.abs(cmd), color=f"C{k}", lw=1.4, label=ctx.t(f"vertex {vtx:g}°", f"вершина {vtx:g}°"))
        axes[2].plot(th, lat, color=f"C{k}", lw=1.4, label=ctx.t(f"vertex {vtx:g}°", f"вершина {vtx:g}°"))
    axes[0].set_ylabel(ctx.t("position error [km]", "ошибка места [км]"))
    axes[0].set_title(ctx.t("Typical errors on routes over the pole region", "Типовые погрешности на маршрутах через "
                                                                               "приполярную область"), fontsize=10)
    axes[1].set_ylabel(ctx.t("I-21 azimuth command [°/h]", "азимутальная команда И-21 [°/ч]"))
    axes[1].axhline(15.041, color="0.5", lw=0.8, ls=":")
    axes[1].text(0.02, 15.041, ctx.t(" Earth rate", " угловая скорость Земли"), fontsize=7, va="bottom",
                 transform=axes[1].get_yaxis_transform())
    axes[2].set_ylabel(ctx.t("latitude [°]", "широта [°]"))
    axes[2].set_xlabel(ctx.t("time [h]", "время [ч]"))
    for ax in axes:
        ax.grid(True, alpha=0.3, which="both")
        ax.legend(fontsize=7)
    p = C.save(fig, ctx.outdir, "i21_polar.png")
    res.add_figure(p, "Routes passing near the pole: position errors of both systems with typical errors, the I-21 "
                      "azimuth command U sin φ + V_E tg φ/(N + h) (log scale) and the latitude.",
                   "Маршруты вблизи полюса: ошибки места обеих систем при типовых погрешностях, азимутальная команда "
                   "И-21 U sin φ + V_E tg φ/(N + h) (лог. шкала) и широта.")


def _conclude(res, rows, prow):
    n = len(rows["case"])
    for cname, en_name, ru_name in (("parked", "Parked", "На стоянке"), ("cruise_E", "Cruising east", "В полёте на восток")):
        idx = [i for i in range(n) if rows["case"][i] == cname and rows["factor"][i] not in CAVEATS
               and math.isfinite(rows["geo_to_orth"][i])]
        if not idx:
            continue
        ratios = [rows["geo_to_orth"][i] for i in idx]
        far = max(idx, key=lambda i: abs(math.log(rows["geo_to_orth"][i])) if rows["geo_to_orth"][i] > 0 else 0)
        dev = max(abs(r - 1.0) for r in ratios)
        if dev < 0.01:
            res.conclude(
                f"{en_name}, the two systems give the same errors for every factor: the largest position errors differ "
                f"by at most {C.en(100 * dev, 2)}%. At rest both trihedra are fixed to the Earth and coincide up to the "
                "naming of the axes, and the transport term V_E tg φ/R is zero.",
                f"{ru_name} обе системы дают одинаковые ошибки по всем факторам: наибольшие ошибки места различаются не "
                f"более чем на {C.ru(100 * dev, 2)} %. В покое оба трёхгранника неподвижны относительно Земли и "
                "совпадают с точностью до обозначения осей, а переносный член V_E tg φ/R равен нулю.")
            continue
        res.conclude(
            f"{en_name}, the I-21 type's largest position error is {C.en(min(ratios), 3)}–{C.en(max(ratios), 3)} times "
            f"the orthodromic system's over the factors (median {C.en(float(np.median(ratios)), 3)}); the most "
            f"different is factor {rows['number'][far]} ({rows['factor'][far]}: {C.en(rows['pos_orth_km'][far])} km "
            f"against {C.en(rows['pos_geo_km'][far])} km).",
            f"{ru_name} наибольшая ошибка места системы типа И-21 составляет {C.ru(min(ratios), 3)}–"
            f"{C.ru(max(ratios), 3)} от ошибки ортодромической системы по факторам (медиана "
            f"{C.ru(float(np.median(ratios)), 3)}); сильнее всего различается фактор {rows['number'][far]} "
            f"({L.cell(rows['factor'][far], 'ru')}: {C.ru(rows['pos_orth_km'][far])} км против {C.ru(rows['pos_geo_km'][far])} км).")
    ti = [i for i in range(n) if rows["factor"][i] == "track_input"]
    if ti:
        res.conclude(
            "The error of the initial track angle (2b) exists only for the orthodromic system: it gives "
            f"{C.en(max(rows['pos_orth_km'][i] for i in ti))} km at most, the I-21 type (given no track angle) "
            f"{C.en(max(rows['pos_geo_km'][i] for i in ti), 2)} km.",
            "Ошибка ввода начального путевого угла (2б) существует только для ортодромической системы: она даёт не "
            f"более {C.ru(max(rows['pos_orth_km'][i] for i in ti))} км, система типа И-21 (путевой угол ей не "
            f"вводится) — {C.ru(max(rows['pos_geo_km'][i] for i in ti), 2)} км.")
    for vtx in VERTICES:
        k0 = next(i for i in range(len(prow["vertex_deg"])) if prow["vertex_deg"][i] == vtx and prow["errors"][i] == "none")
        k1 = next(i for i in range(len(prow["vertex_deg"])) if prow["vertex_deg"][i] == vtx and prow["errors"][i] == "typical")
        res.conclude(
            f"Route over {C.en(prow['max_lat_deg'][k0], 4)}° N ({C.en(prow['duration_h'][k0])} h): the I-21 azimuth "
            f"command reaches {C.en(prow['max_azimuth_command_degph'][k0])} °/h (the Earth rate is 15.04 °/h); the "
            f"method errors of the error-free computers are {C.en(prow['method_orth_m'][k0], 2)} m (orthodromic) and "
            f"{C.en(prow['method_geo_m'][k0], 2)} m (I-21); with typical errors the largest position errors are "
            f"{C.en(prow['pos_orth_km'][k1])} km and {C.en(prow['pos_geo_km'][k1])} km, heading errors "
            f"{C.en(prow['heading_orth_arcmin'][k1])}′ and {C.en(prow['heading_geo_arcmin'][k1])}′.",
            f"Маршрут через {C.ru(prow['max_lat_deg'][k0], 4)}° с. ш. ({C.ru(prow['duration_h'][k0])} ч): азимутальная "
            f"команда И-21 достигает {C.ru(prow['max_azimuth_command_degph'][k0])} °/ч (угловая скорость Земли "
            f"15,04 °/ч); методические ошибки идеальных вычислителей {C.ru(prow['method_orth_m'][k0], 2)} м "
            f"(ортодромический) и {C.ru(prow['method_geo_m'][k0], 2)} м (И-21); при типовых погрешностях наибольшие "
            f"ошибки места {C.ru(prow['pos_orth_km'][k1])} км и {C.ru(prow['pos_geo_km'][k1])} км, ошибки курса "
            f"{C.ru(prow['heading_orth_arcmin'][k1])}′ и {C.ru(prow['heading_geo_arcmin'][k1])}′.")
    c = {v: max(prow["max_azimuth_command_degph"][i] for i in range(len(prow["vertex_deg"])) if prow["vertex_deg"][i] == v)
         for v in VERTICES}
    lo, hi = min(VERTICES), max(VERTICES)
    res.conclude(
        f"Moving the route's vertex from {lo:g}° to {hi:g}° N raises the I-21 azimuth command from {C.en(c[lo])} to "
        f"{C.en(c[hi])} °/h (it grows like V/d, d the distance from the pole), while the orthodromic trihedron needs no "
        "V_E tg φ/R correction and its direction cosines stay regular: the reason for the orthodromic mechanisation at "
        "high latitudes.",
        f"Смещение вершины маршрута с {lo:g}° до {hi:g}° с. ш. увеличивает азимутальную команду И-21 с {C.ru(c[lo])} до "
        f"{C.ru(c[hi])} °/ч (она растёт как V/d, d — расстояние до полюса), тогда как ортодромическому трёхграннику "
        "коррекция V_E tg φ/R не нужна и его направляющие косинусы регулярны: в этом смысл ортодромического алгоритма "
        "для высоких широт.")


STUDY = register(Study(
    name="i21", task=(7,),
    title_en="Comparison with an INS of the I-21 type", title_ru="Сравнение с ИНС типа И-21",
    summary_en="The I-21-type INS (geographic trihedron) side by side with the orthodromic system on the same motion, "
               "factor by factor, and on routes near the pole.",
    summary_ru="ИНС типа И-21 (географический трёхгранник) и ортодромическая система на одном и том же движении — по "
               "факторам и на маршрутах вблизи полюса.",
    make_default=default_scenario, runner=run))
