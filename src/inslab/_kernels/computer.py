"""The computers of the direct simulation: their right-hand side on scalars (:func:`rhs_core`,
docs/model.md "The computers") and the building blocks every kernel steps them with (the
Runge-Kutta stage and combination on arrays, the rectangle step on registers or on a block's
rows, the noise terms added to the factors). Layouts: :mod:`inslab._kernels.twin`.
"""
import numpy as np
from numba import njit

from inslab._kernels import geodesy as _geodesy
from inslab._kernels.layout import (
    CORIOLIS_NONE,
    CORIOLIS_TRANSPORT_ONLY,
    E_A,
    E_CORIOLIS,
    E_E2,
    E_EPS,
    E_GPROJ,
    E_U,
    ER_BIAS,
    ER_CORR_GAIN,
    ER_DRIFT,
    ER_I1_GAIN,
    ER_I1_OFF,
    ER_I2_GAIN,
    ER_I2_OFF,
    ER_SCALE,
    GAIN_ENTRIES,
    N_ERR,
)
from inslab.noise import step_terms as noise_step_terms

_G = _geodesy.jitted()
earth_radius_newton = _G.earth_radius_newton
earth_radius_newton_start = _G.earth_radius_newton_start
trihedron_rates = _G.trihedron_rates
fma = _G.fma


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



# -- the building blocks of the kernels' step loops -------------------------------------------
@njit(cache=True, inline="always")
def load8(a):
    """The 8 states a[0..7] as a tuple (held in registers across a step loop)."""
    return a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7]


@njit(cache=True, inline="always")
def load11(a):
    """The 11 states a[0..10] as a tuple (held in registers across a step loop)."""
    return a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8], a[9], a[10]


@njit(cache=True, inline="always")
def store8(a, s):
    """a[0..7] = the 8-tuple s."""
    a[0] = s[0]
    a[1] = s[1]
    a[2] = s[2]
    a[3] = s[3]
    a[4] = s[4]
    a[5] = s[5]
    a[6] = s[6]
    a[7] = s[7]


@njit(cache=True, inline="always")
def store11(a, s):
    """a[0..10] = the 11-tuple s."""
    store8(a, s)
    a[8] = s[8]
    a[9] = s[9]
    a[10] = s[10]


@njit(cache=True, inline="always")
def rect8(tau, d, s):
    """The rectangle step of the 8 states s with derivatives d[0..7]: s + tau d, each a fused
    multiply-add (every rectangle kernel's update: the same bits in each)."""
    return (fma(tau, d[0], s[0]), fma(tau, d[1], s[1]), fma(tau, d[2], s[2]), fma(tau, d[3], s[3]),
            fma(tau, d[4], s[4]), fma(tau, d[5], s[5]), fma(tau, d[6], s[6]), fma(tau, d[7], s[7]))


@njit(cache=True, inline="always")
def rect11(tau, d, s):
    """:func:`rect8` for the 11 states of a real computer (+ the platform angles)."""
    return (fma(tau, d[0], s[0]), fma(tau, d[1], s[1]), fma(tau, d[2], s[2]), fma(tau, d[3], s[3]),
            fma(tau, d[4], s[4]), fma(tau, d[5], s[5]), fma(tau, d[6], s[6]), fma(tau, d[7], s[7]),
            fma(tau, d[8], s[8]), fma(tau, d[9], s[9]), fma(tau, d[10], s[10]))


@njit(cache=True, inline="always")
def noisy_factors(noise_p, key0, key1, step, nst, nbuf, nw, err_const, err):
    """The drift and bias of ``err`` for generator step ``step``: the constants of
    ``err_const`` plus the step's noise terms (:func:`inslab.noise.step_terms` of the member's
    key ``key0``, ``key1``, its noise state ``nst`` advanced; ``nbuf`` (5), ``nw`` work)."""
    noise_step_terms(noise_p, key0, key1, step, nst, nbuf, nw)
    for n in range(3):
        err[ER_DRIFT + n] = err_const[ER_DRIFT + n] + nbuf[n]
    err[ER_BIAS] = err_const[ER_BIAS] + nbuf[3]
    err[ER_BIAS + 1] = err_const[ER_BIAS + 1] + nbuf[4]


@njit(cache=True, inline="always")
def member_output(out, m, k, decim, x):
    """After step k: the member's state ``x`` into its output row (k + 1) / decim of ``out``
    (members, n_out, n) when that step ends an output interval."""
    if (k + 1) % decim == 0:
        r = (k + 1) // decim
        for n in range(x.shape[0]):
            out[m, r, n] = x[n]


@njit(cache=True, inline="always")
def rk_work(ns, n):
    """The work of an explicit Runge-Kutta step of an n-state computer with ns stages: the
    stages' derivatives K (ns, n), a stage's state xs (n) and its computed absolute rate om (3)."""
    return np.empty((ns, n)), np.empty(n), np.empty(3)


@njit(cache=True, inline="always")
def ideal_inputs():
    """What the ideal computer's right-hand side is given: no factors (N_ERR zeros) and a zero
    reference rate (3) (its platform equation is not computed)."""
    return np.zeros(N_ERR), np.zeros(3)
