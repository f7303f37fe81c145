"""Numba kernel of the members' error columns (orthodromic system).

:func:`error_columns` computes, for every member and output time, the ten error columns of
:data:`inslab.mechanization.contract.ERROR_COLUMNS` (in that order) from the raw real-computer
states, into a caller buffer ``out`` (members, 10, n_out). The members' navigation outputs
are those of :func:`inslab.mechanization.orthodromic.navigation_outputs` (the atan2 angles of
docs/specification.md §2, the velocities v_N = -omega_E (M + h), v_E = omega_N (N + h) of §3),
the ideal computer's by the same code, once per output time.

Its NumPy twin (the test oracle) is the column code of
:func:`inslab.mechanization.orthodromic.output_columns` with ``backend="numpy"``; the two
agree to rounding (tests/test_columns_kernel.py). The geodetic formulas are those of
:mod:`inslab._kernels.geodesy`, compiled (written once).
"""
import math

import numpy as np
from numba import njit, prange

from inslab._kernels import geodesy as _geodesy
from inslab._kernels.twin import E_A, E_E2, E_EPS, E_U

_G = _geodesy.jitted()
trihedron_inverse_radii = _G.trihedron_inverse_radii
relative_rates = _G.relative_rates
meridian_radius = _G.meridian_radius
prime_vertical_radius = _G.prime_vertical_radius

#: rows of ``out`` (the order of inslab.mechanization.contract.ERROR_COLUMNS)
N_ERROR_COLUMNS = 10
RAD2ARCMIN = 180.0 * 60.0 / math.pi
TWO_PI = 2.0 * math.pi


@njit(cache=True, inline="always")
def wrap_pi(x):
    """x wrapped to (-pi, pi] [rad] (inslab.frames.wrap_pi: pi - mod(pi - x, 2 pi)); x
    itself when already there (the usual case: no division)."""
    if -np.pi < x <= np.pi:
        return x
    return np.pi - np.mod(np.pi - x, TWO_PI)


@njit(cache=True, inline="always")
def navigation(E, x, k, i, hi):
    """lat, lon, track [rad], v_N, v_E [m/s] of computer state ``x[k, i, :8]`` (Earth vector
    ``E``, altitude ``hi`` [m]): the scalar form of
    :func:`inslab.mechanization.orthodromic.navigation_outputs`."""
    a, e2, eps, U = E[E_A], E[E_E2], E[E_EPS], E[E_U]
    u11 = x[k, i, 0]
    u21 = x[k, i, 1]
    u31 = x[k, i, 2]
    u12 = x[k, i, 3]
    u22 = x[k, i, 4]
    u32 = x[k, i, 5]
    # angles from the first two columns of u; column 3 = column 1 x column 2
    u33 = u11 * u22 - u21 * u12
    r2 = u11 * u11 + u21 * u21
    r = math.sqrt(r2)
    lat = math.atan2(u31, r)
    lon = -math.atan2(u32, u33)
    trk = math.atan2(u21, u11)
    # cos, sin of the track and sin of the latitude from the same components (no trig)
    ct = u11 / r
    st = u21 / r
    sl = u31 / math.sqrt(r2 + u31 * u31)
    # relative rates omega' = omega(V) - U u of this computer's Earth, then v_N, v_E
    _, irx, iry, irxy = trihedron_inverse_radii(a, e2, eps, u11, u21, u31, hi)
    wx, wy = relative_rates(irx, iry, irxy, x[k, i, 6], x[k, i, 7])
    wpx = wx - U * u11
    wpy = wy - U * u21
    w_n = wpx * ct + wpy * st
    w_e = wpx * st - wpy * ct
    vn = -w_e * (meridian_radius(a, e2, sl) + hi)
    ve = w_n * (prime_vertical_radius(a, e2, sl) + hi)
    return lat, lon, trk, vn, ve


@njit(cache=True, nogil=True)
def _member(E, h, nav, m_r, n_r, real, alpha, a_off, j, out):
    for i in range(real.shape[1]):
        rlat, rlon, rtrk, rvn, rve = navigation(E, real, j, i, h[i])
        dlat = rlat - nav[i, 0]
        dlon = wrap_pi(rlon - nav[i, 1])
        out[j, 0, i] = dlat * RAD2ARCMIN
        out[j, 1, i] = dlon * RAD2ARCMIN
        out[j, 2, i] = dlat * m_r[i]
        out[j, 3, i] = dlon * n_r[i]
        out[j, 4, i] = wrap_pi(rtrk - nav[i, 2]) * RAD2ARCMIN
        out[j, 5, i] = rvn - nav[i, 3]
        out[j, 6, i] = rve - nav[i, 4]
        out[j, 7, i] = alpha[j, i, a_off] * RAD2ARCMIN
        out[j, 8, i] = alpha[j, i, a_off + 1] * RAD2ARCMIN
        out[j, 9, i] = alpha[j, i, a_off + 2] * RAD2ARCMIN


@njit(cache=True, parallel=True, nogil=True)
def error_columns(E_true, E_comp, h, ideal, m_r, n_r, real, alpha, a_off, out):
    """The members' error columns into ``out`` (members, 10, n_out).

    The ideal and the real computers' navigation outputs come from the same code
    (:func:`navigation`): a member whose states equal the ideal's (no errors, same Earth) has
    columns of exactly zero.

    Parameters
    ----------
    E_true, E_comp : (E_SIZE,)
        The ideal and the real computer's Earth vectors (:mod:`inslab._kernels.twin` layout).
    h : (n_out,)
        Altitude [m].
    ideal : (1, n_out, 8)
        The ideal computer's states.
    m_r, n_r : (n_out,)
        Meridian radius M + h and parallel radius (N + h) cos(lat) of the true Earth at the
        ideal position [m] (the metres of the position errors).
    real : (members, n_out, >= 8)
        The real computers' states (u11 u21 u31 u12 u22 u32 V_xi V_eta ...).
    alpha : (members, n_out, >= a_off + 3)
        The platform angles [rad] at ``alpha[..., a_off:a_off + 3]`` (the real states with
        ``a_off = 8`` for the small-angle model, the exact model's rotation vectors with 0).
    out : (members, 10, n_out)
        err_lat, err_lon [arcmin], err_north, err_east [m], err_track [arcmin], err_vn,
        err_ve [m/s], alpha_x, alpha_y, alpha_z [arcmin] (rows in the order of ``ERROR_COLUMNS``).
    """
    n_out = real.shape[1]
    nav = np.empty((n_out, 5))
    for i in range(n_out):
        lat, lon, trk, vn, ve = navigation(E_true, ideal, 0, i, h[i])
        nav[i, 0] = lat
        nav[i, 1] = lon
        nav[i, 2] = trk
        nav[i, 3] = vn
        nav[i, 4] = ve
    for j in prange(real.shape[0]):
        _member(E_comp, h, nav, m_r, n_r, real, alpha, a_off, j, out)
