"""Scalar geodetic formulas shared by the kernels and the public NumPy API.

Each function is compiled with numba and also works on NumPy arrays (its body uses only
arithmetic and ufuncs), so :mod:`inslab.earth` calls the very same code: every formula is
written once.
"""
from numba import njit
import numpy as np

#: gravity model codes used in the packed parameter vectors
GRAVITY_SOMIGLIANA = 0
GRAVITY_CONSTANT = 1
GRAVITY_SPHERE = 2


@njit(cache=True)
def prime_vertical_radius(a, e2, sin_lat):
    """N = a / sqrt(1 - e^2 sin^2 phi) [m]."""
    return a / np.sqrt(1.0 - e2 * sin_lat * sin_lat)


@njit(cache=True)
def meridian_radius(a, e2, sin_lat):
    """M = a (1 - e^2) / (1 - e^2 sin^2 phi)^(3/2) [m]."""
    w2 = 1.0 - e2 * sin_lat * sin_lat
    return a * (1.0 - e2) / (w2 * np.sqrt(w2))


@njit(cache=True)
def somigliana_gravity(a, f, e2, gamma_e, k, m, sin_lat, h):
    """Normal gravity with the free-air term, WGS-84 TR8350.2 eqs. (4-1) and (4-3) [m/s^2].

    gamma_0 = gamma_e (1 + k sin^2 phi) / sqrt(1 - e^2 sin^2 phi),
    gamma = gamma_0 [1 - 2 h / a (1 + f + m - 2 f sin^2 phi) + 3 h^2 / a^2].
    """
    s2 = sin_lat * sin_lat
    g0 = gamma_e * (1.0 + k * s2) / np.sqrt(1.0 - e2 * s2)
    return g0 * (1.0 - 2.0 * h / a * (1.0 + f + m - 2.0 * f * s2) + 3.0 * h * h / (a * a))


@njit(cache=True)
def sphere_gravity(gm, radius, omega, cos_lat, h):
    """Radial effective gravity of a spherical Earth: GM/r^2 - U^2 r cos^2 phi, r = R + h [m/s^2]."""
    r = radius + h
    return gm / (r * r) - omega * omega * r * cos_lat * cos_lat


@njit(cache=True, inline="always")
def trihedron_inverse_radii(a, e2, eps, u11, u21, u31, h):
    """R_E and the inverse radii 1/R_xi, 1/R_eta, 1/R_xieta of the trihedron planes [m, 1/m].

    R_E = a / sqrt(1 - e^2 u31^2) + h; 1/R_xi = (1 + eps u11^2)/R_E,
    1/R_eta = (1 + eps u21^2)/R_E, 1/R_xieta = eps u11 u21 / R_E, with eps = e'^2 (exact at
    h = 0) or e^2 (the manual's first-order form). docs/specification.md §3.
    """
    re = a / np.sqrt(1.0 - e2 * u31 * u31) + h
    inv = 1.0 / re
    return re, (1.0 + eps * u11 * u11) * inv, (1.0 + eps * u21 * u21) * inv, eps * u11 * u21 * inv


@njit(cache=True, inline="always")
def relative_rates(inv_rx, inv_ry, inv_rxy, vx, vy):
    """Rates of the orthodromic trihedron from horizontal velocity components [rad/s].

    omega_xi = -v_eta/R_eta - v_xi/R_xieta, omega_eta = v_xi/R_xi + v_eta/R_xieta. With the
    absolute velocity V this is the absolute (command) rate without the Earth-rate part of
    omega_zeta; with the ground velocity v' it is the relative rate omega'.
    """
    return -vy * inv_ry - vx * inv_rxy, vx * inv_rx + vy * inv_rxy
