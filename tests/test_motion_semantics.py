"""What the motion table means: turn sign, speed profile and climb, checked on the true
trajectory against GeographicLib (Karney 2013), not against the table itself.

The kernels and the NumPy twin integrate the same ``plan_motion`` table, so comparing them
cannot reveal a wrong table: a flipped turn, a wrong speed ramp or a climb with the wrong
sign would pass. Here the truth's positions (from its direction cosines, docs/model.md
"Conventions") are turned into ground speed and velocity azimuth by GeographicLib geodesics
between samples 2 s apart, and compared with the profile written out by hand from the
scenario's legs: docs/model.md says the heading theta is measured clockwise seen from above
(a positive turn is to the right, so the azimuth of the velocity grows), speed and altitude
are linear within a leg.

Tolerances: over the 2 s chord of a turn at 0.3 deg/s the chord's length differs from the
arc by (theta^2/24) = 5e-6 (1e-3 m/s at 250 m/s) and its azimuth from the tangent's by < 1e-6
rad; the distance at altitude h is (1 + h/R) times that on the ellipsoid (R to 0.5 % at most:
1e-6 relative for h = 1.5 km). Hence 5e-3 m/s and 2e-5 rad (4 arcsec) below, far below the
effects of the bugs the test exists for (a sign is 180 deg; a ramp 50 m/s).
"""
import math

import numpy as np
import pytest
from geographiclib.geodesic import Geodesic

from inslab.earth import WGS84
from inslab.scenario import Leg, Motion, RunSettings, Scenario, StartPoint
from inslab.simulation import run_direct

LAT0, LON0, TRACK0, H0 = 50.0, 10.0, 30.0, 1000.0
S0, S1, TURN, CLIMB = 200.0, 250.0, 90.0, 5.0
T1, T2, T3 = 300.0, 600.0, 900.0  # ends of the straight leg, the turn-accelerate-climb leg, the last leg


def _expected(t):
    """Speed [m/s], heading theta from xi [rad, clockwise] and altitude [m] written out from
    the legs below (not from plan_motion)."""
    f = np.clip((t - T1) / (T2 - T1), 0.0, 1.0)
    return S0 + (S1 - S0) * f, math.radians(TURN) * f, H0 + CLIMB * (T2 - T1) * f


@pytest.fixture(scope="module")
def truth():
    legs = (Leg(T1 - 0.0), Leg(T2 - T1, speed=S1, turn=math.radians(TURN), climb_rate=CLIMB), Leg(T3 - T2))
    sc = Scenario(run=RunSettings(T3, 0.1, 1.0, "rk4"),
                  start=StartPoint(math.radians(LAT0), math.radians(LON0), math.radians(TRACK0), H0),
                  motion=Motion("legs", legs=legs, initial_speed=S0))
    sh = run_direct(sc).shared
    t = sh[:, 0]
    u11, u21, u31, u12, u22, u32 = sh[:, 1:7].T
    u33 = u11 * u22 - u21 * u12
    lat = np.degrees(np.arctan2(u31, np.hypot(u11, u21)))
    lon = -np.degrees(np.arctan2(u32, u33))
    chi = np.arctan2(u21, u11)
    return t, lat, lon, chi, sh[:, 7], sh[:, 8], sh[:, 9]


def _chords(t, lat, lon, h):
    """Ground speed and velocity azimuth at samples 1..n-2 from the geodesics i-1 -> i+1."""
    geod = Geodesic(WGS84.a, WGS84.f)
    r_mean = math.sqrt(float(WGS84.meridian_radius(math.radians(LAT0)))
                       * float(WGS84.prime_vertical_radius(math.radians(LAT0))))
    speed, azi = [], []
    for i in range(1, len(t) - 1):
        g = geod.Inverse(lat[i - 1], lon[i - 1], lat[i + 1], lon[i + 1])
        mid = geod.Line(lat[i - 1], lon[i - 1], g["azi1"]).Position(g["s12"] / 2)
        speed.append(g["s12"] * (1.0 + h[i] / r_mean) / (t[i + 1] - t[i - 1]))
        azi.append(math.radians(mid["azi2"]))
    return np.array(speed), np.array(azi)


def test_speed_heading_and_climb_mean_what_the_legs_say(truth):
    t, lat, lon, chi, h, vx, vy = truth
    s_exp, th_exp, h_exp = _expected(t)
    speed, azi = _chords(t, lat, lon, h)
    inner = slice(1, -1)
    # away from the leg boundaries (where a 2 s chord straddles a kink in the profile)
    ok = np.all(np.abs(t[inner, None] - np.array([T1, T2])[None, :]) > 1.5, axis=1)
    np.testing.assert_allclose(speed[ok], s_exp[inner][ok], atol=5e-3)
    # velocity azimuth = track of xi + theta (theta clockwise: a positive turn turns right)
    dazi = np.angle(np.exp(1j * (azi - chi[inner] - th_exp[inner])))
    assert np.max(np.abs(dazi[ok])) < 2e-5
    # the trihedron starts on the start track, and the first chord points along it (its
    # azimuth turns with the meridian convergence, 1.1e-3 deg/s here)
    assert math.degrees(chi[0]) == pytest.approx(TRACK0, abs=1e-9)
    assert math.degrees(azi[0]) == pytest.approx(TRACK0, abs=3e-3)
    # a right turn: the velocity azimuth grows by the turn plus the track's own change
    gain = math.degrees(np.angle(np.exp(1j * (azi[-1] - azi[0]))))
    dchi = math.degrees(np.angle(np.exp(1j * (chi[-2] - chi[1]))))
    assert gain == pytest.approx(TURN + dchi, abs=1e-3) and gain > 45.0
    # altitude: the climb leg raises it linearly by 1.5 km, then it holds
    np.testing.assert_allclose(h, h_exp, atol=1e-6)
    # the ground velocity components in the trihedron: v'_xi = s cos theta, v'_eta = -s sin theta
    np.testing.assert_allclose(vx, s_exp * np.cos(th_exp), atol=1e-9)
    np.testing.assert_allclose(vy, -s_exp * np.sin(th_exp), atol=1e-9)


def test_vertical_speed_is_the_climb_rate(truth):
    t, _, _, _, h, _, _ = truth
    hd = np.gradient(h, t)
    m = (t > T1 + 1.5) & (t < T2 - 1.5)
    np.testing.assert_allclose(hd[m], CLIMB, atol=1e-9)
    m = t > T2 + 1.5
    np.testing.assert_allclose(hd[m], 0.0, atol=1e-9)
