"""Scalar geodetic formulas shared by the kernels and the public NumPy API.

Each function here is plain Python whose body uses only arithmetic and NumPy ufuncs, so it
works on floats and on NumPy arrays alike: :mod:`inslab.earth` and the output columns call
it directly (no numba compilation, no numba import). The kernels call the very same code
compiled by numba: :func:`jitted` returns the compiled versions. Every formula is written
once.
"""
import types

import numpy as np

#: gravity model codes used in the packed parameter vectors
GRAVITY_SOMIGLIANA = 0
GRAVITY_CONSTANT = 1
GRAVITY_SPHERE = 2


def prime_vertical_radius(a, e2, sin_lat):
    """N = a / sqrt(1 - e^2 sin^2 phi) [m]."""
    return a / np.sqrt(1.0 - e2 * sin_lat * sin_lat)


def meridian_radius(a, e2, sin_lat):
    """M = a (1 - e^2) / (1 - e^2 sin^2 phi)^(3/2) [m]."""
    w2 = 1.0 - e2 * sin_lat * sin_lat
    return a * (1.0 - e2) / (w2 * np.sqrt(w2))


def somigliana_gravity(a, f, e2, gamma_e, k, m, sin_lat, h):
    """Normal gravity with the free-air term, WGS-84 TR8350.2 eqs. (4-1) and (4-3) [m/s^2].

    gamma_0 = gamma_e (1 + k sin^2 phi) / sqrt(1 - e^2 sin^2 phi),
    gamma = gamma_0 [1 - 2 h / a (1 + f + m - 2 f sin^2 phi) + 3 h^2 / a^2].
    """
    s2 = sin_lat * sin_lat
    g0 = gamma_e * (1.0 + k * s2) / np.sqrt(1.0 - e2 * s2)
    return g0 * (1.0 - 2.0 * h / a * (1.0 + f + m - 2.0 * f * s2) + 3.0 * h * h / (a * a))


def sphere_gravity(gm, radius, omega, cos_lat, h):
    """Radial effective gravity of a spherical Earth: GM/r^2 - U^2 r cos^2 phi, r = R + h [m/s^2]."""
    r = radius + h
    return gm / (r * r) - omega * omega * r * cos_lat * cos_lat


def plane_inverse_radii(eps, u11, u21, inv_re):
    """1/R_xi, 1/R_eta, 1/R_xieta of the trihedron planes from 1/R_E [1/m].

    1/R_xi = (1 + eps u11^2)/R_E, 1/R_eta = (1 + eps u21^2)/R_E, 1/R_xieta = eps u11 u21 / R_E,
    with eps = e'^2 (exact at h = 0) or e^2 (the manual's first-order form). docs/specification.md §3.
    """
    return (1.0 + eps * u11 * u11) * inv_re, (1.0 + eps * u21 * u21) * inv_re, eps * u11 * u21 * inv_re


def trihedron_inverse_radii(a, e2, eps, u11, u21, u31, h):
    """R_E and the inverse radii 1/R_xi, 1/R_eta, 1/R_xieta of the trihedron planes [m, 1/m].

    R_E = a / sqrt(1 - e^2 u31^2) + h; the inverse radii by :func:`plane_inverse_radii`.
    """
    re = a / np.sqrt(1.0 - e2 * u31 * u31) + h
    irx, iry, irxy = plane_inverse_radii(eps, u11, u21, 1.0 / re)
    return re, irx, iry, irxy


def earth_radius_newton(a, e2, u31, h, r, q):
    """R_E = a r + h and q = 1/R_E by Newton steps from the previous values [m, 1/m].

    ``r`` approximates 1/sqrt(1 - e^2 u31^2) and ``q`` 1/R_E (from the previous step, or
    exact). One Newton step for the inverse square root, r <- r (3 - z r^2)/2 with
    z = 1 - e^2 u31^2, and one for the reciprocal, q <- q (2 - R_E q): only multiplications
    and additions, no square root nor division. The new altitude h is known before the new
    u31 (it is the truth's), so q first takes a Newton step to a r_prev + h off the step's
    dependency chain; the steps that depend on u31 are written expanded, so that the terms
    made of the previous values are off the chain too:
    r <- A + B u31^2 with A = r (1.5 - 0.5 r^2), B = 0.5 e^2 r^3, and
    q <- C - D r with C = 2 q - q^2 h, D = a q^2.
    A relative error d of a starting value leaves about 1.5 d^2 (r) and d^2 (q); d is the
    relative change of R_E per step from u31 alone, < e^2 |du31/dt| tau (about 3e-8 at
    300 m/s and tau = 0.1 s): round-off. Returns (R_E, r, q).
    """
    q = q * (2.0 - fma(a, r, h) * q)  # to the new h, off the chain
    rr = r * r
    A = r * (1.5 - 0.5 * rr)
    B = 0.5 * e2 * rr * r
    qq = q * q
    C = 2.0 * q - qq * h
    D = a * qq
    r = fma(B, u31 * u31, A)
    q = fma(-D, r, C)
    return fma(a, r, h), r, q


def earth_radius_newton_start(a, e2, u31, h):
    """Exact starting values (r, q) of :func:`earth_radius_newton`: r = 1/sqrt(1 - e^2 u31^2),
    q = 1/(a r + h) [-, 1/m]."""
    r = 1.0 / np.sqrt(1.0 - e2 * u31 * u31)
    return r, 1.0 / (a * r + h)


def relative_rates(inv_rx, inv_ry, inv_rxy, vx, vy):
    """Rates of the orthodromic trihedron from horizontal velocity components [rad/s].

    omega_xi = -v_eta/R_eta - v_xi/R_xieta, omega_eta = v_xi/R_xi + v_eta/R_xieta. With the
    absolute velocity V this is the absolute (command) rate without the Earth-rate part of
    omega_zeta; with the ground velocity v' it is the relative rate omega'.
    """
    return -vy * inv_ry - vx * inv_rxy, vx * inv_rx + vy * inv_rxy


def trihedron_rates(eps, u11, u21, inv_re, vx, vy):
    """:func:`relative_rates` with the inverse radii of :func:`plane_inverse_radii`, factored
    (fewer operations, the same quantity) [rad/s]:

    omega_xi = -(v_eta + eps u21 S) / R_E, omega_eta = (v_xi + eps u11 S) / R_E,
    S = v_xi u11 + v_eta u21.
    """
    s = eps * fma(vx, u11, vy * u21)
    return -inv_re * fma(s, u21, vy), inv_re * fma(s, u11, vx)


def fma(a, b, c):
    """a * b + c. Compiled (:func:`jitted`) it is one fused multiply-add, rounded once: the
    same result in scalar and in vectorised code, shorter on a step's dependency chain."""
    return a * b + c


def fma_intrinsic(float_type=None):
    """A numba intrinsic ``fma(a, b, c)``: llvm.fma of ``float_type`` (numba float64, the
    default, or float32), a * b + c rounded once, the arguments cast to that type."""
    from llvmlite import ir
    from numba import types as nt
    from numba.extending import intrinsic

    ft = nt.float64 if float_type is None else float_type
    lt = ir.DoubleType() if ft == nt.float64 else ir.FloatType()

    @intrinsic
    def fma_(typingctx, a, b, c):
        sig = ft(ft, ft, ft)

        def codegen(context, builder, signature, args):
            args = [context.cast(builder, v, t, ft) for v, t in zip(args, signature.args)]
            fn = builder.module.declare_intrinsic("llvm.fma", [lt], ir.FunctionType(lt, [lt, lt, lt]))
            return builder.call(fn, args)

        return sig, codegen

    return fma_


_FUNCTIONS = ("prime_vertical_radius", "meridian_radius", "somigliana_gravity", "sphere_gravity",
              "plane_inverse_radii", "trihedron_inverse_radii", "earth_radius_newton", "earth_radius_newton_start",
              "relative_rates", "trihedron_rates")
_JITTED = None


def jitted():
    """The functions of this module compiled by numba (a namespace with the same names).

    Each compiled function is the same code object as its plain version, with a namespace in
    which the other functions it calls are the compiled ones. Compilation is lazy and cached
    on disk (numba ``cache=True``, keyed by this file).
    """
    global _JITTED
    if _JITTED is None:
        from numba import njit

        ns = dict(globals())
        out = {"fma": fma_intrinsic()}
        for name in _FUNCTIONS:
            f = globals()[name]
            g = types.FunctionType(f.__code__, ns, name, f.__defaults__, f.__closure__)
            g.__qualname__ = f.__qualname__
            g.__doc__ = f.__doc__
            out[name] = njit(cache=True)(g)
        ns.update(out)
        _JITTED = types.SimpleNamespace(**out)
    return _JITTED
