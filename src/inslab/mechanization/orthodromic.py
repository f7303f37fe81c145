"""The system of the laboratory manual: a platform INS following the orthodromic trihedron.

Its contract (:class:`inslab.mechanization.contract.System`) implementation: the state
layouts, the initial states from a scenario (factors 1-4), the kernels that advance it
(:mod:`inslab._kernels.twin`; NumPy twin :mod:`inslab.mechanization.numpy_twin`) and the
output columns. Equations: docs/specification.md §3-§4 and docs/model.md.

State layouts
-------------
ideal (8): u11 u21 u31 u12 u22 u32, V_xi, V_eta [m/s];
real (11): the same + alpha_x, alpha_y, alpha_z [rad] (small-angle platform model);
real (12) with ``[model] platform = "exact"``: the same 8 + the unit quaternion q0..q3 of the
platform relative to the trihedron (:mod:`inslab._kernels.exact_platform`); the initial
platform angles (factors 1, 2) are then its rotation vector, and the ``alpha_*`` output
columns are the rotation vector of q (equal to the small angles to first order).
"""
from __future__ import annotations

import numpy as np

from inslab import _kernels, frames
from inslab._kernels import aot as _aot
from inslab._kernels import exact_platform as _kx
from inslab._kernels import geodesy as _g
from inslab._kernels import twin as _k
from inslab.errors import flat_index
from inslab.mechanization.common import (
    CHUNK_STEPS,
    RAD2ARCMIN,
    RAD2DEG,
    DirectStates,
    earth_vectors,
    initial_velocity,
    true_earth,
)
from inslab.mechanization.contract import COLUMNS, ERROR_COLUMNS, System
from inslab.motion import MotionPlan
from inslab.scenario import Scenario

__all__ = ["OrthodromicSystem", "SYSTEM", "initial_states", "navigation_outputs", "output_columns"]

IDEAL_STATE = ("u11", "u21", "u31", "u12", "u22", "u32", "V_xi_mps", "V_eta_mps")
REAL_STATE_SMALL = IDEAL_STATE + ("alpha_x_rad", "alpha_y_rad", "alpha_z_rad")
REAL_STATE_EXACT = IDEAL_STATE + ("q0", "q1", "q2", "q3")


def _columns12(lat, lon, track):
    u = frames.mat_tg(lat, lon, track)
    return np.concatenate([u[:, 0], u[:, 1]])


def _earth_rotation_velocity(u6, h, E):
    re, _, _, _ = _g.trihedron_inverse_radii(E[_k.E_A], E[_k.E_E2], E[_k.E_EPS], u6[0], u6[1], u6[2], h)
    U = E[_k.E_U]
    return U * re * u6[1], -U * re * u6[0]


def initial_states(scenario: Scenario, plan: MotionPlan, errors: np.ndarray, E_true, E_comp):
    """Truth (6), ideal (8) and real (members, 11) states at t = 0 (docs/model.md), the
    small-angle layout (alpha in rad).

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


def navigation_outputs(x, h, E):
    """phi, lambda, chi [rad] and v_N, v_E [m/s] of a computer state array (..., >= 8).

    v_N = -omega_E (M + h), v_E = omega_N (N + h) (docs/specification.md §3), from the relative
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


def output_columns(scenario: Scenario, states: DirectStates, member: int | None = 0,
                   alpha: np.ndarray | None = None, backend: str = "kernel") -> dict[str, np.ndarray]:
    """The CSV columns (:data:`inslab.mechanization.contract.COLUMNS`) of one member,
    engineering units as named.

    With ``member=None`` the error columns of all members at once, shape (members, n_out);
    the navigation and method columns (shared by all members) stay (n_out,). ``alpha``
    (..., 3) [rad] overrides the platform angles (the exact platform model's rotation vector).
    ``backend``: the members' error columns by the numba kernel
    (:func:`inslab._kernels.columns.error_columns`, default) or by its NumPy twin ``"numpy"``
    (:data:`ERROR_COLUMN_BACKENDS`).
    """
    E_true, E_comp = earth_vectors(scenario)
    sh = states.shared
    h = sh[:, 7]
    ideal = sh[:, 10:18]
    lat, lon, trk, vn, ve = navigation_outputs(ideal, h, E_true)
    tlat, tlon, ttrk = frames.angles_from_columns(sh[:, 1:4], sh[:, 4:7])
    vx, vy = sh[:, 8], sh[:, 9]
    tvn = vx * np.cos(ttrk) + vy * np.sin(ttrk)
    tve = vx * np.sin(ttrk) - vy * np.cos(ttrk)
    ell = true_earth(scenario)
    sl = np.sin(lat)
    m_r = _g.meridian_radius(ell.a, ell.e2, sl) + h
    n_r = (_g.prime_vertical_radius(ell.a, ell.e2, sl) + h) * np.cos(lat)
    errors = ERROR_COLUMN_BACKENDS[backend](states, member, alpha, E_true, E_comp, h, (lat, lon, trk, vn, ve),
                                            m_r, n_r)
    cols = {
        "t_s": sh[:, 0],
        "lat_deg": lat * RAD2DEG,
        "lon_deg": lon * RAD2DEG,
        "track_deg": np.mod(trk * RAD2DEG, 360.0),
        "alt_m": h,
        "vn_mps": vn,
        "ve_mps": ve,
        **errors,
        "method_north_m": (lat - tlat) * m_r,
        "method_east_m": frames.wrap_pi(lon - tlon) * n_r,
        "method_vn_mps": vn - tvn,
        "method_ve_mps": ve - tve,
    }
    return cols


def _error_columns_numpy(states, member, alpha, E_true, E_comp, h, nav, m_r, n_r):
    """The error columns by NumPy (the twin of :func:`_error_columns_kernel`)."""
    lat, lon, trk, vn, ve = nav
    real = states.members if member is None else states.members[member]
    if alpha is None:
        alpha = real[..., 8:11]
    rlat, rlon, rtrk, rvn, rve = navigation_outputs(real, h, E_comp)
    dlat = rlat - lat
    dlon = frames.wrap_pi(rlon - lon)
    return {
        "err_lat_arcmin": dlat * RAD2ARCMIN,
        "err_lon_arcmin": dlon * RAD2ARCMIN,
        "err_north_m": dlat * m_r,
        "err_east_m": dlon * n_r,
        "err_track_arcmin": frames.wrap_pi(rtrk - trk) * RAD2ARCMIN,
        "err_vn_mps": rvn - vn,
        "err_ve_mps": rve - ve,
        "alpha_x_arcmin": alpha[..., 0] * RAD2ARCMIN,
        "alpha_y_arcmin": alpha[..., 1] * RAD2ARCMIN,
        "alpha_z_arcmin": alpha[..., 2] * RAD2ARCMIN,
    }


def _error_columns_kernel(states, member, alpha, E_true, E_comp, h, nav, m_r, n_r):
    """The error columns by :func:`inslab._kernels.columns.error_columns` (all members in
    parallel, one pass over their states; the ideal's navigation outputs recomputed there by
    the same code as the members', ``nav`` unused); views of one (members, 10, n_out) buffer."""
    from inslab._kernels import columns as _kc

    real = states.members if member is None else states.members[member:member + 1]
    real = np.ascontiguousarray(real)
    if alpha is None:
        a_src, a_off = real, 8
    else:
        a_src = np.ascontiguousarray(np.reshape(alpha, real.shape[:2] + (3,)), dtype=float)
        a_off = 0
    out = np.empty((real.shape[0], _kc.N_ERROR_COLUMNS, real.shape[1]))
    ideal = np.ascontiguousarray(states.shared[None, :, 10:18])
    # one member: the ahead-of-time module's (serial) kernel when built; several: numba's parallel one
    kernel = _aot.kernel("error_columns") if real.shape[0] == 1 else _kc.error_columns
    kernel(E_true, E_comp, np.ascontiguousarray(h), ideal, np.ascontiguousarray(m_r),
           np.ascontiguousarray(n_r), real, a_src, a_off, out)
    if member is not None:
        out = out[0]
        return {name: out[c] for c, name in enumerate(ERROR_COLUMNS)}
    return {name: out[:, c] for c, name in enumerate(ERROR_COLUMNS)}


#: how the members' error columns are computed: the numba kernel, or its NumPy twin
ERROR_COLUMN_BACKENDS = {"kernel": _error_columns_kernel, "numpy": _error_columns_numpy}


def _small_angle_stepper(grid, truth, ideal, real, shared, members, parallel, noise):
    tab, plan, errs = grid.tab, grid.plan, grid.errs
    ta = np.ascontiguousarray(tab.a)
    tb = np.ascontiguousarray(tab.b)
    tsub = tab.stage_substep
    chunk = min(CHUNK_STEPS, max(grid.n_steps, 1))
    # one member: the fused twin kernel; several (or noise on): truth and ideal once, members
    # in parallel
    noise_p, noise_keys, noise_state = noise
    fused = errs.shape[0] == 1 and not noise_p.size
    stage_buf = np.empty((0 if fused else chunk, tab.stages, _k.N_STAGE))
    ileg = np.zeros(1, dtype=np.int64)
    tau, decim, E_true, E_comp = grid.tau, grid.decim, grid.E_true, grid.E_comp

    # the rectangle scheme has its own (smaller, faster; ahead-of-time compiled when built)
    # single-member kernel with the arguments of twin_chunk
    if fused:
        kernels = [_aot.kernel("twin_chunk_rect") if tab.stages == 1 else _k.twin_chunk]
    else:
        kernels = [_k.shared_chunk, _k.members_chunk_rect if tab.stages == 1 else _k.members_chunk]
    # one member: its error columns' kernel too (the ahead-of-time module's, else compiled)
    _kernels.compile_notice(kernels + ([_aot.kernel("error_columns")] if errs.shape[0] == 1 else []))

    def advance(k0, k1):
        if fused:
            kernels[0](k0, k1, tau, ta, tb, tsub, tab.substeps, plan.legs, E_true, E_comp, errs[0],
                       truth, ileg, ideal, real[0], shared, members[0], decim)
            return
        _k.shared_chunk(k0, k1, tau, ta, tb, tsub, tab.substeps, plan.legs, E_true, truth, ileg,
                        ideal, stage_buf, shared, decim)
        if tab.stages == 1:
            _k.members_chunk_rect(k0, k1, tau, stage_buf, E_comp, errs, real, members, decim,
                                  noise_p, noise_keys, noise_state)
        else:
            _k.members_chunk(k0, k1, tau, ta, tb, stage_buf, E_comp, errs, real, members, decim,
                             noise_p, noise_keys, noise_state)

    return advance


def _exact_stepper(grid, truth, ideal, real, shared, members, parallel, noise):
    """Truth and the ideal computer by twin's shared kernel, the members by the exact-platform
    kernel (one path for any number of members; no noise terms)."""
    if noise[0].size:
        raise ValueError('[noise] needs model.platform = "small_angle" (the exact platform kernel has no noise terms)')
    tab, plan, errs = grid.tab, grid.plan, grid.errs
    ta = np.ascontiguousarray(tab.a)
    tb = np.ascontiguousarray(tab.b)
    tsub = tab.stage_substep
    chunk = min(CHUNK_STEPS, max(grid.n_steps, 1))
    stage_buf = np.empty((chunk, tab.stages, _k.N_STAGE))
    ileg = np.zeros(1, dtype=np.int64)
    tau, decim = grid.tau, grid.decim
    _kernels.compile_notice([_k.shared_chunk, _kx.exact_members_chunk])

    def advance(k0, k1):
        _k.shared_chunk(k0, k1, tau, ta, tb, tsub, tab.substeps, plan.legs, grid.E_true, truth, ileg,
                        ideal, stage_buf, shared, decim)
        _kx.exact_members_chunk(k0, k1, tau, ta, tb, stage_buf, grid.E_comp, errs, real, members, decim)

    return advance


class OrthodromicSystem(System):
    """The manual's system: orthodromic trihedron, azimuth command U sin(phi) only."""

    name = "orthodromic"
    title = "platform INS with an orthodromic trihedron (the laboratory manual's system)"
    title_ru = "платформенная ИНС с ортодромическим сопровождающим трёхгранником"
    ideal_state = IDEAL_STATE
    columns = COLUMNS
    column_notes = {}
    platform_models = ("small_angle", "exact")

    def real_state(self, scenario):
        return REAL_STATE_EXACT if scenario.model.platform == "exact" else REAL_STATE_SMALL

    def initial_states(self, scenario, grid):
        truth, ideal, real = initial_states(scenario, grid.plan, grid.errs, grid.E_true, grid.E_comp)
        if scenario.model.platform == "exact":
            q = _kx.quaternion_from_rotation_vector(real[:, 8:11])
            real = np.ascontiguousarray(np.concatenate([real[:, :8], q], axis=1))
        return truth, ideal, real

    def stepper(self, scenario, grid, truth, ideal, real, shared, members, *, parallel, noise=None):
        if noise is None:
            from inslab.noise import run_noise

            noise = run_noise(scenario, grid.tau, grid.errs.shape[0])
        if scenario.model.platform == "exact":
            return _exact_stepper(grid, truth, ideal, real, shared, members, parallel, noise)
        return _small_angle_stepper(grid, truth, ideal, real, shared, members, parallel, noise)

    def output_columns(self, scenario, states, member=0):
        alpha = None
        if states.members.shape[-1] == _kx.N_EXACT:
            real = states.members if member is None else states.members[member]
            alpha = _kx.rotation_vector_from_quaternion(real[..., 8:12])
        return output_columns(scenario, states, member, alpha)


#: the registered instance
SYSTEM = OrthodromicSystem()
