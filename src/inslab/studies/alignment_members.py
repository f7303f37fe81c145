"""The alignment study's setup and members: the figures and latitudes, the sigmas of the
budget, the alignment settings per mode, the Monte Carlo of the platform angles at the end
of alignment (in tasks), a scenario with an ``[alignment]`` table."""
from __future__ import annotations

import math

import numpy as np

from inslab.alignment.handoff import with_initial_angles
from inslab.alignment.run import run_members
from inslab.earth import earth_model
from inslab.errors import N_ERROR_PARAMS, ErrorFactors, flat_index
from inslab.scenario import AlignmentSettings
from inslab.studies import _common as C
from inslab.studies._base import Context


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
    from inslab.studies.requirements_search import budget
    from inslab.studies.requirements_spec import SPEC_802M, default_scenario

    rsc = C.with_duration(default_scenario(True).replace(errors=ErrorFactors()), SPEC_802M.duration)
    sig, _ = budget(rsc, SPEC_802M, executor=ctx.executor)
    return sig, "requirements"


def _noise_budget(ctx: Context):
    """The noise of the study: ``options["noise"]`` or the noise budget's (the gyros' ARW and
    bias instability of ``inslab study noise_budget`` on the requirements' quick scenario)."""
    noise = ctx.options.get("noise")
    if noise is not None:
        return noise, "given"
    from inslab.studies.noise_budget import allowable_noise, budget_noise
    from inslab.studies.requirements_spec import SPEC_802M, default_scenario

    return budget_noise(allowable_noise(default_scenario(True), SPEC_802M)), "noise_budget"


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
