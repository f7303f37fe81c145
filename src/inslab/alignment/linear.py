"""The state-space (linear) model of each alignment stage, from the error equations
(docs/alignment.md, "Linear model").

State x = (alpha_x, alpha_y, alpha_z [rad], v_x, v_y [m/s], w_x, w_y [m], i_z [rad]);
dx/dt = A x + b with A and the constant forcing b built here entry by entry from the stage's
member parameters and factors (no sway: it is a time-varying input). The small-angle model is
this system exactly; the exact model agrees to second order in the angles.
"""
from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from inslab.alignment import _kernel as K
from inslab.errors import FACTOR_OFFSET

N = 8


def system(P, err) -> tuple[np.ndarray, np.ndarray]:
    """(A (8, 8), b (8,)) of one member: ``P`` its parameter row (N_P), ``err`` its factors."""
    o = FACTOR_OFFSET
    d = err[o["gyro_drift"]:o["gyro_drift"] + 3]
    da = err[o["accel_bias"]:o["accel_bias"] + 2]
    b1 = err[o["integrator1_offset"]:o["integrator1_offset"] + 2]
    ks = err[o["accel_scale"]:o["accel_scale"] + 2]
    k1 = err[o["integrator1_gain"]:o["integrator1_gain"] + 2]
    kc = err[o["correction_gain"]:o["correction_gain"] + 3]
    g = P[K.P_G]
    om = P[K.P_W:K.P_W + 3]
    omc = P[K.P_WC:K.P_WC + 3]
    K1, K2, K3, K4, K5 = P[K.P_K:K.P_K + 5]
    se, ce = P[K.P_SE], P[K.P_CE]
    A = np.zeros((N, N))
    # corrections c = C x (rows x, y, z) on the loop states
    C = np.zeros((3, N))
    C[0, 4], C[0, 6] = -K2, -K3          # c_x = -(K2 v_y + K3 w_y)
    C[1, 3], C[1, 5] = K2, K3            # c_y = K2 v_x + K3 w_x
    sE = se * C[0] - ce * C[1]           # east signal
    C[2] = -K4 * sE
    C[2, 7] += -K5                       # c_z = -K4 s_E - K5 i_z
    # platform: dalpha = (1 + kc) o (omega~ + c) + d - omega - omega x alpha
    A[0:3] = (1.0 + kc)[:, None] * C
    Wx = np.array([[0.0, -om[2], om[1]], [om[2], 0.0, -om[0]], [-om[1], om[0], 0.0]])
    A[0:3, 0:3] -= Wx
    b = np.zeros(N)
    b[0:3] = (1.0 + kc) * omc + d - om
    # velocity integrators: dv_x = (1 + k1)((1 + ks)(-g alpha_y) + da + b1) - K1 v_x, likewise y with +g alpha_x
    A[3, 1] = -(1.0 + k1[0]) * (1.0 + ks[0]) * g
    A[4, 0] = (1.0 + k1[1]) * (1.0 + ks[1]) * g
    A[3, 3] = -K1
    A[4, 4] = -K1
    b[3] = (1.0 + k1[0]) * (da[0] + b1[0])
    b[4] = (1.0 + k1[1]) * (da[1] + b1[1])
    A[5, 3] = 1.0
    A[6, 4] = 1.0
    if K4 != 0.0 or K5 != 0.0:  # the azimuth integrator runs only with the azimuth loop closed
        A[7] = sE
    return A, b


def poles(P) -> np.ndarray:
    """Eigenvalues [1/s] of the stage's A (factor-free)."""
    from inslab.errors import N_ERROR_PARAMS

    return np.linalg.eigvals(system(P, np.zeros(N_ERROR_PARAMS))[0])


def steady_state(P, err) -> np.ndarray:
    """x with dx/dt = 0 (gyrocompass stages; a levelling stage leaves alpha_z free: singular A)."""
    A, b = system(P, err)
    return np.linalg.solve(A, -b)


def propagate(P, err, x0, dt: float, n: int) -> np.ndarray:
    """x at t = k dt, k = 0..n (n + 1, 8): exp of the augmented matrix [[A, b], [0, 0]]."""
    A, b = system(P, err)
    M = np.zeros((N + 1, N + 1))
    M[:N, :N] = A
    M[:N, N] = b
    Phi = expm(M * dt)
    out = np.empty((n + 1, N))
    z = np.concatenate([np.asarray(x0, dtype=float), [1.0]])
    out[0] = z[:N]
    for k in range(n):
        z = Phi @ z
        out[k + 1] = z[:N]
    return out


def corrections_matrix(P) -> np.ndarray:
    """C (4, 8): the corrections c_x, c_y, c_z and the east signal s_E as rows, c = C x."""
    K1, K2, K3, K4, K5 = P[K.P_K:K.P_K + 5]
    C = np.zeros((4, N))
    C[0, 4], C[0, 6] = -K2, -K3
    C[1, 3], C[1, 5] = K2, K3
    C[3] = P[K.P_SE] * C[0] - P[K.P_CE] * C[1]
    C[2] = -K4 * C[3]
    C[2, 7] -= K5
    return C


def bumpless_map(x, P_old, P_new) -> np.ndarray:
    """The state after a stage change with the horizontal corrections kept and a newly engaged
    azimuth loop starting from c_z = 0 (the linear form of :func:`inslab.alignment._kernel.bumpless`)."""
    x = np.array(x, dtype=float)
    c_old = corrections_matrix(P_old) @ x
    K2, K3, K4, K5 = P_new[K.P_K + 1:K.P_K + 5]
    if K3 != 0.0:
        x[5] = (c_old[1] - K2 * x[3]) / K3
        x[6] = (-c_old[0] - K2 * x[4]) / K3
    else:
        x[3] = c_old[1] / K2
        x[4] = -c_old[0] / K2
    if P_old[K.P_K + 3] == 0.0 and P_old[K.P_K + 4] == 0.0 and K5 != 0.0:
        x[7] = 0.0
        x[7] = -K4 * (corrections_matrix(P_new) @ x)[3] / K5
    return x


def linear_run(run, errs, initial, turn_error=0.0, member: int = 0):
    """The linear model of a whole mode for one member of a :class:`~inslab.alignment.run.MemberRun`
    (same stages, parameters, output grid, turn and double-gyrocompassing correction).

    Returns (t_s (n_out,), x (n_out, 8)).
    """
    errs = np.atleast_2d(errs)
    rows = []
    x = np.zeros(N)
    x[0:3] = initial
    rows.append(x.copy())
    turned = False
    az1 = None
    prev = None
    for rec in run.stages:
        if prev is not None:
            x = bumpless_map(x, prev.P[member], rec.P[member])
        prev = rec
        a, b_ = rec.rows
        m = b_ - a
        dt = (rec.t1 - rec.t0) / m
        e = errs[member].copy()
        if turned and run.drift_change is not None:
            e[FACTOR_OFFSET["gyro_drift"]:FACTOR_OFFSET["gyro_drift"] + 3] += run.drift_change[member]
        xs = propagate(rec.P[member], e, x, dt, m)
        rows.extend(xs[1:])
        x = xs[-1].copy()
        if rec.turn_after:
            az1 = x[2]
            x[0], x[1] = -x[0], -x[1]
            turned = True
    if run.double is not None:
        D = az1 - x[2] + turn_error
        x[2] += 0.5 * D
        rows.append(x.copy())
    return run.t_s, np.array(rows)
