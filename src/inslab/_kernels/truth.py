"""The truth of the direct simulation: the vehicle's profile, the true trihedron's Poisson
equation by RK4 on its own coarse grid, the true apparent accelerations, their interpolation to
the computers' step and stage times, and the output rows the truth writes.

The truth (performance, ``docs/performance.md``): the true motion is smooth within a leg, so
it is integrated by RK4 on its own coarse grid (P_TRUTH steps of at most H_NODE_MAX per truth
step, each turning at most TURN_NODE_MAX) and its signals are interpolated to the computers'
step and stage times by the polynomial through the P_TRUTH + 1 nodes. A truth step never
spans a leg boundary nor a chunk boundary. Every kernel walks the truth steps with the same
building blocks: :func:`truth_buffers` (its work arrays), :func:`truth_step` (the next truth
step and its table) and :func:`shared_row` (an output row of the truth and ideal computer).
Layouts: :mod:`inslab._kernels.twin`.
"""
import numpy as np
from numba import njit

from inslab._kernels import geodesy as _geodesy
from inslab._kernels.geodesy import GRAVITY_CONSTANT, GRAVITY_SPHERE
from inslab._kernels.layout import (
    E_A,
    E_E2,
    E_EPS,
    E_F,
    E_GAMMA_E,
    E_GCONST,
    E_GKIND,
    E_GM,
    E_K,
    E_M,
    E_U,
)

_G = _geodesy.jitted()
plane_inverse_radii = _G.plane_inverse_radii
relative_rates = _G.relative_rates
fma = _G.fma
somigliana_gravity = _G.somigliana_gravity
sphere_gravity = _G.sphere_gravity
trihedron_inverse_radii = _G.trihedron_inverse_radii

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



@njit(cache=True)
def truth_row_u(tab, kk1, kA, kB, sc, truth_u, ns, u_out):
    """The true cosines at the end of step kk1 - 1 of the truth step kA..kB: the node
    ``truth_u`` at its end, else interpolated (``sc`` = P_TRUTH / (kB - kA))."""
    if kk1 == kB:
        for n in range(6):
            u_out[n] = truth_u[n]
    else:
        truth_interp(tab, (kk1 - kA) * sc, ns, 6, u_out)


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


# -- the building blocks of every kernel's truth loop -----------------------------------------
@njit(cache=True, inline="always")
def truth_buffers(n_sig):
    """The work arrays of a kernel's truth: ``work`` (5, 6) (the RK4 stages and state of
    :func:`truth_rk4_step`), the table ``tab`` (P_TRUTH + 1, n_sig + 6) and the node row
    ``node`` (n_sig) of :func:`truth_macro`, the interpolated signals ``sig`` (n_sig) and the
    output row's cosines ``urow`` (6)."""
    return (np.empty((5, 6)), np.empty((P_TRUTH + 1, n_sig + 6)), np.empty(n_sig), np.empty(n_sig),
            np.empty(6))


@njit(cache=True)
def truth_step(kA, k1, tau, legs, ileg, E, truth_u, tab, node, work):
    """The truth step that starts at computer step kA of a chunk ending at k1: the leg of its
    first step's midpoint (searched from ``ileg``), its end kB (:func:`macro_end`) and its table
    ``tab`` (:func:`truth_macro`, ``truth_u`` advanced to kB tau). Returns (ileg, kB, rest, sc)
    with ``rest`` the vehicle at rest and sc = P_TRUTH / (kB - kA) node spacings per step."""
    ileg = leg_index(legs, kA * tau + 0.5 * tau, ileg)
    kB, rest = macro_end(legs, ileg, kA, k1, tau)
    truth_macro(kA, kB, tau, legs, ileg, rest, E, truth_u, tab, node, work[0], work[1], work[2], work[3],
                work[4])
    return ileg, kB, rest, P_TRUTH / (kB - kA)


@njit(cache=True, inline="always")
def stage_fractions(tsub, m_sub):
    """The stages' times as fractions of the step [-]: tsub[i] / m_sub (explicit RK tableau)."""
    cst = np.empty(tsub.shape[0])
    for i in range(tsub.shape[0]):
        cst[i] = tsub[i] / m_sub
    return cst


@njit(cache=True)
def shared_row(out, k, tau, decim, tab, kA, kB, sc, truth_u, ns, urow, legs, ileg, ideal_x):
    """Output row (k + 1) / decim of the truth and the ideal computer at the end of step k of the
    truth step kA..kB (:func:`truth_row_u`, :func:`write_shared_row`); returns the row."""
    r = (k + 1) // decim
    tt = (k + 1) * tau
    truth_row_u(tab, k + 1, kA, kB, sc, truth_u, ns, urow)
    write_shared_row(out, r, tt, urow, legs, leg_index(legs, tt, ileg), ideal_x)
    return r
