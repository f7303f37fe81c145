"""The alignment study's error budget: the parking heading's 2-sigma and its shares by the
covariance, the allowable noise, the optimum azimuth time constants, each input's
contribution and allowable value."""
from __future__ import annotations

import math

import numpy as np

from inslab.alignment import MODES
from inslab.alignment.closed_forms import double_gyrocompass_residual
from inslab.alignment.run import run_members
from inslab.earth import earth_model
from inslab.errors import FACTORS, N_ERROR_PARAMS, ErrorFactors, flat_index
from inslab.scenario import AlignmentSettings
from inslab.studies import _common as C
from inslab.studies.alignment_members import (
    ALIGN_COMPONENTS,
    AZIMUTH_T_MAX_STAGE,
    AZIMUTH_T_MIN_LEVEL,
    LIMIT,
    LIMIT_LAT,
    MODE_RU,
    OPTIMUM_LAT,
    PRE_AZIMUTH_2S,
    PRE_TILT_2S,
    TURN_2S,
    _final,
    _settings,
)


def _at(base, st, lat, noise):
    from dataclasses import replace

    return base.replace(start=replace(base.start, latitude=lat), alignment=st, noise=noise)


def heading_budget(base, st: AlignmentSettings, lat: float, s1, noise) -> dict:
    """The heading error's 2 sigma [rad] at the end of the alignment ``st`` at latitude ``lat``
    [rad] from the covariance of the linearised alignment: ``constants`` (the packed 1-sigma
    ``s1`` [SI]), ``noise`` (NoiseSettings), ``misalignment`` (the misalignment before
    alignment, 2 sigma PRE_TILT_2S / PRE_AZIMUTH_2S, as a random initial state) and ``turn`` (the
    turn error, 2 sigma TURN_2S), and their root sum of squares ``total``. The emergency mode's
    heading is the stored one (its misalignment stays)."""
    from dataclasses import replace

    from inslab.alignment.covariance import alignment_covariance
    from inslab.alignment.run import mode_of

    # only the end counts: the coarsest output grid that divides every stage
    steps = [int(round(s.duration / st.step)) for s in mode_of(st).stages]
    sc = _at(base, replace(st, output_interval=math.gcd(*steps) * st.step), lat, noise)
    cov = alignment_covariance(sc, ErrorFactors.from_packed(s1))
    kinds = {"gyro_arw", "gyro_bias_instability", "gyro_rrw", "accel_vrw", "accel_bias_instability"}
    var_c = sum(float(v["heading_arcmin"][-1]) for k, v in cov.variance.items() if k not in kinds) * C.ARCMIN ** 2
    var_n = sum(float(v["heading_arcmin"][-1]) for k, v in cov.variance.items() if k in kinds) * C.ARCMIN ** 2
    resp = _deterministic_responses(sc)
    var_m = (resp[0] * PRE_TILT_2S / 2) ** 2 + (resp[1] * PRE_TILT_2S / 2) ** 2 + (resp[2] * PRE_AZIMUTH_2S / 2) ** 2
    var_t = (resp[3] * TURN_2S / 2) ** 2
    out = {"constants": math.sqrt(var_c), "noise": math.sqrt(var_n), "misalignment": math.sqrt(var_m),
           "turn": math.sqrt(var_t)}
    out = {k: 2.0 * v for k, v in out.items()}
    out["total"] = math.sqrt(sum(v * v for v in out.values()))
    return out


def _deterministic_responses(sc) -> np.ndarray:
    """The end azimuth's response of the linear alignment model (:func:`inslab.alignment.linear.linear_run`)
    to a unit initial alpha_x, alpha_y, alpha_z [rad/rad] and a unit turn error [rad/rad]."""
    from inslab.alignment.linear import linear_run

    ell = earth_model(sc.earth.model, sc.earth.radius)
    zero = np.zeros((1, N_ERROR_PARAMS))
    run = run_members(sc.alignment, zero, sc.start.latitude, lon=sc.start.longitude, track=sc.start.track, earth=ell,
                      gravity=sc.earth.gravity, decimation="stages")
    out = np.zeros(4)
    for k in range(3):
        e = np.zeros(3)
        e[k] = 1.0
        out[k] = linear_run(run, zero, e)[1][-1, 2]
    if run.double is not None:
        out[3] = linear_run(run, zero, np.zeros(3), turn_error=1.0)[1][-1, 2]
    return out


def _noise_allowables(base, s1, noise, res) -> dict:
    """Per mode with gyrocompassing, at 70 deg: the angle random walk and the bias instability
    that alone give 0.25 deg of heading 2 sigma, and that fit beside the rest (the constants, the
    misalignment before alignment, the turn error and the other noise kind). The heading's noise
    variance is proportional to the square of the noise's size (linear model, fixed loops)."""
    from dataclasses import replace

    lat = math.radians(LIMIT_LAT)
    rows = {"mode": [], "noise": [], "unit": [], "budget": [], "heading_2sigma_deg": [], "allowable_alone": [],
            "allowable_with_the_rest": []}
    out = {}
    units = {"gyro_arw": (C.DEG / 60.0, "deg/h^0.5"), "gyro_bias_instability": (C.DEG_H, "deg/h")}
    for name, mode in MODES.items():
        if not any(s.kind == "gyrocompass" for s in mode.stages):
            continue
        st = _settings(base, name)
        zero = ErrorFactors()
        for kind, (unit, uname) in units.items():
            value = getattr(noise, kind)[0]
            if value == 0.0:
                continue
            only = replace(noise, **{k: (0.0,) * len(getattr(noise, k)) for k in units if k != kind})
            h_k = heading_budget(base, st, lat, zero.packed(), only)["noise"]
            other = replace(noise, **{kind: (0.0,) * len(getattr(noise, kind))})
            rest = heading_budget(base, st, lat, s1, other)["total"]
            left = math.sqrt(max(LIMIT * LIMIT - rest * rest, 0.0))
            alone = value * LIMIT / h_k
            beside = value * left / h_k
            rows["mode"].append(name)
            rows["noise"].append(kind)
            rows["unit"].append(uname)
            rows["budget"].append(value / unit)
            rows["heading_2sigma_deg"].append(math.degrees(h_k))
            rows["allowable_alone"].append(alone / unit)
            rows["allowable_with_the_rest"].append(beside / unit)
            out.setdefault(name, {})[kind] = {"alone": alone / unit, "with_the_rest": beside / unit, "unit": uname,
                                              "heading_2sigma_deg_at_budget": math.degrees(h_k)}
    res.add_table("alignment_noise_allowable", rows,
                  f"The gyro noise that gives 0.25° of heading 2σ at {C.en(LIMIT_LAT)}°: alone, and beside the rest of "
                  "the budget (constants, misalignment before alignment, turn error, the other noise kind); the heading 2σ "
                  "of the budget's value",
                  f"Шумы гироскопов, дающие 0,25° (2σ) по курсу на широте {C.ru(LIMIT_LAT)}°: в отдельности и вместе с "
                  "остальным бюджетом (постоянные факторы, ошибки до выставки, ошибка разворота, другой вид шума); 2σ курса "
                  "при значении из бюджета",
                  {"mode": "режим", "noise": "шум", "unit": "ед.", "budget": "бюджет", "heading_2sigma_deg": "курс 2σ, °",
                   "allowable_alone": "допустимо отдельно", "allowable_with_the_rest": "допустимо с остальными"})
    return out


def _with_azimuth_time_constant(st: AlignmentSettings, T: float) -> AlignmentSettings:
    """``st`` with every gyrocompass stage's azimuth time constant set to T [s] (other overrides kept)."""
    from dataclasses import replace

    from inslab.alignment.run import mode_of

    over = dict((name, dict(p)) for name, p in st.stages)
    for s in mode_of(st).stages:
        if s.kind == "gyrocompass":
            over.setdefault(s.name, {})["azimuth_time_constant"] = T
    return replace(st, stages=tuple((k, tuple(v.items())) for k, v in over.items()))


def _optimum_time_constants(base, s1, noise, res, quick: bool) -> dict:
    """Per gyrocompassing mode at 70 deg: the azimuth time constant (all its gyrocompass stages
    alike) that minimises the heading 2 sigma of :func:`heading_budget` — a short one lets
    through more noise, a long one leaves the coarse start unsettled — by a bounded search in
    log T (SciPy's bounded Brent) started from a grid, between AZIMUTH_T_MIN_LEVEL x the
    levelling time constant and AZIMUTH_T_MAX_STAGE x the shortest gyrocompass stage."""
    from scipy.optimize import minimize_scalar

    from inslab.alignment.run import mode_of

    lat = math.radians(OPTIMUM_LAT)
    out = {}
    rows = {"mode": [], "preset_s": [], "preset_heading_2sigma_deg": [], "optimum_s": [],
            "optimum_heading_2sigma_deg": [], "search_from_s": [], "search_to_s": []}
    n_grid = 5 if quick else 9
    for name, mode in MODES.items():
        gc = [s for s in mode_of(_settings(base, name)).stages if s.kind == "gyrocompass"]
        if not gc:
            continue
        st = _settings(base, name)
        lo = AZIMUTH_T_MIN_LEVEL * max(s.level_time_constant for s in gc)
        hi = AZIMUTH_T_MAX_STAGE * min(s.duration for s in gc)
        preset = gc[0].azimuth_time_constant

        def f(logT, st=st):
            return heading_budget(base, _with_azimuth_time_constant(st, math.exp(logT)), lat, s1, noise)["total"]

        grid = np.linspace(math.log(lo), math.log(hi), n_grid)
        vals = [f(x) for x in grid]
        k = int(np.argmin(vals))
        a, b = grid[max(k - 1, 0)], grid[min(k + 1, n_grid - 1)]
        r = minimize_scalar(f, bounds=(a, b), method="bounded", options={"xatol": 0.1 if quick else 0.02})
        best_x, best_v = (r.x, r.fun) if r.fun <= vals[k] else (grid[k], vals[k])
        h_preset = heading_budget(base, st, lat, s1, noise)["total"]
        out[name] = {"preset_s": preset, "preset_heading_2sigma_deg": math.degrees(h_preset),
                     "optimum_s": math.exp(best_x), "optimum_heading_2sigma_deg": math.degrees(best_v),
                     "grid_s": np.exp(grid).tolist(), "grid_heading_2sigma_deg": np.degrees(vals).tolist(),
                     "bounds_s": [lo, hi]}
        rows["mode"].append(name)
        rows["preset_s"].append(preset)
        rows["preset_heading_2sigma_deg"].append(math.degrees(h_preset))
        rows["optimum_s"].append(math.exp(best_x))
        rows["optimum_heading_2sigma_deg"].append(math.degrees(best_v))
        rows["search_from_s"].append(lo)
        rows["search_to_s"].append(hi)
    res.add_table("alignment_time_constants", rows,
                  f"The azimuth loop's time constant of each gyrocompassing mode: the preset and the one that minimises the "
                  f"heading 2σ at {C.en(OPTIMUM_LAT)}° (settling against noise), with the searched range",
                  f"Постоянная времени азимутального контура каждого режима с гирокомпасированием: заданная и "
                  f"минимизирующая 2σ курса на широте {C.ru(OPTIMUM_LAT)}° (время отработки против шумов), с диапазоном поиска",
                  {"mode": "режим", "preset_s": "задано, с", "preset_heading_2sigma_deg": "курс 2σ (задано), °",
                   "optimum_s": "оптимум, с", "optimum_heading_2sigma_deg": "курс 2σ (оптимум), °",
                   "search_from_s": "поиск от, с", "search_to_s": "поиск до, с"})
    return out


def _unit(key):
    from inslab.units import from_si

    return 1.0 / from_si(1.0, FACTORS[key].display_unit)


#: the inputs of the contribution table beyond the factor components
EXTRA_INPUTS = ("initial_tilt", "initial_azimuth", "turn_error", "drift_change[0]", "drift_change[1]")


def drift_change_two_sigma(noise, mode: str = "double_gyrocompassing") -> np.ndarray:
    """2 sigma [rad/s] (3,) of the gyro drifts' change between the two estimates of double
    gyrocompassing (the ends of the two gyrocompass stages, Delta t apart) that the bias
    instability gives: a stationary Gauss-Markov process of sigma and T changes over Delta t by
    sigma sqrt(2 (1 - exp(-Delta t / T)))."""
    stages = MODES[mode].stages
    k = next(i for i, s in enumerate(stages) if s.turn_after)
    dt = sum(s.duration for s in stages[k + 1:])
    sig = np.asarray(noise.gyro_bias_instability, dtype=float)
    T = np.asarray(noise.gyro_correlation_time, dtype=float)
    return 2.0 * sig * np.sqrt(-2.0 * np.expm1(-dt / T))


def _single_inputs(s1, noise):
    """Names and rows (factors (n, n_err), initial angles (n, 3), turn error (n,), drift change
    (n, 3)) of every input alone at +2 sigma (the drift change: the bias instability's,
    :func:`drift_change_two_sigma`)."""
    names = [C.component_name(k, i) for k, i in ALIGN_COMPONENTS] + list(EXTRA_INPUTS)
    n = len(names)
    errs = np.zeros((n, N_ERROR_PARAMS))
    init = np.zeros((n, 3))
    eps = np.zeros(n)
    dd = np.zeros((n, 3))
    for m, (k, i) in enumerate(ALIGN_COMPONENTS):
        j = flat_index(k, i)
        errs[m, j] = 2.0 * s1[j]
    b = len(ALIGN_COMPONENTS)
    init[b] = (PRE_TILT_2S, PRE_TILT_2S, 0.0)
    init[b + 1] = (0.0, 0.0, PRE_AZIMUTH_2S)
    eps[b + 2] = TURN_2S
    dd2 = drift_change_two_sigma(noise)
    dd[b + 3, 0] = dd2[0]
    dd[b + 4, 1] = dd2[1]
    return names, (errs, init, eps, dd)


def _contributions(base, names, inputs, ell, lon, track, res):
    """Heading error at the end of each mode [arcmin] from every input alone at +2 sigma, at 70 deg."""
    errs, init, eps, dd = inputs
    out = {}
    cols = {"input": names}
    for name in MODES:
        r = run_members(_settings(base, name), errs, math.radians(LIMIT_LAT), lon=lon, track=track, earth=ell,
                        gravity=base.earth.gravity, initial=init, turn_error=eps, drift_change=dd,
                        decimation="stages")
        az = _final(r.alpha[:, -1, :], errs)[0] / C.ARCMIN
        out[name] = {nm: float(v) for nm, v in zip(names, az)}
        cols[name + "_arcmin"] = az
    cols["input"] = cols["input"] + ["RSS"]
    for name in MODES:
        v = cols[name + "_arcmin"]
        cols[name + "_arcmin"] = list(v) + [float(np.sqrt(np.sum(np.square(v))))]
        out[name]["RSS"] = cols[name + "_arcmin"][-1]
    res.add_table("alignment_contributions", cols,
                  f"Heading error at the end of each mode from each input alone at +2σ, and their root sum of "
                  f"squares, latitude {C.en(LIMIT_LAT)}° [arcmin]",
                  f"Ошибка курса в конце каждого режима от каждого фактора в отдельности (+2σ) и их "
                  f"среднеквадратичная сумма, широта {C.ru(LIMIT_LAT)}° [′]",
                  {"input": "фактор", **{m + "_arcmin": MODE_RU[m] + ", ′" for m in MODES}})
    return out


def _allowables(base, ell, lon, track, res):
    """What alone gives 0.25 deg at 70 deg: simulated response (linear in the input) and closed form."""
    phi = math.radians(LIMIT_LAT)
    U = ell.omega
    g = float(ell.normal_gravity(phi)) if base.earth.gravity is None else base.earth.gravity
    unit_rate = 0.001 * C.DEG_H
    unit_acc = 10 * C.UG
    unit_ang = C.ARCMIN
    se, ce = math.sin(track), math.cos(track)
    rows = {"mode": [], "quantity": [], "unit": [], "allowable_simulated": [], "allowable_closed_form": []}
    out = {}

    def add(mode, qty, unit, scale, response, closed):
        allowable = LIMIT / abs(response) if response != 0 else math.inf
        rows["mode"].append(mode)
        rows["quantity"].append(qty)
        rows["unit"].append(unit)
        rows["allowable_simulated"].append(allowable * scale)
        rows["allowable_closed_form"].append(closed * scale if math.isfinite(closed) else float("inf"))
        out.setdefault(mode, {})[qty] = {"simulated": allowable * scale, "closed_form": closed * scale, "unit": unit}

    for mode in ("normal_15", "double_gyrocompassing"):
        st = _settings(base, mode)
        errs = np.zeros((4, N_ERROR_PARAMS))
        j = flat_index("gyro_drift", 0)
        errs[0, j], errs[0, j + 1] = se * unit_rate, -ce * unit_rate       # east drift
        j = flat_index("accel_bias", 0)
        errs[1, j], errs[1, j + 1] = se * unit_acc, -ce * unit_acc         # east bias
        eps = np.array([0.0, 0.0, unit_ang, 0.0])
        dd = np.zeros((4, 3))
        dd[3, 0], dd[3, 1] = se * unit_rate, -ce * unit_rate               # east drift change
        base_r = run_members(st, np.zeros((1, N_ERROR_PARAMS)), phi, lon=lon, track=track, earth=ell,
                             gravity=base.earth.gravity, decimation="stages")
        r = run_members(st, errs, phi, lon=lon, track=track, earth=ell, gravity=base.earth.gravity,
                        turn_error=eps, drift_change=dd, decimation="stages")
        resp = r.alpha[:, -1, 2] - base_r.alpha[0, -1, 2]
        double = MODES[mode].double
        uc = U * math.cos(phi)
        add(mode, "residual east drift", "deg/h", 1.0 / C.DEG_H, resp[0] / unit_rate,
            math.inf if double else LIMIT * uc)
        add(mode, "east accelerometer bias", "ug", 1.0 / C.UG, resp[1] / unit_acc,
            math.inf if double else LIMIT * g / math.tan(phi))
        if double:
            add(mode, "turn error", "deg", 1.0 / C.DEG, resp[2] / unit_ang,
                LIMIT / abs(double_gyrocompass_residual(phi, track, 1.0, (0, 0, 0))))
            add(mode, "east drift change between positions", "deg/h", 1.0 / C.DEG_H, resp[3] / unit_rate,
                LIMIT / abs(double_gyrocompass_residual(phi, track, 0.0, (se, -ce, 0.0))))
    res.add_table("alignment_allowable", rows,
                  f"What alone gives 0.25° of heading error at {C.en(LIMIT_LAT)}°: simulated (linear response) and closed form "
                  "(inf: cancelled by the mode)",
                  f"Что в отдельности даёт 0,25° по курсу на широте {C.ru(LIMIT_LAT)}°: моделирование (линейный отклик) "
                  "и формула (inf: компенсируется режимом)",
                  {"mode": "режим", "quantity": "величина", "unit": "ед.", "allowable_simulated": "допустимо (модель)",
                   "allowable_closed_form": "допустимо (формула)"})
    return out
