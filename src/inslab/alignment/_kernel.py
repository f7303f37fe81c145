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

Two kernels advance the members with the same bits: :func:`advance_member`, one member at a time
(the reference), and the blocked kernel (:func:`block_kernels`, used by :func:`run_stage` from
:data:`B` members on), which advances B members at once in a structure-of-arrays buffer with the
loops over the members innermost, so that they vectorise (docs/performance.md, "Alignment batch").
"""
import threading
import types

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


def _noise_arrays(noise):
    return (_NO_P, _NO_KEYS, _NO_STATE) if noise is None or not noise[0].size else noise


def run_stage_members(exact, x, P, err, t0, tau, n_steps, decim, out, o0, noise=None, step0=0):
    """:func:`run_stage` member by member (:func:`advance_member`): the reference of the
    blocked kernel (the same bits, ``tests/test_alignment_block.py``)."""
    noise_p, keys, state = _noise_arrays(noise)
    f = run_stage_parallel if x.shape[0] >= PARALLEL_MIN_MEMBERS else run_stage_serial
    f(exact, x, P, err, t0, tau, n_steps, decim, out, o0, noise_p, keys, state, np.int64(step0))


# -- the blocked kernel -------------------------------------------------------------------------
# A block of B members lives in one flat structure-of-arrays buffer: row r of member (lane) j at
# r * B + j. Each RK4 stage is a loop over the lanes computing the right-hand side (written out
# per field, on scalars), then a loop forming the next stage's state: with one base pointer and
# constant offsets LLVM vectorises these loops over the lanes (4 members per AVX2 instruction, 8
# with 512-bit vectors), and their short independent iterations overlap in the core (one loop
# over a whole RK4 step per lane would be bound by the latency of its four right-hand sides).
# The operations are those of rk4_step / rhs in the same order, without fast-math (LLVM neither
# reassociates nor fuses multiply-adds), so every member gets the bits of advance_member. The only
# rewrites are ones that IEEE arithmetic makes exact: the gain factors 1 + k formed once per block;
# -K4 s_E from a row holding -K4; sin(chi~) c_x as (-sin chi~)(K2 v_y + K3 w_y) and omega~_x + c_x
# as omega~_x - (K2 v_y + K3 w_y) (a negation is exact, and a + (-b) is a - b); the sway's sines
# computed once per step and time; the exact model's specific force without sway (_block_step).
# tests/test_alignment_block.py compares the two kernels bit for bit.

#: members per block of the blocked kernel
B = 8
R_X = 0                  # N_X: the state
R_P = R_X + N_X          # N_P: the parameters P
R_KS = R_P + N_P         # 2: 1 + accelerometer scale factor
R_BIAS = R_KS + 2        # 2: accelerometer bias of the current step (constant + noise term)
R_KI = R_BIAS + 2        # 2: 1 + first-integrator gain
R_IOFF = R_KI + 2        # 2: first-integrator offset
R_KC = R_IOFF + 2        # 3: 1 + correction gain
R_DRIFT = R_KC + 3       # 3: gyro drift of the current step (constant + noise term)
R_AS = R_DRIFT + 3       # 6: sway accelerations a_xi, a_eta at t, t + tau/2, t + tau (zero without sway)
R_A = R_AS + 6           # 2: those of the current stage
R_NK4 = R_A + 2          # -K4 (exactly the negation)
R_NSE = R_NK4 + 1        # -sin of the computer's heading
R_AZ = R_NSE + 1         # 1.0 where the azimuth loop is closed (K4 or K5 non-zero), else 0.0
R_K = R_AZ + 1           # N_X: the derivative of the current stage
R_Y = R_K + N_X          # N_X: the state of the next stage
R_S = R_Y + N_X          # N_X: k1 + 2 k2 (+ 2 k3) of the step
N_ROWS = R_S + N_X
# with noise (inslab.noise.block_terms): the noise states over a fill's steps, the constant
# drift and bias (each for BLOCK_STEPS steps), the drift and bias of each step ahead
R_NS = N_ROWS
R_NC = R_NS + nz.N_STATE * nz.STATE_ROWS
R_ND = R_NC + 5 * nz.BLOCK_STEPS
R_NB = R_ND + 3 * nz.BLOCK_STEPS
N_ROWS_NOISE = R_NB + 2 * nz.BLOCK_STEPS


def _block_step(sway, x, tau):
    """One RK4 step (:func:`rk4_step` with :func:`rhs`) of every lane of a block's buffer x, in
    place. Each stage reads its state from rows R_Y (which hold x at the first stage), the sway
    accelerations of its time from rows R_A (copied from rows R_AS with ``sway``; else zero, as
    rhs's) and the step's drift and bias from rows R_DRIFT, R_BIAS, and writes its derivative
    to rows R_K (dw = v is read from the state); the step's new state goes to rows R_X and R_Y.
    The model is the global ``_EXACT``, a constant of each compiled copy (:func:`_specialise`).

    Without sway the exact model's specific force (R^T (0, 0, g) + R^T (a_xi, a_eta, 0) with a
    zero sway) is formed as r20 g, r21 g only: r00 0 + r10 0 + r20 g is r20 g exactly unless
    r20 g is a zero (then the sign of the zero depends on r00 and r10); when a lane has a zero
    there the block's stage is done again with the whole formula, so the bits are rhs's always.
    """
    h = 0.5 * tau
    s6 = tau / 6.0
    for s in range(4):
        if sway and s != 2:   # the sway accelerations of the stage's time into rows R_A
            ra = R_AS + (0 if s == 0 else (2 if s == 1 else 4))
            for j in range(B):
                x[R_A * B + j] = x[ra * B + j]
                x[(R_A + 1) * B + j] = x[(ra + 1) * B + j]
        # the right-hand side into rows R_K (rhs, term by term)
        full = True
        if _EXACT and not sway:
            zero = np.int64(0)
            for j in range(B):
                qw = x[R_Y * B + j]
                qx = x[(R_Y + 1) * B + j]
                qy = x[(R_Y + 2) * B + j]
                qz = x[(R_Y + 3) * B + j]
                v0 = x[(R_Y + 4) * B + j]
                v1 = x[(R_Y + 5) * B + j]
                g = x[(R_P + P_G) * B + j]
                fx = 2.0 * (qx * qz - qw * qy) * g
                fy = 2.0 * (qy * qz + qw * qx) * g
                zero |= np.int64(fx == 0.0) | np.int64(fy == 0.0)
                mx = x[R_KS * B + j] * fx + x[R_BIAS * B + j]
                my = x[(R_KS + 1) * B + j] * fy + x[(R_BIAS + 1) * B + j]
                k1 = x[(R_P + P_K) * B + j]
                x[(R_K + 4) * B + j] = x[R_KI * B + j] * (mx + x[R_IOFF * B + j]) - k1 * v0
                x[(R_K + 5) * B + j] = x[(R_KI + 1) * B + j] * (my + x[(R_IOFF + 1) * B + j]) - k1 * v1
                k2 = x[(R_P + P_K + 1) * B + j]
                k3 = x[(R_P + P_K + 2) * B + j]
                cy = k2 * v0 + k3 * x[(R_Y + 6) * B + j]
                ncx = k2 * v1 + k3 * x[(R_Y + 7) * B + j]
                se = x[R_NSE * B + j] * ncx - x[(R_P + P_CE) * B + j] * cy
                cz = x[R_NK4 * B + j] * se - x[(R_P + P_K + 4) * B + j] * x[(R_Y + 8) * B + j]
                x[(R_K + 8) * B + j] = se if x[R_AZ * B + j] != 0.0 else 0.0
                px = x[R_KC * B + j] * (x[(R_P + P_WC) * B + j] - ncx) + x[R_DRIFT * B + j]
                py = x[(R_KC + 1) * B + j] * (x[(R_P + P_WC + 1) * B + j] + cy) + x[(R_DRIFT + 1) * B + j]
                pz = x[(R_KC + 2) * B + j] * (x[(R_P + P_WC + 2) * B + j] + cz) + x[(R_DRIFT + 2) * B + j]
                ox = x[(R_P + P_W) * B + j]
                oy = x[(R_P + P_W + 1) * B + j]
                oz = x[(R_P + P_W + 2) * B + j]
                x[R_K * B + j] = 0.5 * (-(qx * px + qy * py + qz * pz) + (ox * qx + oy * qy + oz * qz))
                x[(R_K + 1) * B + j] = 0.5 * (qw * px + (qy * pz - qz * py) - qw * ox - (oy * qz - oz * qy))
                x[(R_K + 2) * B + j] = 0.5 * (qw * py + (qz * px - qx * pz) - qw * oy - (oz * qx - ox * qz))
                x[(R_K + 3) * B + j] = 0.5 * (qw * pz + (qx * py - qy * px) - qw * oz - (ox * qy - oy * qx))
            full = zero != 0
        if full:
            if _EXACT:
                for j in range(B):
                    qw = x[R_Y * B + j]
                    qx = x[(R_Y + 1) * B + j]
                    qy = x[(R_Y + 2) * B + j]
                    qz = x[(R_Y + 3) * B + j]
                    v0 = x[(R_Y + 4) * B + j]
                    v1 = x[(R_Y + 5) * B + j]
                    g = x[(R_P + P_G) * B + j]
                    asx = x[R_A * B + j]
                    asy = x[(R_A + 1) * B + j]
                    r00 = 1.0 - 2.0 * (qy * qy + qz * qz)
                    r10 = 2.0 * (qx * qy + qw * qz)
                    r20 = 2.0 * (qx * qz - qw * qy)
                    r01 = 2.0 * (qx * qy - qw * qz)
                    r11 = 1.0 - 2.0 * (qx * qx + qz * qz)
                    r21 = 2.0 * (qy * qz + qw * qx)
                    fx = r00 * asx + r10 * asy + r20 * g
                    fy = r01 * asx + r11 * asy + r21 * g
                    mx = x[R_KS * B + j] * fx + x[R_BIAS * B + j]
                    my = x[(R_KS + 1) * B + j] * fy + x[(R_BIAS + 1) * B + j]
                    k1 = x[(R_P + P_K) * B + j]
                    x[(R_K + 4) * B + j] = x[R_KI * B + j] * (mx + x[R_IOFF * B + j]) - k1 * v0
                    x[(R_K + 5) * B + j] = x[(R_KI + 1) * B + j] * (my + x[(R_IOFF + 1) * B + j]) - k1 * v1
                    k2 = x[(R_P + P_K + 1) * B + j]
                    k3 = x[(R_P + P_K + 2) * B + j]
                    cy = k2 * v0 + k3 * x[(R_Y + 6) * B + j]
                    ncx = k2 * v1 + k3 * x[(R_Y + 7) * B + j]
                    se = x[R_NSE * B + j] * ncx - x[(R_P + P_CE) * B + j] * cy
                    cz = x[R_NK4 * B + j] * se - x[(R_P + P_K + 4) * B + j] * x[(R_Y + 8) * B + j]
                    x[(R_K + 8) * B + j] = se if x[R_AZ * B + j] != 0.0 else 0.0
                    px = x[R_KC * B + j] * (x[(R_P + P_WC) * B + j] - ncx) + x[R_DRIFT * B + j]
                    py = x[(R_KC + 1) * B + j] * (x[(R_P + P_WC + 1) * B + j] + cy) + x[(R_DRIFT + 1) * B + j]
                    pz = x[(R_KC + 2) * B + j] * (x[(R_P + P_WC + 2) * B + j] + cz) + x[(R_DRIFT + 2) * B + j]
                    ox = x[(R_P + P_W) * B + j]
                    oy = x[(R_P + P_W + 1) * B + j]
                    oz = x[(R_P + P_W + 2) * B + j]
                    x[R_K * B + j] = 0.5 * (-(qx * px + qy * py + qz * pz) + (ox * qx + oy * qy + oz * qz))
                    x[(R_K + 1) * B + j] = 0.5 * (qw * px + (qy * pz - qz * py) - qw * ox - (oy * qz - oz * qy))
                    x[(R_K + 2) * B + j] = 0.5 * (qw * py + (qz * px - qx * pz) - qw * oy - (oz * qx - ox * qz))
                    x[(R_K + 3) * B + j] = 0.5 * (qw * pz + (qx * py - qy * px) - qw * oz - (ox * qy - oy * qx))
            else:
                for j in range(B):
                    ax = x[R_Y * B + j]
                    ay = x[(R_Y + 1) * B + j]
                    az = x[(R_Y + 2) * B + j]
                    v0 = x[(R_Y + 4) * B + j]
                    v1 = x[(R_Y + 5) * B + j]
                    asx = x[R_A * B + j]
                    asy = x[(R_A + 1) * B + j]
                    g = x[(R_P + P_G) * B + j]
                    fx = asx + az * asy - ay * g
                    fy = -az * asx + asy + ax * g
                    mx = x[R_KS * B + j] * fx + x[R_BIAS * B + j]
                    my = x[(R_KS + 1) * B + j] * fy + x[(R_BIAS + 1) * B + j]
                    k1 = x[(R_P + P_K) * B + j]
                    x[(R_K + 4) * B + j] = x[R_KI * B + j] * (mx + x[R_IOFF * B + j]) - k1 * v0
                    x[(R_K + 5) * B + j] = x[(R_KI + 1) * B + j] * (my + x[(R_IOFF + 1) * B + j]) - k1 * v1
                    k2 = x[(R_P + P_K + 1) * B + j]
                    k3 = x[(R_P + P_K + 2) * B + j]
                    cy = k2 * v0 + k3 * x[(R_Y + 6) * B + j]
                    ncx = k2 * v1 + k3 * x[(R_Y + 7) * B + j]
                    se = x[R_NSE * B + j] * ncx - x[(R_P + P_CE) * B + j] * cy
                    cz = x[R_NK4 * B + j] * se - x[(R_P + P_K + 4) * B + j] * x[(R_Y + 8) * B + j]
                    x[(R_K + 8) * B + j] = se if x[R_AZ * B + j] != 0.0 else 0.0
                    px = x[R_KC * B + j] * (x[(R_P + P_WC) * B + j] - ncx) + x[R_DRIFT * B + j]
                    py = x[(R_KC + 1) * B + j] * (x[(R_P + P_WC + 1) * B + j] + cy) + x[(R_DRIFT + 1) * B + j]
                    pz = x[(R_KC + 2) * B + j] * (x[(R_P + P_WC + 2) * B + j] + cz) + x[(R_DRIFT + 2) * B + j]
                    ox = x[(R_P + P_W) * B + j]
                    oy = x[(R_P + P_W + 1) * B + j]
                    oz = x[(R_P + P_W + 2) * B + j]
                    x[R_K * B + j] = px - ox - (oy * az - oz * ay)
                    x[(R_K + 1) * B + j] = py - oy - (oz * ax - ox * az)
                    x[(R_K + 2) * B + j] = pz - oz - (ox * ay - oy * ax)
        # k1 + 2 k2 + 2 k3 summed from the left; the next stage's state x + (tau/2 or tau) k
        if s == 0:
            hs = h
            for j in range(B):
                d6 = x[(R_Y + 4) * B + j]   # dw = v (the stage's state, read before it is overwritten)
                d7 = x[(R_Y + 5) * B + j]
                d = x[(R_K + 0) * B + j]
                x[(R_S + 0) * B + j] = d
                x[(R_Y + 0) * B + j] = x[(R_X + 0) * B + j] + hs * d
                d = x[(R_K + 1) * B + j]
                x[(R_S + 1) * B + j] = d
                x[(R_Y + 1) * B + j] = x[(R_X + 1) * B + j] + hs * d
                d = x[(R_K + 2) * B + j]
                x[(R_S + 2) * B + j] = d
                x[(R_Y + 2) * B + j] = x[(R_X + 2) * B + j] + hs * d
                if _EXACT:   # (slot 3 of the small-angle model: no derivative; only the last stage adds 0)
                    d = x[(R_K + 3) * B + j]
                    x[(R_S + 3) * B + j] = d
                    x[(R_Y + 3) * B + j] = x[(R_X + 3) * B + j] + hs * d
                d = x[(R_K + 4) * B + j]
                x[(R_S + 4) * B + j] = d
                x[(R_Y + 4) * B + j] = x[(R_X + 4) * B + j] + hs * d
                d = x[(R_K + 5) * B + j]
                x[(R_S + 5) * B + j] = d
                x[(R_Y + 5) * B + j] = x[(R_X + 5) * B + j] + hs * d
                x[(R_S + 6) * B + j] = d6
                x[(R_Y + 6) * B + j] = x[(R_X + 6) * B + j] + hs * d6
                x[(R_S + 7) * B + j] = d7
                x[(R_Y + 7) * B + j] = x[(R_X + 7) * B + j] + hs * d7
                d = x[(R_K + 8) * B + j]
                x[(R_S + 8) * B + j] = d
                x[(R_Y + 8) * B + j] = x[(R_X + 8) * B + j] + hs * d
        elif s < 3:
            hs = h if s == 1 else tau
            for j in range(B):
                d6 = x[(R_Y + 4) * B + j]   # dw = v (the stage's state, read before it is overwritten)
                d7 = x[(R_Y + 5) * B + j]
                d = x[(R_K + 0) * B + j]
                x[(R_S + 0) * B + j] += 2.0 * d
                x[(R_Y + 0) * B + j] = x[(R_X + 0) * B + j] + hs * d
                d = x[(R_K + 1) * B + j]
                x[(R_S + 1) * B + j] += 2.0 * d
                x[(R_Y + 1) * B + j] = x[(R_X + 1) * B + j] + hs * d
                d = x[(R_K + 2) * B + j]
                x[(R_S + 2) * B + j] += 2.0 * d
                x[(R_Y + 2) * B + j] = x[(R_X + 2) * B + j] + hs * d
                if _EXACT:   # (slot 3 of the small-angle model: no derivative; only the last stage adds 0)
                    d = x[(R_K + 3) * B + j]
                    x[(R_S + 3) * B + j] += 2.0 * d
                    x[(R_Y + 3) * B + j] = x[(R_X + 3) * B + j] + hs * d
                d = x[(R_K + 4) * B + j]
                x[(R_S + 4) * B + j] += 2.0 * d
                x[(R_Y + 4) * B + j] = x[(R_X + 4) * B + j] + hs * d
                d = x[(R_K + 5) * B + j]
                x[(R_S + 5) * B + j] += 2.0 * d
                x[(R_Y + 5) * B + j] = x[(R_X + 5) * B + j] + hs * d
                x[(R_S + 6) * B + j] += 2.0 * d6
                x[(R_Y + 6) * B + j] = x[(R_X + 6) * B + j] + hs * d6
                x[(R_S + 7) * B + j] += 2.0 * d7
                x[(R_Y + 7) * B + j] = x[(R_X + 7) * B + j] + hs * d7
                d = x[(R_K + 8) * B + j]
                x[(R_S + 8) * B + j] += 2.0 * d
                x[(R_Y + 8) * B + j] = x[(R_X + 8) * B + j] + hs * d
        else:
            # x + tau/6 (k1 + 2 k2 + 2 k3 + k4); the quaternion renormalised
            for j in range(B):
                d6 = x[(R_Y + 4) * B + j]
                d7 = x[(R_Y + 5) * B + j]
                q0 = x[R_X * B + j] + s6 * (x[R_S * B + j] + x[R_K * B + j])
                q1 = x[(R_X + 1) * B + j] + s6 * (x[(R_S + 1) * B + j] + x[(R_K + 1) * B + j])
                q2 = x[(R_X + 2) * B + j] + s6 * (x[(R_S + 2) * B + j] + x[(R_K + 2) * B + j])
                if _EXACT:
                    q3 = x[(R_X + 3) * B + j] + s6 * (x[(R_S + 3) * B + j] + x[(R_K + 3) * B + j])
                    nq = np.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
                    q0 /= nq
                    q1 /= nq
                    q2 /= nq
                    q3 /= nq
                    x[(R_Y + 3) * B + j] = q3
                else:
                    q3 = x[(R_X + 3) * B + j] + s6 * 0.0   # x3 + tau/6 (0 + 2 0 + 2 0 + 0)
                x[(R_X + 3) * B + j] = q3
                x[(R_X + 0) * B + j] = x[(R_Y + 0) * B + j] = q0
                x[(R_X + 1) * B + j] = x[(R_Y + 1) * B + j] = q1
                x[(R_X + 2) * B + j] = x[(R_Y + 2) * B + j] = q2
                x4 = x[(R_X + 4) * B + j] + s6 * (x[(R_S + 4) * B + j] + x[(R_K + 4) * B + j])
                x[(R_X + 4) * B + j] = x[(R_Y + 4) * B + j] = x4
                x5 = x[(R_X + 5) * B + j] + s6 * (x[(R_S + 5) * B + j] + x[(R_K + 5) * B + j])
                x[(R_X + 5) * B + j] = x[(R_Y + 5) * B + j] = x5
                x6 = x[(R_X + 6) * B + j] + s6 * (x[(R_S + 6) * B + j] + d6)
                x[(R_X + 6) * B + j] = x[(R_Y + 6) * B + j] = x6
                x7 = x[(R_X + 7) * B + j] + s6 * (x[(R_S + 7) * B + j] + d7)
                x[(R_X + 7) * B + j] = x[(R_Y + 7) * B + j] = x7
                x8 = x[(R_X + 8) * B + j] + s6 * (x[(R_S + 8) * B + j] + x[(R_K + 8) * B + j])
                x[(R_X + 8) * B + j] = x[(R_Y + 8) * B + j] = x8


@njit(cache=True)
def _block_noise(Z, D, HI, LO, WA, WB, p0, p, x, ns, gyro, rrw, accel):
    """A fill of a block's noise: the normals of the next BLOCK_STEPS steps
    (:func:`inslab.noise.block_fill`), then the drift and bias of the next ns steps (constant +
    the step's term, :func:`inslab.noise.block_terms`) and the noise states after them. Called,
    not inlined, so that its loops do not take registers from the step loop."""
    nz.block_fill(Z, D, HI, LO, WA, WB, p0, B)
    nz.block_terms(p, WA, WB, x, B, ns, R_NS, R_NC, R_ND, R_NB, gyro, rrw, accel)


@njit(cache=True)
def _sway_rows(x, t, tau):
    """Rows R_AS ..: the sway accelerations of every lane at t, t + tau/2 and t + tau, as
    :func:`rhs` forms them (amplitude times np.sin or np.cos of frequency times time; zero
    without sway). The sines and cosines are computed once for lanes in a row that share the
    frequency (in a batch all lanes do)."""
    th = t + 0.5 * tau
    te = t + tau
    wl = 0.0
    s1 = c1 = s2 = c2 = s4 = c4 = 0.0
    for j in range(B):
        ws = x[(R_P + P_SWW) * B + j]
        if ws != 0.0:
            if ws != wl:
                s1 = np.sin(ws * t)
                c1 = np.cos(ws * t)
                s2 = np.sin(ws * th)
                c2 = np.cos(ws * th)
                s4 = np.sin(ws * te)
                c4 = np.cos(ws * te)
                wl = ws
            ax = x[(R_P + P_SWX) * B + j]
            ay = x[(R_P + P_SWY) * B + j]
            x[R_AS * B + j] = ax * s1
            x[(R_AS + 1) * B + j] = ay * c1
            x[(R_AS + 2) * B + j] = ax * s2
            x[(R_AS + 3) * B + j] = ay * c2
            x[(R_AS + 4) * B + j] = ax * s4
            x[(R_AS + 5) * B + j] = ay * c4


@njit(cache=True)
def _aligned_zeros(n, dtype):
    """n zeros of ``dtype`` starting on a 64-byte boundary: a block's row of B = 8 float64 is
    then one cache line and no vector load straddles two (10-30 % of the speed, which an
    allocator that aligns to 16 bytes would otherwise leave to chance)."""
    raw = np.zeros(n + 64, dtype)
    off = (64 - raw.ctypes.data % 64) % 64 // raw.itemsize
    return raw[off:off + n]


def _advance_block(x, P, err, t0, tau, n_steps, decim, out, o0, noise_p, keys, noise_state, step0, m0):
    """Advance the block of members m0 .. m0 + B - 1 of ``x`` (the arguments of
    :func:`advance_member`) in one structure-of-arrays buffer. The lanes past the last member
    repeat it (computed, not written back). The model (``_STEP``) and whether there is noise
    (``_NOISY``: ``noise_p`` non-empty) are constants of each compiled copy
    (:func:`block_kernels`). With noise the block draws the normals of BLOCK_STEPS steps at a
    time (:func:`_block_noise`) and copies each step's drift and bias into the rows that the step
    reads."""
    nm = x.shape[0]
    nbm = min(m0 + B, nm) - m0
    NB = nz.BLOCK_STEPS
    if _NOISY:
        p0, npr = nz.pair_range(noise_p)
        n_gyro, n_rrw, n_accel = nz.groups_on(noise_p)
        xb = _aligned_zeros(N_ROWS_NOISE * B, np.float64)
        kk = np.zeros(2 * B, dtype=np.uint64)
        # the normals' work arrays: nz.block_work's sizes, aligned like the buffer (and zero)
        Z, D, HI, LO, WA, WB = nz.block_work(npr, B)
        Z = _aligned_zeros(Z.size, np.uint64)
        D = _aligned_zeros(D.size, np.uint64)
        HI = _aligned_zeros(HI.size, np.uint32)
        LO = _aligned_zeros(LO.size, np.uint32)
        WA = _aligned_zeros(WA.size, np.float32)
        WB = _aligned_zeros(WB.size, np.float32)
    else:
        xb = _aligned_zeros(N_ROWS * B, np.float64)
    sway = False
    for j in range(B):
        m = m0 + min(j, nbm - 1)
        for n in range(N_X):
            xb[(R_X + n) * B + j] = x[m, n]
            xb[(R_Y + n) * B + j] = x[m, n]
        for n in range(N_P):
            xb[(R_P + n) * B + j] = P[m, n]
        sway = sway or P[m, P_SWW] != 0.0
        xb[R_NK4 * B + j] = -P[m, P_K + 3]
        xb[R_NSE * B + j] = -P[m, P_SE]
        xb[R_AZ * B + j] = 1.0 if (P[m, P_K + 3] != 0.0 or P[m, P_K + 4] != 0.0) else 0.0
        for i in range(2):
            xb[(R_KS + i) * B + j] = 1.0 + err[m, ER_SCALE + i]
            xb[(R_BIAS + i) * B + j] = err[m, ER_BIAS + i]
            xb[(R_KI + i) * B + j] = 1.0 + err[m, ER_I1_GAIN + i]
            xb[(R_IOFF + i) * B + j] = err[m, ER_I1_OFF + i]
        for i in range(3):
            xb[(R_KC + i) * B + j] = 1.0 + err[m, ER_CORR_GAIN + i]
            xb[(R_DRIFT + i) * B + j] = err[m, ER_DRIFT + i]
        if _NOISY:
            for s in range(NB):
                for i in range(3):
                    xb[(R_NC + i * NB + s) * B + j] = err[m, ER_DRIFT + i]
                    # the terms of a group that is off: exactly 0.0 (as step_terms)
                    xb[(R_ND + i * NB + s) * B + j] = err[m, ER_DRIFT + i] + 0.0
                for i in range(2):
                    xb[(R_NC + (3 + i) * NB + s) * B + j] = err[m, ER_BIAS + i]
                    xb[(R_NB + i * NB + s) * B + j] = err[m, ER_BIAS + i] + 0.0
            for n in range(nz.N_STATE):
                xb[(R_NS + n * nz.STATE_ROWS) * B + j] = noise_state[m, n]
            kk[j] = keys[m, 0]
            kk[B + j] = keys[m, 1]
    if _NOISY:
        nz.block_setup(kk, B, p0, npr, nz.ALIGNMENT_STEP0 + step0, Z, D)
    cnt = decim
    row = o0
    for k in range(n_steps):
        if _NOISY:
            sa = k % NB
            if sa == 0:
                _block_noise(Z, D, HI, LO, WA, WB, p0, noise_p, xb, min(NB, n_steps - k), n_gyro, n_rrw, n_accel)
            for j in range(B):
                xb[R_DRIFT * B + j] = xb[(R_ND + sa) * B + j]
                xb[(R_DRIFT + 1) * B + j] = xb[(R_ND + NB + sa) * B + j]
                xb[(R_DRIFT + 2) * B + j] = xb[(R_ND + 2 * NB + sa) * B + j]
                xb[R_BIAS * B + j] = xb[(R_NB + sa) * B + j]
                xb[(R_BIAS + 1) * B + j] = xb[(R_NB + NB + sa) * B + j]
        if sway:
            _sway_rows(xb, t0 + k * tau, tau)
        _STEP(sway, xb, tau)
        cnt -= 1
        if cnt == 0:
            row += 1
            for j in range(nbm):
                for n in range(N_X):
                    out[m0 + j, row, n] = xb[(R_X + n) * B + j]
            cnt = decim
    for j in range(nbm):
        for n in range(N_X):
            x[m0 + j, n] = xb[(R_X + n) * B + j]
        if _NOISY:
            for n in range(nz.N_STATE):
                noise_state[m0 + j, n] = xb[(R_NS + n * nz.STATE_ROWS) * B + j]


def _run_blocks(x, P, err, t0, tau, n_steps, decim, out, o0, noise_p, keys, noise_state, step0):
    """:func:`run_stage` in blocks of :data:`B` members (the model's :func:`_advance_block`; a
    prange over the blocks in the parallel copies)."""
    nb = (x.shape[0] + B - 1) // B
    for blk in prange(nb):
        _ADVANCE(x, P, err, t0, tau, n_steps, decim, out, o0, noise_p, keys, noise_state, step0, blk * B)


def _specialise(func, name, **constants):
    """A copy of ``func`` under another name whose globals add ``constants``: numba takes
    globals as compile-time constants, so each copy compiles only its model's code (the other
    branch of ``if _EXACT`` is pruned before typing), and its on-disk cache entries are its own
    (the cache is keyed by the qualified name)."""
    g = dict(func.__globals__)
    g.update(constants)
    f = types.FunctionType(func.__code__, g, name, func.__defaults__, func.__closure__)
    f.__qualname__ = name
    f.__doc__ = func.__doc__
    return f


_BLOCK_KERNELS = {}
_BLOCK_KERNELS_LOCK = threading.Lock()


def block_kernels(exact: bool, noisy: bool):
    """The blocked kernel of a model and noise (exact: the quaternion model, else the
    small-angle one; noisy: with the [noise] terms): ``(advance_block, run_blocks_serial,
    run_blocks_parallel)``, one block, the blocks on one thread and on all cores. Each is a
    :func:`_specialise` copy that numba compiles (or loads from its cache) on its first call;
    they are made on the first request (not at import: each dispatcher costs about a
    millisecond)."""
    key = (bool(exact), bool(noisy))
    with _BLOCK_KERNELS_LOCK:
        if key not in _BLOCK_KERNELS:
            _BLOCK_KERNELS[key] = _make_block_kernels(*key)
        return _BLOCK_KERNELS[key]


def _make_block_kernels(exact, noisy):
    model = "exact" if exact else "small"
    name = f"{model}_noise" if noisy else model
    step = _BLOCK_KERNELS.get(("step", exact))
    if step is None:
        step = _BLOCK_KERNELS["step", exact] = njit(cache=True, inline="always", error_model="numpy")(
            _specialise(_block_step, f"block_step_{model}", _EXACT=exact))
    adv = njit(cache=True, error_model="numpy")(
        _specialise(_advance_block, f"advance_block_{name}", _STEP=step, _NOISY=noisy))
    serial = njit(cache=True)(_specialise(_run_blocks, f"run_blocks_serial_{name}", _ADVANCE=adv))
    parallel = njit(cache=True, parallel=True)(_specialise(_run_blocks, f"run_blocks_parallel_{name}",
                                                           _ADVANCE=adv))
    return adv, serial, parallel


def run_stage(exact, x, P, err, t0, tau, n_steps, decim, out, o0, noise=None, step0=0):
    """Advance every member ``n_steps`` steps of ``tau`` [s] from alignment time ``t0``.

    ``x`` (members, 9) in place; ``P`` (members, N_P); ``err`` (members, n_err). Every
    ``decim`` steps the state is written to ``out[m, o0 + j]`` (j = 1, 2, ...). ``noise``:
    None, or (packed coefficients at ``tau``, keys (members, 2) uint64, states (members,
    N_STATE), advanced in place) with ``step0`` the alignment step of this stage's first step.

    The members run in blocks of :data:`B` (:func:`block_kernels`: on all cores from
    :data:`PARALLEL_MIN_MEMBERS` members, else on one thread); fewer than B members
    run member by member (:func:`advance_member`: a block would compute B lanes for them, and
    that kernel compiles faster). Every path gives the same bits for every member.
    """
    noise_p, keys, state = _noise_arrays(noise)
    n = x.shape[0]
    if n < B:
        run_stage_serial(exact, x, P, err, t0, tau, n_steps, decim, out, o0, noise_p, keys, state, np.int64(step0))
        return
    f = block_kernels(exact, noise_p.size > 0)[2 if n >= PARALLEL_MIN_MEMBERS else 1]
    f(x, P, err, float(t0), float(tau), np.int64(n_steps), np.int64(decim), out, np.int64(o0), noise_p, keys,
      state, np.int64(step0))


def run_stage_blocks(exact, x, P, err, t0, tau, n_steps, decim, out, o0, noise=None, step0=0, parallel=None):
    """:func:`run_stage` in blocks whatever the number of members (``parallel``: None chooses
    as run_stage; True or False forces it): for the tests and the benchmark."""
    noise_p, keys, state = _noise_arrays(noise)
    if parallel is None:
        parallel = x.shape[0] >= PARALLEL_MIN_MEMBERS
    f = block_kernels(exact, noise_p.size > 0)[2 if parallel else 1]
    f(x, P, err, float(t0), float(tau), np.int64(n_steps), np.int64(decim), out, np.int64(o0), noise_p, keys,
      state, np.int64(step0))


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
