"""Plain NumPy twin of the exact platform model, and an independent continuous reference.

The platform's orientation is carried here as a direction-cosine matrix C_PT (trihedron ->
platform components), integrated by the run's Runge-Kutta tableau as nine numbers and
re-orthonormalised after every step by SciPy (:class:`scipy.spatial.transform.Rotation`,
the nearest rotation), where the kernel (:mod:`inslab._kernels.exact_platform`) carries a
quaternion; the platform angles come back through SciPy's ``as_rotvec``. Nothing of
:mod:`inslab._kernels` is used: the truth and the computer's navigation equations are those of
the NumPy twin :mod:`inslab.mechanization.numpy_twin` (its ``_computer_rhs`` with zero small
angles and the exactly rotated specific force).

Equations (docs/model.md, "Exact platform model")::

    measured specific force   f = C_PT a
    platform rate (P axes)    w = (1 + k_c) omega~ + omega_dr - C_PT omega
    kinematics                dC_PT/dt = -[w x] C_PT

:func:`run_exact_twin` mirrors the kernel step by step (a few thousand steps);
:func:`reference_at_rest` integrates the same continuous equations of a parked vehicle with
SciPy's adaptive DOP853 (no fixed step at all) over hours, the nonlinear reference of the tests.
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from inslab.earth import EARTH_RATE
from inslab.mechanization.numpy_twin import (
    TwinStates,
    _computer_rhs,
    _ComputerParams,
    _Gravity,
    _Legs,
    _prime_vertical,
    _Truth,
    computer_params,
    cosines_from_angles,
    step_grid,
)

__all__ = ["run_exact_twin", "reference_at_rest", "platform_angles"]


def _skew(w):
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _real_exact_rhs(p: _ComputerParams, xr, acc, h, hdot, omega_ideal):
    """Derivative of (u~ 6, V~ 2, C_PT 9 row-major) given the ideal absolute rate."""
    C = xr[8:17].reshape(3, 3)
    f = C @ np.asarray(acc)
    du, dV, omega_t = _computer_rhs(p, xr[0:6], xr[6:8], np.zeros(3), tuple(f), h, hdot)
    w = (1.0 + np.asarray(p.kc)) * omega_t + np.asarray(p.drift) - C @ omega_ideal
    dC = -_skew(w) @ C
    return np.concatenate([du, dV, dC.ravel()])


def _ideal_rhs(p, x, acc, h, hdot):
    du, dV, omega = _computer_rhs(p, x[0:6], x[6:8], np.zeros(3), acc, h, hdot)
    return np.concatenate([du, dV]), omega


def platform_angles(C_pt) -> np.ndarray:
    """Rotation vectors (..., 3) [rad] of the platform relative to the trihedron from C_PT
    (..., 3, 3): the rotation taking trihedron to platform axes is C_TP = C_PT^T."""
    C = np.asarray(C_pt).reshape(-1, 3, 3)
    return Rotation.from_matrix(np.transpose(C, (0, 2, 1))).as_rotvec().reshape(np.shape(C_pt)[:-2] + (3,))


def _initial(scenario, ideal_p, real_p, m0, track):
    st = scenario.start
    err = scenario.errors
    U = EARTH_RATE
    h0 = m0.h
    u_true = cosines_from_angles(st.latitude, st.longitude, track)
    r_e0 = _prime_vertical(ideal_p.a, ideal_p.e2, u_true[2]) + h0
    x = np.concatenate([u_true, [m0.v_xi + U * r_e0 * u_true[1], m0.v_eta - U * r_e0 * u_true[0]]])
    ur = cosines_from_angles(st.latitude + err.position[0], st.longitude + err.position[1], track + err.track_input)
    rr_e0 = _prime_vertical(real_p.a, real_p.e2, ur[2]) + h0
    C0 = Rotation.from_rotvec([err.tilt[0], err.tilt[1], err.azimuth]).as_matrix().T
    xr = np.concatenate([ur, [m0.v_xi + U * rr_e0 * ur[1] + err.velocity[0],
                              m0.v_eta - U * rr_e0 * ur[0] + err.velocity[1]], C0.ravel()])
    return u_true, x, xr


def run_exact_twin(scenario, legs: dict, n_steps: int | None = None) -> TwinStates:
    """Direct modelling with the exact platform, step by step (``scenario.start.track`` and
    ``legs`` as for :func:`inslab.mechanization.numpy_twin.run_twin`).

    Returns a :class:`~inslab.mechanization.numpy_twin.TwinStates` whose ``real`` is
    (n_out, 11): u~ (6), V~ (2) and the platform's rotation vector (3) [rad].
    """
    tau, dec, n_steps, tab, n_sub, sub_index = step_grid(scenario, n_steps)
    true_ell, ideal_p, real_p = computer_params(scenario)
    motion = _Legs(legs)
    truth = _Truth(true_ell, _Gravity(true_ell, scenario.earth.gravity), motion)
    u_true, x, xr = _initial(scenario, ideal_p, real_p, motion(0.0), scenario.start.track)
    rows = range(0, n_steps + 1, dec)
    n_out = len(rows)
    res = TwinStates(t=np.empty(n_out), truth_u=np.empty((n_out, 6)), truth_h=np.empty(n_out),
                     truth_v=np.empty((n_out, 2)), ideal=np.empty((n_out, 8)), real=np.empty((n_out, 11)))

    def record(row, k):
        mk = motion(k * tau)
        res.t[row] = k * tau
        res.truth_u[row] = u_true
        res.truth_h[row] = mk.h
        res.truth_v[row] = (mk.v_xi, mk.v_eta)
        res.ideal[row] = x
        res.real[row, :8] = xr[:8]
        res.real[row, 8:] = platform_angles(xr[8:17].reshape(3, 3))

    record(0, 0)
    row = 1
    for k in range(n_steps):
        motion.pinned = motion.index((k + 0.5) * tau)
        u_grid = [u_true]
        for j in range(n_sub):
            u_grid.append(truth.rk4_step(u_grid[-1], (k + j / n_sub) * tau, tau / n_sub))
        K, Kr = [], []
        for i in range(tab.n_stages):
            xs = x + tau * sum((aij * K[j] for j, aij in enumerate(tab.a[i])), np.zeros_like(x))
            xrs = xr + tau * sum((aij * Kr[j] for j, aij in enumerate(tab.a[i])), np.zeros_like(xr))
            ti = (k + tab.c[i]) * tau
            mi = motion(ti)
            acc = truth.accelerations(u_grid[sub_index[i]], ti)
            kx, omega = _ideal_rhs(ideal_p, xs, acc, mi.h, mi.hdot)
            K.append(kx)
            Kr.append(_real_exact_rhs(real_p, xrs, acc, mi.h, mi.hdot, omega))
        x = x + tau * sum(bi * Ki for bi, Ki in zip(tab.b, K))
        xr = xr + tau * sum(bi * Ki for bi, Ki in zip(tab.b, Kr))
        # the nearest rotation to the integrated matrix (SciPy: Markley's method)
        xr[8:17] = Rotation.from_matrix(xr[8:17].reshape(3, 3).T).as_matrix().T.ravel()
        u_true = u_grid[-1]
        motion.pinned = None
        if (k + 1) % dec == 0:
            record(row, k + 1)
            row += 1
    return res


def reference_at_rest(scenario, t_out, *, rtol: float = 1e-11) -> dict:
    """The exact-platform real computer of a parked vehicle (``scenario.motion`` parked, the
    truth constant), integrated by SciPy's adaptive DOP853 at tolerance ``rtol``.

    At rest the ideal computer is an equilibrium (its state is the truth's), so it is not
    integrated. Returns ``{"t": (n,), "ideal": (8,), "real": (n, 8), "alpha": (n, 3)}``.
    """
    true_ell, ideal_p, real_p = computer_params(scenario)
    zero = {k: np.zeros(1) for k in ("t0", "s0", "sdot", "th0", "thdot", "hdot")}
    motion = _Legs(dict(zero, h0=np.array([scenario.start.altitude])))
    truth = _Truth(true_ell, _Gravity(true_ell, scenario.earth.gravity), motion)
    m0 = motion(0.0)
    u_true, x, xr0 = _initial(scenario, ideal_p, real_p, m0, scenario.start.track)
    acc = truth.accelerations(u_true, 0.0)
    _, omega = _ideal_rhs(ideal_p, x, acc, m0.h, 0.0)

    def f(_t, y):
        return _real_exact_rhs(real_p, y, acc, m0.h, 0.0, omega)

    sol = solve_ivp(f, (0.0, float(t_out[-1])), xr0, method="DOP853", t_eval=t_out, rtol=rtol,
                    atol=rtol * 1e-3)
    if not sol.success:  # pragma: no cover - a numerical failure says so
        raise RuntimeError(f"reference_at_rest: solve_ivp failed: {sol.message}")
    Y = sol.y.T
    C = Y[:, 8:17].reshape(-1, 3, 3)
    return {"t": sol.t, "ideal": x, "real": Y[:, :8], "alpha": platform_angles(C)}
