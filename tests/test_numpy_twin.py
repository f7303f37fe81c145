"""Self-checks of the plain NumPy twin (inslab.mechanization.numpy_twin).

None of these uses the numba kernels: they check the twin against physics and against
GeographicLib, so that the twin can then serve as the oracle for the kernels.
"""
import math

import numpy as np
import pytest
from geographiclib.geodesic import Geodesic

from inslab.earth import EARTH_RATE, WGS84
from inslab.errors import ErrorFactors
from inslab.mechanization.numpy_twin import TABLEAUX, run_twin
from inslab.scenario import ComputerModel, EarthSettings, RunSettings, Scenario, StartPoint


def one_leg(s0=0.0, sdot=0.0, th0=0.0, thdot=0.0, h0=0.0, hdot=0.0):
    """A motion table with a single leg starting at t = 0."""
    return {k: np.array([v], dtype=float) for k, v in
            dict(t0=0.0, s0=s0, sdot=sdot, th0=th0, thdot=thdot, h0=h0, hdot=hdot).items()}


def angles(u6):
    """phi, lambda, chi [rad] from (..., 6) columns 1, 2 of u (atan2 forms of model.md)."""
    u6 = np.asarray(u6)
    u11, u21, u31, u12, u22, u32 = (u6[..., i] for i in range(6))
    u33 = u11 * u22 - u21 * u12
    lat = np.arctan2(u31, np.hypot(u11, u21))
    lon = -np.arctan2(u32, u33)
    chi = np.arctan2(u21, u11)
    return lat, lon, chi


def wrap(x):
    return np.pi - np.mod(np.pi - np.asarray(x), 2.0 * np.pi)


@pytest.mark.parametrize("scheme", list(TABLEAUX))
def test_parked_without_errors_stays_at_initial_state(scheme):
    sc = Scenario(
        run=RunSettings(duration=1000.0, step=1.0, output_interval=10.0, integrator=scheme),
        earth=EarthSettings(model="WGS84"),
        start=StartPoint(latitude=math.radians(55.75), longitude=math.radians(37.62),
                         track=math.radians(45.0), altitude=0.0),
    )
    res = run_twin(sc, one_leg(h0=0.0))
    assert res.ideal.shape == (101, 8) and res.real.shape == (101, 11)
    assert res.t[-1] == pytest.approx(1000.0)
    x0 = res.ideal[0]
    # ideal initial state: u(phi0, lambda0, chi0) and the Earth-rotation velocity
    lat, lon, chi = angles(x0[:6])
    assert (lat, lon, chi) == pytest.approx((math.radians(55.75), math.radians(37.62),
                                             math.radians(45.0)), abs=1e-15)
    n = WGS84.a / math.sqrt(1.0 - WGS84.e2 * x0[2] ** 2)
    assert x0[6] == pytest.approx(EARTH_RATE * n * x0[1], rel=1e-15)
    assert x0[7] == pytest.approx(-EARTH_RATE * n * x0[0], rel=1e-15)
    # nothing moves
    scale_u, scale_v = 1.0, np.max(np.abs(x0[6:8]))
    assert np.max(np.abs(res.ideal[:, :6] - x0[:6])) < 1e-12 * scale_u
    assert np.max(np.abs(res.ideal[:, 6:8] - x0[6:8])) < 1e-12 * scale_v
    assert np.max(np.abs(res.real[:, :8] - res.ideal)) < 1e-12 * max(scale_u, scale_v)
    assert np.max(np.abs(res.real[:, 8:])) < 1e-15
    assert np.max(np.abs(res.truth_u - x0[:6])) < 1e-12
    assert np.all(res.truth_v == 0.0) and np.all(res.truth_h == 0.0)


def test_truth_cruise_follows_the_wgs84_geodesic():
    lat0, lon0, chi0 = 55.75, 37.62, 45.0
    speed, duration = 250.0, 1000.0
    sc = Scenario(
        run=RunSettings(duration=duration, step=1.0, output_interval=10.0, integrator="rectangle"),
        earth=EarthSettings(model="WGS84"),
        start=StartPoint(latitude=math.radians(lat0), longitude=math.radians(lon0),
                         track=math.radians(chi0), altitude=0.0),
    )
    res = run_twin(sc, one_leg(s0=speed))
    lat, lon, chi = angles(res.truth_u)
    geo = Geodesic.WGS84
    worst_pos = worst_chi = 0.0
    for i, t in enumerate(res.t):
        g = geo.Direct(lat0, lon0, chi0, speed * t)
        phi_ref = math.radians(g["lat2"])
        s = math.sin(phi_ref)
        w2 = 1.0 - WGS84.e2 * s * s
        n_rad = WGS84.a / math.sqrt(w2)
        m_rad = WGS84.a * (1.0 - WGS84.e2) / w2 ** 1.5
        dn = (lat[i] - phi_ref) * m_rad
        de = wrap(lon[i] - math.radians(g["lon2"])) * n_rad * math.cos(phi_ref)
        worst_pos = max(worst_pos, math.hypot(dn, de))
        worst_chi = max(worst_chi, abs(wrap(chi[i] - math.radians(g["azi2"]))))
    assert speed * res.t[-1] == pytest.approx(250e3)
    assert worst_pos < 1e-3, worst_pos
    assert worst_chi < 1e-9, worst_chi       # the trihedron's xi stays along the geodesic
    # ground velocity stays along xi
    assert np.allclose(res.truth_v, [[speed, 0.0]], rtol=0, atol=1e-12)


def test_accelerometer_bias_gives_the_schuler_position_error():
    R, g = 6371.0e3, 9.80665
    da = 1e-4 * g
    sc = Scenario(
        run=RunSettings(duration=3600.0, step=1.0, output_interval=10.0, integrator="rectangle"),
        earth=EarthSettings(model="sphere", radius=R, gravity=g),
        start=StartPoint(latitude=math.radians(45.0), longitude=0.3, track=0.0, altitude=0.0),
        errors=ErrorFactors(accel_bias=(da, 0.0)),
        model=ComputerModel(earth="same"),
    )
    res = run_twin(sc, one_leg())
    lat_i, _, _ = angles(res.ideal[:, :6])
    lat_r, _, _ = angles(res.real[:, :6])
    err_north = (lat_r - lat_i) * R
    nu = math.sqrt(g / R)
    expected = da / nu**2 * (1.0 - np.cos(nu * res.t))
    peak = 2.0 * da / nu**2
    dev = np.max(np.abs(err_north - expected))
    assert dev < 0.02 * peak, (dev, peak)
    # the ideal computer stays put
    assert np.max(np.abs(lat_i - math.radians(45.0))) < 1e-12
