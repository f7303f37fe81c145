"""The true motion: geodesics against GeographicLib, an adaptive integrator, rest."""
import math

import numpy as np
import pytest
from geographiclib.geodesic import Geodesic
from scipy.integrate import solve_ivp

from inslab import frames
from inslab._kernels import twin as _k
from inslab.earth import WGS84
from inslab.motion import plan_motion
from inslab.scenario import Leg, Motion, RunSettings, Scenario, StartPoint
from inslab.simulation import earth_vectors, run_direct


def _final_position(sc):
    st = run_direct(sc)
    sh = st.shared
    lat, lon, trk = frames.angles_from_columns(sh[:, 1:4], sh[:, 4:7])
    return np.degrees(lat), np.degrees(lon), np.degrees(trk), st


@pytest.mark.parametrize("lat0,azi0", [(55.75, 45.0), (0.0, 90.0), (-33.0, 170.0), (70.0, -30.0)])
def test_cruise_is_the_geodesic_to_a_millimetre(lat0, azi0):
    """Cruise at h = 0: after 1000 km the true track is GeographicLib's geodesic (< 1 mm)."""
    speed = 250.0
    sc = Scenario(run=RunSettings(4000.0, 0.1, 100.0), motion=Motion("cruise", speed),
                  start=StartPoint(math.radians(lat0), math.radians(37.0), math.radians(azi0), 0.0))
    lat, lon, trk, _ = _final_position(sc)
    for i, t in enumerate(np.arange(0.0, 4000.1, 1000.0)):
        j = int(t / 100.0)
        g = Geodesic.WGS84.Direct(lat0, 37.0, azi0, speed * t)
        s = Geodesic.WGS84.Inverse(lat[j], lon[j], g["lat2"], g["lon2"])["s12"]
        assert s < 1e-3, f"t={t} s: {s * 1e3:.3f} mm off the geodesic"
        assert abs(((trk[j] - g["azi2"]) + 180) % 360 - 180) < 1e-9  # deg


def test_route_flies_to_its_destination():
    sc = Scenario(run=RunSettings(None, 0.1, 10.0), motion=Motion("route", 250.0, destination=(math.radians(55.03), math.radians(82.92))),
                  start=StartPoint(math.radians(55.75), math.radians(37.62), 0.0, 0.0))
    plan = plan_motion(sc)
    g = Geodesic.WGS84.Inverse(55.75, 37.62, 55.03, 82.92)
    assert plan.track == pytest.approx(math.radians(g["azi1"]))
    assert plan.duration == pytest.approx(g["s12"] / 250.0)
    sc = sc.replace(run=RunSettings(round(plan.duration, 1), 0.1, 0.1))
    lat, lon, _, st = _final_position(sc)
    # the run ends at the whole step nearest to arrival: within half a step of travel
    miss = Geodesic.WGS84.Inverse(lat[-1], lon[-1], 55.03, 82.92)["s12"]
    assert miss < 0.5 * 0.1 * 250.0 + 1e-3


def _truth_rhs_numpy(legs, E):
    """Continuous Poisson equation of docs/specification.md §3a written with NumPy, for solve_ivp."""
    a, e2, ep2 = E[_k.E_A], E[_k.E_E2], E[_k.E_EPS]

    def rhs(t, u):
        i = max(int(np.searchsorted(legs[:, 0], t, side="right")) - 1, 0)
        t0, s0, sd, th0, thd, h0, hd = legs[i, :7]
        s, th, h = s0 + sd * (t - t0), th0 + thd * (t - t0), h0 + hd * (t - t0)
        vx, vy = s * math.cos(th), -s * math.sin(th)
        re = a / math.sqrt(1 - e2 * u[2] ** 2) + h
        irx, iry, irxy = (1 + ep2 * u[0] ** 2) / re, (1 + ep2 * u[1] ** 2) / re, ep2 * u[0] * u[1] / re
        wx, wy = -vy * iry - vx * irxy, vx * irx + vy * irxy
        w = np.array([wx, wy, 0.0])
        return np.concatenate([-np.cross(w, u[0:3]), -np.cross(w, u[3:6])])

    return rhs


def test_truth_against_adaptive_dop853_with_turns_and_climb():
    """The kernel's RK4 truth against SciPy's adaptive DOP853 (rtol 1e-12) over legs."""
    legs = (Leg(300.0, speed=300.0), Leg(300.0, turn=math.radians(120.0), climb_rate=10.0),
            Leg(400.0, speed=150.0, turn=-math.radians(45.0)), Leg(200.0))
    sc = Scenario(run=RunSettings(1200.0, 0.1, 300.0), motion=Motion("legs", legs=legs, initial_speed=100.0),
                  start=StartPoint(math.radians(50.0), 0.3, math.radians(10.0), 100.0))
    st = run_direct(sc)
    E_true, _ = earth_vectors(sc)
    u0 = st.shared[0, 1:7]
    sol = solve_ivp(_truth_rhs_numpy(st.plan.legs, E_true), (0.0, 1200.0), u0, method="DOP853",
                    rtol=1e-12, atol=1e-14, t_eval=st.shared[:, 0], max_step=50.0)
    # 1e-10 in the cosines is 0.6 mm on the Earth's surface
    np.testing.assert_allclose(st.shared[:, 1:7], sol.y.T, atol=1e-10)


def test_truth_at_rest_has_only_gravity():
    """At rest the apparent acceleration is (0, 0, gamma) exactly (docs/specification.md §3a)."""
    for lat in (0.0, 0.5, 1.2):
        sc = Scenario(start=StartPoint(lat, 0.4, 0.3, 0.0))
        E_true, _ = earth_vectors(sc)
        u = frames.mat_tg(lat, 0.4, 0.3)
        u6 = np.concatenate([u[:, 0], u[:, 1]])
        legs = plan_motion(sc).legs
        out = np.empty(5)
        _k.truth_signals(u6, legs, 0, 0.0, E_true, out)
        assert abs(out[0]) < 1e-16 and abs(out[1]) < 1e-16
        assert out[2] == pytest.approx(WGS84.normal_gravity(lat, 0.0), rel=1e-15)
