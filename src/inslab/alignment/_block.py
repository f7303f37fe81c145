"""The blocked alignment kernel: B members at once in a structure-of-arrays buffer, the loops over
the members (lanes) innermost so that they vectorise (docs/performance.md, "Alignment batch").

The same bits as the member kernel (:func:`inslab.alignment._member.advance_member`, the
reference; ``tests/test_alignment_block.py``): the right-hand side is the member kernel's
building blocks (:mod:`inslab.alignment._rhs`) applied to a lane's rows (:func:`_lane_rhs`).
Used through :func:`inslab.alignment._kernel.run_stage`.
"""
import threading
import types

import numpy as np
from numba import njit, prange

from inslab import noise as nz
from inslab._kernels.layout import ER_BIAS, ER_CORR_GAIN, ER_DRIFT, ER_I1_GAIN, ER_I1_OFF, ER_SCALE
from inslab.alignment._rhs import (
    N_P,
    N_X,
    P_CE,
    P_G,
    P_K,
    P_SE,
    P_SWW,
    P_SWX,
    P_SWY,
    P_W,
    P_WC,
    command_offset,
    level_offset,
    level_rates,
    loop_terms,
    platform_command,
    half_quaternion_rates,
    small_angle_rates,
    specific_force_exact,
    specific_force_small,
)

# -- the blocked kernel -------------------------------------------------------------------------
# A block of B members lives in one flat structure-of-arrays buffer: row r of member (lane) j at
# r * B + j. Each RK4 stage is a loop over the lanes computing the right-hand side (the building
# blocks of inslab.alignment._rhs on a lane's scalars, inlined), then a loop forming the next
# stage's state: with one base pointer and constant offsets LLVM vectorises these loops over the
# lanes (4 members per AVX2 instruction, 8 with 512-bit vectors), and their short independent
# iterations overlap in the core (one loop over a whole RK4 step per lane would be bound by the
# latency of its four right-hand sides). The operations are those of rk4_step / rhs in the same
# order, without fast-math (LLVM neither reassociates nor fuses multiply-adds), so every member
# gets the bits of advance_member. The only rewrites are ones that IEEE arithmetic makes exact:
# the gain factors 1 + k formed once per block and the level and command offsets once per step
# (the member kernel forms them per call; the exact model's correction gains, drift and omega
# halved, as rhs does), -K4 and -sin chi~ held in rows;
# the sway's sines computed once per step and time; the exact model's specific force without
# sway (_block_step). tests/test_alignment_block.py compares the two kernels bit for bit.

#: members per block of the blocked kernel
B = 8
R_X = 0                  # N_X: the state
R_P = R_X + N_X          # N_P: the parameters P
R_KS = R_P + N_P         # 2: 1 + accelerometer scale factor
R_BIAS = R_KS + 2        # 2: level offset of the current step: accelerometer bias (constant + noise term) + R_IOFF
R_KI = R_BIAS + 2        # 2: 1 + first-integrator gain
R_IOFF = R_KI + 2        # 2: first-integrator offset
R_KC = R_IOFF + 2        # 3: 1 + correction gain (exact model: halved)
R_DRIFT = R_KC + 3       # 3: command offset of the current step: R_KC omega~ + the gyro drift (constant + noise
                         # term; exact model: halved)
R_AS = R_DRIFT + 3       # 6: sway accelerations a_xi, a_eta at t, t + tau/2, t + tau (zero without sway)
R_A = R_AS + 6           # 2: those of the current stage
R_NK4 = R_A + 2          # -K4 (exactly the negation)
R_NSE = R_NK4 + 1        # -sin of the computer's heading
R_AZ = R_NSE + 1         # 1.0 where the azimuth loop is closed (K4 or K5 non-zero), else 0.0
R_HO = R_AZ + 1          # 3: omega / 2 (the exact model's half rates)
R_K = R_HO + 3           # N_X: the derivative of the current stage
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

@njit(cache=True, inline="always")
def _lane_rhs(x, j, exact, sway):
    """The right-hand side of lane j (:func:`inslab.alignment._rhs.rhs` from the same building
    blocks) into rows R_K: the state from rows R_Y, the stage's sway accelerations from rows R_A
    (read only with ``sway``), the factors from their rows; dw = v is left to the stage's sum
    (read from the state). Returns 1 where the exact model's specific force without the sway
    terms has a zero (then the stage is done again with them, :func:`_block_step`), else 0."""
    v0 = x[(R_Y + 4) * B + j]
    v1 = x[(R_Y + 5) * B + j]
    g = x[(R_P + P_G) * B + j]
    a0 = x[R_Y * B + j]
    a1 = x[(R_Y + 1) * B + j]
    a2 = x[(R_Y + 2) * B + j]
    asx = 0.0
    asy = 0.0
    if sway or not exact:
        asx = x[R_A * B + j]
        asy = x[(R_A + 1) * B + j]
    if exact:
        a3 = x[(R_Y + 3) * B + j]
        fx, fy = specific_force_exact(a0, a1, a2, a3, asx, asy, g, sway)
    else:
        a3 = 0.0
        fx, fy = specific_force_small(a0, a1, a2, asx, asy, g)
    x[(R_K + 4) * B + j], x[(R_K + 5) * B + j] = level_rates(
        fx, fy, v0, v1, x[R_KS * B + j], x[(R_KS + 1) * B + j], x[R_BIAS * B + j], x[(R_BIAS + 1) * B + j],
        x[R_KI * B + j], x[(R_KI + 1) * B + j], x[(R_P + P_K) * B + j])
    ncx, cy, se, cz = loop_terms(x[(R_P + P_K + 1) * B + j], x[(R_P + P_K + 2) * B + j], v0, v1,
                                 x[(R_Y + 6) * B + j], x[(R_Y + 7) * B + j], x[(R_Y + 8) * B + j],
                                 x[R_NSE * B + j], x[(R_P + P_CE) * B + j], x[R_NK4 * B + j],
                                 x[(R_P + P_K + 4) * B + j])
    x[(R_K + 8) * B + j] = se if x[R_AZ * B + j] != 0.0 else 0.0
    px, py, pz = platform_command(x[R_KC * B + j], x[(R_KC + 1) * B + j], x[(R_KC + 2) * B + j],
                                  x[R_DRIFT * B + j], x[(R_DRIFT + 1) * B + j], x[(R_DRIFT + 2) * B + j],
                                  ncx, cy, cz)
    if exact:   # (px, py, pz) = omega_p / 2 from the halved rows
        (x[R_K * B + j], x[(R_K + 1) * B + j], x[(R_K + 2) * B + j],
         x[(R_K + 3) * B + j]) = half_quaternion_rates(a0, a1, a2, a3, px, py, pz, x[R_HO * B + j],
                                                       x[(R_HO + 1) * B + j], x[(R_HO + 2) * B + j])
    else:
        ox = x[(R_P + P_W) * B + j]
        oy = x[(R_P + P_W + 1) * B + j]
        oz = x[(R_P + P_W + 2) * B + j]
        x[R_K * B + j], x[(R_K + 1) * B + j], x[(R_K + 2) * B + j] = small_angle_rates(
            a0, a1, a2, px, py, pz, ox, oy, oz)
    return np.int64(fx == 0.0) | np.int64(fy == 0.0)


@njit(cache=True, inline="always")
def _stage_row(x, r, j, hs, d, first):
    """Row r of lane j after a stage with derivative d: the step's sum k1 (+ 2 k2 + 2 k3) summed
    from the left (``first``: the first stage) and the next stage's state x + hs d."""
    x[(R_S + r) * B + j] = d if first else x[(R_S + r) * B + j] + 2.0 * d
    x[(R_Y + r) * B + j] = x[(R_X + r) * B + j] + hs * d


@njit(cache=True, inline="always")
def _lane_stage(x, j, hs, exact, first):
    """The end of stage 1, 2 or 3 for lane j: every row through :func:`_stage_row` (dw = v from
    the stage's state, read before it is overwritten; slot 3 of the small-angle model has no
    derivative: only the last stage adds its 0)."""
    d6 = x[(R_Y + 4) * B + j]
    d7 = x[(R_Y + 5) * B + j]
    _stage_row(x, 0, j, hs, x[R_K * B + j], first)
    _stage_row(x, 1, j, hs, x[(R_K + 1) * B + j], first)
    _stage_row(x, 2, j, hs, x[(R_K + 2) * B + j], first)
    if exact:
        _stage_row(x, 3, j, hs, x[(R_K + 3) * B + j], first)
    _stage_row(x, 4, j, hs, x[(R_K + 4) * B + j], first)
    _stage_row(x, 5, j, hs, x[(R_K + 5) * B + j], first)
    _stage_row(x, 6, j, hs, d6, first)
    _stage_row(x, 7, j, hs, d7, first)
    _stage_row(x, 8, j, hs, x[(R_K + 8) * B + j], first)


@njit(cache=True, inline="always")
def _step_end(x, r, j, s6, d):
    """Row r of lane j at the step's end: x + tau/6 (k1 + 2 k2 + 2 k3 + k4), d the last stage's
    derivative."""
    return x[(R_X + r) * B + j] + s6 * (x[(R_S + r) * B + j] + d)


@njit(cache=True, inline="always")
def _lane_end(x, j, s6, exact):
    """The step's new state of lane j into rows R_X and R_Y; the quaternion renormalised."""
    d6 = x[(R_Y + 4) * B + j]
    d7 = x[(R_Y + 5) * B + j]
    q0 = _step_end(x, 0, j, s6, x[R_K * B + j])
    q1 = _step_end(x, 1, j, s6, x[(R_K + 1) * B + j])
    q2 = _step_end(x, 2, j, s6, x[(R_K + 2) * B + j])
    if exact:
        q3 = _step_end(x, 3, j, s6, x[(R_K + 3) * B + j])
        r = 1.0 / np.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
        q0 *= r
        q1 *= r
        q2 *= r
        q3 *= r
        x[(R_Y + 3) * B + j] = q3
    else:
        q3 = x[(R_X + 3) * B + j] + s6 * 0.0   # x3 + tau/6 (0 + 2 0 + 2 0 + 0)
    x[(R_X + 3) * B + j] = q3
    x[(R_X + 0) * B + j] = x[(R_Y + 0) * B + j] = q0
    x[(R_X + 1) * B + j] = x[(R_Y + 1) * B + j] = q1
    x[(R_X + 2) * B + j] = x[(R_Y + 2) * B + j] = q2
    x[(R_X + 4) * B + j] = x[(R_Y + 4) * B + j] = _step_end(x, 4, j, s6, x[(R_K + 4) * B + j])
    x[(R_X + 5) * B + j] = x[(R_Y + 5) * B + j] = _step_end(x, 5, j, s6, x[(R_K + 5) * B + j])
    x[(R_X + 6) * B + j] = x[(R_Y + 6) * B + j] = _step_end(x, 6, j, s6, d6)
    x[(R_X + 7) * B + j] = x[(R_Y + 7) * B + j] = _step_end(x, 7, j, s6, d7)
    x[(R_X + 8) * B + j] = x[(R_Y + 8) * B + j] = _step_end(x, 8, j, s6, x[(R_K + 8) * B + j])


def _block_step(sway, x, tau):
    """One RK4 step (:func:`inslab.alignment._member.rk4_step` with :func:`rhs`) of every lane
    of a block's buffer x, in place. Each stage reads its state from rows R_Y (which hold x at
    the first stage), the sway accelerations of its time from rows R_A (copied from rows R_AS
    with ``sway``; else zero, as rhs's) and the step's drift and bias from rows R_DRIFT, R_BIAS,
    and writes its derivative to rows R_K (:func:`_lane_rhs`); the step's new state goes to rows
    R_X and R_Y. The model is the global ``_EXACT``, a constant of each compiled copy
    (:func:`_specialise`).

    Without sway the exact model's specific force (R^T (0, 0, g) + R^T (a_xi, a_eta, 0) with a
    zero sway) is formed as r20 g, r21 g only: r00 0 + r10 0 + r20 g is r20 g exactly unless
    r20 g is a zero (then the sign of the zero depends on r00 and r10); when a lane has a zero
    there the block's stage is done again with the whole formula, so the bits are rhs's always.
    Both passes are the one building block :func:`_lane_rhs` (its ``sway`` a constant of each
    loop, so that each loop compiles to its own branch-free body).
    """
    h = 0.5 * tau
    s6 = tau / 6.0
    for s in range(4):
        if sway and s != 2:   # the sway accelerations of the stage's time into rows R_A
            ra = R_AS + (0 if s == 0 else (2 if s == 1 else 4))
            for j in range(B):
                x[R_A * B + j] = x[ra * B + j]
                x[(R_A + 1) * B + j] = x[(ra + 1) * B + j]
        # the right-hand side into rows R_K
        full = True
        if _EXACT and not sway:
            zero = np.int64(0)
            for j in range(B):
                zero |= _lane_rhs(x, j, True, False)
            full = zero != 0
        if full:
            for j in range(B):
                _lane_rhs(x, j, _EXACT, True)
        # k1 + 2 k2 + 2 k3 summed from the left; the next stage's state x + (tau/2 or tau) k
        if s == 0:
            for j in range(B):
                _lane_stage(x, j, h, _EXACT, True)
        elif s < 3:
            hs = h if s == 1 else tau
            for j in range(B):
                _lane_stage(x, j, hs, _EXACT, False)
        else:
            for j in range(B):
                _lane_end(x, j, s6, _EXACT)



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
    HK = 0.5 if _EXACT else 1.0   # the exact model's half rates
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
            xb[(R_KI + i) * B + j] = 1.0 + err[m, ER_I1_GAIN + i]
            xb[(R_IOFF + i) * B + j] = err[m, ER_I1_OFF + i]
            xb[(R_BIAS + i) * B + j] = level_offset(err[m, ER_BIAS + i], err[m, ER_I1_OFF + i])
        for i in range(3):   # the exact model's half rates: gains, drift and omega halved (as rhs)
            xb[(R_KC + i) * B + j] = HK * (1.0 + err[m, ER_CORR_GAIN + i])
            xb[(R_DRIFT + i) * B + j] = command_offset(xb[(R_KC + i) * B + j], P[m, P_WC + i],
                                                       HK * err[m, ER_DRIFT + i])
            xb[(R_HO + i) * B + j] = 0.5 * P[m, P_W + i]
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
            for j in range(B):   # the step's command and level offsets (as rhs forms them)
                for i in range(3):
                    xb[(R_DRIFT + i) * B + j] = command_offset(xb[(R_KC + i) * B + j], xb[(R_P + P_WC + i) * B + j],
                                                               HK * xb[(R_ND + i * NB + sa) * B + j])
                for i in range(2):
                    xb[(R_BIAS + i) * B + j] = level_offset(xb[(R_NB + i * NB + sa) * B + j],
                                                            xb[(R_IOFF + i) * B + j])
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
        _specialise(_advance_block, f"advance_block_{name}", _STEP=step, _NOISY=noisy,
                                _EXACT=exact))
    serial = njit(cache=True)(_specialise(_run_blocks, f"run_blocks_serial_{name}", _ADVANCE=adv))
    parallel = njit(cache=True, parallel=True)(_specialise(_run_blocks, f"run_blocks_parallel_{name}",
                                                           _ADVANCE=adv))
    return adv, serial, parallel

