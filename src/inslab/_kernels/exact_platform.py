"""Numba kernel of the exact platform model (``[model] platform = "exact"``).

The platform's orientation relative to the orthodromic trihedron is a unit quaternion q
(scalar first) with R(q) = C_TP, the rotation matrix taking platform components to trihedron
components; C_PT = R(q)^T. The equations (docs/model.md, "Exact platform model"):

- measured specific force: the accelerometers see C_PT a (a = a_xi, a_eta, a_zeta the true
  apparent acceleration in trihedron axes), then scale factor and bias as in the small-angle
  model;
- platform kinematics: the platform turns in inertial space at (1 + k_c) omega~ + omega_dr
  along its own axes, the trihedron at omega (trihedron axes), so the platform's rate relative
  to the trihedron in platform axes is w = (1 + k_c) omega~ + omega_dr - C_PT omega and
  dq/dt = q (x) (0, w) / 2; q is renormalised after every step.

Its first-order expansion (C_PT = I - [alpha x]) is the small-angle model of
:mod:`inslab._kernels.twin`. The navigation part is twin's :func:`~inslab._kernels.twin.rhs_core`
itself, called with zero small angles and the exactly rotated specific force (so the scale
factor, bias, W, g' and integrator terms are the same code); the platform rate comes from its
returned d(alpha) + omega_ref, which is (1 + k_c) omega~ + omega_dr. Truth and the ideal
computer are twin's :func:`~inslab._kernels.twin.shared_chunk` (its stage buffer).

Real state (12): u~11 u~21 u~31 u~12 u~22 u~32, V~_xi, V~_eta [m/s], q0 q1 q2 q3.
The NumPy twin is :mod:`inslab.mechanization.exact_numpy`.
"""
import numpy as np
from numba import njit, prange

from inslab._kernels.computer import (
    earth_radius_newton_start,
    earth_scalars,
    gain_form,
    member_output,
    rhs_core,
    rk_combine,
    stage_state,
)
from inslab._kernels.members import _clone

N_EXACT = 12
Q0 = 8  # index of the quaternion's scalar part in the real state


@njit(cache=True, inline="always")
def platform_from_trihedron(q0, q1, q2, q3):
    """C_PT (row-major 9-tuple) of the quaternion (normalised here) [-]."""
    n = np.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    w = q0 / n
    x = q1 / n
    y = q2 / n
    z = q3 / n
    # R(q) = C_TP; C_PT is its transpose
    return (1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + w * z), 2.0 * (x * z - w * y),
            2.0 * (x * y - w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z + w * x),
            2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y))


@njit(cache=True, inline="always")
def exact_rhs(x, sig, E, err, om_ref, dx):
    """Right-hand side of the real computer with the exact platform (state ``x`` (12);
    ``err`` in the gain form of :func:`inslab._kernels.twin.gain_form`)."""
    c = platform_from_trihedron(x[Q0], x[Q0 + 1], x[Q0 + 2], x[Q0 + 3])
    fx = c[0] * sig[0] + c[1] * sig[1] + c[2] * sig[2]
    fy = c[3] * sig[0] + c[4] * sig[1] + c[5] * sig[2]
    fz = c[6] * sig[0] + c[7] * sig[1] + c[8] * sig[2]
    a, e2, eps, U, cw, ca, cb, cc = earth_scalars(E)
    r, q = earth_radius_newton_start(a, e2, x[2], sig[4])  # exact R_E and 1/R_E
    d = rhs_core(x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], 0.0, 0.0, 0.0,
                 fx, fy, fz, sig[3], a * r + sig[4], q, eps, U, cw, ca, cb, cc, err, 0, 1,
                 om_ref[0], om_ref[1], om_ref[2], True)
    for n in range(8):
        dx[n] = d[n]
    ox = om_ref[0]
    oy = om_ref[1]
    oz = om_ref[2]
    # with zero small angles rhs_core's d(alpha) is (1 + k_c) omega~ + omega_dr - omega_ref
    wx = d[8] + ox - (c[0] * ox + c[1] * oy + c[2] * oz)
    wy = d[9] + oy - (c[3] * ox + c[4] * oy + c[5] * oz)
    wz = d[10] + oz - (c[6] * ox + c[7] * oy + c[8] * oz)
    quaternion_rate(x, Q0, wx, wy, wz, dx)


@njit(cache=True, inline="always")
def quaternion_rate(x, i0, wx, wy, wz, dx):
    """dq/dt = q (x) (0, w) / 2 into dx[i0:i0 + 4] for the quaternion x[i0:i0 + 4] (scalar
    first) and the rate w [rad/s] of the rotated frame relative to the reference, in the
    rotated frame's axes (also the geographic exact platform, :mod:`inslab._kernels.geographic`)."""
    q0 = x[i0]
    q1 = x[i0 + 1]
    q2 = x[i0 + 2]
    q3 = x[i0 + 3]
    dx[i0] = -0.5 * (q1 * wx + q2 * wy + q3 * wz)
    dx[i0 + 1] = 0.5 * (q0 * wx + q2 * wz - q3 * wy)
    dx[i0 + 2] = 0.5 * (q0 * wy + q3 * wx - q1 * wz)
    dx[i0 + 3] = 0.5 * (q0 * wz + q1 * wy - q2 * wx)


@njit(cache=True, inline="always")
def normalise_quaternion(x, i0=Q0):
    """Divide the quaternion x[i0:i0 + 4] by its norm (in place); a zero or overflowing norm
    (a run blowing up) gives NaN, for the numeric health check, not a ZeroDivisionError."""
    n = np.sqrt(x[i0] ** 2 + x[i0 + 1] ** 2 + x[i0 + 2] ** 2 + x[i0 + 3] ** 2)
    if not (n > 0.0 and n < np.inf):
        n = np.nan
    for i in range(4):
        x[i0 + i] /= n


def _exact_members_chunk(k0, k1, tau, ta, tb, stage_buf, E_comp, errs, real_x, out_members, decim):
    """Advance every member's real computer with the exact platform over steps k0..k1-1,
    from the stage buffer of :func:`inslab._kernels.twin.shared_chunk` (truth signals and the
    ideal absolute rate at every stage). ``real_x`` (members, 12) in place; every decim-th
    step into ``out_members`` (members, n_out, 12)."""
    nm = errs.shape[0]
    ns = tb.shape[0]
    for mbr in prange(nm):
        x = real_x[mbr].copy()
        err = gain_form(errs[mbr])
        K = np.empty((ns, N_EXACT))
        xs = np.empty(N_EXACT)
        for k in range(k0, k1):
            row = k - k0
            for i in range(ns):
                stage_state(x, K, ta, i, tau, xs)
                sg = stage_buf[row, i]
                exact_rhs(xs, sg, E_comp, err, sg[5:8], K[i])
            rk_combine(x, K, tb, tau)
            normalise_quaternion(x)
            member_output(out_members, mbr, k, decim, x)
        for n in range(N_EXACT):
            real_x[mbr, n] = x[n]


exact_members_chunk = njit(cache=True, parallel=True)(_clone(_exact_members_chunk, "exact_members_chunk"))


def quaternion_from_rotation_vector(rv):
    """Unit quaternions (..., 4) of rotation vectors (..., 3) [rad] (plain NumPy)."""
    rv = np.asarray(rv, dtype=float)
    th = np.linalg.norm(rv, axis=-1)
    half = 0.5 * th
    # sin(th/2)/th -> 1/2 as th -> 0 (series below 1e-8 rad: exact in double precision)
    k = np.where(th > 1e-8, np.sin(half) / np.where(th > 1e-8, th, 1.0), 0.5 - th * th / 48.0)
    return np.concatenate([np.cos(half)[..., None], rv * k[..., None]], axis=-1)


def rotation_vector_from_quaternion(q):
    """Rotation vectors (..., 3) [rad] of quaternions (..., 4) (scalar first; sign-fixed to
    the rotation angle in [0, pi])."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    q = np.where(q[..., :1] < 0.0, -q, q)
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1)
    th = 2.0 * np.arctan2(s, q[..., 0])
    k = np.where(s > 1e-12, th / np.where(s > 1e-12, s, 1.0), 2.0 / q[..., 0])
    return v * k[..., None]
