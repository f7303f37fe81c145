"""Numba kernel of the parked platform in alignment mode (docs/alignment.md).

State of one member (9, float64): attitude slots 0..3 and the computer's loop states 4..8:

- small-angle model: alpha_x, alpha_y, alpha_z [rad] in slots 0..2 (slot 3 unused, zero);
- exact model: the unit quaternion q = (w, x, y, z) of the rotation R from platform to reference
  trihedron axes (v_ref = q v_p q*), renormalised after every step;
- v_x, v_y [m/s]: the velocity integrators of the x and y accelerometer channels;
- w_x, w_y [m]: their second integrators (third-order levelling);
- i_z [rad]: the integral of the east torquing signal (azimuth loop).

Member parameters ``P`` (N_P): see the P_* indices. Factors ``err``: the packed layout of
:mod:`inslab.errors` (indices from :mod:`inslab._kernels.twin`).

Right-hand side: sensed f_p = R^T (a_xi, a_eta, g) (sway accelerations a_xi, a_eta);
a~ = (1 + k_s) f_p + da; dv = (1 + k1)(a~ + b1) - K1 v; dw = v;
c_y = K2 v_x + K3 w_x, c_x = -(K2 v_y + K3 w_y); s_E = sin(chi~) c_x - cos(chi~) c_y;
c_z = -K4 s_E - K5 i_z; di_z = s_E; Omega = (1 + k_c) o (omega~ + c); omega_p = Omega + drift;
small: dalpha = omega_p - omega - omega x alpha; exact: dq = q (0, omega_p)/2 - (0, omega) q/2.
"""
import numpy as np
from numba import njit, prange

from inslab import noise as nz
from inslab._kernels.twin import ER_BIAS, ER_CORR_GAIN, ER_DRIFT, ER_I1_GAIN, ER_I1_OFF, ER_SCALE

N_X = 9
# member parameters
P_G = 0          # a_zeta: local gravity [m/s^2]
P_W = 1          # 3: true absolute rate of the reference trihedron, reference axes [rad/s]
P_WC = 4         # 3: the computer's Earth-rate command in reference axes [rad/s]
P_SE = 7         # sin of the computer's reference heading (east projection)
P_CE = 8         # cos of it
P_K = 9          # 5: K1..K5
P_SWX = 14       # sway acceleration amplitude along xi [m/s^2]
P_SWY = 15       # ... along eta [m/s^2]
P_SWW = 16       # sway angular frequency [rad/s]
N_P = 17


@njit(cache=True, inline="always")
def loop_signals(x, P):
    """The computer's torquing corrections c_x, c_y, c_z [rad/s] and the east signal s_E."""
    k2 = P[P_K + 1]
    k3 = P[P_K + 2]
    cy = k2 * x[4] + k3 * x[6]
    cx = -(k2 * x[5] + k3 * x[7])
    se = P[P_SE] * cx - P[P_CE] * cy
    cz = -P[P_K + 3] * se - P[P_K + 4] * x[8]
    return cx, cy, cz, se


@njit(cache=True)
def rhs(exact, x, t, P, err, dx):
    """Derivative of one member's state at time t [s] (alignment time)."""
    g = P[P_G]
    ws = P[P_SWW]
    asx = 0.0
    asy = 0.0
    if ws != 0.0:  # base sway
        asx = P[P_SWX] * np.sin(ws * t)
        asy = P[P_SWY] * np.cos(ws * t)
    if exact:
        qw = x[0]
        qx = x[1]
        qy = x[2]
        qz = x[3]
        r00 = 1.0 - 2.0 * (qy * qy + qz * qz)
        r10 = 2.0 * (qx * qy + qw * qz)
        r20 = 2.0 * (qx * qz - qw * qy)
        r01 = 2.0 * (qx * qy - qw * qz)
        r11 = 1.0 - 2.0 * (qx * qx + qz * qz)
        r21 = 2.0 * (qy * qz + qw * qx)
        fx = r00 * asx + r10 * asy + r20 * g
        fy = r01 * asx + r11 * asy + r21 * g
    else:
        fx = asx + x[2] * asy - x[1] * g
        fy = -x[2] * asx + asy + x[0] * g
    mx = (1.0 + err[ER_SCALE]) * fx + err[ER_BIAS]
    my = (1.0 + err[ER_SCALE + 1]) * fy + err[ER_BIAS + 1]
    k1 = P[P_K]
    dx[4] = (1.0 + err[ER_I1_GAIN]) * (mx + err[ER_I1_OFF]) - k1 * x[4]
    dx[5] = (1.0 + err[ER_I1_GAIN + 1]) * (my + err[ER_I1_OFF + 1]) - k1 * x[5]
    dx[6] = x[4]
    dx[7] = x[5]
    cx, cy, cz, se = loop_signals(x, P)
    # the azimuth integrator runs only while the azimuth loop is closed
    dx[8] = se if (P[P_K + 3] != 0.0 or P[P_K + 4] != 0.0) else 0.0
    px = (1.0 + err[ER_CORR_GAIN]) * (P[P_WC] + cx) + err[ER_DRIFT]
    py = (1.0 + err[ER_CORR_GAIN + 1]) * (P[P_WC + 1] + cy) + err[ER_DRIFT + 1]
    pz = (1.0 + err[ER_CORR_GAIN + 2]) * (P[P_WC + 2] + cz) + err[ER_DRIFT + 2]
    ox = P[P_W]
    oy = P[P_W + 1]
    oz = P[P_W + 2]
    if exact:
        # q (0, p) / 2 - (0, o) q / 2
        dx[0] = 0.5 * (-(qx * px + qy * py + qz * pz) + (ox * qx + oy * qy + oz * qz))
        dx[1] = 0.5 * (qw * px + (qy * pz - qz * py) - qw * ox - (oy * qz - oz * qy))
        dx[2] = 0.5 * (qw * py + (qz * px - qx * pz) - qw * oy - (oz * qx - ox * qz))
        dx[3] = 0.5 * (qw * pz + (qx * py - qy * px) - qw * oz - (ox * qy - oy * qx))
    else:
        ax = x[0]
        ay = x[1]
        az = x[2]
        dx[0] = px - ox - (oy * az - oz * ay)
        dx[1] = py - oy - (oz * ax - ox * az)
        dx[2] = pz - oz - (ox * ay - oy * ax)
        dx[3] = 0.0


@njit(cache=True)
def rk4_step(exact, x, t, tau, P, err, k1, k2, k3, k4, tmp):
    """One classical RK4 step of ``tau`` from ``t`` in place (the quaternion renormalised)."""
    rhs(exact, x, t, P, err, k1)
    for n in range(N_X):
        tmp[n] = x[n] + 0.5 * tau * k1[n]
    rhs(exact, tmp, t + 0.5 * tau, P, err, k2)
    for n in range(N_X):
        tmp[n] = x[n] + 0.5 * tau * k2[n]
    rhs(exact, tmp, t + 0.5 * tau, P, err, k3)
    for n in range(N_X):
        tmp[n] = x[n] + tau * k3[n]
    rhs(exact, tmp, t + tau, P, err, k4)
    for n in range(N_X):
        x[n] += tau / 6.0 * (k1[n] + 2.0 * k2[n] + 2.0 * k3[n] + k4[n])
    if exact:
        nq = np.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3])
        for n in range(4):
            x[n] /= nq


@njit(cache=True)
def advance_member(exact, x, m, P, err, t0, tau, n_steps, decim, out, o0, noise_p, keys, noise_state, step0):
    """Advance member ``m`` of ``x`` by ``n_steps`` steps; every ``decim`` steps its state is
    written to ``out[m, o0 + j]`` (j = 1, 2, ...).

    With noise (``noise_p`` the packed coefficients of :func:`inslab.noise.pack` at ``tau``,
    non-empty): step k holds the terms of generator step ``noise.ALIGNMENT_STEP0 + step0 + k``
    of the member's key ``keys[m]`` (:func:`inslab.noise.step_terms`) on top of the member's
    gyro drifts and accelerometer biases, and ``noise_state[m]`` advances with them.
    """
    xm = x[m].copy()
    k1 = np.empty(N_X)
    k2 = np.empty(N_X)
    k3 = np.empty(N_X)
    k4 = np.empty(N_X)
    tmp = np.empty(N_X)
    Pm = P[m]
    em = err[m]
    noisy = noise_p.size > 0
    if noisy:
        el = em.copy()
        st = noise_state[m].copy()
        kk0 = keys[m, 0]
        kk1 = keys[m, 1]
    else:
        el = em
        st = np.empty(0)
        kk0 = np.uint64(0)
        kk1 = np.uint64(0)
    terms = np.empty(5)
    w = np.zeros(nz.N_STEP_CHANNELS)
    cnt = decim
    j = o0
    for k in range(n_steps):
        if noisy:
            nz.step_terms(noise_p, kk0, kk1, nz.ALIGNMENT_STEP0 + step0 + k, st, terms, w)
            for i in range(3):
                el[ER_DRIFT + i] = em[ER_DRIFT + i] + terms[i]
            for i in range(2):
                el[ER_BIAS + i] = em[ER_BIAS + i] + terms[3 + i]
        rk4_step(exact, xm, t0 + k * tau, tau, Pm, el, k1, k2, k3, k4, tmp)
        cnt -= 1
        if cnt == 0:
            j += 1
            for n in range(N_X):
                out[m, j, n] = xm[n]
            cnt = decim
    for n in range(N_X):
        x[m, n] = xm[n]
    if noisy:
        for n in range(st.shape[0]):
            noise_state[m, n] = st[n]


@njit(cache=True, parallel=True)
def run_stage_parallel(exact, x, P, err, t0, tau, n_steps, decim, out, o0, noise_p, keys, noise_state, step0):
    """:func:`run_stage` with the members on all cores (numba ``prange``)."""
    for m in prange(x.shape[0]):
        advance_member(exact, x, m, P, err, t0, tau, n_steps, decim, out, o0, noise_p, keys, noise_state, step0)


@njit(cache=True)
def run_stage_serial(exact, x, P, err, t0, tau, n_steps, decim, out, o0, noise_p, keys, noise_state, step0):
    """:func:`run_stage` on one thread (no thread start-up: for a few members)."""
    for m in range(x.shape[0]):
        advance_member(exact, x, m, P, err, t0, tau, n_steps, decim, out, o0, noise_p, keys, noise_state, step0)


#: below this many members a stage runs on one thread
PARALLEL_MIN_MEMBERS = 16

_NO_P = np.zeros(0)
_NO_KEYS = np.zeros((0, 2), dtype=np.uint64)
_NO_STATE = np.zeros((0, nz.N_STATE))


def run_stage(exact, x, P, err, t0, tau, n_steps, decim, out, o0, noise=None, step0=0):
    """Advance every member ``n_steps`` steps of ``tau`` [s] from alignment time ``t0``.

    ``x`` (members, 9) in place; ``P`` (members, N_P); ``err`` (members, n_err). Every
    ``decim`` steps the state is written to ``out[m, o0 + j]`` (j = 1, 2, ...). Many members run
    in parallel, a few on one thread. ``noise``: None, or (packed coefficients at ``tau``, keys
    (members, 2) uint64, states (members, N_STATE), advanced in place) with ``step0`` the
    alignment step of this stage's first step.
    """
    noise_p, keys, state = (_NO_P, _NO_KEYS, _NO_STATE) if noise is None or not noise[0].size else noise
    f = run_stage_parallel if x.shape[0] >= PARALLEL_MIN_MEMBERS else run_stage_serial
    f(exact, x, P, err, t0, tau, n_steps, decim, out, o0, noise_p, keys, state, np.int64(step0))


@njit(cache=True)
def bumpless(x, P_old, P_new):
    """Stage change without a jump of the torquing commands (bumpless transfer), in place.

    The horizontal corrections c_x, c_y keep their values: with a second integrator in the new
    stage (K3 > 0) its states w are set, else the velocity integrators v. When the azimuth loop
    is engaged (the old stage had none) its integrator is set so that c_z starts at zero.
    """
    for m in range(x.shape[0]):
        cx, cy, cz, se = loop_signals(x[m], P_old[m])
        k2 = P_new[m, P_K + 1]
        k3 = P_new[m, P_K + 2]
        if k3 != 0.0:
            x[m, 6] = (cy - k2 * x[m, 4]) / k3
            x[m, 7] = (-cx - k2 * x[m, 5]) / k3
        else:
            x[m, 4] = cy / k2
            x[m, 5] = -cx / k2
        engage = P_old[m, P_K + 3] == 0.0 and P_old[m, P_K + 4] == 0.0
        if engage and P_new[m, P_K + 4] != 0.0:
            x[m, 8] = 0.0
            cx, cy, cz, se = loop_signals(x[m], P_new[m])
            x[m, 8] = -P_new[m, P_K + 3] * se / P_new[m, P_K + 4]
