"""Steady states of the alignment loops in closed form (docs/alignment.md, "Steady states").

Conventions: platform angles alpha (docs/model.md), the reference trihedron at track chi from
north (xi = cos chi N + sin chi E, eta = sin chi N - cos chi E), platform-axis factors. The east
and north components of a platform-axis vector (p_x, p_y) are p_E = sin chi p_x - cos chi p_y,
p_N = cos chi p_x + sin chi p_y.
"""
from __future__ import annotations

import math

from inslab.earth import EARTH_RATE


def east(track: float, px: float, py: float) -> float:
    """East component of a horizontal platform-axis vector."""
    return math.sin(track) * px - math.cos(track) * py


def north(track: float, px: float, py: float) -> float:
    """North component of a horizontal platform-axis vector."""
    return math.cos(track) * px + math.sin(track) * py


def level_tilt(bias, g: float, offset=(0.0, 0.0), scale=(0.0, 0.0)) -> tuple[float, float]:
    """Steady tilts (alpha_x, alpha_y) [rad] of third-order levelling (or second-order without
    drift): the accelerometer reads zero at the integrator input, so
    alpha_y = (da_x + b1_x) / ((1 + k_x) g), alpha_x = -(da_y + b1_y) / ((1 + k_y) g).

    bias, offset [m/s^2] (2), scale [-] (2), g [m/s^2] the local gravity.
    """
    return (-(bias[1] + offset[1]) / ((1.0 + scale[1]) * g), (bias[0] + offset[0]) / ((1.0 + scale[0]) * g))


def gyrocompass_azimuth(lat: float, track: float, drift, bias, g: float, U: float = EARTH_RATE,
                        track_input: float = 0.0) -> float:
    """Steady azimuth alpha_z [rad] of gyrocompassing (third-order levelling, azimuth loop with an
    integral path): the east torquing signal vanishes, so
    U cos(phi) alpha_z = d_E + U sin(phi) alpha_N, alpha_N = da_E / g:

        alpha_z = d_E / (U cos phi) + tg(phi) da_E / g,

    d_E = sin chi d_x - cos chi d_y the east component of the horizontal drift [rad/s], da_E that
    of the accelerometer biases [m/s^2]. The azimuth drift d_z leaves no steady azimuth error.

    With an error ``track_input`` = dchi of the computer's track the gyrocompass still finds the
    meridian: the platform settles at heading chi + dchi, alpha_z = -dchi + (the above with the
    east components at chi + dchi), so the system's heading error H = dchi + alpha_z is the
    above (to first order).
    """
    chi = track + track_input
    d_e = east(chi, drift[0], drift[1])
    a_e = east(chi, bias[0], bias[1])
    return -track_input + d_e / (U * math.cos(lat)) + math.tan(lat) * a_e / g


def double_gyrocompass_residual(lat: float, track: float, turn_error: float, drift_change,
                                U: float = EARTH_RATE) -> float:
    """Azimuth [rad] after double gyrocompassing with settled positions: the east terms of both
    positions cancel (the platform-fixed drifts and biases change sign with the 180 deg turn);
    what is left is half the error of the measured turn and half the equivalent azimuth of the
    drift change between the positions:

        alpha_z = turn_error / 2 + dd_E / (2 U cos phi).
    """
    return 0.5 * turn_error + east(track, drift_change[0], drift_change[1]) / (2.0 * U * math.cos(lat))
