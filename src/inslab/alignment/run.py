"""Sequencing an alignment: the stages of a mode, the 180 deg turn, the double-gyrocompassing
correction, and the outputs (docs/alignment.md).

:func:`run_members` is the low level (many members, each with its own latitude, factors,
initial misalignment, turn error and drift change); :func:`align` runs the ``[alignment]`` of a
scenario and returns an :class:`AlignmentResult`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from inslab import frames
from inslab.alignment import _kernel as K
from inslab.alignment import design
from inslab.alignment.modes import MAX_GYROCOMPASS_LATITUDE, MODELS, Mode, resolve_mode  # noqa: F401
from inslab.alignment.rotations import euler_zyx, quat_axis, quat_from_zyx, quat_mul, quat_to_matrix
from inslab.earth import earth_model
from inslab.errors import FACTOR_OFFSET, N_ERROR_PARAMS
from inslab.scenario import AlignmentSettings, Scenario

RAD2ARCMIN = 180.0 * 60.0 / math.pi
RAD2DEG_H = 180.0 / math.pi * 3600.0

#: CSV columns of alignment.csv
COLUMNS = ("t_s", "stage", "alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin", "v_x_mps", "v_y_mps",
           "w_x_m", "w_y_m", "i_z_arcmin", "c_x_deg_h", "c_y_deg_h", "c_z_deg_h", "s_east_deg_h")


def mode_of(settings: AlignmentSettings) -> Mode:
    """The settings' mode with its stage overrides applied."""
    return resolve_mode(settings.mode, settings.stages)


@dataclass
class StageRecord:
    """A stage as run: its name, the output rows it wrote (start, end inclusive) and the
    parameters of every member (members, N_P)."""

    name: str
    kind: str
    t0: float
    t1: float
    rows: tuple
    P: np.ndarray
    turn_after: bool = False


@dataclass
class MemberRun:
    """Raw result of :func:`run_members`.

    t_s (n_out,) output times [s]; stage_index (n_out,); states (members, n_out, 9) kernel
    states; alpha (members, n_out, 3) platform angles [rad] (z-y-x angles of the exact model);
    stages: :class:`StageRecord` list; double: for a double-gyrocompassing mode, the azimuths at
    the end of the two positions ``alpha_z1``, ``alpha_z2``, the measured difference ``D`` and
    the east-drift estimate ``drift_east`` [rad/s] (members,) each, else None; the last output
    row is then the state after the correction. drift_change (members, 3) [rad/s]: the
    deterministic change of the drifts in the second position.
    """

    t_s: np.ndarray
    stage_index: np.ndarray
    states: np.ndarray
    alpha: np.ndarray
    stages: list
    exact: bool
    double: dict | None = None
    drift_change: np.ndarray | None = None
    #: with noise: the members' noise states (members, N_STATE) at the end and the step they
    #: are at [s] (:func:`inslab.noise.continue_states` hands them to navigation); else None
    noise_state: np.ndarray | None = None
    noise_step: float | None = None


def _member_array(x, n, width=None):
    a = np.asarray(x, dtype=float)
    if width is None:
        return np.broadcast_to(a, (n,)).astype(float)
    return np.broadcast_to(a, (n, width)).astype(float)


def stage_parameters(stage, lat, lon, track, errs, g_true, g_comp, U, sway):
    """Member parameter rows (members, N_P) of a stage (see :mod:`inslab.alignment._kernel`).

    The reference trihedron is the scenario's (track chi) or, for a ``turned`` stage, the one
    turned by 180 deg; the computer builds its Earth-rate command and its east direction from its
    own latitude, longitude and track (factors ``position`` and ``track_input``).
    """
    n = lat.shape[0]
    o = FACTOR_OFFSET
    turn = math.pi if stage.turned else 0.0
    dlat = errs[:, o["position"]]
    dlon = errs[:, o["position"] + 1]
    dchi = errs[:, o["track_input"]]
    chi_ref = track + turn
    chi_comp = track + dchi + turn
    u_true = frames.mat_tg(lat, lon, chi_ref)[..., :, 0]
    lat_c = lat + dlat
    u_comp = frames.mat_tg(lat_c, lon + dlon, chi_comp)[..., :, 0]
    P = np.zeros((n, K.N_P))
    P[:, K.P_G] = g_true
    P[:, K.P_W:K.P_W + 3] = U * u_true
    P[:, K.P_WC:K.P_WC + 3] = U * u_comp
    P[:, K.P_SE] = np.sin(chi_comp)
    P[:, K.P_CE] = np.cos(chi_comp)
    # the gains of all members at once (design.*_members: the scalar functions' numbers and errors)
    if stage.kind == "gyrocompass":
        bad = np.flatnonzero(np.abs(lat_c) > MAX_GYROCOMPASS_LATITUDE)
        k = bad[0] if bad.size else n   # the members before the first one out of range come first
        u_cos = U * np.array([math.cos(v) for v in lat_c[:k].tolist()])   # math.cos, as the scalar design
        P[:k, K.P_K:K.P_K + 5] = design.gyrocompass_gains_members(
            stage.level_time_constant, stage.level_damping, stage.azimuth_time_constant, stage.azimuth_damping,
            g_comp[:k], u_cos)
        if k < n:
            raise ValueError(f"gyrocompassing at latitude {math.degrees(lat_c[k]):.3f} deg: expected "
                             f"|latitude| <= {math.degrees(MAX_GYROCOMPASS_LATITUDE):g} deg")
    else:
        P[:, K.P_K:K.P_K + 5] = design.level_gains_members(stage.level_order, stage.level_time_constant,
                                                           stage.level_damping, g_comp)
    amp, period, lever = sway
    if amp != 0.0:
        w = 2.0 * math.pi / period
        P[:, K.P_SWX] = lever * amp * w * w
        P[:, K.P_SWY] = lever * amp * w * w
        P[:, K.P_SWW] = w
    return P


def _alpha(states, exact):
    if exact:
        ax, ay, az = euler_zyx(quat_to_matrix(states[..., 0:4]))
        return np.stack([ax, ay, az], -1)
    return states[..., 0:3].copy()


def _turn(x, exact):
    """The platform turned by 180 deg about its own z, now referred to the trihedron turned back."""
    if exact:
        qz = quat_axis(2, np.full(x.shape[0], math.pi))
        x[:, 0:4] = quat_mul(quat_mul(qz, x[:, 0:4]), qz)
    else:
        x[:, 0] = -x[:, 0]
        x[:, 1] = -x[:, 1]


def _slew_azimuth(x, angle, exact):
    """Turn the platform about its own z by ``angle`` [rad] (members,)."""
    if exact:
        x[:, 0:4] = quat_mul(x[:, 0:4], quat_axis(2, angle))
    else:
        x[:, 2] += angle


def _steps(duration, tau, what):
    n = int(round(duration / tau))
    if n < 1 or abs(n * tau - duration) > 1e-9 * max(duration, 1.0):
        raise ValueError(f"{what} ({duration:g} s) must be a whole multiple >= 1 of the alignment step ({tau:g} s)")
    return n


def run_members(settings: AlignmentSettings, errs, lat, *, lon=0.0, track=0.0, earth=None, gravity=None,
                initial=None, turn_error=None, drift_change=None, backend: str = "kernel",
                decimation: str | int = "settings", noise=None, noise_keys=None) -> MemberRun:
    """Align many members at once.

    Parameters
    ----------
    settings : AlignmentSettings
        Mode, overrides, model, step, output interval, sway; its ``initial_*``, ``turn_error``
        and ``drift_change`` are the defaults of the per-member arguments.
    errs : array_like (members, n_err)
        Packed factors [SI] (:mod:`inslab.errors`); the initial ``tilt``/``azimuth`` there are not
        used (the misalignment before alignment is ``initial``).
    lat, lon, track : float or (members,)
        Start point and the reference trihedron's track [rad].
    earth : Ellipsoid, optional
        The true Earth (default WGS-84); ``gravity`` a constant [m/s^2] instead of normal gravity.
    initial : (members, 3), optional
        alpha_x, alpha_y, alpha_z before alignment [rad].
    turn_error : (members,), optional  [rad];  drift_change : (members, 3), optional  [rad/s]
    backend : "kernel" (numba) or "numpy" (the twin)
    decimation : "settings" (every ``output_interval``), "stages" (only the stage ends) or an int.
    noise : NoiseSettings, optional
        Random sensor errors during the alignment (the processes of navigation, discretised at
        the alignment step; the bias instability starts in its stationary law); off when None
        or not enabled.
    noise_keys : (members, 2) uint64, optional
        The members' noise-stream keys (:func:`inslab.noise.member_keys`; default: members
        0.. of ``noise.seed``); the alignment draws the generator's steps
        ``noise.ALIGNMENT_STEP0 + k`` of the same streams that navigation draws from step 0.
    """
    errs = np.ascontiguousarray(np.atleast_2d(np.asarray(errs, dtype=float)))
    if errs.shape[1] != N_ERROR_PARAMS:
        raise ValueError(f"errs: expected {N_ERROR_PARAMS} columns, got {errs.shape[1]}")
    n = errs.shape[0]
    lat = _member_array(lat, n)
    lon = _member_array(lon, n)
    track = _member_array(track, n)
    if settings.model not in MODELS:
        raise ValueError(f"alignment.model: expected one of {', '.join(MODELS)}, got {settings.model!r}")
    exact = settings.model == "exact"
    mode = mode_of(settings)
    ell = earth_model("WGS84") if earth is None else earth
    U = ell.omega
    if gravity is None:
        g_true = np.asarray(ell.normal_gravity(lat), dtype=float)
        g_comp = np.asarray(ell.normal_gravity(lat + errs[:, FACTOR_OFFSET["position"]]), dtype=float)
    else:
        g_true = np.full(n, float(gravity))
        g_comp = g_true.copy()
    if initial is None:
        initial = (*settings.initial_tilt, settings.initial_azimuth)
    initial = _member_array(initial, n, 3)
    eps = _member_array(settings.turn_error if turn_error is None else turn_error, n)
    dd = _member_array(settings.drift_change if drift_change is None else drift_change, n, 3)
    tau = settings.step
    if decimation == "settings":
        dec_out = _steps(settings.output_interval, tau, "alignment.output_interval")
    elif decimation == "stages":
        dec_out = None
    else:
        dec_out = int(decimation)
    plan = []
    n_rows = 1
    for s in mode.stages:
        ns = _steps(s.duration, tau, f"stage {s.name!r} duration")
        dec = ns if dec_out is None else dec_out
        if ns % dec:
            raise ValueError(f"stage {s.name!r} duration ({s.duration:g} s) must be a whole multiple of the "
                             f"output interval ({dec * tau:g} s)")
        plan.append((s, ns, dec))
        n_rows += ns // dec
    if mode.double:
        n_rows += 1
    noise_args = _noise_arguments(noise, noise_keys, tau, n)
    if noise_args is not None and backend == "numpy":
        from inslab import noise as nz

        n_total = sum(ns for _, ns, _ in plan)
        terms_all = np.empty((n, n_total, 5))
        for m in range(n):
            terms_all[m], noise_args[2][m] = nz.sequence(noise, tau, noise_args[1][m], n_total, nz.normals_kernel,
                                                         step0=nz.ALIGNMENT_STEP0, return_state=True)
    x = np.zeros((n, K.N_X))
    if exact:
        x[:, 0:4] = quat_from_zyx(initial[:, 0], initial[:, 1], initial[:, 2])
    else:
        x[:, 0:3] = initial
    out = np.empty((n, n_rows, K.N_X))
    out[:, 0] = x
    t_s = np.empty(n_rows)
    stage_idx = np.empty(n_rows)
    t_s[0] = 0.0
    stage_idx[0] = 0
    records = []
    row = 0
    t0 = 0.0
    turned_seen = False
    alpha_z1 = None
    sway = (settings.sway_amplitude, settings.sway_period, settings.sway_lever)
    e_run = errs.copy()
    step0 = 0
    for k, (s, ns, dec) in enumerate(plan):
        if turned_seen:
            e_run[:, FACTOR_OFFSET["gyro_drift"]:FACTOR_OFFSET["gyro_drift"] + 3] = \
                errs[:, FACTOR_OFFSET["gyro_drift"]:FACTOR_OFFSET["gyro_drift"] + 3] + dd
        P = stage_parameters(s, lat, lon, track, e_run, g_true, g_comp, U, sway)
        if records:
            K.bumpless(x, records[-1].P, P)
        if backend == "kernel":
            K.run_stage(exact, x, P, e_run, t0, tau, ns, dec, out, row, noise_args, step0)
        elif backend == "numpy":
            _numpy_stage(exact, x, P, e_run, t0, tau, ns, dec, out, row,
                         None if noise_args is None else terms_all[:, step0:step0 + ns])
        else:
            raise ValueError(f"backend: expected 'kernel' or 'numpy', got {backend!r}")
        m = ns // dec
        t_s[row + 1:row + 1 + m] = t0 + tau * dec * np.arange(1, m + 1)
        stage_idx[row + 1:row + 1 + m] = k
        records.append(StageRecord(s.name, s.kind, t0, t0 + ns * tau, (row, row + m), P, s.turn_after))
        row += m
        t0 += ns * tau
        step0 += ns
        if s.turn_after:
            alpha_z1 = _alpha(x, exact)[:, 2]
            _turn(x, exact)
            turned_seen = True
    double = None
    if mode.double:
        if alpha_z1 is None:
            raise ValueError(f"mode {mode.name!r}: double gyrocompassing needs a stage with turn_after")
        alpha_z2 = _alpha(x, exact)[:, 2]
        D = alpha_z1 - alpha_z2 + eps
        _slew_azimuth(x, 0.5 * D, exact)
        lat_c = lat + errs[:, FACTOR_OFFSET["position"]]
        double = {"alpha_z1": alpha_z1, "alpha_z2": alpha_z2, "D": D,
                  "drift_east": -U * np.cos(lat_c) * 0.5 * D}
        row += 1
        out[:, row] = x
        t_s[row] = t0
        stage_idx[row] = len(plan)
    run = MemberRun(t_s, stage_idx, out, _alpha(out, exact), records, exact, double, dd)
    kappa = tilt_coupling(run, errs, g_comp)
    if exact and kappa.size and float(kappa.max()) > TILT_COUPLING_WARN:
        import warnings

        k = int(np.argmax(kappa))
        warnings.warn(GyrocompassStabilityWarning(
            f"alignment: the east tilt of levelling times the azimuth gain, K4 |da_E| / g, is {kappa[k]:.2f} for "
            f"member {k} ({int(np.sum(kappa > TILT_COUPLING_WARN))} of {kappa.size} members above "
            f"{TILT_COUPLING_WARN:g}); near 0.5 the exact platform's gyrocompass loop loses its stability and the "
            "azimuth departs from the closed form (docs/alignment.md, \"The tilt limit of gyrocompassing\")"),
            stacklevel=2)
    if noise_args is not None:
        run.noise_state, run.noise_step = noise_args[2], tau
    return run


#: K4 |da_E| / g above which run_members warns (the exact model's gyrocompass loop loses its
#: stability near 0.5: docs/alignment.md, "The tilt limit of gyrocompassing")
TILT_COUPLING_WARN = 0.25


class GyrocompassStabilityWarning(UserWarning):
    """The levelled east tilt is large against the azimuth loop's gain (:func:`tilt_coupling`)."""


def tilt_coupling(run: MemberRun, errs, g_comp) -> np.ndarray:
    """Per member, max over the gyrocompass stages of K4 |da_E| / g: the azimuth gain K4 times
    the east accelerometer error over gravity, da_E = sin chi~ (da_x + b1_x) - cos chi~ (da_y +
    b1_y) (the tilt about north that levelling leaves). The exact model's levelling corrects
    the tilt that the azimuth loop's own turning carries round (a turn about the tilted z axis
    moves the tilt into the other axis), and that correction enters the east signal with the
    gain K4, which feeds the azimuth loop back on its own rate: it loses its stability near 0.5
    (measured, normal 15 min at 55 deg: 0.49 agrees with the closed form, 0.63 is six times off,
    0.95 diverges; the same at any RK4 step). The small-angle model drops this second-order
    coupling. (members,); empty without a gyrocompass stage."""
    o = FACTOR_OFFSET
    da = errs[:, o["accel_bias"]:o["accel_bias"] + 2] + errs[:, o["integrator1_offset"]:o["integrator1_offset"] + 2]
    out = None
    for rec in run.stages:
        if rec.kind != "gyrocompass":
            continue
        k4 = rec.P[:, K.P_K + 3]
        d_e = rec.P[:, K.P_SE] * da[:, 0] - rec.P[:, K.P_CE] * da[:, 1]
        kap = np.abs(k4 * d_e) / np.asarray(g_comp, dtype=float)
        out = kap if out is None else np.maximum(out, kap)
    return np.zeros(0) if out is None else out


def _noise_arguments(noise, keys, tau, n):
    """(packed coefficients, keys, states at the alignment's step 0) of the alignment's noise,
    or None when it is off."""
    if noise is None or not noise.enabled:
        return None
    from inslab import noise as nz

    p = nz.pack(noise, tau)
    keys = nz.member_keys(noise.seed, n) if keys is None else np.ascontiguousarray(keys, dtype=np.uint64)
    if keys.shape != (n, 2):
        raise ValueError(f"noise_keys: expected shape ({n}, 2), got {keys.shape}")
    states = np.empty((n, nz.N_STATE))
    nz.init_states_at(p, keys, np.int64(nz.ALIGNMENT_STEP0), states)
    return p, keys, states


def _numpy_stage(exact, x, P, err, t0, tau, ns, dec, out, row, noise_terms=None):
    from inslab.alignment import numpy_twin as T
    from inslab.alignment.rotations import matrix_zyx

    if exact:
        R = quat_to_matrix(x[:, 0:4])
        # re-derive R from its angles (the twin's own elementary matrices): same rotation
        ax, ay, az = euler_zyx(R)
        att = matrix_zyx(ax, ay, az)
    else:
        att = x[:, 0:3].copy()
    att, loops, rec = T.run_stage(exact, att, x[:, 4:9].copy(), P, err, t0, tau, ns, dec, noise_terms)

    def pack(a, lp):
        y = np.zeros((x.shape[0], K.N_X))
        if exact:
            ax, ay, az = euler_zyx(a)
            y[:, 0:4] = quat_from_zyx(ax, ay, az)
        else:
            y[:, 0:3] = a
        y[:, 4:9] = lp
        return y

    for j, (a, lp) in enumerate(rec):
        out[:, row + 1 + j] = pack(a, lp)
    x[:] = pack(att, loops)


def loop_columns(run: MemberRun, member: int = 0) -> dict:
    """The loop signals of one member at the output rows: corrections c [rad/s] and s_E."""
    X = run.states[member]
    n = X.shape[0]
    c = np.zeros((n, 3))
    se = np.zeros(n)
    for rec in run.stages:
        a, b = rec.rows
        for r in range(a if rec is run.stages[0] else a + 1, b + 1):
            cx, cy, cz, s = K.loop_signals(X[r], rec.P[member])
            c[r] = (cx, cy, cz)
            se[r] = s
    if run.double is not None:
        c[-1] = c[-2]
        se[-1] = se[-2]
    return {"c": c, "s_east": se}


@dataclass
class AlignmentResult:
    """The alignment of one scenario.

    Attributes
    ----------
    mode : Mode
        The mode as run (overrides applied).
    settings : AlignmentSettings
    columns : dict
        Time series (:data:`COLUMNS`, units in the names).
    final : dict
        The three platform angles at the end [arcmin] (``alpha_x_arcmin`` ...) and the system's
        heading error ``heading_arcmin`` = track_input + alpha_z (as the requirements study's
        parking-heading figure).
    stage_ends : dict
        Platform angles [arcmin] at the end of every stage, by stage name.
    double : dict or None
        Double gyrocompassing: the two positions' azimuths, the measured difference and the
        east-drift estimate (engineering units).
    run : MemberRun
    """

    mode: Mode
    settings: AlignmentSettings
    columns: dict
    final: dict
    stage_ends: dict
    double: dict | None
    run: MemberRun = field(repr=False)
    #: the sensors' noise that acted (``[noise]``), or None: the result is then one realisation
    noise: object = None

    @property
    def alpha_rad(self) -> tuple:
        """(alpha_x, alpha_y, alpha_z) at the end [rad]: the navigation's initial platform angles."""
        return tuple(float(v) for v in self.run.alpha[0, -1])

    def summary(self) -> dict:
        """The content of the alignment's ``summary.json``."""
        from dataclasses import asdict

        return {"mode": self.mode.name, "model": self.settings.model, "duration_s": self.mode.duration,
                "settings": asdict(self.settings),
                "final": dict(self.final), "stage_ends": self.stage_ends, "double_gyrocompassing": self.double,
                "stages": [{"name": s.name, "kind": s.kind, "duration_s": s.duration, "level_order":
                            3 if s.kind == "gyrocompass" else s.level_order,
                            "level_time_constant_s": s.level_time_constant, "level_damping": s.level_damping,
                            "azimuth_time_constant_s": s.azimuth_time_constant if s.kind == "gyrocompass" else None,
                            "azimuth_damping": s.azimuth_damping if s.kind == "gyrocompass" else None,
                            "turned": s.turned, "turn_after": s.turn_after} for s in self.mode.stages],
                "noise": None if self.noise is None else {**asdict(self.noise), "realisation": "member 0 of the seed"}}

    def write(self, outdir, plots: bool = True) -> dict:
        """Write ``alignment.csv``, ``summary.json`` and ``plots/alignment.png`` into ``outdir``."""
        from pathlib import Path

        from inslab import io

        outdir = Path(outdir)
        paths = {"alignment": io.write_csv(outdir / "alignment.csv", self.columns),
                 "summary": io.write_json(outdir / "summary.json", {"alignment": self.summary()})}
        if plots:
            paths["plot"] = plot_alignment(self, outdir / "plots" / "alignment.png")
        return paths


def platform_track(scenario) -> float:
    """The track chi [rad] of the trihedron the scenario's platform holds at the start
    (:meth:`inslab.mechanization.contract.System.platform_track`: the start track for the
    orthodromic system, 90 deg (east, north) for the geographic one): the alignment levels and
    gyrocompasses in those axes."""
    from inslab.mechanization.systems import get_system

    return get_system(scenario.system.kind).platform_track(scenario)


def align(scenario, *, backend: str = "kernel") -> AlignmentResult:
    """Run the ``[alignment]`` of a scenario (its start point, Earth and factors).

    Parameters
    ----------
    scenario : Scenario, dict or path
        With an ``alignment`` section (:class:`~inslab.scenario.AlignmentSettings`).
    backend : "kernel" or "numpy"

    Returns
    -------
    AlignmentResult
    """
    if not isinstance(scenario, Scenario):
        from inslab.config import load_scenario

        scenario = load_scenario(scenario)
    st = scenario.alignment
    if st is None:
        raise ValueError("the scenario has no [alignment] table")
    ell = earth_model(scenario.earth.model, scenario.earth.radius)
    start = scenario.start
    run = run_members(st, scenario.errors.packed()[None, :], start.latitude, lon=start.longitude,
                      track=platform_track(scenario), earth=ell, gravity=scenario.earth.gravity, backend=backend,
                      noise=scenario.noise)
    mode = mode_of(st)
    lc = loop_columns(run)
    X = run.states[0]
    al = run.alpha[0]
    cols = {
        "t_s": run.t_s, "stage": run.stage_index,
        "alpha_x_arcmin": al[:, 0] * RAD2ARCMIN, "alpha_y_arcmin": al[:, 1] * RAD2ARCMIN,
        "alpha_z_arcmin": al[:, 2] * RAD2ARCMIN,
        "v_x_mps": X[:, 4], "v_y_mps": X[:, 5], "w_x_m": X[:, 6], "w_y_m": X[:, 7],
        "i_z_arcmin": X[:, 8] * RAD2ARCMIN,
        "c_x_deg_h": lc["c"][:, 0] * RAD2DEG_H, "c_y_deg_h": lc["c"][:, 1] * RAD2DEG_H,
        "c_z_deg_h": lc["c"][:, 2] * RAD2DEG_H, "s_east_deg_h": lc["s_east"] * RAD2DEG_H,
    }
    final = {k: float(cols[k][-1]) for k in ("alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin")}
    # the system's heading error H = dchi + alpha_z (the computer's track error plus the platform azimuth)
    final["heading_arcmin"] = final["alpha_z_arcmin"] + scenario.errors.track_input * RAD2ARCMIN
    ends = {rec.name: {k: float(al[rec.rows[1], i] * RAD2ARCMIN) for i, k in
                       enumerate(("alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin"))} for rec in run.stages}
    double = None
    if run.double is not None:
        d = run.double
        double = {"alpha_z1_arcmin": float(d["alpha_z1"][0] * RAD2ARCMIN),
                  "alpha_z2_arcmin": float(d["alpha_z2"][0] * RAD2ARCMIN),
                  "difference_arcmin": float(d["D"][0] * RAD2ARCMIN),
                  "east_drift_estimate_deg_h": float(d["drift_east"][0] * RAD2DEG_H),
                  "turn_error_arcmin": st.turn_error * RAD2ARCMIN}
    return AlignmentResult(mode, st, cols, final, ends, double, run,
                           scenario.noise if scenario.noise.enabled else None)


def plot_alignment(result: AlignmentResult, path):
    """Platform angles and the east torquing signal during the alignment (one PNG)."""
    from matplotlib.figure import Figure

    from inslab.io import save_figure

    c = result.columns
    t = c["t_s"] / 60.0
    fig = Figure(figsize=(9, 7), layout="constrained")
    ax1, ax2, ax3 = fig.subplots(3, 1, sharex=True)
    ax1.plot(t, c["alpha_x_arcmin"], label="alpha x")
    ax1.plot(t, c["alpha_y_arcmin"], label="alpha y")
    ax1.set_ylabel("tilt [arcmin]")
    ax2.plot(t, c["alpha_z_arcmin"], color="C2", label="alpha z")
    ax2.set_ylabel("azimuth [arcmin]")
    ax3.plot(t, c["s_east_deg_h"], color="C3", label="east torquing signal s_E")
    ax3.plot(t, c["c_z_deg_h"], color="C4", label="azimuth correction c_z")
    ax3.set_ylabel("[deg/h]")
    ax3.set_xlabel("alignment time [min]")
    for rec in result.run.stages:
        for ax in (ax1, ax2, ax3):
            ax.axvline(rec.t1 / 60.0, color="0.6", lw=0.7, ls=":")
    for ax in (ax1, ax2, ax3):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    # the last 30 % of the run in the azimuth panel's inset scale: the residual is what matters
    fin = c["alpha_z_arcmin"][int(0.7 * len(t)):]
    if fin.size and np.ptp(c["alpha_z_arcmin"]) > 20 * (np.ptp(fin) + 1e-9):
        ins = ax2.inset_axes([0.55, 0.45, 0.42, 0.5])
        ins.plot(t[int(0.7 * len(t)):], fin, color="C2")
        ins.grid(True, alpha=0.3)
        ins.tick_params(labelsize=7)
    fig.suptitle(f"Alignment: {result.mode.title_en} ({result.settings.model} model)")
    save_figure(fig, path)
    return path
