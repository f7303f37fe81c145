"""The blocked generator of the batch kernels: 16 steps for a block of 8 members at once, the
same bits as :func:`~inslab.noise.discretisation.step_terms`."""
from __future__ import annotations

import numpy as np
from numba import njit

from inslab.noise.layout import (
    CH_ACCEL,
    CH_GYRO,
    CH_RRW,
    N_STATE,
    PAIRS_PER_STEP,
    P_AG,
    P_APHI,
    P_AS,
    P_AV,
    P_GG,
    P_GPHI,
    P_GS,
    P_GV,
    P_RRW,
    S_ACCEL,
    S_GYRO,
    S_RRW,
)
from inslab.noise.generator import _LOW32, _S32, _cos_sin32, _fma64, _mix64, _radius32, gamma
from inslab.noise.discretisation import W_PAIRS, _pair_on


#: steps of normals that the block kernels draw at once (:func:`block_fill`)
BLOCK_STEPS = 16


@njit(cache=True)
def pair_range(p):
    """(first, count): the contiguous range of channel pairs that holds every channel that is
    on (count 0: none). The block kernels draw every pair in it (a pair inside whose channels
    are both off gets normals that its zero coefficients cancel)."""
    first = -1
    last = -1
    for pr in range(W_PAIRS):
        if _pair_on(p, pr):
            if first < 0:
                first = pr
            last = pr
    return (first, last - first + 1) if first >= 0 else (0, 0)


@njit(cache=True, inline="always")
def block_setup(kk, B, p0, npr, k, Z, D):
    """The flat work arrays of :func:`block_fill` for a block of B members with keys kk (2 B;
    k0 then k1), the pair range (p0, npr) and the first step k: element n = (i BLOCK_STEPS +
    s) B + j (pair p0 + i, step ahead s < :data:`BLOCK_STEPS`, member j) holds the SplitMix64
    state k0_j + (16 (k + s) + p0 + i) gamma_j of :func:`hash64` in Z[n] and the advance of
    one fill, 16 BLOCK_STEPS gamma_j, in D[n] (uint64, BLOCK_STEPS npr B each). The product is
    formed mod 2^64 from k, so Z is the same whatever step a chunk starts at."""
    n = 0
    for i in range(npr):
        for s in range(BLOCK_STEPS):
            c = np.uint64(k + s) * np.uint64(PAIRS_PER_STEP) + np.uint64(p0 + i)
            for j in range(B):
                g = gamma(kk[B + j])
                Z[n] = kk[j] + c * g
                D[n] = np.uint64(BLOCK_STEPS * PAIRS_PER_STEP) * g
                n += 1


@njit(cache=True, inline="always")
def block_work(npr, B):
    """The work arrays of :func:`block_setup` and :func:`block_fill` for npr drawn pairs and
    blocks of B members: (Z, D, HI, LO, WA, WB), Z and D uint64 and HI and LO uint32 of
    BLOCK_STEPS npr B elements, WA and WB float32 zeros of BLOCK_STEPS B normals for each of
    the W_PAIRS channel pairs (the pairs outside the drawn range stay zero); all empty when
    npr is 0 (no noise)."""
    nn = BLOCK_STEPS * npr * B
    nw = W_PAIRS * BLOCK_STEPS * B if npr > 0 else 0
    return (np.empty(nn, dtype=np.uint64), np.empty(nn, dtype=np.uint64), np.empty(nn, dtype=np.uint32),
            np.empty(nn, dtype=np.uint32), np.zeros(nw, dtype=np.float32), np.zeros(nw, dtype=np.float32))


@njit(cache=True, inline="always")
def block_hashes(Z, D, HI, LO):
    """:func:`block_fill`'s first loop: the SplitMix64 finaliser of every state Z (then
    advanced by D), its 32-bit halves into HI and LO (``bench/bench_stochastic.py --parts``
    times it alone)."""
    for n in range(Z.shape[0]):
        z = Z[n]
        h = _mix64(z)
        Z[n] = z + D[n]
        HI[n] = np.uint32(h >> _S32)
        LO[n] = np.uint32(h & _LOW32)


@njit(cache=True, inline="always")
def block_fill(Z, D, HI, LO, WA, WB, p0, B):
    """The normals of the next BLOCK_STEPS steps of a block (states Z, advanced by D: see
    :func:`block_setup`; call once per BLOCK_STEPS steps) into WA and WB (float32, of
    :func:`block_work`): the first and the second normal of channel pair q at step ahead s
    for member j at (q BLOCK_STEPS + s) B + j, so that a channel's normals over the steps are
    contiguous (:func:`block_terms`). HI, LO (Z.size) uint32 work: the hashes' halves.

    Three flat loops over the Z.size elements without branches, with a trip count known only
    at run time (so LLVM vectorises them rather than unrolling them into scalar code; and
    long, so that the transform's long dependency chains overlap): the 64-bit hashing (4
    lanes of AVX2, 8 of AVX-512), then the transform in float32 (8 or 16 lanes) in two
    loops, the radius (held in WA) and then the angle's cosine and sine times it: each loop
    keeps its constants in AVX2's 16 vector registers, where the whole transform reloaded
    some from memory every iteration (the same operations on the same values: the same bits
    as :func:`~inslab.noise.generator.normal_pair`)."""
    block_hashes(Z, D, HI, LO)
    o = p0 * BLOCK_STEPS * B
    wa = WA[o:o + Z.shape[0]]   # views: loop-counter indices, no wraparound
    wb = WB[o:o + Z.shape[0]]
    for n in range(Z.shape[0]):
        wa[n] = _radius32(HI[n])
    for n in range(Z.shape[0]):
        c, s = _cos_sin32(LO[n])
        r = wa[n]
        wa[n] = r * c
        wb[n] = r * s


@njit(cache=True)
def groups_on(p):
    """(gyro, rate random walk, accelerometer): whether any gyro channel, any gyro rate random
    walk, any accelerometer channel (or initial state) is on, from the packed coefficients
    (:func:`block_terms` skips the groups that are off)."""
    gyro = False
    rrw = False
    for i in range(3):
        gyro = gyro or p[P_GS + i] != 0.0 or p[P_GV + i] != 0.0
        rrw = rrw or p[P_RRW + i] != 0.0
    accel = False
    for i in range(2):
        accel = accel or p[P_AS + i] != 0.0 or p[P_AV + i] != 0.0
    return gyro or rrw, rrw, accel


#: rows of one noise state in a block's buffer: its value at the steps ahead 0 .. BLOCK_STEPS
STATE_ROWS = BLOCK_STEPS + 1


@njit(cache=True, inline="always")
def _w(WA, WB, c, L, n):
    """The normal of channel c at element n (step ahead s, member j: n = s B + j) of
    :func:`block_fill`'s arrays: WA holds the even, WB the odd channels, a pair's BLOCK_STEPS B
    normals (L) after the other (c is a constant in the kernels: the choice is made at compile
    time)."""
    return WA[c // 2 * L + n] if c % 2 == 0 else WB[c // 2 * L + n]


@njit(cache=True, inline="always")
def _innovation(xb, B, i_out, i_c, i_x, n, sd, e, f, g):
    """One axis of :func:`block_terms` without a random walk at element n: the constant
    (xb[i_c + n]) plus the predictor x (xb[i_x + n]) plus the innovation sd e into
    xb[i_out + n], then x <- f x + g e at the next step, B elements on (the order of
    :func:`step_terms`' operations; e float32)."""
    x = xb[i_x + n]
    e = float(e)
    xb[i_out + n] = xb[i_c + n] + _fma64(sd, e, x)
    xb[i_x + n + B] = _fma64(f, x, g * e)


@njit(cache=True, inline="always")
def block_terms(p, WA, WB, xb, B, ns, r_s, r_c, r_d, r_b, gyro, rrw, accel):
    """:func:`step_terms` for the next ns <= BLOCK_STEPS steps of a block of B members, from the
    normals WA, WB of :func:`block_fill`, in the block's flat structure-of-arrays buffer xb
    (row r holds member j at r B + j): noise state k at step ahead s in row r_s + k
    STATE_ROWS + s (row s = 0 holds the state at the first step on entry, and the state
    after the ns steps on return). The constant plus the noise term of step ahead s go to
    row r_d + i BLOCK_STEPS + s for the gyro drift of axis i [rad/s], r_b + i BLOCK_STEPS + s
    for the accelerometer bias [m/s^2]; the constants are read from rows r_c + t
    BLOCK_STEPS + s (t: gyro 0-2, accelerometer 3-4; the same value at every s).

    The noise does not depend on the motion, so a whole fill's terms are formed at once:
    with n = s B + j every access is at a fixed offset from xb or from WA, WB plus n, and
    each state's recursion reads at n what the element B earlier wrote at n + B, so each
    group (``gyro``, ``rrw``, ``accel`` of :func:`groups_on`; the groups that are off are
    skipped, their terms and states stay zero) is one loop that vectorises with vectors of
    up to B members. The same numbers as :func:`step_terms` member by member (a channel that
    is off has a zero coefficient or reads a zero normal; a rate random walk that is off
    adds an exact 0.0)."""
    m = ns * B
    L = BLOCK_STEPS * B
    S = STATE_ROWS * B
    x0 = r_s * B + S_GYRO * S
    r0 = r_s * B + S_RRW * S
    e0 = r_s * B + S_ACCEL * S
    d0 = r_d * B
    b0 = r_b * B
    c0 = r_c * B
    if gyro:
        f0, f1, f2 = p[P_GPHI], p[P_GPHI + 1], p[P_GPHI + 2]
        s0, s1, s2 = p[P_GS], p[P_GS + 1], p[P_GS + 2]
        g0, g1, g2 = p[P_GG], p[P_GG + 1], p[P_GG + 2]
        if rrw:
            k0, k1, k2 = p[P_RRW], p[P_RRW + 1], p[P_RRW + 2]
            for n in range(m):
                # gyro axes: the innovations form of the white noise + Gauss-Markov, rate random walk
                x = xb[x0 + n]
                rr = xb[r0 + n]
                e = float(_w(WA, WB, CH_GYRO, L, n))
                xb[d0 + n] = xb[c0 + n] + _fma64(s0, e, x + rr)
                xb[x0 + n + B] = _fma64(f0, x, g0 * e)
                xb[r0 + n + B] = _fma64(k0, float(_w(WA, WB, CH_RRW, L, n)), rr)
                x = xb[x0 + S + n]
                rr = xb[r0 + S + n]
                e = float(_w(WA, WB, CH_GYRO + 1, L, n))
                xb[d0 + L + n] = xb[c0 + L + n] + _fma64(s1, e, x + rr)
                xb[x0 + S + n + B] = _fma64(f1, x, g1 * e)
                xb[r0 + S + n + B] = _fma64(k1, float(_w(WA, WB, CH_RRW + 1, L, n)), rr)
                x = xb[x0 + 2 * S + n]
                rr = xb[r0 + 2 * S + n]
                e = float(_w(WA, WB, CH_GYRO + 2, L, n))
                xb[d0 + 2 * L + n] = xb[c0 + 2 * L + n] + _fma64(s2, e, x + rr)
                xb[x0 + 2 * S + n + B] = _fma64(f2, x, g2 * e)
                xb[r0 + 2 * S + n + B] = _fma64(k2, float(_w(WA, WB, CH_RRW + 2, L, n)), rr)
        else:
            for n in range(m):
                # gyro axes (the rate random walk states stay zero)
                _innovation(xb, B, d0, c0, x0, n, s0, _w(WA, WB, CH_GYRO, L, n), f0, g0)
                _innovation(xb, B, d0 + L, c0 + L, x0 + S, n, s1, _w(WA, WB, CH_GYRO + 1, L, n), f1, g1)
                _innovation(xb, B, d0 + 2 * L, c0 + 2 * L, x0 + 2 * S, n, s2, _w(WA, WB, CH_GYRO + 2, L, n),
                            f2, g2)
    if accel:
        h0, h1 = p[P_APHI], p[P_APHI + 1]
        v0, v1 = p[P_AS], p[P_AS + 1]
        a0, a1 = p[P_AG], p[P_AG + 1]
        for n in range(m):
            # accelerometer axes
            _innovation(xb, B, b0, c0 + 3 * L, e0, n, v0, _w(WA, WB, CH_ACCEL, L, n), h0, a0)
            _innovation(xb, B, b0 + L, c0 + 4 * L, e0 + S, n, v1, _w(WA, WB, CH_ACCEL + 1, L, n), h1, a1)
    for k in range(N_STATE):   # the states after the ns steps: the next fill's first step
        for j in range(B):
            xb[r_s * B + k * S + j] = xb[r_s * B + k * S + m + j]
