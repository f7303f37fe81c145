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
from inslab.alignment.closed_forms import double_gyrocompass_residual
from inslab.alignment.handoff import with_initial_angles
from inslab.alignment.run import run_members
from inslab.earth import earth_model
from inslab.errors import FACTORS, N_ERROR_PARAMS, ErrorFactors, flat_index
from inslab.scenario import AlignmentSettings
from inslab.studies import _common as C
from inslab.studies._base import Context, Study, StudyResult, register

LIMIT = math.radians(0.25)          # parking heading by double gyrocompassing, 2 sigma
LIMIT_LAT = 70.0                    # ... at latitudes up to +-70 deg
LATS_FULL = tuple(float(x) for x in range(0, 81, 10))
LATS_QUICK = (0.0, 20.0, 40.0, 60.0, 70.0, 80.0)
#: the factor components that act in alignment (the others are silent on a parked platform
#: whose computer does not integrate position: velocity, Poisson integrators)
ALIGN_COMPONENTS = (("gyro_drift", 0), ("gyro_drift", 1), ("gyro_drift", 2), ("accel_bias", 0), ("accel_bias", 1),
                    ("integrator1_offset", 0), ("integrator1_offset", 1), ("accel_scale", 0), ("accel_scale", 1),
                    ("integrator1_gain", 0), ("integrator1_gain", 1), ("correction_gain", 0),
                    ("correction_gain", 1), ("correction_gain", 2), ("position", 0), ("position", 1),
                    ("track_input", None))
#: 2 sigma of what the budget does not hold: misalignment before alignment, the turn's error,
#: the change of the gyro drifts between the two positions (a fraction of their 2 sigma)
PRE_TILT_2S = math.radians(1.0)
PRE_AZIMUTH_2S = math.radians(2.0)
TURN_2S = math.radians(1.0 / 60.0)
SEED = 802
#: the latitudes of the time-constant search
OPTIMUM_LAT = LIMIT_LAT
#: the search's bounds on the azimuth time constant, as multiples of the levelling time
#: constant (below: the azimuth and levelling poles merge) and fractions of the stage
#: duration (above: the coarse start cannot settle within the stage)
AZIMUTH_T_MIN_LEVEL = 2.0
AZIMUTH_T_MAX_STAGE = 0.5
MODE_RU = {"emergency": "ЭП", "accelerated": "УП", "normal_10": "НП 10", "normal_15": "НП 15",
           "double_gyrocompassing": "ГК"}


def default_scenario(quick: bool):
    """Parked at Moscow (55.75 N, 37.62 E), the trihedron's xi to the north-east (track 45 deg),
    WGS-84; the study sets the latitude. Alignment: exact model, step 0.1 s (quick: 0.2 s)."""
    sc = C.parked(55.75, 37.62, 45.0, hours=1.0)
    return sc.replace(alignment=AlignmentSettings(step=0.2 if quick else 0.1, output_interval=10.0))


def _budget(ctx: Context):
    sig = ctx.options.get("sigmas")
    if sig is not None:
        return sig, "given"
    from inslab.studies import requirements as R

    rsc = C.with_duration(R.default_scenario(True).replace(errors=ErrorFactors()), R.SPEC_802M.duration)
    sig, _ = R.budget(rsc, R.SPEC_802M, executor=ctx.executor)
    return sig, "requirements"


def _noise_budget(ctx: Context):
    """The noise of the study: ``options["noise"]`` or the noise budget's (the gyros' ARW and
    bias instability of ``inslab study noise_budget`` on the requirements' quick scenario)."""
    noise = ctx.options.get("noise")
    if noise is not None:
        return noise, "given"
    from inslab.studies import requirements as R
    from inslab.studies.noise_budget import allowable_noise, budget_noise

    return budget_noise(allowable_noise(R.default_scenario(True), R.SPEC_802M)), "noise_budget"


def _component_sigmas(sig: ErrorFactors) -> np.ndarray:
    """1-sigma [SI] of the components that act in alignment, in the packed layout (others 0)."""
    full = sig.packed()
    out = np.zeros(N_ERROR_PARAMS)
    for key, idx in ALIGN_COMPONENTS:
        j = flat_index(key, idx)
        out[j] = full[j]
    return out


def _settings(base, mode: str) -> AlignmentSettings:
    st = base.alignment or AlignmentSettings()
    keep = st.stages if st.mode == mode else ()
    return AlignmentSettings(mode=mode, model=st.model, step=st.step, output_interval=st.output_interval,
                             sway_amplitude=st.sway_amplitude, sway_period=st.sway_period, sway_lever=st.sway_lever,
                             stages=keep)


TRACK_J = flat_index("track_input", None)
#: estimated cost of one member-step of the alignment kernels on one core [s] (the quick
#: study: 1200 members x 16350 steps of its five modes in about 9 s on 2 cores); sets the size
#: of the tasks on a cluster (>= inslab.batch.MIN_TASK_S each)
ALIGN_MEMBER_STEP_S = 9e-7


def _final_alpha_task(st, errs, lat, lon, track, earth, gravity, initial, turn_error, drift_change, numba_threads,
                      noise=None, noise_keys=None):
    """A task of :func:`final_alpha`: the members' platform angles at the end (m, 3) [rad]."""
    from inslab.batch import _numba_threads

    with _numba_threads(numba_threads):
        r = run_members(st, errs, lat, lon=lon, track=track, earth=earth, gravity=gravity, initial=initial,
                        turn_error=turn_error, drift_change=drift_change, decimation="stages", noise=noise,
                        noise_keys=noise_keys)
    return np.ascontiguousarray(r.alpha[:, -1, :])


def final_alpha(st: AlignmentSettings, errs, lat, *, lon, track, earth, gravity, initial, turn_error, drift_change,
                executor=None, progress=None, noise=None, noise_keys=None) -> np.ndarray:
    """alpha_x, alpha_y, alpha_z [rad] at the end of the alignment of every member (n, 3):
    :func:`inslab.alignment.run.run_members` (``decimation="stages"``) with per-member
    ``lat``, ``initial``, ``turn_error``, ``drift_change`` (or one value for all), and with
    ``noise`` (NoiseSettings) each member's noise from its key ``noise_keys[i]`` (default:
    members 0.. of ``noise.seed``).

    ``executor``: None or :class:`inslab.batch.InProcess` aligns all members at once here;
    a splitting one (:class:`inslab.distributed.DaskExecutor`) in tasks of
    :func:`inslab.batch.split_chunk` members, each with its members' inputs (drawn before,
    so they do not depend on the split; members do not interact): the same bits.
    ``progress(done, n)`` after every task.
    """
    from inslab.alignment.run import mode_of
    from inslab.batch import InProcess, map_member_ranges, split_chunk

    executor = executor or InProcess()
    errs = np.ascontiguousarray(np.atleast_2d(np.asarray(errs, dtype=float)))
    n = errs.shape[0]
    lat = np.broadcast_to(np.asarray(lat, dtype=float), (n,))
    initial = np.broadcast_to(np.asarray(initial, dtype=float), (n, 3))
    turn_error = np.broadcast_to(np.asarray(turn_error, dtype=float), (n,))
    drift_change = np.broadcast_to(np.asarray(drift_change, dtype=float), (n, 3))
    if noise is not None and noise.enabled and noise_keys is None:
        from inslab.noise import member_keys

        noise_keys = member_keys(noise.seed, n)
    steps = sum(s.duration for s in mode_of(st).stages) / st.step
    chunk = split_chunk(n, steps * ALIGN_MEMBER_STEP_S, executor.slots) if getattr(executor, "splits", False) else n
    parts = map_member_ranges(
        executor, _final_alpha_task, n, chunk,
        lambda i0, i1: (st, errs[i0:i1], np.array(lat[i0:i1]), lon, track, earth, gravity, np.array(initial[i0:i1]),
                        np.array(turn_error[i0:i1]), np.array(drift_change[i0:i1]), executor.numba_threads,
                        noise, None if noise_keys is None else np.ascontiguousarray(noise_keys[i0:i1])),
        progress)
    return np.concatenate(parts)


def _final(a, errs):
    """The system's heading error H = dchi + alpha_z [rad] (the requirements study's
    parking-heading quantity) and the tilt max(|alpha_x|, |alpha_y|) [rad] from the platform
    angles at the end ``a`` (n, 3) [rad]."""
    return a[:, 2] + errs[:, TRACK_J], np.maximum(np.abs(a[:, 0]), np.abs(a[:, 1]))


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


def with_alignment(sc, errs, seed: int, mode: str = "double_gyrocompassing", *, executor=None, progress=None,
                   noise=None):
    """Member error vectors whose initial tilt and azimuth are what a simulated alignment leaves.

    Each member (row of ``errs``, packed SI factors) is aligned at the scenario's start point by
    ``mode`` with its own sensor factors, a coarse start (tilts 2σ = 1°, azimuth 2σ = 2°) and a turn
    error (2σ = 1′), drawn with ``seed``, and with ``noise`` (NoiseSettings) each member's noise
    (keys of ``seed``), which also changes the drifts between the positions; the rows' ``tilt``
    and ``azimuth`` are replaced by the alignment's final platform angles.
    Returns (new errs, the alignment's final heading errors H = dchi + alpha_z [rad]).
    ``executor``, ``progress``: where the members are aligned (:func:`final_alpha`).
    """
    errs = np.array(errs, dtype=float)
    n = errs.shape[0]
    rng = np.random.default_rng(seed)
    init = rng.standard_normal((n, 3)) * np.array([PRE_TILT_2S, PRE_TILT_2S, PRE_AZIMUTH_2S]) / 2.0
    eps = rng.standard_normal(n) * TURN_2S / 2.0
    st = sc.alignment or AlignmentSettings()
    st = AlignmentSettings(mode=mode, model=st.model, step=st.step, output_interval=st.output_interval)
    ell = earth_model(sc.earth.model, sc.earth.radius)
    fin = final_alpha(st, errs, sc.start.latitude, lon=sc.start.longitude, track=sc.start.track, earth=ell,
                      gravity=sc.earth.gravity, initial=init, turn_error=eps, drift_change=(0.0, 0.0, 0.0),
                      executor=executor, progress=progress, noise=noise,
                      noise_keys=None if noise is None or not noise.enabled else _member_keys(seed, n))
    return with_initial_angles(errs, fin), fin[:, 2] + errs[:, TRACK_J]


def _member_keys(seed, n):
    from inslab.noise import member_keys

    return member_keys(seed, n)
