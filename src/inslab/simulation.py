"""Direct modelling ("ideal vs real"): sequence the kernels and turn states into outputs.

:func:`simulate` is the pure-function core of the package: a :class:`~inslab.scenario.Scenario`
in, a :class:`Result` out. :func:`run_direct` is the lower level that returns raw states,
and runs many error members at once on the same truth (sweeps, Monte Carlo).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numba
import numpy as np

from inslab import frames
from inslab._kernels import geodesy as _g
from inslab._kernels import twin as _k
from inslab.earth import Ellipsoid, earth_model, sphere
from inslab.errors import N_ERROR_PARAMS, flat_index
from inslab.mechanization.schemes import get_method
from inslab.motion import MotionPlan, plan_motion
from inslab.scenario import Scenario

if N_ERROR_PARAMS != _k.N_ERR:  # pragma: no cover - a layout bug, caught at import
    raise ImportError("inslab.errors and inslab._kernels.twin disagree on the error vector layout")

RAD2ARCMIN = 180.0 * 60.0 / math.pi
RAD2DEG = 180.0 / math.pi

#: navigation columns of the ideal solution
NAV_COLUMNS = ("lat_deg", "lon_deg", "track_deg", "alt_m", "vn_mps", "ve_mps")
#: error columns (real - ideal)
ERROR_COLUMNS = (
    "err_lat_arcmin", "err_lon_arcmin", "err_north_m", "err_east_m", "err_track_arcmin",
    "err_vn_mps", "err_ve_mps", "alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin",
)
#: method error of the ideal solution (ideal - truth)
METHOD_COLUMNS = ("method_north_m", "method_east_m", "method_vn_mps", "method_ve_mps")
COLUMNS = ("t_s",) + NAV_COLUMNS + ERROR_COLUMNS + METHOD_COLUMNS

#: steps per kernel call (bounds the stage buffer and sets the progress granularity)
CHUNK_STEPS = 16384


# -- packing -------------------------------------------------------------------------------
#: ``[model] coriolis`` values -> kernel code
CORIOLIS_CODES = {True: _k.CORIOLIS_FULL, False: _k.CORIOLIS_NONE, "transport_only": _k.CORIOLIS_TRANSPORT_ONLY}


def pack_earth(ell: Ellipsoid, *, eps: float, gravity: float | None = None,
               coriolis: bool | str = True, gravity_projection: bool = True) -> np.ndarray:
    """The packed Earth vector of the kernels (layout in :mod:`inslab._kernels.twin`).

    ``coriolis``: True (the full W), False (no W) or "transport_only" (W without 2 U x v').
    """
    E = np.zeros(_k.E_SIZE)
    E[_k.E_A] = ell.a
    E[_k.E_E2] = ell.e2
    E[_k.E_EPS] = eps
    E[_k.E_F] = ell.f
    E[_k.E_GM] = ell.gm
    E[_k.E_U] = ell.omega
    if gravity is not None:
        E[_k.E_GKIND] = _g.GRAVITY_CONSTANT
        E[_k.E_GCONST] = gravity
    elif ell.is_sphere:
        E[_k.E_GKIND] = _g.GRAVITY_SPHERE
    else:
        E[_k.E_GKIND] = _g.GRAVITY_SOMIGLIANA
        E[_k.E_GAMMA_E] = ell.gamma_e
        E[_k.E_K] = ell.k_somigliana
        E[_k.E_M] = ell.m
    try:
        E[_k.E_CORIOLIS] = CORIOLIS_CODES[coriolis]
    except (KeyError, TypeError):
        raise ValueError(f"model.coriolis: expected true, false or 'transport_only', got {coriolis!r}") from None
    E[_k.E_GPROJ] = 1.0 if gravity_projection else 0.0
    return E


def true_earth(scenario: Scenario) -> Ellipsoid:
    """The Earth the vehicle moves on."""
    return earth_model(scenario.earth.model, scenario.earth.radius)


def computer_earth(scenario: Scenario) -> Ellipsoid:
    """The Earth model of the real computer (``[model] earth``)."""
    ell = true_earth(scenario)
    if scenario.model.earth == "same":
        return ell
    if scenario.model.earth == "sphere":
        r = scenario.model.sphere_radius
        return sphere(ell.mean_radius if r is None else r)
    raise ValueError(f"model.earth: expected 'same' or 'sphere', got {scenario.model.earth!r}")


def _eps(ell: Ellipsoid, form: str) -> float:
    forms = {"exact": ell.ep2, "first_order": ell.e2}
    try:
        return forms[form]
    except KeyError:
        raise ValueError(f"model.inverse_radii: expected one of {', '.join(forms)}, got {form!r}") from None


def earth_vectors(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """Packed Earth vectors of the truth/ideal computer and of the real computer."""
    ell = true_earth(scenario)
    E_true = pack_earth(ell, eps=ell.ep2, gravity=scenario.earth.gravity)
    ce = computer_earth(scenario)
    m = scenario.model
    E_comp = pack_earth(ce, eps=_eps(ce, m.inverse_radii), gravity=scenario.earth.gravity,
                        coriolis=m.coriolis, gravity_projection=m.gravity_projection)
    return E_true, E_comp


# -- initial conditions --------------------------------------------------------------------
def _columns12(lat, lon, track):
    u = frames.mat_tg(lat, lon, track)
    return np.concatenate([u[:, 0], u[:, 1]])


def initial_velocity(plan: MotionPlan) -> tuple[float, float]:
    """Ground velocity v'_xi, v'_eta at t = 0 [m/s]."""
    s0, th0 = plan.legs[0, 1], plan.legs[0, 3]
    return s0 * math.cos(th0), -s0 * math.sin(th0)


def _earth_rotation_velocity(u6, h, E):
    re, _, _, _ = _g.trihedron_inverse_radii(E[_k.E_A], E[_k.E_E2], E[_k.E_EPS], u6[0], u6[1], u6[2], h)
    U = E[_k.E_U]
    return U * re * u6[1], -U * re * u6[0]


def initial_states(scenario: Scenario, plan: MotionPlan, errors: np.ndarray, E_true, E_comp):
    """Truth (6), ideal (8) and real (members, 11) states at t = 0 (docs/model.md).

    ``errors`` is (members, n_err) in the :mod:`inslab.errors` packed layout [SI].
    """
    st = scenario.start
    h0 = st.altitude
    vx, vy = initial_velocity(plan)
    truth = _columns12(st.latitude, st.longitude, plan.track)
    ideal = np.empty(_k.N_IDEAL)
    ideal[:6] = truth
    ex, ey = _earth_rotation_velocity(truth, h0, E_true)
    ideal[6], ideal[7] = vx + ex, vy + ey
    o = {key: flat_index(key, None if key in ("azimuth", "track_input") else 0)
         for key in ("tilt", "azimuth", "track_input", "velocity", "position")}
    real = np.empty((errors.shape[0], _k.N_REAL))
    for m, err in enumerate(errors):
        u6 = _columns12(st.latitude + err[o["position"]], st.longitude + err[o["position"] + 1],
                        plan.track + err[o["track_input"]])
        ex, ey = _earth_rotation_velocity(u6, h0, E_comp)
        real[m, :6] = u6
        real[m, 6] = vx + ex + err[o["velocity"]]
        real[m, 7] = vy + ey + err[o["velocity"] + 1]
        real[m, 8] = err[o["tilt"]]
        real[m, 9] = err[o["tilt"] + 1]
        real[m, 10] = err[o["azimuth"]]
    return truth, ideal, real


# -- the run -------------------------------------------------------------------------------
@dataclass(frozen=True)
class RunGrid:
    """What every direct run needs before its kernels: the scheme, the motion, the members'
    error vectors, the packed Earths and the step grid (tau [s], decimation, step and output
    counts)."""

    tab: object
    plan: MotionPlan
    errs: np.ndarray
    E_true: np.ndarray
    E_comp: np.ndarray
    tau: float
    decim: int
    n_steps: int
    n_out: int


def prepare_run(scenario: Scenario, member_errors=None) -> RunGrid:
    """Validate the members' error vectors (default: the scenario's own) and lay the grid."""
    run = scenario.run
    tab = get_method(run.integrator)
    plan = plan_motion(scenario)
    if member_errors is None:
        member_errors = scenario.errors.packed()[None, :]
    errs = np.ascontiguousarray(np.atleast_2d(np.asarray(member_errors, dtype=float)))
    if errs.shape[1] != N_ERROR_PARAMS:
        raise ValueError(f"member_errors: expected {N_ERROR_PARAMS} columns, got {errs.shape[1]}")
    decim = run.decimation
    if decim < 1:
        raise ValueError("run.output_interval must be a whole multiple >= 1 of run.step")
    E_true, E_comp = earth_vectors(scenario)
    n_steps = int(round(plan.duration / run.step))
    return RunGrid(tab, plan, errs, E_true, E_comp, run.step, decim, n_steps, n_steps // decim + 1)


@dataclass
class DirectStates:
    """Raw states at the output samples.

    Attributes
    ----------
    shared : numpy.ndarray
        (n_out, 18): t [s], truth u (6), h [m], v'_xi, v'_eta [m/s], ideal state (8).
    members : numpy.ndarray
        (members, n_out, 11): real state (u~ 6, V~ 2 [m/s], alpha 3 [rad]).
    plan : MotionPlan
    """

    shared: np.ndarray
    members: np.ndarray
    plan: MotionPlan

    @property
    def t(self) -> np.ndarray:
        return self.shared[:, 0]


def run_direct(scenario: Scenario, member_errors=None, *, progress: Callable[[int, int], None] | None = None,
               parallel: bool | None = None) -> DirectStates:
    """Integrate truth, the ideal computer and one real computer per member.

    Parameters
    ----------
    scenario : Scenario
    member_errors : array_like, optional
        (members, n_err) packed error vectors [SI]; default: the scenario's own errors.
    progress : callable, optional
        Called as ``progress(steps_done, steps_total)`` after every chunk.
    parallel : bool, optional
        Run members on all cores (numba ``prange``); default: when there are several.
        False runs everything on one thread.

    Returns
    -------
    DirectStates
    """
    g = prepare_run(scenario, member_errors)
    tab, plan, errs, E_true, E_comp = g.tab, g.plan, g.errs, g.E_true, g.E_comp
    truth, ideal, real = initial_states(scenario, plan, errs, E_true, E_comp)
    tau, decim, n_steps, n_out = g.tau, g.decim, g.n_steps, g.n_out
    shared = np.empty((n_out, _k.N_SHARED_OUT))
    members = np.empty((errs.shape[0], n_out, _k.N_REAL))
    _k.write_shared_row(shared, 0, 0.0, truth, plan.legs, 0, ideal)
    members[:, 0, :] = real
    ta = np.ascontiguousarray(tab.a)
    tb = np.ascontiguousarray(tab.b)
    tsub = tab.stage_substep
    chunk = min(CHUNK_STEPS, max(n_steps, 1))
    # one member: the fused twin kernel; several: truth and ideal once, members in parallel
    fused = errs.shape[0] == 1
    stage_buf = np.empty((0 if fused else chunk, tab.stages, _k.N_STAGE))
    ileg = np.zeros(1, dtype=np.int64)
    if parallel is None:
        parallel = errs.shape[0] > 1
    threads = numba.get_num_threads()
    numba.set_num_threads(threads if parallel else 1)
    try:
        k0 = 0
        while k0 < n_steps:
            k1 = min(k0 + chunk, n_steps)
            if fused:
                _k.twin_chunk(k0, k1, tau, ta, tb, tsub, tab.substeps, plan.legs, E_true, E_comp, errs[0],
                              truth, ileg, ideal, real[0], shared, members[0], decim)
            else:
                _k.shared_chunk(k0, k1, tau, ta, tb, tsub, tab.substeps, plan.legs, E_true, truth, ileg,
                                ideal, stage_buf, shared, decim)
                if tab.stages == 1:
                    _k.members_chunk_rect(k0, k1, tau, stage_buf, E_comp, errs, real, members, decim)
                else:
                    _k.members_chunk(k0, k1, tau, ta, tb, stage_buf, E_comp, errs, real, members, decim)
            k0 = k1
            if progress is not None:
                progress(k0, n_steps)
    finally:
        numba.set_num_threads(threads)
    return DirectStates(shared, members, plan)


# -- outputs -------------------------------------------------------------------------------
def navigation_outputs(x, h, E):
    """phi, lambda, chi [rad] and v_N, v_E [m/s] of a computer state array (..., >= 8).

    v_N = -omega_E (M + h), v_E = omega_N (N + h) (SYSTEM.md section 3), from the relative
    rates omega' = omega(V) - U u, each computer with its own Earth vector ``E``.
    """
    c1, c2 = x[..., 0:3], x[..., 3:6]
    lat, lon, track = frames.angles_from_columns(c1, c2)
    a, e2, eps, U = E[_k.E_A], E[_k.E_E2], E[_k.E_EPS], E[_k.E_U]
    h = np.broadcast_to(h, x.shape[:-1])
    u11, u21, u31 = (np.ascontiguousarray(x[..., i]) for i in range(3))
    _, irx, iry, irxy = _g.trihedron_inverse_radii(a, e2, eps, u11, u21, u31, np.ascontiguousarray(h))
    wx, wy = _g.relative_rates(irx, iry, irxy, np.ascontiguousarray(x[..., 6]), np.ascontiguousarray(x[..., 7]))
    wpx = wx - U * u11
    wpy = wy - U * u21
    ct, stk = np.cos(track), np.sin(track)
    w_n = wpx * ct + wpy * stk
    w_e = wpx * stk - wpy * ct
    sl = np.sin(lat)
    vn = -w_e * (_g.meridian_radius(a, e2, sl) + h)
    ve = w_n * (_g.prime_vertical_radius(a, e2, sl) + h)
    return lat, lon, track, vn, ve


def output_columns(scenario: Scenario, states: DirectStates, member: int | None = 0) -> dict[str, np.ndarray]:
    """The CSV columns (:data:`COLUMNS`) of one member, engineering units as named.

    With ``member=None`` the error columns of all members at once, shape (members, n_out);
    the navigation and method columns (shared by all members) stay (n_out,).
    """
    E_true, E_comp = earth_vectors(scenario)
    sh = states.shared
    h = sh[:, 7]
    ideal = sh[:, 10:18]
    real = states.members if member is None else states.members[member]
    lat, lon, trk, vn, ve = navigation_outputs(ideal, h, E_true)
    rlat, rlon, rtrk, rvn, rve = navigation_outputs(real, h, E_comp)
    tlat, tlon, ttrk = frames.angles_from_columns(sh[:, 1:4], sh[:, 4:7])
    vx, vy = sh[:, 8], sh[:, 9]
    tvn = vx * np.cos(ttrk) + vy * np.sin(ttrk)
    tve = vx * np.sin(ttrk) - vy * np.cos(ttrk)
    ell = true_earth(scenario)
    sl = np.sin(lat)
    m_r = _g.meridian_radius(ell.a, ell.e2, sl) + h
    n_r = (_g.prime_vertical_radius(ell.a, ell.e2, sl) + h) * np.cos(lat)
    dlat = rlat - lat
    dlon = frames.wrap_pi(rlon - lon)
    cols = {
        "t_s": sh[:, 0],
        "lat_deg": lat * RAD2DEG,
        "lon_deg": lon * RAD2DEG,
        "track_deg": np.mod(trk * RAD2DEG, 360.0),
        "alt_m": h,
        "vn_mps": vn,
        "ve_mps": ve,
        "err_lat_arcmin": dlat * RAD2ARCMIN,
        "err_lon_arcmin": dlon * RAD2ARCMIN,
        "err_north_m": dlat * m_r,
        "err_east_m": dlon * n_r,
        "err_track_arcmin": frames.wrap_pi(rtrk - trk) * RAD2ARCMIN,
        "err_vn_mps": rvn - vn,
        "err_ve_mps": rve - ve,
        "alpha_x_arcmin": real[..., 8] * RAD2ARCMIN,
        "alpha_y_arcmin": real[..., 9] * RAD2ARCMIN,
        "alpha_z_arcmin": real[..., 10] * RAD2ARCMIN,
        "method_north_m": (lat - tlat) * m_r,
        "method_east_m": frames.wrap_pi(lon - tlon) * n_r,
        "method_vn_mps": vn - tvn,
        "method_ve_mps": ve - tve,
    }
    return cols


@dataclass
class Result:
    """The result of one direct simulation.

    Attributes
    ----------
    scenario : Scenario
        The scenario as run (SI).
    columns : dict of str to numpy.ndarray
        Time series at the output samples, keys :data:`COLUMNS` (units in the names:
        ``_deg``, ``_arcmin``, ``_m``, ``_mps``, ``_s``).
    states : DirectStates
        Raw states (truth, ideal, real) for analysis.
    """

    scenario: Scenario
    columns: dict
    states: DirectStates
    #: the alignment run before navigation (``[alignment]``), else None
    alignment: object = None

    @property
    def t_s(self) -> np.ndarray:
        """Output times [s]."""
        return self.columns["t_s"]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def summary(self) -> dict:
        """``{"final": {col: v}, "max_abs": {col: v}}`` over the error and method columns."""
        names = ERROR_COLUMNS + METHOD_COLUMNS
        return {
            "final": {n: float(self.columns[n][-1]) for n in names},
            "max_abs": {n: float(np.max(np.abs(self.columns[n]))) for n in names},
        }

    def to_pandas(self):
        """The time series as a :class:`pandas.DataFrame` (pandas must be installed)."""
        try:
            import pandas as pd
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise ImportError("Result.to_pandas() needs pandas: python3 -m pip install pandas") from exc
        return pd.DataFrame({k: np.asarray(v) for k, v in self.columns.items()})

    def plot(self, outdir=None):
        """Plot position, velocity and platform-angle errors; save PNGs into ``outdir``.

        Returns the list of matplotlib figures (and writes ``outdir/*.png`` when given).
        """
        from inslab import plot

        return plot.plot_errors(self, outdir)


def simulate(scenario, *, progress: Callable[[int, int], None] | None = None) -> Result:
    """Run the direct simulation of a scenario.

    Parameters
    ----------
    scenario : Scenario, dict, str or Path
        A scenario, or anything :func:`inslab.load_scenario` accepts.
    progress : callable, optional
        ``progress(steps_done, steps_total)`` after every chunk of steps.

    Returns
    -------
    Result
        With an ``[alignment]`` in the scenario, the platform is aligned first
        (:mod:`inslab.alignment`) and ``Result.alignment`` holds that run; the navigation's
        initial tilt and azimuth are the alignment's final platform angles.
    """
    if not isinstance(scenario, Scenario):
        from inslab.config import load_scenario

        scenario = load_scenario(scenario)
    alignment = None
    if scenario.alignment is not None:  # align first; navigation starts from its end state
        from inslab.alignment.handoff import align_for_navigation

        scenario, alignment = align_for_navigation(scenario)
    states = run_direct(scenario, progress=progress)
    if scenario.run.duration is None:
        scenario = scenario.replace(run=_with_duration(scenario, states.plan.duration))
    return Result(scenario, output_columns(scenario, states), states, alignment)


def _with_duration(scenario, duration):
    from dataclasses import replace

    return replace(scenario.run, duration=duration)
