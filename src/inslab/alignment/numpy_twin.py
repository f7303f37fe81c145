"""Plain NumPy twin of :mod:`inslab.alignment._kernel` (the test oracle).

Written independently of the kernel from docs/alignment.md, vectorised over members: the exact
platform is a rotation matrix R (platform -> reference axes) integrated with
dR/dt = R [omega_p x] - [omega x] R and re-orthonormalised by its polar factor (SVD) after every
step (the kernel integrates a quaternion); the small-angle platform is
dalpha/dt = omega_p - omega - omega x alpha in vector form. Sensed specific force f_p = R^T f.
"""
from __future__ import annotations

import numpy as np

from inslab.errors import FACTOR_OFFSET


def _skew(v):
    z = np.zeros(v.shape[:-1])
    return np.stack([np.stack([z, -v[..., 2], v[..., 1]], -1),
                     np.stack([v[..., 2], z, -v[..., 0]], -1),
                     np.stack([-v[..., 1], v[..., 0], z], -1)], -2)


def _factors(err):
    o = FACTOR_OFFSET
    return dict(drift=err[:, o["gyro_drift"]:o["gyro_drift"] + 3],
                bias=err[:, o["accel_bias"]:o["accel_bias"] + 2],
                b1=err[:, o["integrator1_offset"]:o["integrator1_offset"] + 2],
                ks=err[:, o["accel_scale"]:o["accel_scale"] + 2],
                k1=err[:, o["integrator1_gain"]:o["integrator1_gain"] + 2],
                kc=err[:, o["correction_gain"]:o["correction_gain"] + 3])


def corrections(loops, P):
    """(c (members, 3) [rad/s], s_E (members,)) from the loop states (members, 5) [v_x, v_y, w_x, w_y, i_z]."""
    K = P[:, 9:14]
    v = loops[:, 0:2]
    w = loops[:, 2:4]
    lev = K[:, 1:2] * v + K[:, 2:3] * w          # per accelerometer channel x, y
    c_xy = np.stack([-lev[:, 1], lev[:, 0]], -1)  # y accel torques x (negative), x accel torques y
    s_e = P[:, 7] * c_xy[:, 0] - P[:, 8] * c_xy[:, 1]
    c_z = -K[:, 3] * s_e - K[:, 4] * loops[:, 4]
    return np.column_stack([c_xy, c_z]), s_e


def _deriv(exact, att, loops, t, P, F):
    n = P.shape[0]
    f = np.stack([P[:, 14] * np.sin(P[:, 16] * t), P[:, 15] * np.cos(P[:, 16] * t), P[:, 0]], -1)
    if exact:
        f_p = np.einsum("mji,mj->mi", att, f)
    else:
        f_p = f - np.cross(att, f)
    meas = (1.0 + F["ks"]) * f_p[:, :2] + F["bias"]
    K1 = P[:, 9:10]
    dv = (1.0 + F["k1"]) * (meas + F["b1"]) - K1 * loops[:, 0:2]
    c, s_e = corrections(loops, P)
    az_on = (P[:, 12] != 0.0) | (P[:, 13] != 0.0)
    d_loops = np.column_stack([dv, loops[:, 0:2], np.where(az_on, s_e, 0.0)])
    w_p = (1.0 + F["kc"]) * (P[:, 4:7] + c) + F["drift"]
    om = P[:, 1:4]
    if exact:
        d_att = att @ _skew(w_p) - _skew(om) @ att
    else:
        d_att = w_p - om - np.cross(om, att)
    assert d_loops.shape == (n, 5)
    return d_att, d_loops


def _orthonormal(R):
    u, _, vt = np.linalg.svd(R)
    return u @ vt


def run_stage(exact, att, loops, P, err, t0, tau, n_steps, decim, noise_terms=None):
    """Advance ``att`` ((members, 3, 3) R, or (members, 3) alpha) and ``loops`` (members, 5)
    by ``n_steps`` RK4 steps; returns them and the list of (att, loops) every ``decim`` steps.
    ``noise_terms`` (members, n_steps, 5): the random gyro drifts [rad/s] and accelerometer
    biases [m/s^2] held during each step, on top of the constants (:func:`inslab.noise.sequence`)."""
    F0 = _factors(np.atleast_2d(err))
    F = F0
    rec = []
    for k in range(n_steps):
        t = t0 + k * tau
        if noise_terms is not None:
            F = dict(F0, drift=F0["drift"] + noise_terms[:, k, 0:3], bias=F0["bias"] + noise_terms[:, k, 3:5])
        a1, l1 = _deriv(exact, att, loops, t, P, F)
        a2, l2 = _deriv(exact, att + 0.5 * tau * a1, loops + 0.5 * tau * l1, t + 0.5 * tau, P, F)
        a3, l3 = _deriv(exact, att + 0.5 * tau * a2, loops + 0.5 * tau * l2, t + 0.5 * tau, P, F)
        a4, l4 = _deriv(exact, att + tau * a3, loops + tau * l3, t + tau, P, F)
        att = att + tau / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)
        loops = loops + tau / 6.0 * (l1 + 2 * l2 + 2 * l3 + l4)
        if exact:
            att = _orthonormal(att)
        if (k + 1) % decim == 0:
            rec.append((att.copy(), loops.copy()))
    return att, loops, rec
