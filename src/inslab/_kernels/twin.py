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
- Truth table ``tab`` (P_TRUTH + 1, n_sig + 6): forward differences of the truth signals
  (a_xi, a_eta, a_zeta, hdot, h [, cos chi, sin chi]) and of the true cosines (6) at the
  P_TRUTH + 1 nodes of the current truth step (:func:`truth_macro`).

The equations are those of ``docs/model.md``; the NumPy twin implements the same page
independently.

The truth (performance, ``docs/performance.md``): the true motion is smooth within a leg, so
it is integrated by RK4 on its own coarse grid (P_TRUTH steps of at most H_NODE_MAX per truth
step, each turning at most TURN_NODE_MAX) and its signals are interpolated to the computers'
step and stage times by the polynomial through the P_TRUTH + 1 nodes. A truth step never
spans a leg boundary nor a chunk boundary. The computers' Earth radius is updated by Newton
steps from its previous value (:func:`inslab._kernels.geodesy.earth_radius_newton`) instead
of a square root and two divisions per right-hand side.
"""
import types

import numpy as np
from numba import njit, prange

from inslab._kernels import geodesy as _geodesy
from inslab._kernels.geodesy import GRAVITY_CONSTANT, GRAVITY_SPHERE

_G = _geodesy.jitted()
earth_radius_newton = _G.earth_radius_newton
earth_radius_newton_start = _G.earth_radius_newton_start
plane_inverse_radii = _G.plane_inverse_radii
relative_rates = _G.relative_rates
trihedron_rates = _G.trihedron_rates
fma = _G.fma
somigliana_gravity = _G.somigliana_gravity
sphere_gravity = _G.sphere_gravity
trihedron_inverse_radii = _G.trihedron_inverse_radii
from inslab.noise import N_STATE as N_NOISE_STATE
from inslab.noise import N_STEP_CHANNELS as N_NOISE_CHANNELS
from inslab.noise import BLOCK_STEPS as NOISE_BLOCK_STEPS
from inslab.noise import STATE_ROWS as NOISE_STATE_ROWS
from inslab.noise import block_fill as noise_block_fill
from inslab.noise import block_terms as noise_block_terms
from inslab.noise import block_work as noise_block_work
from inslab.noise import block_setup as noise_block_setup
from inslab.noise import groups_on as noise_groups_on
from inslab.noise import pair_range as noise_pair_range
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
N_SIG = 5  # truth signals: a_xi, a_eta, a_zeta, hdot, h

#: truth RK4 steps (and degree of the signal interpolation) per truth step (truth_interp
#: is written out for 4)
P_TRUTH = 4
#: largest truth RK4 step [s]
H_NODE_MAX = 0.5
#: largest heading change per truth RK4 step on a turning leg [rad]
TURN_NODE_MAX = 0.01
# Interpolation error of a signal f over a truth step of nodes h apart (degree 4, equispaced):
# |f^(5)| h^5 max|x(x-1)...(x-4)| / 5! <= 0.03 |f^(5)| h^5. On a turn f ~ A cos(theta_dot t)
# with A = s theta_dot, so the error is <= 0.03 A (theta_dot h)^5 <= 3e-12 A (TURN_NODE_MAX):
# 3e-11 m/s^2 (3 ng) in a 10 m/s^2 turn; the slow parts (Earth rate, v/R < 2e-4 rad/s) add
# < 0.03 * 10 * (1e-4)^5 m/s^2. The truth's RK4 at h <= 0.5 s has a local error ~ (v/R)
# (theta_dot h)^4 h / 2880 < 1e-17 per step (tests/test_truth.py: GeographicLib, DOP853).


@njit(cache=True)
def leg_index(legs, t, i0):
    """Index of the leg containing t, searching forward from i0."""
    i = i0
    n = legs.shape[0]
    while i + 1 < n and t >= legs[i + 1, 0]:
        i += 1
    while i > 0 and t < legs[i, 0]:
        i -= 1
    return i


@njit(cache=True)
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


@njit(cache=True)
def gravity(E, sin_lat, h):
    """Normal gravity of the packed Earth vector [m/s^2]."""
    kind = E[E_GKIND]
    if kind == GRAVITY_CONSTANT:
        return E[E_GCONST]
    if kind == GRAVITY_SPHERE:
        return sphere_gravity(E[E_GM], E[E_A], E[E_U], np.sqrt(max(0.0, 1.0 - sin_lat * sin_lat)), h)
    return somigliana_gravity(E[E_A], E[E_F], E[E_E2], E[E_GAMMA_E], E[E_K], E[E_M], sin_lat, h)


@njit(cache=True)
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

    The whole step uses leg ``i`` (the leg of the computer steps' midpoints; its linear profile
    is exact up to the step's ends, so a leg boundary on the grid costs no accuracy).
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


@njit(cache=True)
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


@njit(cache=True)
def truth_signals_at(u6s, t, legs, leg_idx, E, out):
    """:func:`truth_signals` at many times: row n of ``out`` (n, 5) from the true cosines
    ``u6s[n]`` at ``t[n]`` on leg ``leg_idx[n]`` (for the error model's reference)."""
    for n in range(t.shape[0]):
        truth_signals(u6s[n], legs, leg_idx[n], t[n], E, out[n])


# -- the truth on its coarse grid -----------------------------------------------------------
@njit(cache=True)
def macro_end(legs, ileg, kA, k1, tau):
    """End kB (exclusive) of the truth step that starts at computer step kA on leg ``ileg``,
    and whether the vehicle is at rest on that leg.

    The truth step ends at k1 (the chunk's end), at the first step whose midpoint lies in a
    later leg, and (when moving) after P_TRUTH RK4 steps of at most H_NODE_MAX and of at most
    TURN_NODE_MAX of heading change each.
    """
    kB = k1
    if ileg + 1 < legs.shape[0]:
        tn = legs[ileg + 1, 0]
        n = int(tn / tau)
        if n < kA + 1:
            n = kA + 1
        while n < kB and n * tau + 0.5 * tau < tn:
            n += 1
        while n > kA + 1 and (n - 1) * tau + 0.5 * tau >= tn:
            n -= 1
        if n < kB:
            kB = n
    rest = legs[ileg, 1] == 0.0 and legs[ileg, 2] == 0.0 and legs[ileg, 6] == 0.0
    if not rest:
        hn = H_NODE_MAX
        thd = abs(legs[ileg, 4])
        if thd * hn > TURN_NODE_MAX:
            hn = TURN_NODE_MAX / thd
        m = int(P_TRUTH * hn / tau)
        if m < 1:
            m = 1
        if kA + m < kB:
            kB = kA + m
    return kB, rest


@njit(cache=True)
def truth_macro(kA, kB, tau, legs, ileg, rest, E, truth_u, tab, node, k1v, k2v, k3v, k4v, tmp):
    """One truth step over computer steps kA..kB on leg ``ileg``: advance ``truth_u`` to
    t = kB tau by P_TRUTH RK4 steps and fill ``tab`` (P_TRUTH + 1, n_sig + 6) with the forward
    differences of the signals (:func:`truth_signals`, n_sig = ``node.shape[0]``) and of the
    cosines at the P_TRUTH + 1 equispaced nodes. At rest the truth is constant: one
    evaluation, zero differences. Evaluate with :func:`truth_interp`.
    """
    ns = node.shape[0]
    tA = kA * tau
    truth_signals(truth_u, legs, ileg, tA, E, node)
    for n in range(ns):
        tab[0, n] = node[n]
    for n in range(6):
        tab[0, ns + n] = truth_u[n]
    if rest:
        for j in range(1, P_TRUTH + 1):
            for n in range(ns + 6):
                tab[j, n] = 0.0
        return
    hT = (kB - kA) * tau / P_TRUTH
    for j in range(1, P_TRUTH + 1):
        truth_rk4_step(truth_u, tA + (j - 1) * hT, hT, legs, ileg, E, k1v, k2v, k3v, k4v, tmp)
        truth_signals(truth_u, legs, ileg, tA + j * hT, E, node)
        for n in range(ns):
            tab[j, n] = node[n]
        for n in range(6):
            tab[j, ns + n] = truth_u[n]
    for lvl in range(1, P_TRUTH + 1):
        for j in range(P_TRUTH, lvl - 1, -1):
            for n in range(ns + 6):
                tab[j, n] -= tab[j - 1, n]


@njit(cache=True)
def truth_interp(tab, x, n0, n, out):
    """out[0:n] = channels n0..n0+n-1 of the truth table at x (in node spacings, 0..P_TRUTH),
    Newton's forward-difference form (exact at the nodes; constant at rest)."""
    w1 = x - 1.0
    w2 = (x - 2.0) * (1.0 / 3.0)
    w3 = (x - 3.0) * 0.25
    for c in range(n):
        # P_TRUTH = 4: f0 + x (d1 + (x-1)/2 (d2 + (x-2)/3 (d3 + (x-3)/4 d4)))
        r = fma(w3, tab[4, n0 + c], tab[3, n0 + c])
        r = fma(w2, r, tab[2, n0 + c])
        r = fma(0.5 * w1, r, tab[1, n0 + c])
        out[c] = fma(x, r, tab[0, n0 + c])


# -- the computers ----------------------------------------------------------------------------
@njit(cache=True)
def earth_scalars(E):
    """The packed Earth vector as the scalars the computers take: a, e2, eps, U and the
    coefficients of -W + g' in :func:`rhs_core`: cw (W on, 1.0 / 0.0), ca = (cw - 2 ct) U,
    cb = (cg - 2 ct) U^2, cc = 2 ct U, with ct = 1.0 for W without its Coriolis part and
    cg = 1.0 for g' on (else 0.0)."""
    cor = E[E_CORIOLIS]
    U = E[E_U]
    cw = 1.0 if cor != CORIOLIS_NONE else 0.0
    ct = 1.0 if cor == CORIOLIS_TRANSPORT_ONLY else 0.0
    cg = 1.0 if E[E_GPROJ] != 0.0 else 0.0
    return E[E_A], E[E_E2], E[E_EPS], U, cw, (cw - 2.0 * ct) * U, (cg - 2.0 * ct) * U * U, 2.0 * ct * U


#: error-vector entries that the kernels hold in gain form 1 + k (:func:`gain_form`)
GAIN_ENTRIES = (ER_I2_GAIN, ER_I2_GAIN + 1, ER_SCALE, ER_SCALE + 1, ER_I1_GAIN, ER_I1_GAIN + 1,
                ER_CORR_GAIN, ER_CORR_GAIN + 1, ER_CORR_GAIN + 2)


@njit(cache=True)
def gain_form(err):
    """A copy of the packed error vector with the gain-type factors (scale, integrator and
    correction gains) as 1 + k: the form :func:`rhs_core` reads (computed once, not per step)."""
    g = err.copy()
    for n in GAIN_ENTRIES:
        g[n] += 1.0
    return g


@njit(cache=True, inline="always")
def rhs_core(u11, u21, u31, u12, u22, u32, Vx, Vy, alx, aly, alz, ax, ay, az, hd, re, inv_re,
             eps, U, cw, ca, cb, cc, err, j0, js, ox, oy, oz, with_alpha):
    """The computers' right-hand side on scalars (docs/model.md, "The computers").

    ``re`` and ``inv_re`` are the computer's R_E and 1/R_E at this state (exact, or by
    :func:`earth_radius_newton`). Earth and model coefficients as from :func:`earth_scalars`;
    they multiply their terms, so the code has no branches and vectorises across members.
    The factors are read from ``err`` in gain form (:func:`gain_form`) at ``j0 + n * js`` for
    factor component n (js = 1 for a packed error vector; js = block width for the blocked
    member layout). Returns the 11 derivatives (6 cosines, 2 velocities, 3 platform angles)
    and the computed absolute rate omega~ (3). ``with_alpha`` False is the ideal computer: no
    platform angles and no factors (``err`` is not read).
    """
    wx, wy = trihedron_rates(eps, u11, u21, inv_re, Vx, Vy)
    wz = U * u31
    if with_alpha:
        rx = err[j0 + ER_I2_GAIN * js] * (wx - U * u11) + err[j0 + ER_I2_OFF * js]
        ry = err[j0 + (ER_I2_GAIN + 1) * js] * (wy - U * u21) + err[j0 + (ER_I2_OFF + 1) * js]
        mx = err[j0 + ER_SCALE * js] * (ax + alz * ay - aly * az) + err[j0 + ER_BIAS * js]
        my = err[j0 + (ER_SCALE + 1) * js] * (ay - alz * ax + alx * az) + err[j0 + (ER_BIAS + 1) * js]
    else:  # the ideal computer: no factors
        rx = wx - U * u11
        ry = wy - U * u21
        mx = ax
        my = ay
    # -W + g' expanded (docs/model.md step 5): W = cw (w x V)_h - ct 2 U x v' with
    # v' = V - U R_E (u21, -u11), v'_zeta = hdot, and g' = cg U^2 R_E u31 (u11, u21)
    cbre = cb * re
    fx = u31 * (ca * Vy + cbre * u11) - hd * (cw * wy - cc * u21)
    fy = u31 * (cbre * u21 - ca * Vx) + hd * (cw * wx - cc * u11)
    dax = 0.0
    day = 0.0
    daz = 0.0
    if not with_alpha:
        dvx = mx + fx
        dvy = my + fy
    else:
        dvx = err[j0 + ER_I1_GAIN * js] * (mx + fx + err[j0 + ER_I1_OFF * js])
        dvy = err[j0 + (ER_I1_GAIN + 1) * js] * (my + fy + err[j0 + (ER_I1_OFF + 1) * js])
        dax = err[j0 + ER_CORR_GAIN * js] * wx - ox + err[j0 + ER_DRIFT * js] - (oy * alz - oz * aly)
        day = err[j0 + (ER_CORR_GAIN + 1) * js] * wy - oy + err[j0 + (ER_DRIFT + 1) * js] - (oz * alx - ox * alz)
        daz = err[j0 + (ER_CORR_GAIN + 2) * js] * wz - oz + err[j0 + (ER_DRIFT + 2) * js] - (ox * aly - oy * alx)
    # Poisson with rho_zeta = omega~'_zeta = 0 (omega~_zeta = U u31 exactly)
    return (-ry * u31, rx * u31, ry * u11 - rx * u21,
            -ry * u32, rx * u32, ry * u12 - rx * u22,
            dvx, dvy, dax, day, daz, wx, wy, wz)


@njit(cache=True, inline="always")
def computer_rhs(x, with_alpha, sig, E, err, om_ref, dx, om_out, rq):
    """Right-hand side of a computer on arrays (ideal: with_alpha False, err zero; real: True).

    ``x`` the state (8 or 11), ``sig`` the truth a_xi, a_eta, a_zeta, hdot, h at the stage
    time, ``err`` the packed error vector, ``om_ref`` the ideal (reference) absolute rate for
    the platform equation (``err`` in gain form, :func:`gain_form`), ``rq`` (2) the computer's Newton pair (r, 1/R_E) of
    :func:`earth_radius_newton`, updated in place. Writes dx and the computed absolute rate
    omega~ into om_out.
    """
    if with_alpha:
        alx = x[8]
        aly = x[9]
        alz = x[10]
    else:
        alx = 0.0
        aly = 0.0
        alz = 0.0
    a, e2, eps, U, cw, ca, cb, cc = earth_scalars(E)
    re, r, q = earth_radius_newton(a, e2, x[2], sig[4], rq[0], rq[1])
    rq[0] = r
    rq[1] = q
    d = rhs_core(x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], alx, aly, alz,
                 sig[0], sig[1], sig[2], sig[3], re, q, eps, U, cw, ca, cb, cc, err, 0, 1,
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


@njit(cache=True)
def newton_init(E, u31, h, rq):
    """Exact Newton pair (r, 1/R_E) of a computer (Earth vector E) at u31 and h into ``rq``."""
    r, q = earth_radius_newton_start(E[E_A], E[E_E2], u31, h)
    rq[0] = r
    rq[1] = q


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
    """x += tau sum_i b[i] K[i] (the end of an explicit RK step), in place (the last
    operation a fused multiply-add, as in the rectangle kernels)."""
    for n in range(x.shape[0]):
        acc = 0.0
        for i in range(tb.shape[0]):
            acc += tb[i] * K[i, n]
        x[n] = fma(tau, acc, x[n])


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


@njit(cache=True)
def truth_row_u(tab, kk1, kA, kB, sc, truth_u, ns, u_out):
    """The true cosines at the end of step kk1 - 1 of the truth step kA..kB: the node
    ``truth_u`` at its end, else interpolated (``sc`` = P_TRUTH / (kB - kA))."""
    if kk1 == kB:
        for n in range(6):
            u_out[n] = truth_u[n]
    else:
        truth_interp(tab, (kk1 - kA) * sc, ns, 6, u_out)


def _shared_chunk(k0, k1, tau, ta, tb, tsub, m_sub, legs, E_true, truth_u, ileg_arr, ideal_x,
                  stage_buf, out_shared, decim):
    """Advance truth and the ideal computer over steps k0..k1-1; fill stage_buf and outputs.

    ``ta``/``tb`` the tableau; stage i is at t_k + (tsub[i] / m_sub) tau. ``ileg_arr[0]``
    carries the current leg index between chunks. The truth advances by truth steps
    (:func:`truth_macro`) and its signals are interpolated to the stage times.
    """
    ns = tb.shape[0]
    k1v = np.empty(6)
    k2v = np.empty(6)
    k3v = np.empty(6)
    k4v = np.empty(6)
    tmp = np.empty(6)
    tab = np.empty((P_TRUTH + 1, N_SIG + 6))
    node = np.empty(N_SIG)
    sig = np.empty(N_SIG)
    urow = np.empty(6)
    rq = np.empty(2)
    K = np.empty((ns, N_IDEAL))
    xs = np.empty(N_IDEAL)
    om = np.empty(3)
    zero_err = np.zeros(N_ERR)
    zero_om = np.zeros(3)
    cst = np.empty(ns)
    for i in range(ns):
        cst[i] = tsub[i] / m_sub
    ileg = ileg_arr[0]
    left = decim - k0 % decim  # steps to the next output row (no integer division per step)
    kA = k0
    while kA < k1:
        ileg = leg_index(legs, kA * tau + 0.5 * tau, ileg)
        kB, rest = macro_end(legs, ileg, kA, k1, tau)
        truth_macro(kA, kB, tau, legs, ileg, rest, E_true, truth_u, tab, node, k1v, k2v, k3v, k4v, tmp)
        if kA == k0:
            newton_init(E_true, ideal_x[2], tab[0, 4], rq)
        sc = P_TRUTH / (kB - kA)
        for k in range(kA, kB):
            row = k - k0
            for i in range(ns):
                stage_state(ideal_x, K, ta, i, tau, xs)
                truth_interp(tab, (k - kA + cst[i]) * sc, 0, N_SIG, sig)
                computer_rhs(xs, False, sig, E_true, zero_err, zero_om, K[i], om, rq)
                for n in range(N_SIG):
                    stage_buf[row, i, n] = sig[n]
                stage_buf[row, i, 5] = om[0]
                stage_buf[row, i, 6] = om[1]
                stage_buf[row, i, 7] = om[2]
            rk_combine(ideal_x, K, tb, tau)
            left -= 1
            if left == 0:
                left = decim
                r = (k + 1) // decim
                tt = (k + 1) * tau
                truth_row_u(tab, k + 1, kA, kB, sc, truth_u, N_SIG, urow)
                write_shared_row(out_shared, r, tt, urow, legs, leg_index(legs, tt, ileg), ideal_x)
        kA = kB
    ileg_arr[0] = ileg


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
        K = np.empty((ns, N_REAL))
        xs = np.empty(N_REAL)
        om = np.empty(3)
        rq = np.empty(2)
        newton_init(E_comp, x[2], stage_buf[0, 0, 4], rq)
        for k in range(k0, k1):
            row = k - k0
            if noisy:  # drift and bias are additive entries: gain_form left them as errs'
                noise_step_terms(noise_p, noise_keys[mbr, 0], noise_keys[mbr, 1], k, nst, nbuf, nw)
                for n in range(3):
                    err[ER_DRIFT + n] = errs[mbr, ER_DRIFT + n] + nbuf[n]
                err[ER_BIAS] = errs[mbr, ER_BIAS] + nbuf[3]
                err[ER_BIAS + 1] = errs[mbr, ER_BIAS + 1] + nbuf[4]
            for i in range(ns):
                stage_state(x, K, ta, i, tau, xs)
                sg = stage_buf[row, i]
                computer_rhs(xs, True, sg, E_comp, err, sg[5:8], K[i], om, rq)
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
_RQ = N_REAL + N_ERR  # rows of the Newton pair (r, 1/R_E) in a block's buffer
# noise on: the rows below follow (a block's buffer has _NW rows; without noise _NS)
_NS = _RQ + 2  # the noise states over a fill's steps (noise.block_terms)
_NC = _NS + N_NOISE_STATE * NOISE_STATE_ROWS  # the constant drift (3) and bias (2), each for BLOCK_STEPS steps
_NE = _NC + 5 * NOISE_BLOCK_STEPS  # the factors of each step ahead: factor n, step s in row _NE + n BLOCK_STEPS + s
_NW = _NE + N_ERR * NOISE_BLOCK_STEPS


@njit(cache=True, inline="always")
def _block_member_step(x, j, eo, es, tau, a, e2, h, ax, ay, az, hd, ox, oy, oz, eps, U, cw, ca, cb, cc):
    """One rectangle step of member j of a block (the loop body of :func:`_members_chunk_rect`:
    the Newton pair of the Earth radius, the right-hand side, the state update), with the
    factors read at x[eo + n es] for factor n."""
    re, r, q = earth_radius_newton(a, e2, x[2 * BLOCK + j], h, x[_RQ * BLOCK + j],
                                   x[(_RQ + 1) * BLOCK + j])
    x[_RQ * BLOCK + j] = r
    x[(_RQ + 1) * BLOCK + j] = q
    d = rhs_core(x[j], x[BLOCK + j], x[2 * BLOCK + j], x[3 * BLOCK + j], x[4 * BLOCK + j],
                 x[5 * BLOCK + j], x[6 * BLOCK + j], x[7 * BLOCK + j], x[8 * BLOCK + j],
                 x[9 * BLOCK + j], x[10 * BLOCK + j], ax, ay, az, hd, re, q,
                 eps, U, cw, ca, cb, cc, x, eo, es, ox, oy, oz, True)
    # written out (not a loop over the tuple) so that the loop over j vectorises;
    # fma as in twin_chunk_rect (the same results bit for bit)
    x[j] = fma(tau, d[0], x[j])
    x[BLOCK + j] = fma(tau, d[1], x[BLOCK + j])
    x[2 * BLOCK + j] = fma(tau, d[2], x[2 * BLOCK + j])
    x[3 * BLOCK + j] = fma(tau, d[3], x[3 * BLOCK + j])
    x[4 * BLOCK + j] = fma(tau, d[4], x[4 * BLOCK + j])
    x[5 * BLOCK + j] = fma(tau, d[5], x[5 * BLOCK + j])
    x[6 * BLOCK + j] = fma(tau, d[6], x[6 * BLOCK + j])
    x[7 * BLOCK + j] = fma(tau, d[7], x[7 * BLOCK + j])
    x[8 * BLOCK + j] = fma(tau, d[8], x[8 * BLOCK + j])
    x[9 * BLOCK + j] = fma(tau, d[9], x[9 * BLOCK + j])
    x[10 * BLOCK + j] = fma(tau, d[10], x[10 * BLOCK + j])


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
    tab = np.empty((P_TRUTH + 1, N_SIG + 6))
    node = np.empty(N_SIG)
    sig = np.empty(N_SIG)
    urow = np.empty(6)
    rq = np.empty(2)
    rqr = np.empty(2)
    K = np.empty((ns, N_IDEAL))
    Kr = np.empty((ns, N_REAL))
    xs = np.empty(N_IDEAL)
    xrs = np.empty(N_REAL)
    om = np.empty(3)
    omr = np.empty(3)
    zero_err = np.zeros(N_ERR)
    zero_om = np.zeros(3)
    cst = np.empty(ns)
    for i in range(ns):
        cst[i] = tsub[i] / m_sub
    errg = gain_form(err)
    ileg = ileg_arr[0]
    left = decim - k0 % decim
    kA = k0
    while kA < k1:
        ileg = leg_index(legs, kA * tau + 0.5 * tau, ileg)
        kB, rest = macro_end(legs, ileg, kA, k1, tau)
        truth_macro(kA, kB, tau, legs, ileg, rest, E_true, truth_u, tab, node, k1v, k2v, k3v, k4v, tmp)
        if kA == k0:
            newton_init(E_true, ideal_x[2], tab[0, 4], rq)
            newton_init(E_comp, real_x[2], tab[0, 4], rqr)
        sc = P_TRUTH / (kB - kA)
        for k in range(kA, kB):
            for i in range(ns):
                stage_state(ideal_x, K, ta, i, tau, xs)
                stage_state(real_x, Kr, ta, i, tau, xrs)
                truth_interp(tab, (k - kA + cst[i]) * sc, 0, N_SIG, sig)
                computer_rhs(xs, False, sig, E_true, zero_err, zero_om, K[i], om, rq)
                computer_rhs(xrs, True, sig, E_comp, errg, om, Kr[i], omr, rqr)
            rk_combine(ideal_x, K, tb, tau)
            rk_combine(real_x, Kr, tb, tau)
            left -= 1
            if left == 0:
                left = decim
                r = (k + 1) // decim
                tt = (k + 1) * tau
                truth_row_u(tab, k + 1, kA, kB, sc, truth_u, N_SIG, urow)
                write_shared_row(out_shared, r, tt, urow, legs, leg_index(legs, tt, ileg), ideal_x)
                for n in range(N_REAL):
                    out_real[r, n] = real_x[n]
        kA = kB
    ileg_arr[0] = ileg


@njit(cache=True)
def twin_chunk_rect(k0, k1, tau, ta, tb, tsub, m_sub, legs, E_true, E_comp, err, truth_u, ileg_arr,
                    ideal_x, real_x, out_shared, out_real, decim):
    """:func:`twin_chunk` for the rectangle scheme (the arguments of twin_chunk; ``ta``,
    ``tb``, ``tsub``, ``m_sub`` are not read): the same equations and results bit for bit,
    with both computers' states in scalar variables (registers) across the step loop.
    """
    k1v = np.empty(6)
    k2v = np.empty(6)
    k3v = np.empty(6)
    k4v = np.empty(6)
    tmp = np.empty(6)
    tab = np.empty((P_TRUTH + 1, N_SIG + 6))
    node = np.empty(N_SIG)
    sig = np.empty(N_SIG)
    urow = np.empty(6)
    at, e2t, epst, Ut, cwt, cat, cbt, cct = earth_scalars(E_true)
    ac, e2c, epsc, Uc, cwc, cac, cbc, ccc = earth_scalars(E_comp)
    errg = gain_form(err)
    x0, x1, x2, x3, x4, x5, x6, x7 = (ideal_x[0], ideal_x[1], ideal_x[2], ideal_x[3], ideal_x[4],
                                      ideal_x[5], ideal_x[6], ideal_x[7])
    y0, y1, y2, y3, y4, y5, y6, y7, y8, y9, y10 = (real_x[0], real_x[1], real_x[2], real_x[3],
                                                   real_x[4], real_x[5], real_x[6], real_x[7],
                                                   real_x[8], real_x[9], real_x[10])
    rt = 0.0
    qt = 0.0
    rc = 0.0
    qc = 0.0
    ileg = ileg_arr[0]
    left = decim - k0 % decim
    kA = k0
    while kA < k1:
        ileg = leg_index(legs, kA * tau + 0.5 * tau, ileg)
        kB, rest = macro_end(legs, ileg, kA, k1, tau)
        truth_macro(kA, kB, tau, legs, ileg, rest, E_true, truth_u, tab, node, k1v, k2v, k3v, k4v, tmp)
        if kA == k0:
            rt, qt = earth_radius_newton_start(at, e2t, x2, tab[0, 4])
            rc, qc = earth_radius_newton_start(ac, e2c, y2, tab[0, 4])
        sc = P_TRUTH / (kB - kA)
        ax = tab[0, 0]
        ay = tab[0, 1]
        az = tab[0, 2]
        hd = tab[0, 3]
        h = tab[0, 4]
        for k in range(kA, kB):
            if not rest:
                truth_interp(tab, (k - kA + 0.0) * sc, 0, N_SIG, sig)
                ax = sig[0]
                ay = sig[1]
                az = sig[2]
                hd = sig[3]
                h = sig[4]
            re_t, rt, qt = earth_radius_newton(at, e2t, x2, h, rt, qt)
            d = rhs_core(x0, x1, x2, x3, x4, x5, x6, x7, 0.0, 0.0, 0.0, ax, ay, az, hd, re_t, qt,
                         epst, Ut, cwt, cat, cbt, cct, errg, 0, 1, 0.0, 0.0, 0.0, False)
            re_c, rc, qc = earth_radius_newton(ac, e2c, y2, h, rc, qc)
            e = rhs_core(y0, y1, y2, y3, y4, y5, y6, y7, y8, y9, y10, ax, ay, az, hd, re_c, qc,
                         epsc, Uc, cwc, cac, cbc, ccc, errg, 0, 1, d[11], d[12], d[13], True)
            x0 = fma(tau, d[0], x0)
            x1 = fma(tau, d[1], x1)
            x2 = fma(tau, d[2], x2)
            x3 = fma(tau, d[3], x3)
            x4 = fma(tau, d[4], x4)
            x5 = fma(tau, d[5], x5)
            x6 = fma(tau, d[6], x6)
            x7 = fma(tau, d[7], x7)
            y0 = fma(tau, e[0], y0)
            y1 = fma(tau, e[1], y1)
            y2 = fma(tau, e[2], y2)
            y3 = fma(tau, e[3], y3)
            y4 = fma(tau, e[4], y4)
            y5 = fma(tau, e[5], y5)
            y6 = fma(tau, e[6], y6)
            y7 = fma(tau, e[7], y7)
            y8 = fma(tau, e[8], y8)
            y9 = fma(tau, e[9], y9)
            y10 = fma(tau, e[10], y10)
            left -= 1
            if left == 0:
                left = decim
                r = (k + 1) // decim
                tt = (k + 1) * tau
                ideal_x[0] = x0
                ideal_x[1] = x1
                ideal_x[2] = x2
                ideal_x[3] = x3
                ideal_x[4] = x4
                ideal_x[5] = x5
                ideal_x[6] = x6
                ideal_x[7] = x7
                truth_row_u(tab, k + 1, kA, kB, sc, truth_u, N_SIG, urow)
                write_shared_row(out_shared, r, tt, urow, legs, leg_index(legs, tt, ileg), ideal_x)
                out_real[r, 0] = y0
                out_real[r, 1] = y1
                out_real[r, 2] = y2
                out_real[r, 3] = y3
                out_real[r, 4] = y4
                out_real[r, 5] = y5
                out_real[r, 6] = y6
                out_real[r, 7] = y7
                out_real[r, 8] = y8
                out_real[r, 9] = y9
                out_real[r, 10] = y10
        kA = kB
    ideal_x[0] = x0
    ideal_x[1] = x1
    ideal_x[2] = x2
    ideal_x[3] = x3
    ideal_x[4] = x4
    ideal_x[5] = x5
    ideal_x[6] = x6
    ideal_x[7] = x7
    real_x[0] = y0
    real_x[1] = y1
    real_x[2] = y2
    real_x[3] = y3
    real_x[4] = y4
    real_x[5] = y5
    real_x[6] = y6
    real_x[7] = y7
    real_x[8] = y8
    real_x[9] = y9
    real_x[10] = y10
    ileg_arr[0] = ileg


def _clone(func, name):
    """A copy of ``func`` under another name: numba's on-disk cache is keyed by the
    function's qualified name, so a serial and a parallel compilation of one Python
    function would otherwise overwrite (or load) each other's machine code."""
    g = types.FunctionType(func.__code__, func.__globals__, name, func.__defaults__, func.__closure__)
    g.__qualname__ = name
    g.__doc__ = func.__doc__
    return g


# The member kernels run their prange on all cores (parallel=True). The single-member and
# shared kernels are serial (no prange): compiled without the parallel pipeline, which costs
# seconds of compilation (docs/performance.md).
shared_chunk = njit(cache=True)(_clone(_shared_chunk, "shared_chunk"))
members_chunk = njit(cache=True, parallel=True)(_clone(_members_chunk, "members_chunk"))
twin_chunk = njit(cache=True)(_clone(_twin_chunk, "twin_chunk"))
members_chunk_rect = njit(cache=True, parallel=True)(_clone(_members_chunk_rect, "members_chunk_rect"))
