"""The orthodromic trihedron and its direction cosines (docs/specification.md §2).

``mat_tg[i, j]`` is u_(i+1)(j+1): the cosine between trihedron axis i (xi, eta, zeta) and
Greenwich axis j (xi_G = polar axis, eta_G, zeta_G = equator at lambda = 0). Its columns are
the Greenwich axes in trihedron coordinates; its rows are the trihedron axes in Greenwich
coordinates: up = row 3, xi = cos chi N + sin chi E, eta = sin chi N - cos chi E.
Arrays of angles broadcast: the matrix axes are the last two.
"""
from __future__ import annotations

import numpy as np


def mat_tg(lat, lon, track):
    """Direction-cosine matrix u_ij of the trihedron [-] from phi, lambda, chi [rad]."""
    lat, lon, track = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (lat, lon, track)))
    sp, cp = np.sin(lat), np.cos(lat)
    sl, cl = np.sin(lon), np.cos(lon)
    sc, cc = np.sin(track), np.cos(track)
    u = np.empty(lat.shape + (3, 3))
    u[..., 0, 0] = cp * cc
    u[..., 0, 1] = -cl * sc + sl * cc * sp
    u[..., 0, 2] = -sl * sc - cl * cc * sp
    u[..., 1, 0] = cp * sc
    u[..., 1, 1] = cl * cc + sl * sc * sp
    u[..., 1, 2] = sl * cc - cl * sc * sp
    u[..., 2, 0] = sp
    u[..., 2, 1] = -cp * sl
    u[..., 2, 2] = cp * cl
    return u


def third_column(c1, c2):
    """Column 3 = column 1 x column 2 (the manual's orthogonality relations) [-].

    ``c1``, ``c2``: arrays (..., 3) holding (u11, u21, u31) and (u12, u22, u32).
    """
    return np.cross(c1, c2)


def angles_from_columns(c1, c2):
    """phi, lambda, chi [rad] from the first two columns of u (arrays (..., 3)).

    phi = atan2(u31, sqrt(u11^2 + u21^2)), lambda = -atan2(u32, u33), chi = atan2(u21, u11).
    The atan2 forms of docs/specification.md §2; a non-orthonormal u (as the rectangle scheme
    makes) is used as it is, as the manual's computer does.
    """
    c1 = np.asarray(c1, dtype=float)
    c2 = np.asarray(c2, dtype=float)
    c3 = third_column(c1, c2)
    lat = np.arctan2(c1[..., 2], np.hypot(c1[..., 0], c1[..., 1]))
    lon = -np.arctan2(c2[..., 2], c3[..., 2])
    track = np.arctan2(c1[..., 1], c1[..., 0])
    return lat, lon, track


def angles_from_mat(u):
    """phi, lambda, chi [rad] from a full matrix u (..., 3, 3)."""
    u = np.asarray(u, dtype=float)
    return angles_from_columns(u[..., :, 0], u[..., :, 1])


def wrap_pi(x):
    """Wrap an angle [rad] to (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(x), 2.0 * np.pi)
