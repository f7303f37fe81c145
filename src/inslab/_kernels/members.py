"""The member kernels of the orthodromic system: every member's real computer and platform
(small-angle model) from the stage buffer of :func:`inslab._kernels.twin.shared_chunk`, by any
explicit Runge-Kutta tableau (:func:`members_chunk`, one member per iteration) or by the
rectangle scheme in blocks of :data:`BLOCK` members whose loop vectorises
(:func:`members_chunk_rect`); both with the random sensor errors of :mod:`inslab.noise`.
The right-hand side and the step are the building blocks of :mod:`inslab._kernels.computer`.
Layouts: :mod:`inslab._kernels.twin`.
"""
import types

import numpy as np
from numba import njit, prange

from inslab._kernels.computer import (
    computer_rhs,
    earth_radius_newton,
    earth_radius_newton_start,
    earth_scalars,
    gain_form,
    member_output,
    newton_init,
    noisy_factors,
    rect11,
    rhs_core,
    rk_combine,
    rk_work,
    stage_state,
)
from inslab._kernels.layout import ER_BIAS, ER_DRIFT, GAIN_ENTRIES, N_ERR, N_REAL
from inslab.noise import BLOCK_STEPS as NOISE_BLOCK_STEPS
from inslab.noise import N_STATE as N_NOISE_STATE
from inslab.noise import N_STEP_CHANNELS as N_NOISE_CHANNELS
from inslab.noise import STATE_ROWS as NOISE_STATE_ROWS
from inslab.noise import block_fill as noise_block_fill
from inslab.noise import block_setup as noise_block_setup
from inslab.noise import block_terms as noise_block_terms
from inslab.noise import block_work as noise_block_work
from inslab.noise import groups_on as noise_groups_on
from inslab.noise import pair_range as noise_pair_range


def _clone(func, name):
    """A copy of ``func`` under another name: numba's on-disk cache is keyed by the
    function's qualified name, so a serial and a parallel compilation of one Python
    function would otherwise overwrite (or load) each other's machine code."""
    g = types.FunctionType(func.__code__, func.__globals__, name, func.__defaults__, func.__closure__)
    g.__qualname__ = name
    g.__doc__ = func.__doc__
    return g


def _members_chunk(k0, k1, tau, ta, tb, stage_buf, E_comp, errs, real_x, out_members, decim,
                   noise_p, noise_keys, noise_state):
    """Advance every member's real computer and platform over steps k0..k1-1.

    ``errs`` (members, n_err), ``real_x`` (members, 11) updated in place, ``out_members``
    (members, n_out, 11) receives the state at every decim-th step. Random sensor errors
    (:mod:`inslab.noise`): ``noise_p`` the packed coefficients (empty: no noise, the
    noise-free path), ``noise_keys`` (members, 2) uint64, ``noise_state`` (members, 8)
    updated in place; the step's noise terms add to the gyro drift and accelerometer bias.
    """
    nm = errs.shape[0]
    ns = tb.shape[0]
    noisy = noise_p.shape[0] > 0
    for mbr in prange(nm):
        x = real_x[mbr].copy()
        err = gain_form(errs[mbr])
        nst = noise_state[mbr].copy() if noisy else np.empty(0)
        nbuf = np.empty(5)
        nw = np.zeros(N_NOISE_CHANNELS)
        K, xs, om = rk_work(ns, N_REAL)
        rq = np.empty(2)
        newton_init(E_comp, x[2], stage_buf[0, 0, 4], rq)
        for k in range(k0, k1):
            row = k - k0
            if noisy:  # drift and bias are additive entries: gain_form left them as errs'
                noisy_factors(noise_p, noise_keys[mbr, 0], noise_keys[mbr, 1], k, nst, nbuf, nw, errs[mbr], err)
            for i in range(ns):
                stage_state(x, K, ta, i, tau, xs)
                sg = stage_buf[row, i]
                computer_rhs(xs, True, sg, E_comp, err, sg[5:8], K[i], om, rq)
            rk_combine(x, K, tb, tau)
            member_output(out_members, mbr, k, decim, x)
        for n in range(N_REAL):
            real_x[mbr, n] = x[n]
        if noisy:
            for n in range(N_NOISE_STATE):
                noise_state[mbr, n] = nst[n]


#: members per block of the blocked rectangle-scheme kernel
BLOCK = 8
_RQ = N_REAL + N_ERR  # rows of the Newton pair (r, 1/R_E) in a block's buffer
# noise on: the rows below follow (a block's buffer has _NW rows; without noise _NS)
_NS = _RQ + 2  # the noise states over a fill's steps (noise.block_terms)
_NC = _NS + N_NOISE_STATE * NOISE_STATE_ROWS  # the constant drift (3) and bias (2), each for BLOCK_STEPS steps
_NE = _NC + 5 * NOISE_BLOCK_STEPS  # the factors of each step ahead: factor n, step s in row _NE + n BLOCK_STEPS + s
_NW = _NE + N_ERR * NOISE_BLOCK_STEPS


@njit(cache=True, inline="always")
def _lane(x, j):
    """The 11 states of member j of a block's buffer (rows 0..10) as a tuple."""
    return (x[j], x[BLOCK + j], x[2 * BLOCK + j], x[3 * BLOCK + j], x[4 * BLOCK + j], x[5 * BLOCK + j],
            x[6 * BLOCK + j], x[7 * BLOCK + j], x[8 * BLOCK + j], x[9 * BLOCK + j], x[10 * BLOCK + j])


@njit(cache=True, inline="always")
def _set_lane(x, j, s):
    """Rows 0..10 of member j of a block's buffer = the 11-tuple s (written out, not a loop
    over the tuple, so that the loop over j vectorises)."""
    x[j] = s[0]
    x[BLOCK + j] = s[1]
    x[2 * BLOCK + j] = s[2]
    x[3 * BLOCK + j] = s[3]
    x[4 * BLOCK + j] = s[4]
    x[5 * BLOCK + j] = s[5]
    x[6 * BLOCK + j] = s[6]
    x[7 * BLOCK + j] = s[7]
    x[8 * BLOCK + j] = s[8]
    x[9 * BLOCK + j] = s[9]
    x[10 * BLOCK + j] = s[10]


@njit(cache=True, inline="always")
def _block_member_step(x, j, eo, es, tau, a, e2, h, ax, ay, az, hd, ox, oy, oz, eps, U, cw, ca, cb, cc):
    """One rectangle step of member j of a block (the loop body of :func:`_members_chunk_rect`:
    the Newton pair of the Earth radius, the right-hand side, the state update :func:`rect11`
    as in twin_chunk_rect), with the factors read at x[eo + n es] for factor n."""
    s = _lane(x, j)
    re, r, q = earth_radius_newton(a, e2, s[2], h, x[_RQ * BLOCK + j], x[(_RQ + 1) * BLOCK + j])
    x[_RQ * BLOCK + j] = r
    x[(_RQ + 1) * BLOCK + j] = q
    d = rhs_core(s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7], s[8], s[9], s[10], ax, ay, az, hd, re, q,
                 eps, U, cw, ca, cb, cc, x, eo, es, ox, oy, oz, True)
    _set_lane(x, j, rect11(tau, d, s))


@njit(cache=True)
def _block_noise(Z, D, HI, LO, WA, WB, p0, p, x, ns, gyro, rrw, accel):
    """A fill of a block's noise for :func:`_members_chunk_rect`: the normals of the next
    BLOCK_STEPS steps (:func:`inslab.noise.block_fill`), then the noise terms and states of the
    next ns steps in the block's buffer x (:func:`inslab.noise.block_terms`), written as the
    constant plus the step's term into the drift and bias rows of each step's copy of the
    factors. Called, not inlined, so that its loops do not take registers from the kernel's
    step loop (inlined, they slowed the noise-free path by 15 %); the block size and rows are
    constants here, so the loops vectorise."""
    noise_block_fill(Z, D, HI, LO, WA, WB, p0, BLOCK)
    noise_block_terms(p, WA, WB, x, BLOCK, ns, _NS, _NC, _NE + ER_DRIFT * NOISE_BLOCK_STEPS,
                      _NE + ER_BIAS * NOISE_BLOCK_STEPS, gyro, rrw, accel)


def _members_chunk_rect(k0, k1, tau, stage_buf, E_comp, errs, real_x, out_members, decim,
                        noise_p, noise_keys, noise_state):
    """The rectangle scheme for many members, in blocks of :data:`BLOCK` members.

    Same equations and same results (bit for bit) as :func:`_members_chunk` with the
    one-stage tableau. A block's states, factors and Newton pairs live in one flat
    structure-of-arrays buffer (component n of member j at n * BLOCK + j): with a single base
    pointer and constant offsets LLVM can prove the accesses independent and vectorises the
    loop over the block's members (AVX2: 4 members per instruction; 8 with 512-bit vectors). Noise arguments as in
    :func:`_members_chunk`: with noise the buffer holds a copy of the factors for each of
    BLOCK_STEPS steps ahead (factor n of step ahead s in row _NE + n BLOCK_STEPS + s, read with
    the stride BLOCK_STEPS BLOCK), and every BLOCK_STEPS steps the block draws the normals of
    those steps and writes constant + noise term into their drift and bias rows
    (:func:`_block_noise`), so the step loop is the noise-free one reading another copy.
    """
    nm = errs.shape[0]
    nb = (nm + BLOCK - 1) // BLOCK
    a, e2, eps, U, cw, ca, cb, cc = earth_scalars(E_comp)
    h0 = stage_buf[0, 0, 4]
    noisy = noise_p.shape[0] > 0
    p0, npr = noise_pair_range(noise_p) if noisy else (0, 0)
    n_gyro, n_rrw, n_accel = noise_groups_on(noise_p) if noisy else (False, False, False)
    for blk in prange(nb):
        m0 = blk * BLOCK
        nbm = min(m0 + BLOCK, nm) - m0
        # states, factors, Newton pairs; with noise the noise states, the constant drift and
        # bias, the per-step copies of the factors (rows _NS, _NC, _NE)
        x = np.zeros((_NW if noisy else _NS) * BLOCK)
        nkey = np.zeros(2 * BLOCK, dtype=np.uint64)
        nzs, nd, nhi, nlo, nwa, nwb = noise_block_work(npr, BLOCK)   # the normals' work (noise.block_fill)
        for j in range(nbm):
            for n in range(N_REAL):
                x[n * BLOCK + j] = real_x[m0 + j, n]
            for n in range(N_ERR):
                x[(N_REAL + n) * BLOCK + j] = errs[m0 + j, n]
            for n in GAIN_ENTRIES:  # gain form (gain_form)
                x[(N_REAL + n) * BLOCK + j] += 1.0
            if noisy:
                for n in range(N_ERR):   # a copy of the factors for every step ahead
                    for s in range(NOISE_BLOCK_STEPS):
                        x[(_NE + n * NOISE_BLOCK_STEPS + s) * BLOCK + j] = x[(N_REAL + n) * BLOCK + j]
                for s in range(NOISE_BLOCK_STEPS):
                    # drift and bias are not gain entries: the constants as in errs
                    for n in range(3):
                        x[(_NC + n * NOISE_BLOCK_STEPS + s) * BLOCK + j] = errs[m0 + j, ER_DRIFT + n]
                    for n in range(2):
                        x[(_NC + (3 + n) * NOISE_BLOCK_STEPS + s) * BLOCK + j] = errs[m0 + j, ER_BIAS + n]
                for n in range(N_NOISE_STATE):
                    x[(_NS + n * NOISE_STATE_ROWS) * BLOCK + j] = noise_state[m0 + j, n]
                nkey[j] = noise_keys[m0 + j, 0]
                nkey[BLOCK + j] = noise_keys[m0 + j, 1]
        for j in range(BLOCK):
            r0, q0 = earth_radius_newton_start(a, e2, x[2 * BLOCK + j], h0)
            x[_RQ * BLOCK + j] = r0
            x[(_RQ + 1) * BLOCK + j] = q0
        if noisy:
            noise_block_setup(nkey, BLOCK, p0, npr, k0, nzs, nd)
        for k in range(k0, k1):
            row = k - k0
            sa = row % NOISE_BLOCK_STEPS   # the step ahead in the noise terms
            if noisy and sa == 0:
                _block_noise(nzs, nd, nhi, nlo, nwa, nwb, p0, noise_p, x, min(NOISE_BLOCK_STEPS, k1 - k),
                             n_gyro, n_rrw, n_accel)
            ax = stage_buf[row, 0, 0]
            ay = stage_buf[row, 0, 1]
            az = stage_buf[row, 0, 2]
            hd = stage_buf[row, 0, 3]
            h = stage_buf[row, 0, 4]
            ox = stage_buf[row, 0, 5]
            oy = stage_buf[row, 0, 6]
            oz = stage_buf[row, 0, 7]
            if noisy:   # the factors of this step ahead (its drift and bias with the noise)
                for j in range(BLOCK):
                    _block_member_step(x, j, (_NE + sa) * BLOCK + j, NOISE_BLOCK_STEPS * BLOCK, tau, a, e2, h,
                                       ax, ay, az, hd, ox, oy, oz, eps, U, cw, ca, cb, cc)
            else:
                for j in range(BLOCK):
                    _block_member_step(x, j, N_REAL * BLOCK + j, BLOCK, tau, a, e2, h, ax, ay, az, hd, ox, oy, oz,
                                       eps, U, cw, ca, cb, cc)
            if (k + 1) % decim == 0:
                r = (k + 1) // decim
                for j in range(nbm):
                    for n in range(N_REAL):
                        out_members[m0 + j, r, n] = x[n * BLOCK + j]
        for j in range(nbm):
            for n in range(N_REAL):
                real_x[m0 + j, n] = x[n * BLOCK + j]
            if noisy:
                for n in range(N_NOISE_STATE):
                    noise_state[m0 + j, n] = x[(_NS + n * NOISE_STATE_ROWS) * BLOCK + j]


# The member kernels run their prange on all cores (parallel=True).
members_chunk = njit(cache=True, parallel=True)(_clone(_members_chunk, "members_chunk"))
members_chunk_rect = njit(cache=True, parallel=True)(_clone(_members_chunk_rect, "members_chunk_rect"))
