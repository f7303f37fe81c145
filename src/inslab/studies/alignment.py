"""The alignment study: the 802M preparation modes simulated on the parked platform.

For every named mode of :data:`inslab.alignment.MODES` (emergency, accelerated, normal 10 and
15 min, double gyrocompassing) and latitudes 0-80 deg, the platform is aligned by the direct
(exact) model from a coarse misalignment, with the sensor factors of the 802M error budget. The
heading figure is the system's heading error H = dchi + alpha_z (the computer's track error plus
the platform azimuth), as in the requirements study's parking-heading figure.

- *deterministic*: every input at 2 sigma of the budget (the misalignment before alignment,
  the turn error and the drift change between the positions too) with the sign that adds up
  at 70 deg (worst signs);
- *2 sigma*: a seeded Monte Carlo over the same budget (2 x RMS of the members);
- *which factor limits each mode*: every factor alone at +2 sigma, at 70 deg (the sheet's
  latitude limit);
- *what the 0.25 deg figure allows*: the residual east drift, the east accelerometer bias, the
  error of the 180 deg turn and the drift change between the positions that alone give 0.25 deg
  at 70 deg, from the simulated (linear) response, next to the closed forms;
- *with the sensors' noise* (the noise budget of ``inslab study noise_budget``: the gyros'
  angle random walk and bias instability that the 802M navigation figures allow): the heading
  2 sigma of every mode against latitude from the covariance of the alignment
  (:func:`inslab.alignment.covariance.alignment_covariance`, constants and noise with every
  correlation, the misalignment before alignment and the turn error as random inputs), checked
  by the Monte Carlo (which now carries the noise, drawn from each member's stream; the drifts
  change between the two positions by what the bias instability gives, no fixed fraction);
- *what the 0.25 deg figure allows of the noise*: the angle random walk and the bias
  instability that alone, and next to the constants' budget, give 0.25 deg at 70 deg;
- *the loops' time constants*: the azimuth time constant of each gyrocompassing mode that
  minimises the heading 2 sigma at 70 deg (settling of the coarse start against the noise
  let through), found by a bounded search (SciPy), next to the preset.

The budget is that of the requirements study (``inslab.studies.requirements.budget``: each
component's allowable value for the 802M navigation figures, equal shares of variance), found on
its quick scenario; ``sigmas=`` (an ErrorFactors of 1-sigma values) replaces it; ``noise=`` (a
NoiseSettings) replaces the noise budget.
"""
from __future__ import annotations

import math

import numpy as np

from inslab import lang as L
from inslab.alignment import MODES
from inslab.alignment.closed_forms import double_gyrocompass_residual  # noqa: F401  (re-exported)
from inslab.alignment.handoff import with_initial_angles  # noqa: F401  (re-exported)
from inslab.alignment.run import run_members
from inslab.earth import earth_model
from inslab.errors import FACTORS, N_ERROR_PARAMS, ErrorFactors, flat_index  # noqa: F401  (ErrorFactors re-exported)
from inslab.scenario import AlignmentSettings
from inslab.studies import _common as C
from inslab.studies.alignment_members import (  # noqa: F401  (re-exported)
    LIMIT,
    LIMIT_LAT,
    LATS_FULL,
    LATS_QUICK,
    ALIGN_COMPONENTS,
    PRE_TILT_2S,
    PRE_AZIMUTH_2S,
    TURN_2S,
    SEED,
    OPTIMUM_LAT,
    AZIMUTH_T_MIN_LEVEL,
    AZIMUTH_T_MAX_STAGE,
    MODE_RU,
    default_scenario,
    _budget,
    _noise_budget,
    _component_sigmas,
    _settings,
    TRACK_J,
    ALIGN_MEMBER_STEP_S,
    _final_alpha_task,
    final_alpha,
    _final,
    with_alignment,
    _member_keys,
)
from inslab.studies.alignment_budget import (  # noqa: F401  (re-exported)
    _at,
    heading_budget,
    _deterministic_responses,
    _noise_allowables,
    _with_azimuth_time_constant,
    _optimum_time_constants,
    _unit,
    EXTRA_INPUTS,
    drift_change_two_sigma,
    _single_inputs,
    _contributions,
    _allowables,
)
from inslab.studies._base import Context, Study, StudyResult, register


def run(base, ctx: Context) -> StudyResult:
    res = StudyResult("alignment")
    quick = ctx.quick
    lats = LATS_QUICK if quick else LATS_FULL
    members = 200 if quick else 1000
    ell = earth_model(base.earth.model, base.earth.radius)
    lon, track = base.start.longitude, base.start.track
    sig, source = _budget(ctx)
    noise, nsource = _noise_budget(ctx)
    s1 = _component_sigmas(sig)
    st0 = base.alignment or AlignmentSettings()
    res.method(
        f"Parked platform at latitudes {', '.join(C.en(x) for x in lats)}°, longitude {C.en(math.degrees(lon))}°, "
        f"trihedron track {C.en(math.degrees(track))}°, Earth {base.earth.model}; {st0.model} platform model, RK4 step "
        f"{C.en(st0.step)} s. Each mode of the 802M sheet as its preset of stages (docs/alignment.md).",
        f"Платформа на стоянке на широтах {', '.join(C.ru(x) for x in lats)}°, долгота "
        f"{C.ru(math.degrees(lon))}°, путевой угол трёхгранника {C.ru(math.degrees(track))}°, Земля {base.earth.model}; "
        f"модель платформы {L.cell(st0.model, 'ru')}, шаг РК4 {C.ru(st0.step)} с. Каждый режим 802М — набор этапов "
        "(описание — в документации пакета).")
    src_en = ("the equal-share budget of the requirements study for the 802M navigation figures (its quick scenario)"
              if source == "requirements" else "the given 1σ values")
    src_ru = ("бюджет погрешностей исследования requirements для навигационных характеристик 802М (равные доли "
              "дисперсии, сокращённый сценарий)" if source == "requirements" else "заданные значения 1σ")
    lst = "; ".join(f"{C.component_name(k, i)} 2σ = {C.en(2 * s1[flat_index(k, i)] / _unit(k))} "
                    f"{FACTORS[k].display_unit}" for k, i in ALIGN_COMPONENTS)
    lst_ru = "; ".join(f"{L.cell(C.component_name(k, i), 'ru')} 2σ = {C.ru(2 * s1[flat_index(k, i)] / _unit(k))} "
                       f"{L.unit(FACTORS[k].display_unit, 'ru')}" for k, i in ALIGN_COMPONENTS)
    arw, bi, tcorr = _noise_figures(noise)
    nsrc_en = "the noise budget of the 802M navigation figures (inslab study noise_budget)" if nsource != "given" \
        else "the given noise"
    nsrc_ru = "бюджет шумов навигационных характеристик 802М (исследование noise_budget)" if nsource != "given" \
        else "заданные шумы"
    res.method(f"Factors: {src_en}: {lst}. Sensor noise ({nsrc_en}): gyro angle random walk {C.en(arw)} °/√h and bias "
               f"instability {C.en(bi)} °/h (Gauss–Markov, T = {C.en(tcorr / 3600.0)} h) on every axis, acting through "
               f"the whole alignment; the drifts change between the two positions of double gyrocompassing by the bias "
               f"instability's own course. Before alignment: tilts 2σ = {C.en(math.degrees(PRE_TILT_2S))}°, azimuth "
               f"2σ = {C.en(math.degrees(PRE_AZIMUTH_2S))}° (the emergency mode keeps it: its heading is the stored one); "
               f"turn error 2σ = {C.en(TURN_2S / C.ARCMIN)}′. Deterministic: every constant input at 2σ with the sign "
               f"that adds up at 70° (worst signs, without the noise); 2σ: the covariance of the linearised alignment "
               f"(constants, noise, the misalignment before alignment and the turn error), checked by a Monte Carlo of "
               f"the direct model with the noise, {members} members per latitude, seed {SEED}, 2 × RMS.",
               f"Факторы: {src_ru}: {lst_ru}. Шумы датчиков ({nsrc_ru}): случайное блуждание угла гироскопов "
               f"{C.ru(arw)} °/√ч и нестабильность дрейфа {C.ru(bi)} °/ч (гаусс-марковский процесс, T = "
               f"{C.ru(tcorr / 3600.0)} ч) по всем осям в течение всей выставки; между положениями двойного "
               f"гирокомпасирования дрейфы меняются в силу самой нестабильности. До выставки: наклоны 2σ = "
               f"{C.ru(math.degrees(PRE_TILT_2S))}°, азимут 2σ = {C.ru(math.degrees(PRE_AZIMUTH_2S))}° (в экстренном "
               f"режиме он сохраняется: курс берётся из памяти); ошибка разворота 2σ = {C.ru(TURN_2S / C.ARCMIN)}′. "
               f"Детерминированный расчёт: все постоянные факторы на уровне 2σ со знаками, складывающимися на 70° "
               f"(наихудшие знаки, без шумов); 2σ: ковариационный анализ линеаризованной выставки (постоянные факторы, "
               f"шумы, ошибки до выставки и ошибка разворота), проверенный методом Монте-Карло прямой модели с шумами, "
               f"{members} реализаций на широту, seed {SEED}, 2 × СКЗ.")
    lat_r = np.radians(lats)
    rng = np.random.default_rng(SEED)
    names, inputs = _single_inputs(s1, noise)
    contrib = _contributions(base, names, inputs, ell, lon, track, res)
    det, mc = {}, {}
    n = members * len(lats)
    from inslab.noise import member_keys

    keys = member_keys(SEED, n)
    with ctx.members_progress("alignment: Monte Carlo of the modes", len(MODES) * n) as bar:
        for name in MODES:
            st = _settings(base, name)
            # deterministic: every input at 2 sigma with the sign that adds up at 70 deg
            sg = np.sign([contrib[name][k] for k in names])[:, None]
            sg[sg == 0] = 1.0
            errs = np.tile((sg * inputs[0]).sum(0), (len(lats), 1))
            r = run_members(st, errs, lat_r, lon=lon, track=track, earth=ell, gravity=base.earth.gravity,
                            initial=(sg * inputs[1]).sum(0), turn_error=float((sg[:, 0] * inputs[2]).sum()),
                            drift_change=(sg * inputs[3]).sum(0), decimation="stages")
            det[name] = _final(r.alpha[:, -1, :], errs)
            # Monte Carlo over the budget, with every member's noise from its own stream
            errs = rng.standard_normal((n, N_ERROR_PARAMS)) * s1[None, :]
            init = rng.standard_normal((n, 3)) * np.array([PRE_TILT_2S, PRE_TILT_2S, PRE_AZIMUTH_2S]) / 2.0
            eps = rng.standard_normal(n) * TURN_2S / 2.0
            fin = final_alpha(st, errs, np.repeat(lat_r, members), lon=lon, track=track, earth=ell,
                              gravity=base.earth.gravity, initial=init, turn_error=eps, drift_change=(0.0, 0.0, 0.0),
                              executor=ctx.executor, noise=noise, noise_keys=keys,
                              progress=None if bar is None else
                              (lambda d, _t, k=len(mc): bar(k * n + d, len(MODES) * n)))
            az, tilt = _final(fin, errs)
            az = az.reshape(len(lats), members)
            ax = fin[:, 0].reshape(len(lats), members)
            ay = fin[:, 1].reshape(len(lats), members)
            mc[name] = (2.0 * np.sqrt(np.mean(az * az, axis=1)),
                        np.maximum(2.0 * np.sqrt(np.mean(ax * ax, axis=1)), 2.0 * np.sqrt(np.mean(ay * ay, axis=1))))
    cov = {name: [heading_budget(base, _settings(base, name), math.radians(lat), s1, noise) for lat in lats]
           for name in MODES}
    rows = {"mode": [], "duration_min": [], "latitude_deg": [], "heading_det_deg": [], "heading_2sigma_deg": [],
            "heading_mc_2sigma_deg": [], "heading_noise_2sigma_deg": [], "heading_constants_2sigma_deg": [],
            "tilt_det_arcmin": [], "tilt_2sigma_arcmin": [], "within_0.25deg": []}
    for name, mode in MODES.items():
        for i, lat in enumerate(lats):
            c = cov[name][i]
            rows["mode"].append(name)
            rows["duration_min"].append(mode.duration / 60.0)
            rows["latitude_deg"].append(lat)
            rows["heading_det_deg"].append(math.degrees(det[name][0][i]))
            rows["heading_2sigma_deg"].append(math.degrees(c["total"]))
            rows["heading_mc_2sigma_deg"].append(math.degrees(mc[name][0][i]))
            rows["heading_noise_2sigma_deg"].append(math.degrees(c["noise"]))
            rows["heading_constants_2sigma_deg"].append(math.degrees(c["constants"]))
            rows["tilt_det_arcmin"].append(det[name][1][i] / C.ARCMIN)
            rows["tilt_2sigma_arcmin"].append(mc[name][1][i] / C.ARCMIN)
            rows["within_0.25deg"].append(bool(c["total"] <= LIMIT))
    res.add_table("alignment_modes", rows, "Heading error H = δχ + α_z and tilt at the end of each mode against latitude: deterministic "
                  "(constant inputs at 2σ, worst signs), 2σ of the covariance (all inputs and the noise; its constants' and "
                  "noise parts) and of the Monte Carlo",
                  "Ошибка курса H = δχ + α_z и наклоны в конце каждого режима в зависимости от широты: детерминированно "
                  "(постоянные факторы на уровне 2σ, наихудшие знаки), 2σ ковариационного анализа (все факторы и шумы; "
                  "доли постоянных факторов и шумов) и метода Монте-Карло",
                  {"mode": "режим", "duration_min": "длительность, мин", "latitude_deg": "широта, °",
                   "heading_det_deg": "курс (детерм.), °", "heading_2sigma_deg": "курс 2σ, °",
                   "heading_mc_2sigma_deg": "курс 2σ (М.-К.), °", "heading_noise_2sigma_deg": "курс 2σ от шумов, °",
                   "heading_constants_2sigma_deg": "курс 2σ от пост. факторов, °",
                   "tilt_det_arcmin": "наклон (детерм.), ′", "tilt_2sigma_arcmin": "наклон 2σ, ′",
                   "within_0.25deg": "≤ 0,25°"})
    allow = _allowables(base, ell, lon, track, res)
    noise_allow = _noise_allowables(base, s1, noise, res)
    optimum = _optimum_time_constants(base, s1, noise, res, quick)
    _figures(res, ctx, lats, det, mc, cov, optimum)
    _conclude(res, lats, det, mc, contrib, allow, cov, noise_allow, optimum, noise)
    res.data = {"latitudes_deg": list(lats), "budget_source": source, "noise_source": nsource,
                "noise": {"gyro_arw_deg_sqrt_h": arw, "gyro_bias_instability_deg_h": bi, "correlation_time_s": tcorr},
                "sigma_1": {C.component_name(k, i): float(s1[flat_index(k, i)]) for k, i in ALIGN_COMPONENTS},
                "deterministic": {n: {"azimuth_rad": det[n][0].tolist(), "tilt_rad": det[n][1].tolist()} for n in MODES},
                "two_sigma": {n: {"azimuth_rad": mc[n][0].tolist(), "tilt_rad": mc[n][1].tolist()} for n in MODES},
                "covariance_two_sigma": {n: {k: [c[k] for c in cov[n]] for k in cov[n][0]} for n in MODES},
                "contributions_at_70deg_arcmin": contrib, "allowable_at_70deg": allow,
                "noise_allowable_at_70deg": noise_allow, "optimum_azimuth_time_constant": optimum,
                "members_per_latitude": members, "seed": SEED}
    return res


def _noise_figures(noise):
    """(ARW [deg/sqrt(h)], bias instability [deg/h], its correlation time [s]) of the gyros'
    first axis (the study's noise is the same on every axis)."""
    return (noise.gyro_arw[0] / (C.DEG / 60.0), noise.gyro_bias_instability[0] / C.DEG_H,
            noise.gyro_correlation_time[0])


def _figures(res, ctx, lats, det, mc, cov, optimum):
    plt = C.plt()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.6), layout="constrained")
    for k, name in enumerate(MODES):
        label = ctx.t(name, MODE_RU[name])
        a1.semilogy(lats, [math.degrees(c["total"]) for c in cov[name]], "-", color=f"C{k}", label=label + " 2σ")
        a1.semilogy(lats, np.degrees(mc[name][0]), "o", color=f"C{k}", ms=3,
                    label=label + ctx.t(" Monte Carlo", " М.-К."))
        a1.semilogy(lats, np.abs(np.degrees(det[name][0])), "--", color=f"C{k}", lw=0.9,
                    label=label + ctx.t(" worst signs", " наихудш."))
        a2.plot(lats, mc[name][1] / C.ARCMIN, "-o", color=f"C{k}", ms=3, label=label + " 2σ")
        a2.plot(lats, det[name][1] / C.ARCMIN, "--", color=f"C{k}", lw=0.9)
    a1.axhline(0.25, color="k", lw=1.2, label=ctx.t("0.25° (802M, 2σ)", "0,25° (802М, 2σ)"))
    for ax in (a1, a2):
        ax.axvline(LIMIT_LAT, color="0.4", ls=":", lw=1.2)
        ax.set_xlabel(ctx.t("latitude [deg]", "широта [°]"))
        ax.grid(True, alpha=0.3, which="both")
    a1.text(LIMIT_LAT + 0.5, 0.3, "±70°", fontsize=8)
    a1.set_ylabel(ctx.t("|H| = |δχ + α_z| at the end [deg]", "|H| = |δχ + α_z| в конце [°]"))
    a2.set_ylabel(ctx.t("tilt at the end [arcmin]", "наклон в конце [′]"))
    a1.set_title(ctx.t("Heading error after alignment", "Ошибка курса после выставки"))
    a2.set_title(ctx.t("Tilt after alignment", "Наклон после выставки"))
    a1.legend(fontsize=6, ncol=2, loc="upper left")
    p = C.save(fig, ctx.outdir, "alignment_latitude.png")
    res.add_figure(p, "Heading error H = δχ + α_z (log scale) and tilt at the end of each 802M preparation mode against latitude, "
                      "with the sensors' noise: covariance 2σ (solid), Monte Carlo 2σ (dots) and the constant inputs at 2σ with "
                      "the worst signs (dashed); the 0.25° line of the parking-heading figure and the ±70° latitude limit.",
                   "Ошибка курса H = δχ + α_z (лог. шкала) и наклон в конце каждого режима подготовки 802М в зависимости от широты "
                   "с шумами датчиков: 2σ ковариационного анализа (сплошные), 2σ по Монте-Карло (точки) и постоянные факторы на "
                   "уровне 2σ с наихудшими знаками (пунктир); линия 0,25° стояночного курса и граница широт ±70°.")
    if optimum:
        fig, ax = plt.subplots(figsize=(7, 4.4), layout="constrained")
        for k, (name, o) in enumerate(optimum.items()):
            kk = list(MODES).index(name)
            ax.loglog(o["grid_s"], o["grid_heading_2sigma_deg"], "-o", color=f"C{kk}", ms=3,
                      label=ctx.t(name, MODE_RU[name]))
            ax.plot([o["optimum_s"]], [o["optimum_heading_2sigma_deg"]], "*", color=f"C{kk}", ms=11)
            ax.plot([o["preset_s"]], [o["preset_heading_2sigma_deg"]], "s", color=f"C{kk}", ms=6, mfc="none")
        ax.axhline(0.25, color="k", lw=1.2, label=ctx.t("0.25° (802M, 2σ)", "0,25° (802М, 2σ)"))
        ax.set_xlabel(ctx.t("azimuth loop time constant [s]", "постоянная времени азимутального контура [с]"))
        ax.set_ylabel(ctx.t(f"heading 2σ at {C.en(OPTIMUM_LAT)}° [deg]", f"курс 2σ на {C.ru(OPTIMUM_LAT)}° [°]"))
        ax.grid(True, alpha=0.3, which="both")
        ax.legend(fontsize=7)
        p = C.save(fig, ctx.outdir, "alignment_time_constants.png")
        res.add_figure(p, f"Heading 2σ at {C.en(OPTIMUM_LAT)}° against the azimuth loop's time constant of each gyrocompassing "
                          "mode (covariance with the noise, the constants, the misalignment before alignment and the turn error): "
                          "the optimum (star) and the preset (square).",
                       f"2σ курса на широте {C.ru(OPTIMUM_LAT)}° в зависимости от постоянной времени азимутального контура каждого "
                       "режима с гирокомпасированием (ковариационный анализ с шумами, постоянными факторами, ошибками до выставки "
                       "и ошибкой разворота): оптимум (звезда) и заданное значение (квадрат).")


def _conclude(res, lats, det, mc, contrib, allow, cov, noise_allow, optimum, noise):
    i70 = lats.index(LIMIT_LAT)
    upto = [i for i, x in enumerate(lats) if x <= LIMIT_LAT]
    dg = "double_gyrocompassing"
    tot = [c["total"] for c in cov[dg]]
    worst = max(tot[i] for i in upto)
    ok = worst <= LIMIT
    c70 = cov[dg][i70]
    arw, bi, _ = _noise_figures(noise)
    res.conclude(
        f"Double gyrocompassing (25 min) with the sensors' noise (ARW {C.en(arw)} °/√h, bias instability {C.en(bi)} °/h): "
        f"heading error 2σ at most {C.en(math.degrees(worst))}° over 0–70° ({C.en(math.degrees(tot[i70]))}° at 70°, of which "
        f"noise {C.en(math.degrees(c70['noise']))}° and constants {C.en(math.degrees(c70['constants']))}°; Monte Carlo "
        f"{C.en(math.degrees(mc[dg][0][i70]))}°): "
        + ("the 0.25° figure is met." if ok else "the 0.25° figure is NOT met."),
        f"Двойное гирокомпасирование (25 мин) с шумами датчиков (случайное блуждание {C.ru(arw)} °/√ч, нестабильность "
        f"{C.ru(bi)} °/ч): ошибка курса 2σ не более {C.ru(math.degrees(worst))}° на широтах 0–70° "
        f"({C.ru(math.degrees(tot[i70]))}° на 70°, из них шумы {C.ru(math.degrees(c70['noise']))}°, постоянные факторы "
        f"{C.ru(math.degrees(c70['constants']))}°; Монте-Карло {C.ru(math.degrees(mc[dg][0][i70]))}°): "
        + ("характеристика 0,25° выполнена." if ok else "характеристика 0,25° НЕ выполнена."))
    na = noise_allow.get(dg, {})
    if "gyro_arw" in na:
        a = na["gyro_arw"]
        b = na.get("gyro_bias_instability")
        def beside(v, unit_en, unit_ru):
            if v > 0.0:
                return f"{C.en(v)} {unit_en}", f"{C.ru(v)} {unit_ru}"
            return "none (the rest alone is above 0.25°)", "ничего (остальное уже больше 0,25°)"

        wa = beside(a["with_the_rest"], "°/√h", "°/√ч")
        wb = beside(b["with_the_rest"], "°/h", "°/ч") if b else None
        res.conclude(
            f"What the 0.25° figure at 70° allows of the gyro noise (double gyrocompassing, preset loops): an angle random "
            f"walk of {C.en(a['alone'])} °/√h alone, {wa[0]} beside the rest of the budget"
            + (f"; a bias instability of {C.en(b['alone'])} °/h alone, {wb[0]} beside the rest" if b else "") + ".",
            f"Что допускает характеристика 0,25° на 70° по шумам гироскопов (двойное гирокомпасирование, заданные контуры): "
            f"случайное блуждание угла {C.ru(a['alone'])} °/√ч в отдельности, {wa[1]} вместе с остальным бюджетом"
            + (f"; нестабильность дрейфа {C.ru(b['alone'])} °/ч в отдельности, {wb[1]} вместе с остальными"
               if b else "") + ".")
    if optimum:
        parts_en = [f"{n} {C.en(o['optimum_s'])} s ({C.en(o['optimum_heading_2sigma_deg'])}° 2σ; preset "
                    f"{C.en(o['preset_s'])} s: {C.en(o['preset_heading_2sigma_deg'])}°)" for n, o in optimum.items()]
        parts_ru = [f"{MODE_RU[n]} {C.ru(o['optimum_s'])} с ({C.ru(o['optimum_heading_2sigma_deg'])}° 2σ; задано "
                    f"{C.ru(o['preset_s'])} с: {C.ru(o['preset_heading_2sigma_deg'])}°)" for n, o in optimum.items()]
        res.conclude(
            f"The azimuth loop's time constant that minimises the heading 2σ at {C.en(OPTIMUM_LAT)}° (a short one lets the "
            "noise through, a long one leaves the coarse start unsettled within the stage): " + "; ".join(parts_en) + ".",
            f"Постоянная времени азимутального контура, минимизирующая 2σ курса на {C.ru(OPTIMUM_LAT)}° (малая пропускает "
            "шумы, большая не даёт отработать начальную ошибку за время этапа): " + "; ".join(parts_ru) + ".")
    parts_en, parts_ru = [], []
    for name in MODES:
        c = {k: v for k, v in contrib[name].items() if k != "RSS"}
        top = max(c, key=lambda k: abs(c[k]))
        cv = cov[name][i70]
        share = (cv["noise"] / cv["total"]) ** 2 if cv["total"] > 0 else 0.0
        parts_en.append(f"{name}: {C.en(math.degrees(cv['total']))}° 2σ ({C.en(100 * share)}% of the variance from the "
                        f"noise), its largest constant input {top} ({C.en(c[top])}′ at +2σ)")
        parts_ru.append(f"{MODE_RU[name]}: {C.ru(math.degrees(cv['total']))}° 2σ ({C.ru(100 * share)} % дисперсии от "
                        f"шумов), наибольший постоянный фактор «{L.cell(top, 'ru')}» ({C.ru(c[top])}′ при +2σ)")
    res.conclude("At 70°: " + "; ".join(parts_en) + ".", "На широте 70°: " + "; ".join(parts_ru) + ".")
    ratio = {n: mc[n][0][i70] / cov[n][i70]["total"] for n in MODES}
    res.conclude(
        "Monte Carlo 2σ (direct model, noise from each member's stream) against the covariance 2σ at 70°: "
        + ", ".join(f"{n} {C.en(ratio[n])}" for n in MODES) + " (1 for a linear response; above 1 where the "
        "coarse start has not settled and the large-angle terms of the exact model act together).",
        "2σ по Монте-Карло (прямая модель, шумы каждой реализации из своего потока) в сравнении с 2σ ковариационного "
        "анализа на 70°: "
        + ", ".join(f"{MODE_RU[n]} {C.ru(ratio[n])}" for n in MODES) + " (1 для линейного отклика; больше 1, где "
        "грубая начальная выставка не отработана и совместно действуют члены точной модели при больших углах).")
    a = allow.get(dg, {})
    s = allow.get("normal_15", {})
    if a and s:
        res.conclude(
            f"What alone gives 0.25° at 70°: for single gyrocompassing (normal 15 min) a residual east drift of "
            f"{C.en(s['residual east drift']['simulated'])} °/h (closed form U cos φ · 0.25° = "
            f"{C.en(s['residual east drift']['closed_form'])}) or an east bias of "
            f"{C.en(s['east accelerometer bias']['simulated'])} µg (g · 0.25°/tg φ = "
            f"{C.en(s['east accelerometer bias']['closed_form'])}); double gyrocompassing cancels both (a constant "
            f"drift alone would need {C.en(a['residual east drift']['simulated'])} °/h) and allows a turn error of "
            f"{C.en(a['turn error']['simulated'])}° (2 × 0.25° = {C.en(a['turn error']['closed_form'])}) and a drift "
            f"change between the positions of {C.en(a['east drift change between positions']['simulated'])} °/h "
            f"(2 U cos φ · 0.25° = {C.en(a['east drift change between positions']['closed_form'])}).",
            f"Что в отдельности даёт 0,25° на широте 70°: при однократном гирокомпасировании (НП 15) остаточный "
            f"восточный дрейф {C.ru(s['residual east drift']['simulated'])} °/ч (формула U cos φ · 0,25° = "
            f"{C.ru(s['residual east drift']['closed_form'])}) или восточное смещение нуля "
            f"{C.ru(s['east accelerometer bias']['simulated'])} мкg (g · 0,25°/tg φ = "
            f"{C.ru(s['east accelerometer bias']['closed_form'])}); двойное гирокомпасирование компенсирует оба "
            f"(постоянный дрейф дал бы 0,25° лишь при {C.ru(a['residual east drift']['simulated'])} °/ч) и допускает "
            f"ошибку разворота {C.ru(a['turn error']['simulated'])}° (2 × 0,25° = {C.ru(a['turn error']['closed_form'])})"
            f" и изменение дрейфа между положениями {C.ru(a['east drift change between positions']['simulated'])} °/ч "
            f"(2 U cos φ · 0,25° = {C.ru(a['east drift change between positions']['closed_form'])}).")
    tilt = max(mc[n][1].max() for n in MODES if n != "emergency")
    res.conclude(
        f"Levelling: the tilt 2σ after every gyrocompassing mode is at most {C.en(tilt / C.ARCMIN)}′ (the accelerometer "
        f"bias over g), {C.en(tilt / math.radians(0.1) * 100)}% of the 0.1° vertical figure; the emergency mode "
        f"(1.5 min) leaves {C.en(mc['emergency'][1].max() / C.ARCMIN)}′ and keeps the stored heading "
        f"({C.en(math.degrees(mc['emergency'][0].max()))}° 2σ).",
        f"Горизонтирование: наклон 2σ после каждого режима с гирокомпасированием не более {C.ru(tilt / C.ARCMIN)}′ "
        f"(смещение нуля акселерометра, делённое на g), {C.ru(tilt / math.radians(0.1) * 100)} % нормы 0,1° "
        f"выдерживания вертикали; экстренная подготовка (1,5 мин) оставляет {C.ru(mc['emergency'][1].max() / C.ARCMIN)}′ "
        f"и сохраняет курс из памяти ({C.ru(math.degrees(mc['emergency'][0].max()))}° 2σ).")
    n15 = mc["normal_15"][0]
    res.conclude(
        f"Single gyrocompassing grows as 1/cos φ: normal 15 min gives {C.en(math.degrees(n15[0]))}° 2σ at the equator and "
        f"{C.en(math.degrees(n15[i70]))}° at 70°; accelerated (3 min) {C.en(math.degrees(mc['accelerated'][0][i70]))}° at "
        "70°, where the 2° coarse start has not yet settled.",
        f"Однократное гирокомпасирование ухудшается как 1/cos φ: НП 15 даёт {C.ru(math.degrees(n15[0]))}° 2σ на экваторе "
        f"и {C.ru(math.degrees(n15[i70]))}° на 70°; УП (3 мин) — {C.ru(math.degrees(mc['accelerated'][0][i70]))}° на 70°, "
        "где начальная ошибка 2° ещё не отработана.")


STUDY = register(Study(
    name="alignment", task=(),
    title_en="Alignment: levelling, gyrocompassing and double gyrocompassing (802M preparation modes)",
    title_ru="Выставка: горизонтирование, гирокомпасирование и двойное гирокомпасирование (режимы подготовки 802М)",
    summary_en="The parked platform aligned by each 802M preparation mode, with the sensor factors of the error budget: "
               "azimuth and tilt at the end against latitude (deterministic and Monte Carlo 2σ), against the 0.25° "
               "parking-heading figure; which factor limits each mode; what the figure allows.",
    summary_ru="Выставка платформы на стоянке в каждом режиме подготовки 802М при погрешностях элементов из бюджета: "
               "азимут и наклоны в конце в зависимости от широты (детерминированно и 2σ по Монте-Карло) в сравнении "
               "с нормой 0,25° стояночного курса; какой фактор ограничивает каждый режим; что допускает норма.",
    make_default=default_scenario, runner=run))
