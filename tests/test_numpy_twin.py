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


def _smooth_manoeuvre():
    """One leg: accelerating, turning right, climbing (smooth: no leg boundaries)."""
    return one_leg(s0=150.0, sdot=0.1, th0=0.3, thdot=math.radians(0.2), h0=100.0, hdot=7.0)


def test_ideal_method_error_has_the_order_of_the_scheme():
    """Ideal - truth on a smooth manoeuvre shrinks like tau, tau^2 and (to roundoff) tau^4."""
    worst = {}
    for scheme in TABLEAUX:
        for tau in (1.0, 0.5):
            sc = Scenario(
                run=RunSettings(duration=1000.0, step=tau, output_interval=10.0, integrator=scheme),
                earth=EarthSettings(model="WGS84"),
                start=StartPoint(latitude=math.radians(70.0), longitude=1.0,
                                 track=math.radians(-30.0)),
            )
            res = run_twin(sc, _smooth_manoeuvre())
            lat_t, lon_t, _ = angles(res.truth_u)
            lat_i, lon_i, _ = angles(res.ideal[:, :6])
            worst[scheme, tau] = max(np.max(np.abs(lat_i - lat_t)),
                                     np.max(np.abs(wrap(lon_i - lon_t)) * np.cos(lat_t))) * 6.4e6
            # without error factors the real computer is the ideal one
            assert np.array_equal(res.real[:, :8], res.ideal) and not np.any(res.real[:, 8:])
    assert 1.8 < worst["rectangle", 1.0] / worst["rectangle", 0.5] < 2.2
    assert 3.6 < worst["heun", 1.0] / worst["heun", 0.5] < 4.4
    assert worst["heun", 1.0] < 1e-3 * worst["rectangle", 1.0]
    assert worst["rk4", 1.0] < 1e-6                         # metres


@pytest.mark.parametrize("model", ["WGS84", "sphere"])
def test_truth_accelerations_are_the_specific_force_of_the_truth_path(model):
    """a from docs/model.md equals r'' + 2 U x r' + gamma up (Greenwich frame, finite
    differences of the true position), projected on xi, eta, zeta; v' is r' in the trihedron.

    The check is exact for h = 0 on an ellipsoid and for any h on a sphere (at altitude the
    model's inverse radii with R_E = N + h are not the principal radii M + h, N + h of the
    parallel surface, a ~1e-6 relative effect that is part of the model).
    """
    from inslab.earth import earth_model
    from inslab.mechanization import numpy_twin as tw

    h0, hdot = (0.0, 0.0) if model == "WGS84" else (100.0, 7.0)
    legs = one_leg(s0=150.0, sdot=0.3, th0=0.3, thdot=math.radians(1.0), h0=h0, hdot=hdot)
    sc = Scenario(
        run=RunSettings(duration=200.0, step=1.0, output_interval=1.0, integrator="rk4"),
        earth=EarthSettings(model=model),
        start=StartPoint(latitude=math.radians(70.0), longitude=1.0, track=math.radians(-30.0)),
    )
    res = run_twin(sc, legs)
    ell = earth_model(model, 6371.0e3)
    u, h = res.truth_u, res.truth_h
    u11, u21, u31, u12, u22, u32 = u.T
    u13, u23, u33 = u21 * u32 - u31 * u22, u31 * u12 - u11 * u32, u11 * u22 - u21 * u12
    n_rad = ell.a / np.sqrt(1.0 - ell.e2 * u31**2)
    r = np.stack([(n_rad * (1.0 - ell.e2) + h) * u31, (n_rad + h) * u32, (n_rad + h) * u33], 1)
    d = res.t[1] - res.t[0]
    rd = (r[:-4] - 8 * r[1:-3] + 8 * r[3:-1] - r[4:]) / (12 * d)
    rdd = (-r[:-4] + 16 * r[1:-3] - 30 * r[2:-2] + 16 * r[3:-1] - r[4:]) / (12 * d * d)
    sl = slice(2, -2)
    up = np.stack([u31, u32, u33], 1)[sl]
    xi = np.stack([u11, u12, u13], 1)[sl]
    eta = np.stack([u21, u22, u23], 1)[sl]
    # normal gravity written out here from published constants, not the code's gravity
    # function (which the accelerations under test use): WGS-84 Somigliana (NIMA TR8350.2
    # eq. 4-1, Table 3.4; h = 0 on this path), sphere GM/r^2 - U^2 r cos^2(phi)
    s2 = u31[sl] ** 2
    if model == "WGS84":
        assert np.all(h[sl] == 0.0)
        g = 9.7803253359 * (1 + 0.00193185265241 * s2) / np.sqrt(1 - 0.00669437999014 * s2)
    else:
        rr = 6371.0e3 + h[sl]
        g = 3.986004418e14 / rr**2 - EARTH_RATE**2 * rr * (1 - s2)
    f = rdd + 2.0 * np.cross([EARTH_RATE, 0.0, 0.0], rd) + g[:, None] * up
    f_tri = np.stack([(f * xi).sum(1), (f * eta).sum(1), (f * up).sum(1)], 1)
    truth = tw._Truth(ell, tw._Gravity(ell, None), tw._Legs(legs))
    a = np.array([truth.accelerations(u[i], res.t[i]) for i in range(2, len(res.t) - 2)])
    assert np.max(np.abs(f_tri - a)) < 2e-8
    v_tri = np.stack([(rd * xi).sum(1), (rd * eta).sum(1), (rd * up).sum(1)], 1)
    assert np.max(np.abs(v_tri[:, :2] - res.truth_v[sl])) < 2e-6
    assert np.max(np.abs(v_tri[:, 2] - hdot)) < 1e-7
