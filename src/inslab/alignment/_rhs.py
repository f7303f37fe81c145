"""The alignment kernels' state and parameter layouts and their right-hand side, written once.

State of one member (:data:`N_X`, float64): attitude slots 0..3 and the computer's loop states
4..8 (see :mod:`inslab.alignment._kernel`). Member parameters ``P`` (:data:`N_P`): the P_*
indices below.

Each formula of the right-hand side is one ``@njit(inline="always")`` building block on scalars
(the specific force of either platform model, the levelling and azimuth loops, the attitude
rates of either model). The member kernel (:func:`rhs`, :mod:`inslab.alignment._member`) and
the blocked kernel (:mod:`inslab.alignment._block`) both call them, so that no formula is
written twice; inlined, they compile to the code the kernels had with the formulas written out
(docs/performance.md, "Kernel building blocks"). The blocks take the gains in the form
1 + k, the loop's east projection and azimuth gain negated (-sin chi~, -K4) and return -c_x:
each is exactly what the member kernel formed before (a negation is exact and a + (-b) is a - b),
so both kernels keep their bits. The bias and the first-integrator offset enter as one sum
(:func:`level_offset`), the Earth-rate command and the drift as one (:func:`command_offset`):
the blocked kernel forms them once per step, not per right-hand side. The exact model's
attitude rates take the half rates omega_p / 2 and omega / 2 (:func:`half_quaternion_rates`):
both kernels feed :func:`platform_command` the gains 1 + k_c and the drift halved (a halving
is exact), so that it returns omega_p / 2.

Issue 26 changed the exact model's arithmetic (both kernels alike, so they still agree bit for
bit; the results moved by rounding only): the quaternion rates as (-q_v . d, q_w d + q_v x s),
d, s = (omega_p -/+ omega) / 2, in 26 operations instead of 48, and the renormalisation as one
reciprocal square root and four products instead of four divisions; both models, the offsets
b + b1 and (1 + k_c) omega~ + drift summed first.
"""
import numpy as np
from numba import njit

from inslab._kernels.layout import ER_BIAS, ER_CORR_GAIN, ER_DRIFT, ER_I1_GAIN, ER_I1_OFF, ER_SCALE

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
def specific_force_exact(qw, qx, qy, qz, asx, asy, g, sway):
    """Sensed specific force f_p = R^T (a_xi, a_eta, g), x and y [m/s^2], of the exact model
    (R the rotation of the unit quaternion q, platform to reference axes; a_xi, a_eta the sway
    accelerations). ``sway`` False: the sway terms are left out (r20 g, r21 g: the same bits
    as the whole formula with a zero sway unless r20 g or r21 g is a zero)."""
    r20 = 2.0 * (qx * qz - qw * qy)
    r21 = 2.0 * (qy * qz + qw * qx)
    if sway:
        r00 = 1.0 - 2.0 * (qy * qy + qz * qz)
        r10 = 2.0 * (qx * qy + qw * qz)
        r01 = 2.0 * (qx * qy - qw * qz)
        r11 = 1.0 - 2.0 * (qx * qx + qz * qz)
        fx = r00 * asx + r10 * asy + r20 * g
        fy = r01 * asx + r11 * asy + r21 * g
    else:
        fx = r20 * g
        fy = r21 * g
    return fx, fy


@njit(cache=True, inline="always")
def specific_force_small(ax, ay, az, asx, asy, g):
    """Sensed specific force x and y [m/s^2] of the small-angle model (R = I + [alpha x], f_p =
    R^T f to first order): (a_xi + alpha_z a_eta - alpha_y g, -alpha_z a_xi + a_eta + alpha_x g)."""
    fx = asx + az * asy - ay * g
    fy = -az * asx + asy + ax * g
    return fx, fy


@njit(cache=True, inline="always")
def loop_terms(k2, k3, v0, v1, w0, w1, iz, nse, ce, nk4, k5):
    """The computer's torquing corrections from its loop states: (-c_x, c_y, s_E, c_z) [rad/s]
    with c_y = K2 v_x + K3 w_x, -c_x = K2 v_y + K3 w_y, s_E = (-sin chi~)(-c_x) - cos chi~ c_y
    and c_z = (-K4) s_E - K5 i_z (``nse`` = -sin chi~, ``nk4`` = -K4)."""
    cy = k2 * v0 + k3 * w0
    ncx = k2 * v1 + k3 * w1
    se = nse * ncx - ce * cy
    cz = nk4 * se - k5 * iz
    return ncx, cy, se, cz


@njit(cache=True, inline="always")
def level_offset(b, o):
    """The levelling channel's offset b + b1 [m/s^2] (accelerometer bias plus first-integrator
    offset: :func:`level_rates` adds them to (1 + k_s) f_p at once)."""
    return b + o


@njit(cache=True, inline="always")
def level_rates(fx, fy, v0, v1, ks0, ks1, c0, c1, ki0, ki1, k1):
    """Derivatives of the velocity integrators [m/s^2]: a~ = (1 + k_s) f_p + b,
    dv = (1 + k1)(a~ + b1) - K1 v, as (1 + k1)((1 + k_s) f_p + c) - K1 v with c = b + b1
    (``ks*``, ``ki*`` the gains 1 + k; ``c*`` from :func:`level_offset`)."""
    return ki0 * (ks0 * fx + c0) - k1 * v0, ki1 * (ks1 * fy + c1) - k1 * v1


@njit(cache=True, inline="always")
def command_offset(kc, wc, d):
    """The platform rate without the corrections, (1 + k_c) omega~ + drift [rad/s], one axis
    (``kc`` the gain 1 + k_c, ``wc`` the computer's Earth-rate command, ``d`` the drift)."""
    return kc * wc + d


@njit(cache=True, inline="always")
def platform_command(kc0, kc1, kc2, e0, e1, e2, ncx, cy, cz):
    """The platform's absolute rate omega_p = (1 + k_c) o (omega~ + c) + drift [rad/s], as
    e + (1 + k_c) o c with e from :func:`command_offset` (``kc*`` the gains 1 + k_c,
    ``ncx`` = -c_x)."""
    return e0 - kc0 * ncx, e1 + kc1 * cy, e2 + kc2 * cz


@njit(cache=True, inline="always")
def half_quaternion_rates(qw, qx, qy, qz, hpx, hpy, hpz, hox, hoy, hoz):
    """dq/dt = q (0, omega_p) / 2 - (0, omega) q / 2 [1/s] of the exact model, from the half rates
    h_p = omega_p / 2 and h_o = omega / 2 [rad/s], as (-q_v . d, q_w d + q_v x s) with
    d = h_p - h_o and s = h_p + h_o (26 operations; the product written out term by term takes
    48). ``n`` = h_o - h_p is -d exactly."""
    nx = hox - hpx
    ny = hoy - hpy
    nz = hoz - hpz
    sx = hpx + hox
    sy = hpy + hoy
    sz = hpz + hoz
    return (qx * nx + qy * ny + qz * nz,
            (qy * sz - qz * sy) - qw * nx,
            (qz * sx - qx * sz) - qw * ny,
            (qx * sy - qy * sx) - qw * nz)


@njit(cache=True, inline="always")
def small_angle_rates(ax, ay, az, px, py, pz, ox, oy, oz):
    """dalpha/dt = omega_p - omega - omega x alpha [rad/s] of the small-angle model."""
    return (px - ox - (oy * az - oz * ay),
            py - oy - (oz * ax - ox * az),
            pz - oz - (ox * ay - oy * ax))


@njit(cache=True, inline="always")
def loop_signals(x, P):
    """The computer's torquing corrections c_x, c_y, c_z [rad/s] and the east signal s_E."""
    ncx, cy, se, cz = loop_terms(P[P_K + 1], P[P_K + 2], x[4], x[5], x[6], x[7], x[8],
                                 -P[P_SE], P[P_CE], -P[P_K + 3], P[P_K + 4])
    return -ncx, cy, cz, se


@njit(cache=True)
def rhs(exact, x, t, P, err, dx):
    """Derivative of one member's state at time t [s] (alignment time), from the building
    blocks above (the blocked kernel calls the same ones)."""
    g = P[P_G]
    ws = P[P_SWW]
    asx = 0.0
    asy = 0.0
    if ws != 0.0:  # base sway
        asx = P[P_SWX] * np.sin(ws * t)
        asy = P[P_SWY] * np.cos(ws * t)
    if exact:
        fx, fy = specific_force_exact(x[0], x[1], x[2], x[3], asx, asy, g, True)
    else:
        fx, fy = specific_force_small(x[0], x[1], x[2], asx, asy, g)
    dx[4], dx[5] = level_rates(fx, fy, x[4], x[5], 1.0 + err[ER_SCALE], 1.0 + err[ER_SCALE + 1],
                               level_offset(err[ER_BIAS], err[ER_I1_OFF]),
                               level_offset(err[ER_BIAS + 1], err[ER_I1_OFF + 1]),
                               1.0 + err[ER_I1_GAIN], 1.0 + err[ER_I1_GAIN + 1], P[P_K])
    dx[6] = x[4]
    dx[7] = x[5]
    ncx, cy, se, cz = loop_terms(P[P_K + 1], P[P_K + 2], x[4], x[5], x[6], x[7], x[8],
                                 -P[P_SE], P[P_CE], -P[P_K + 3], P[P_K + 4])
    # the azimuth integrator runs only while the azimuth loop is closed
    dx[8] = se if (P[P_K + 3] != 0.0 or P[P_K + 4] != 0.0) else 0.0
    # the exact model takes the half rates: the gains 1 + k_c, the drift and omega halved
    hk = 0.5 if exact else 1.0
    kc0 = hk * (1.0 + err[ER_CORR_GAIN])
    kc1 = hk * (1.0 + err[ER_CORR_GAIN + 1])
    kc2 = hk * (1.0 + err[ER_CORR_GAIN + 2])
    px, py, pz = platform_command(kc0, kc1, kc2, command_offset(kc0, P[P_WC], hk * err[ER_DRIFT]),
                                  command_offset(kc1, P[P_WC + 1], hk * err[ER_DRIFT + 1]),
                                  command_offset(kc2, P[P_WC + 2], hk * err[ER_DRIFT + 2]), ncx, cy, cz)
    if exact:
        dx[0], dx[1], dx[2], dx[3] = half_quaternion_rates(x[0], x[1], x[2], x[3], px, py, pz,
                                                           0.5 * P[P_W], 0.5 * P[P_W + 1], 0.5 * P[P_W + 2])
    else:
        dx[0], dx[1], dx[2] = small_angle_rates(x[0], x[1], x[2], px, py, pz, P[P_W], P[P_W + 1], P[P_W + 2])
        dx[3] = 0.0
