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
so both kernels keep their bits.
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
def level_rates(fx, fy, v0, v1, ks0, ks1, b0, b1, ki0, ki1, o0, o1, k1):
    """Derivatives of the velocity integrators [m/s^2]: a~ = (1 + k_s) f_p + b,
    dv = (1 + k1)(a~ + b1) - K1 v (``ks*``, ``ki*`` the gains 1 + k; ``b*`` the accelerometer
    biases, ``o*`` the first-integrator offsets)."""
    mx = ks0 * fx + b0
    my = ks1 * fy + b1
    return ki0 * (mx + o0) - k1 * v0, ki1 * (my + o1) - k1 * v1


@njit(cache=True, inline="always")
def platform_command(kc0, kc1, kc2, wc0, wc1, wc2, ncx, cy, cz, d0, d1, d2):
    """The platform's absolute rate omega_p = (1 + k_c) o (omega~ + c) + drift [rad/s]
    (``kc*`` the gains 1 + k_c, ``wc*`` the computer's Earth-rate command, ``ncx`` = -c_x)."""
    return kc0 * (wc0 - ncx) + d0, kc1 * (wc1 + cy) + d1, kc2 * (wc2 + cz) + d2


@njit(cache=True, inline="always")
def quaternion_rates(qw, qx, qy, qz, px, py, pz, ox, oy, oz):
    """dq/dt = q (0, omega_p) / 2 - (0, omega) q / 2 [1/s] of the exact model."""
    return (0.5 * (-(qx * px + qy * py + qz * pz) + (ox * qx + oy * qy + oz * qz)),
            0.5 * (qw * px + (qy * pz - qz * py) - qw * ox - (oy * qz - oz * qy)),
            0.5 * (qw * py + (qz * px - qx * pz) - qw * oy - (oz * qx - ox * qz)),
            0.5 * (qw * pz + (qx * py - qy * px) - qw * oz - (ox * qy - oy * qx)))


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
                               err[ER_BIAS], err[ER_BIAS + 1], 1.0 + err[ER_I1_GAIN], 1.0 + err[ER_I1_GAIN + 1],
                               err[ER_I1_OFF], err[ER_I1_OFF + 1], P[P_K])
    dx[6] = x[4]
    dx[7] = x[5]
    ncx, cy, se, cz = loop_terms(P[P_K + 1], P[P_K + 2], x[4], x[5], x[6], x[7], x[8],
                                 -P[P_SE], P[P_CE], -P[P_K + 3], P[P_K + 4])
    # the azimuth integrator runs only while the azimuth loop is closed
    dx[8] = se if (P[P_K + 3] != 0.0 or P[P_K + 4] != 0.0) else 0.0
    px, py, pz = platform_command(1.0 + err[ER_CORR_GAIN], 1.0 + err[ER_CORR_GAIN + 1], 1.0 + err[ER_CORR_GAIN + 2],
                                  P[P_WC], P[P_WC + 1], P[P_WC + 2], ncx, cy, cz,
                                  err[ER_DRIFT], err[ER_DRIFT + 1], err[ER_DRIFT + 2])
    if exact:
        dx[0], dx[1], dx[2], dx[3] = quaternion_rates(x[0], x[1], x[2], x[3], px, py, pz,
                                                      P[P_W], P[P_W + 1], P[P_W + 2])
    else:
        dx[0], dx[1], dx[2] = small_angle_rates(x[0], x[1], x[2], px, py, pz, P[P_W], P[P_W + 1], P[P_W + 2])
        dx[3] = 0.0
