"""Numba kernels of the direct simulation: truth, ideal computer, real computer + platform.

Layout of the packed vectors (all float64, SI):

- Earth vector ``E`` (see :data:`E_SIZE`): a, e2, eps (inverse-radii form), f, gravity code,
  constant gravity, gamma_e, k, m, GM, U, coriolis flag, gravity-projection flag.
- Leg table ``legs`` (n_legs, 9): t0, s0, sdot, th0, thdot, h0, hdot, cos th0, sin th0
  (inslab.motion).
- Error vector ``err`` (inslab.errors layout, :data:`inslab.errors.N_ERROR_PARAMS`).
- Ideal state (8): u11 u21 u31 u12 u22 u32 V_xi V_eta. Real state (11): the same + alpha x y z.
- Stage buffer ``stage_buf`` (chunk, stages, 8): a_xi, a_eta, a_zeta, hdot, h (truth at the
  stage time) and omega_xi, omega_eta, omega_zeta (the ideal computer's stage rate).
- Shared output rows (18): t, truth u (6), h, v'_xi, v'_eta, ideal state (8).

The equations are those of ``docs/model.md``; the NumPy twin implements the same page
independently.
"""
import types

import numpy as np
from numba import njit, prange

from inslab._kernels.geodesy import (
    GRAVITY_CONSTANT,
    GRAVITY_SPHERE,
    relative_rates,
    somigliana_gravity,
    sphere_gravity,
    trihedron_inverse_radii,
)
from inslab.noise import N_STATE as N_NOISE_STATE
from inslab.noise import N_STEP_CHANNELS as N_NOISE_CHANNELS
from inslab.noise import block_step_terms as noise_block_terms
from inslab.noise import step_terms as noise_step_terms

# Earth vector indices
E_A, E_E2, E_EPS, E_F, E_GKIND, E_GCONST, E_GAMMA_E, E_K, E_M, E_GM, E_U, E_CORIOLIS, E_GPROJ = range(13)
E_SIZE = 13
#: values of E[E_CORIOLIS]: 0 no W, 1 the full W, 2 W without its Coriolis part 2 U x v'
CORIOLIS_NONE, CORIOLIS_FULL, CORIOLIS_TRANSPORT_ONLY = 0.0, 1.0, 2.0

# error vector indices (must match inslab.errors.FACTORS order)
ER_TILT_X, ER_TILT_Y, ER_AZIMUTH, ER_TRACK, ER_DVX, ER_DVY, ER_DLAT, ER_DLON = range(8)
ER_DRIFT = 8        # 3
ER_BIAS = 11        # 2
ER_I1_OFF = 13      # 2
ER_I2_OFF = 15      # 2
ER_SCALE = 17       # 2
ER_I1_GAIN = 19     # 2
ER_I2_GAIN = 21     # 2
ER_CORR_GAIN = 23   # 3

N_ERR = 26
N_IDEAL = 8
N_REAL = 11
N_STAGE = 8
N_SHARED_OUT = 18


@njit(cache=True, inline="always")
def leg_index(legs, t, i0):
    """Index of the leg containing t, searching forward from i0."""
    i = i0
    n = legs.shape[0]
    while i + 1 < n and t >= legs[i + 1, 0]:
        i += 1
    while i > 0 and t < legs[i, 0]:
        i -= 1
    return i


@njit(cache=True, inline="always")
def profile(legs, i, t):
    """Ground velocity v'_xi, v'_eta, its derivative, h, hdot at t in leg i [SI]."""
    dt = t - legs[i, 0]
    s = legs[i, 1] + legs[i, 2] * dt
    sd = legs[i, 2]
    thd = legs[i, 4]
    if thd == 0.0:  # a straight leg: cos and sin of the heading are in the table
        c = legs[i, 7]
        sn = legs[i, 8]
    else:
        th = legs[i, 3] + thd * dt
        c = np.cos(th)
        sn = np.sin(th)
    vx = s * c
    vy = -s * sn
    vdx = sd * c - s * sn * thd
    vdy = -sd * sn - s * c * thd
    h = legs[i, 5] + legs[i, 6] * dt
    return vx, vy, vdx, vdy, h, legs[i, 6]


@njit(cache=True, inline="always")
def gravity(E, sin_lat, h):
    """Normal gravity of the packed Earth vector [m/s^2]."""
    kind = E[E_GKIND]
    if kind == GRAVITY_CONSTANT:
        return E[E_GCONST]
    if kind == GRAVITY_SPHERE:
        return sphere_gravity(E[E_GM], E[E_A], E[E_U], np.sqrt(max(0.0, 1.0 - sin_lat * sin_lat)), h)
    return somigliana_gravity(E[E_A], E[E_F], E[E_E2], E[E_GAMMA_E], E[E_K], E[E_M], sin_lat, h)


@njit(cache=True, inline="always")
def truth_deriv(u, vx, vy, h, E, du):
    """Continuous Poisson equation of the true trihedron, columns 1 and 2."""
    re, irx, iry, irxy = trihedron_inverse_radii(E[E_A], E[E_E2], E[E_EPS], u[0], u[1], u[2], h)
    wx, wy = relative_rates(irx, iry, irxy, vx, vy)
    for j in range(2):
        o = 3 * j
        du[o] = -wy * u[o + 2]
        du[o + 1] = wx * u[o + 2]
        du[o + 2] = wy * u[o] - wx * u[o + 1]


@njit(cache=True)
def truth_rk4_step(u, t, dt, legs, i, E, k1, k2, k3, k4, tmp):
    """Advance the true cosines ``u`` (6) by one RK4 step of ``dt`` from ``t`` in place.

    The whole step uses leg ``i`` (the leg of the step's midpoint; its linear profile is
    exact up to the step's ends, so a leg boundary on the grid costs no accuracy).
    """
    vx, vy, _, _, h, _ = profile(legs, i, t)
    truth_deriv(u, vx, vy, h, E, k1)
    th = t + 0.5 * dt
    vx, vy, _, _, h, _ = profile(legs, i, th)
    for n in range(6):
        tmp[n] = u[n] + 0.5 * dt * k1[n]
    truth_deriv(tmp, vx, vy, h, E, k2)
    for n in range(6):
        tmp[n] = u[n] + 0.5 * dt * k2[n]
    truth_deriv(tmp, vx, vy, h, E, k3)
    te = t + dt
    vx, vy, _, _, h, _ = profile(legs, i, te)
    for n in range(6):
        tmp[n] = u[n] + dt * k3[n]
    truth_deriv(tmp, vx, vy, h, E, k4)
    for n in range(6):
        u[n] += dt / 6.0 * (k1[n] + 2.0 * k2[n] + 2.0 * k3[n] + k4[n])


@njit(cache=True, inline="always")
def truth_signals(u, legs, i, t, E, out):
    """True apparent accelerations a_xi, a_eta, a_zeta, hdot and h at time t into out[0:5]
    (and cos chi, sin chi of the true track into out[5:7] when ``out`` has room).

    Uses the profile of leg ``i`` (the current step's leg: at a leg boundary the left limit).
    """
    vx, vy, vdx, vdy, h, hd = profile(legs, i, t)
    u11 = u[0]
    u21 = u[1]
    u31 = u[2]
    a = E[E_A]
    e2 = E[E_E2]
    U = E[E_U]
    re, irx, iry, irxy = trihedron_inverse_radii(a, e2, E[E_EPS], u11, u21, u31, h)
    wpx, wpy = relative_rates(irx, iry, irxy, vx, vy)
    du11 = -wpy * u31
    du21 = wpx * u31
    du31 = wpy * u11 - wpx * u21
    w2 = 1.0 - e2 * u31 * u31
    red = a * e2 * u31 * du31 / (w2 * np.sqrt(w2)) + hd
    Vx = vx + U * re * u21
    Vy = vy - U * re * u11
    Vdx = vdx + U * (red * u21 + re * du21)
    Vdy = vdy - U * (red * u11 + re * du11)
    wx = wpx + U * u11
    wy = wpy + U * u21
    wz = U * u31
    Wx = wy * hd - wz * Vy
    Wy = wz * Vx - wx * hd
    gx = U * U * re * u11 * u31
    gy = U * U * re * u21 * u31
    out[0] = Vdx + Wx - gx
    out[1] = Vdy + Wy - gy
    out[2] = gravity(E, u31, h) + U * U * re * (1.0 - u31 * u31) + wx * Vy - wy * Vx
    out[3] = hd
    out[4] = h
    if out.shape[0] >= 7:  # the true track chi (for a geographic computer): cos, sin
        c = np.sqrt(u11 * u11 + u21 * u21)
        out[5] = u11 / c
        out[6] = u21 / c


@njit(cache=True, inline="always")
def earth_scalars(E):
    """The packed Earth vector as the scalars :func:`rhs_core` takes: a, e2, eps, U and the
    switches cw (W on), ct (W without its Coriolis part), cg (g' on) as 1.0 / 0.0."""
    cor = E[E_CORIOLIS]
    return (E[E_A], E[E_E2], E[E_EPS], E[E_U], 1.0 if cor != CORIOLIS_NONE else 0.0,
            1.0 if cor == CORIOLIS_TRANSPORT_ONLY else 0.0, 1.0 if E[E_GPROJ] != 0.0 else 0.0)


@njit(cache=True)
def truth_signals_at(u6s, t, legs, leg_idx, E, out):
    """:func:`truth_signals` at many times: row n of ``out`` (n, 5) from the true cosines
    ``u6s[n]`` at ``t[n]`` on leg ``leg_idx[n]`` (for the error model's reference)."""
    for n in range(t.shape[0]):
        truth_signals(u6s[n], legs, leg_idx[n], t[n], E, out[n])


@njit(cache=True, inline="always")
def rhs_core(u11, u21, u31, u12, u22, u32, Vx, Vy, alx, aly, alz, ax, ay, az, hd, h,
             a, e2, eps, U, cw, ct, cg, err, j0, js, ox, oy, oz, with_alpha):
    """The computers' right-hand side on scalars (docs/model.md, "The computers").

    Earth and model switches as from :func:`earth_scalars`; the switches multiply their terms
    (1.0 or 0.0), so the code has no branches and vectorises across members. The factors are
    read from ``err`` at ``j0 + n * js`` for factor component n (js = 1 for a packed error
    vector; js = block width for the blocked member layout). Returns the 11 derivatives
    (6 cosines, 2 velocities, 3 platform angles) and the computed absolute rate omega~ (3).
    ``with_alpha`` False is the ideal computer: no platform angles and no factors (``err`` is
    not read).
    """
    re, irx, iry, irxy = trihedron_inverse_radii(a, e2, eps, u11, u21, u31, h)
    wx, wy = relative_rates(irx, iry, irxy, Vx, Vy)
    wz = U * u31
    rz = wz - U * u31
    if with_alpha:
        rx = (1.0 + err[j0 + ER_I2_GAIN * js]) * (wx - U * u11) + err[j0 + ER_I2_OFF * js]
        ry = (1.0 + err[j0 + (ER_I2_GAIN + 1) * js]) * (wy - U * u21) + err[j0 + (ER_I2_OFF + 1) * js]
        mx = (1.0 + err[j0 + ER_SCALE * js]) * (ax + alz * ay - aly * az) + err[j0 + ER_BIAS * js]
        my = (1.0 + err[j0 + (ER_SCALE + 1) * js]) * (-alz * ax + ay + alx * az) + err[j0 + (ER_BIAS + 1) * js]
    else:  # the ideal computer: no factors
        rx = wx - U * u11
        ry = wy - U * u21
        mx = ax
        my = ay
    # W; with ct = 1 without its Coriolis part 2 U x v' (v' = V - U R_E (u21, -u11), v'_zeta = hdot)
    vpx = Vx - U * re * u21
    vpy = Vy + U * re * u11
    Wx = cw * (wy * hd - wz * Vy) - ct * (2.0 * U * (u21 * hd - u31 * vpy))
    Wy = cw * (wz * Vx - wx * hd) - ct * (2.0 * U * (u31 * vpx - u11 * hd))
    gx = cg * (U * U * re * u11 * u31)
    gy = cg * (U * U * re * u21 * u31)
    dax = 0.0
    day = 0.0
    daz = 0.0
    if not with_alpha:
        dvx = mx - Wx + gx
        dvy = my - Wy + gy
    else:
        dvx = (1.0 + err[j0 + ER_I1_GAIN * js]) * (mx - Wx + gx + err[j0 + ER_I1_OFF * js])
        dvy = (1.0 + err[j0 + (ER_I1_GAIN + 1) * js]) * (my - Wy + gy + err[j0 + (ER_I1_OFF + 1) * js])
        dax = (1.0 + err[j0 + ER_CORR_GAIN * js]) * wx - ox + err[j0 + ER_DRIFT * js] - (oy * alz - oz * aly)
        day = (1.0 + err[j0 + (ER_CORR_GAIN + 1) * js]) * wy - oy + err[j0 + (ER_DRIFT + 1) * js] - (oz * alx - ox * alz)
        daz = (1.0 + err[j0 + (ER_CORR_GAIN + 2) * js]) * wz - oz + err[j0 + (ER_DRIFT + 2) * js] - (ox * aly - oy * alx)
    return (rz * u21 - ry * u31, rx * u31 - rz * u11, ry * u11 - rx * u21,
            rz * u22 - ry * u32, rx * u32 - rz * u12, ry * u12 - rx * u22,
            dvx, dvy, dax, day, daz, wx, wy, wz)


@njit(cache=True, inline="always")
def computer_rhs(x, with_alpha, sig, E, err, om_ref, dx, om_out):
    """Right-hand side of a computer on arrays (ideal: with_alpha False, err zero; real: True).

    ``x`` the state (8 or 11), ``sig`` the truth a_xi, a_eta, a_zeta, hdot, h at the stage
    time, ``err`` the packed error vector, ``om_ref`` the ideal (reference) absolute rate for
    the platform equation. Writes dx and the computed absolute rate omega~ into om_out.
    """
    if with_alpha:
        alx = x[8]
        aly = x[9]
        alz = x[10]
    else:
        alx = 0.0
        aly = 0.0
        alz = 0.0
    a, e2, eps, U, cw, ct, cg = earth_scalars(E)
    d = rhs_core(x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], alx, aly, alz,
                 sig[0], sig[1], sig[2], sig[3], sig[4], a, e2, eps, U, cw, ct, cg, err, 0, 1,
                 om_ref[0], om_ref[1], om_ref[2], with_alpha)
    for n in range(8):
        dx[n] = d[n]
    if with_alpha:
        dx[8] = d[8]
        dx[9] = d[9]
        dx[10] = d[10]
    om_out[0] = d[11]
    om_out[1] = d[12]
    om_out[2] = d[13]


@njit(cache=True, inline="always")
def stage_state(x, K, ta, i, tau, xs):
    """xs = x + tau sum_l a[i, l] K[l] (the state at stage i of an explicit RK step)."""
    for n in range(x.shape[0]):
        acc = x[n]
        for l in range(i):
            acc += tau * ta[i, l] * K[l, n]
        xs[n] = acc


@njit(cache=True, inline="always")
def rk_combine(x, K, tb, tau):
    """x += tau sum_i b[i] K[i] (the end of an explicit RK step), in place."""
    for n in range(x.shape[0]):
        acc = 0.0
        for i in range(tb.shape[0]):
            acc += tb[i] * K[i, n]
        x[n] += tau * acc


@njit(cache=True, inline="always")
def advance_truth(k, tau, m_sub, legs, ileg, rest_leg, E, truth_u, sub, k1v, k2v, k3v, k4v, tmp):
    """Truth signals at the m_sub + 1 substep times of step k into ``sub``, advancing
    ``truth_u`` to t_(k+1). On a leg at rest the constant signals are evaluated once
    (``rest_leg`` remembers for which leg ``sub`` holds them). Returns (ileg, rest_leg)."""
    t = k * tau
    ileg = leg_index(legs, t + 0.5 * tau, ileg)
    if legs[ileg, 1] == 0.0 and legs[ileg, 2] == 0.0 and legs[ileg, 6] == 0.0:
        if rest_leg != ileg:
            truth_signals(truth_u, legs, ileg, t, E, sub[0])
            for j in range(1, m_sub + 1):
                for n in range(sub.shape[1]):
                    sub[j, n] = sub[0, n]
            rest_leg = ileg
    else:
        rest_leg = -1
        dsub = tau / m_sub
        truth_signals(truth_u, legs, ileg, t, E, sub[0])
        for j in range(1, m_sub + 1):
            truth_rk4_step(truth_u, (k + (j - 1) / m_sub) * tau, dsub, legs, ileg, E,
                           k1v, k2v, k3v, k4v, tmp)
            truth_signals(truth_u, legs, ileg, (k + j / m_sub) * tau, E, sub[j])
    return ileg, rest_leg


def _shared_chunk(k0, k1, tau, ta, tb, tsub, m_sub, legs, E_true, truth_u, ileg_arr, ideal_x,
                  stage_buf, out_shared, decim):
    """Advance truth and the ideal computer over steps k0..k1-1; fill stage_buf and outputs.

    ``ta``/``tb`` the tableau, ``tsub`` each stage's index on the substep grid (m_sub substeps
    per step). ``ileg_arr[0]`` carries the current leg index between chunks. On a leg where
    the vehicle is at rest the truth is constant: it is evaluated once, not integrated.
    """
    ns = tb.shape[0]
    k1v = np.empty(6)
    k2v = np.empty(6)
    k3v = np.empty(6)
    k4v = np.empty(6)
    tmp = np.empty(6)
    sub = np.empty((m_sub + 1, 5))
    K = np.empty((ns, N_IDEAL))
    xs = np.empty(N_IDEAL)
    dx = np.empty(N_IDEAL)
    om = np.empty(3)
    zero_err = np.zeros(N_ERR)
    zero_om = np.zeros(3)
    ileg = ileg_arr[0]
    rest_leg = -1  # leg whose constant truth signals are in sub
    left = decim - k0 % decim  # steps to the next output row (no integer division per step)
    for k in range(k0, k1):
        ileg, rest_leg = advance_truth(k, tau, m_sub, legs, ileg, rest_leg, E_true, truth_u, sub,
                                       k1v, k2v, k3v, k4v, tmp)
        row = k - k0
        if ns == 1:
            # the rectangle scheme: x[k+1] = x[k] + tau f(x[k])
            computer_rhs(ideal_x, False, sub[0], E_true, zero_err, zero_om, dx, om)
            for n in range(5):
                stage_buf[row, 0, n] = sub[0, n]
            stage_buf[row, 0, 5] = om[0]
            stage_buf[row, 0, 6] = om[1]
            stage_buf[row, 0, 7] = om[2]
            for n in range(N_IDEAL):
                ideal_x[n] += tau * dx[n]
        else:
            for i in range(ns):
                stage_state(ideal_x, K, ta, i, tau, xs)
                sg = sub[tsub[i]]
                computer_rhs(xs, False, sg, E_true, zero_err, zero_om, K[i], om)
                for n in range(5):
                    stage_buf[row, i, n] = sg[n]
                stage_buf[row, i, 5] = om[0]
                stage_buf[row, i, 6] = om[1]
                stage_buf[row, i, 7] = om[2]
            rk_combine(ideal_x, K, tb, tau)
        left -= 1
        if left == 0:
            left = decim
            r = (k + 1) // decim
            tt = (k + 1) * tau
            write_shared_row(out_shared, r, tt, truth_u, legs, leg_index(legs, tt, ileg), ideal_x)
    ileg_arr[0] = ileg


@njit(cache=True)
def write_shared_row(out, r, t, truth_u, legs, ileg, ideal_x):
    """Write output row r of the shared buffer: t, truth u (6), h, v'_xi, v'_eta, then the
    ideal computer's state (any length: the geographic system's is shorter)."""
    vx, vy, _, _, h, _ = profile(legs, ileg, t)
    out[r, 0] = t
    for n in range(6):
        out[r, 1 + n] = truth_u[n]
    out[r, 7] = h
    out[r, 8] = vx
    out[r, 9] = vy
    for n in range(ideal_x.shape[0]):
        out[r, 10 + n] = ideal_x[n]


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
        err = errs[mbr].copy()
        nst = noise_state[mbr].copy() if noisy else np.empty(0)
        nbuf = np.empty(5)
        nw = np.zeros(N_NOISE_CHANNELS + 1)
        K = np.empty((ns, N_REAL))
        xs = np.empty(N_REAL)
        dx = np.empty(N_REAL)
        om = np.empty(3)
        for k in range(k0, k1):
            row = k - k0
            if noisy:
                noise_step_terms(noise_p, noise_keys[mbr, 0], noise_keys[mbr, 1], k, nst, nbuf, nw)
                for n in range(3):
                    err[ER_DRIFT + n] = errs[mbr, ER_DRIFT + n] + nbuf[n]
                err[ER_BIAS] = errs[mbr, ER_BIAS] + nbuf[3]
                err[ER_BIAS + 1] = errs[mbr, ER_BIAS + 1] + nbuf[4]
            if ns == 1:
                sg = stage_buf[row, 0]
                computer_rhs(x, True, sg, E_comp, err, sg[5:8], dx, om)
                for n in range(N_REAL):
                    x[n] += tau * dx[n]
            else:
                for i in range(ns):
                    stage_state(x, K, ta, i, tau, xs)
                    sg = stage_buf[row, i]
                    computer_rhs(xs, True, sg, E_comp, err, sg[5:8], K[i], om)
                rk_combine(x, K, tb, tau)
            if (k + 1) % decim == 0:
                r = (k + 1) // decim
                for n in range(N_REAL):
                    out_members[mbr, r, n] = x[n]
        for n in range(N_REAL):
            real_x[mbr, n] = x[n]
        if noisy:
            for n in range(N_NOISE_STATE):
                noise_state[mbr, n] = nst[n]


#: members per block of the blocked rectangle-scheme kernel
BLOCK = 8


def _members_chunk_rect(k0, k1, tau, stage_buf, E_comp, errs, real_x, out_members, decim,
                        noise_p, noise_keys, noise_state):
    """The rectangle scheme for many members, in blocks of :data:`BLOCK` members.

    Same equations and same results (bit for bit) as :func:`_members_chunk` with the
    one-stage tableau. A block's states and factors live in one flat structure-of-arrays
    buffer (component n of member j at n * BLOCK + j): with a single base pointer and
    constant offsets LLVM can prove the accesses independent and vectorises the loop over
    the block's members (AVX2: 4 members per instruction). Noise arguments as in
    :func:`_members_chunk`: the step's noise terms are written over the block's drift and
    bias slots (constant + noise) before the right-hand side.
    """
    nm = errs.shape[0]
    nb = (nm + BLOCK - 1) // BLOCK
    a, e2, eps, U, cw, ct, cg = earth_scalars(E_comp)
    noisy = noise_p.shape[0] > 0
    for blk in prange(nb):
        m0 = blk * BLOCK
        nbm = min(m0 + BLOCK, nm) - m0
        x = np.zeros((N_REAL + N_ERR + 5) * BLOCK)  # states, factors, then the constant drift and bias
        nst = np.zeros(N_NOISE_STATE * BLOCK)          # noise states, keys, normals, terms (SoA)
        nkey = np.zeros(2 * BLOCK, dtype=np.uint64)
        nw = np.zeros((N_NOISE_CHANNELS + 1) * BLOCK)
        nbuf = np.zeros(5 * BLOCK)
        for j in range(nbm):
            for n in range(N_REAL):
                x[n * BLOCK + j] = real_x[m0 + j, n]
            for n in range(N_ERR):
                x[(N_REAL + n) * BLOCK + j] = errs[m0 + j, n]
            for n in range(3):
                x[(N_REAL + N_ERR + n) * BLOCK + j] = errs[m0 + j, ER_DRIFT + n]
            x[(N_REAL + N_ERR + 3) * BLOCK + j] = errs[m0 + j, ER_BIAS]
            x[(N_REAL + N_ERR + 4) * BLOCK + j] = errs[m0 + j, ER_BIAS + 1]
            if noisy:
                for n in range(N_NOISE_STATE):
                    nst[n * BLOCK + j] = noise_state[m0 + j, n]
                nkey[j] = noise_keys[m0 + j, 0]
                nkey[BLOCK + j] = noise_keys[m0 + j, 1]
        for k in range(k0, k1):
            row = k - k0
            if noisy:
                noise_block_terms(noise_p, nkey, k, nst, nw, nbuf, BLOCK)
                for j in range(BLOCK):
                    for n in range(3):
                        x[(N_REAL + ER_DRIFT + n) * BLOCK + j] = x[(N_REAL + N_ERR + n) * BLOCK + j] + nbuf[n * BLOCK + j]
                    x[(N_REAL + ER_BIAS) * BLOCK + j] = x[(N_REAL + N_ERR + 3) * BLOCK + j] + nbuf[3 * BLOCK + j]
                    x[(N_REAL + ER_BIAS + 1) * BLOCK + j] = x[(N_REAL + N_ERR + 4) * BLOCK + j] + nbuf[4 * BLOCK + j]
            ax = stage_buf[row, 0, 0]
            ay = stage_buf[row, 0, 1]
            az = stage_buf[row, 0, 2]
            hd = stage_buf[row, 0, 3]
            h = stage_buf[row, 0, 4]
            ox = stage_buf[row, 0, 5]
            oy = stage_buf[row, 0, 6]
            oz = stage_buf[row, 0, 7]
            for j in range(BLOCK):
                d = rhs_core(x[j], x[BLOCK + j], x[2 * BLOCK + j], x[3 * BLOCK + j], x[4 * BLOCK + j],
                             x[5 * BLOCK + j], x[6 * BLOCK + j], x[7 * BLOCK + j], x[8 * BLOCK + j],
                             x[9 * BLOCK + j], x[10 * BLOCK + j], ax, ay, az, hd, h,
                             a, e2, eps, U, cw, ct, cg, x, N_REAL * BLOCK + j, BLOCK, ox, oy, oz, True)
                # written out (not a loop over the tuple) so that the loop over j vectorises
                x[j] += tau * d[0]
                x[BLOCK + j] += tau * d[1]
                x[2 * BLOCK + j] += tau * d[2]
                x[3 * BLOCK + j] += tau * d[3]
                x[4 * BLOCK + j] += tau * d[4]
                x[5 * BLOCK + j] += tau * d[5]
                x[6 * BLOCK + j] += tau * d[6]
                x[7 * BLOCK + j] += tau * d[7]
                x[8 * BLOCK + j] += tau * d[8]
                x[9 * BLOCK + j] += tau * d[9]
                x[10 * BLOCK + j] += tau * d[10]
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
                    noise_state[m0 + j, n] = nst[n * BLOCK + j]


def _twin_chunk(k0, k1, tau, ta, tb, tsub, m_sub, legs, E_true, E_comp, err, truth_u, ileg_arr,
                ideal_x, real_x, out_shared, out_real, decim):
    """One member: truth, ideal computer and real computer + platform in one step loop.

    The same equations as :func:`_shared_chunk` followed by :func:`_members_chunk`, without
    the stage buffer: the ideal and the real computer advance side by side, so their
    dependency chains overlap. ``out_real`` (n_out, 11) receives the real state.
    """
    ns = tb.shape[0]
    k1v = np.empty(6)
    k2v = np.empty(6)
    k3v = np.empty(6)
    k4v = np.empty(6)
    tmp = np.empty(6)
    sub = np.empty((m_sub + 1, 5))
    K = np.empty((ns, N_IDEAL))
    Kr = np.empty((ns, N_REAL))
    xs = np.empty(N_IDEAL)
    xrs = np.empty(N_REAL)
    dx = np.empty(N_IDEAL)
    dxr = np.empty(N_REAL)
    om = np.empty(3)
    omr = np.empty(3)
    zero_err = np.zeros(N_ERR)
    zero_om = np.zeros(3)
    ileg = ileg_arr[0]
    rest_leg = -1
    left = decim - k0 % decim  # steps to the next output row (no integer division per step)
    for k in range(k0, k1):
        ileg, rest_leg = advance_truth(k, tau, m_sub, legs, ileg, rest_leg, E_true, truth_u, sub,
                                       k1v, k2v, k3v, k4v, tmp)
        if ns == 1:
            sg = sub[0]
            computer_rhs(ideal_x, False, sg, E_true, zero_err, zero_om, dx, om)
            computer_rhs(real_x, True, sg, E_comp, err, om, dxr, omr)
            for n in range(N_IDEAL):
                ideal_x[n] += tau * dx[n]
            for n in range(N_REAL):
                real_x[n] += tau * dxr[n]
        else:
            for i in range(ns):
                stage_state(ideal_x, K, ta, i, tau, xs)
                stage_state(real_x, Kr, ta, i, tau, xrs)
                sg = sub[tsub[i]]
                computer_rhs(xs, False, sg, E_true, zero_err, zero_om, K[i], om)
                computer_rhs(xrs, True, sg, E_comp, err, om, Kr[i], omr)
            rk_combine(ideal_x, K, tb, tau)
            rk_combine(real_x, Kr, tb, tau)
        left -= 1
        if left == 0:
            left = decim
            r = (k + 1) // decim
            tt = (k + 1) * tau
            write_shared_row(out_shared, r, tt, truth_u, legs, leg_index(legs, tt, ileg), ideal_x)
            for n in range(N_REAL):
                out_real[r, n] = real_x[n]
    ileg_arr[0] = ileg


def _clone(func, name):
    """A copy of ``func`` under another name: numba's on-disk cache is keyed by the
    function's qualified name, so a serial and a parallel compilation of one Python
    function would otherwise overwrite (or load) each other's machine code."""
    g = types.FunctionType(func.__code__, func.__globals__, name, func.__defaults__, func.__closure__)
    g.__qualname__ = name
    g.__doc__ = func.__doc__
    return g


# Both chunk kernels are compiled with parallel=True: besides running the members' prange
# on all cores, numba's parallel pipeline makes this serial step loop 2.5-3x faster on one
# core (measured: shared 64 -> 26 ns/step, member 77 -> 26 ns/step; bench/bench_kernels.py),
# with bit-identical results (tests/test_kernel_vs_numpy.py, tests/test_batch.py).
shared_chunk = njit(cache=True, parallel=True)(_clone(_shared_chunk, "shared_chunk"))
members_chunk = njit(cache=True, parallel=True)(_clone(_members_chunk, "members_chunk"))
twin_chunk = njit(cache=True, parallel=True)(_clone(_twin_chunk, "twin_chunk"))
members_chunk_rect = njit(cache=True, parallel=True)(_clone(_members_chunk_rect, "members_chunk_rect"))
