"""The I-21-type INS (geographic trihedron, ENU) against its NumPy twin, the truth and the
orthodromic system (docs/theory/i21.md).

(a) kernel == NumPy twin to round-off, all 13 factors, every scheme;
(b) parked with no errors: an exact equilibrium;
(c) cruise with no errors: the ideal computer follows the truth, the method error converges
    with the scheme's order;
(d) parked, chi = 0: the geographic errors equal the orthodromic ones to first order (their
    difference is second order in the factor: it scales with the factor squared);
(e) a route passing 0.2 deg from the pole: what blows up in the geographic system and what
    does not.
"""
import math

import numpy as np
import pytest

from inslab.errors import ErrorFactors
from inslab.mechanization.geographic import errors_from_orthodromic, horizontal_position_error
from inslab.mechanization.geographic_numpy import run_geographic_twin
from inslab.motion import plan_motion
from inslab.scenario import ComputerModel, Motion, RunSettings, Scenario, StartPoint
from inslab.simulation import run_geographic, simulate, simulate_geographic

from conftest import ALL_FACTORS, ARCMIN, DEG_H, LEGS, UG


U_DEGPH = 7.292115e-5 * 180.0 / math.pi * 3600.0  # Earth rate [deg/h]


def _manoeuvre(integrator, model=ComputerModel()):
    return Scenario(run=RunSettings(200.0, 0.1, 5.0, integrator),
                    start=StartPoint(math.radians(60.0), math.radians(30.0), math.radians(20.0), 500.0),
                    motion=LEGS, errors=ALL_FACTORS, model=model)


# -- (a) ----------------------------------------------------------------------------------
@pytest.mark.parametrize("integrator,model", [
    ("rectangle", ComputerModel()), ("heun", ComputerModel()), ("rk4", ComputerModel()),
    ("rectangle", ComputerModel(earth="sphere", coriolis=False)),
])
def test_kernel_equals_numpy_twin(integrator, model):
    sc = _manoeuvre(integrator, model)
    k = run_geographic(sc)
    n = run_geographic_twin(sc, plan_motion(sc).as_dict())
    sh = k.shared
    r = k.members[0]
    np.testing.assert_allclose(sh[:, 0], n.t, atol=1e-9)
    np.testing.assert_allclose(sh[:, 1:7], n.truth_u, atol=1e-13, rtol=0)
    np.testing.assert_allclose(sh[:, 10:12], n.ideal[:, :2], atol=1e-12, rtol=0)   # rad
    np.testing.assert_allclose(sh[:, 12:14], n.ideal[:, 2:4], atol=1e-9, rtol=0)   # m/s
    np.testing.assert_allclose(r[:, :2], n.real[:, :2], atol=1e-12, rtol=0)
    np.testing.assert_allclose(r[:, 2:4], n.real[:, 2:4], atol=1e-9, rtol=0)
    np.testing.assert_allclose(r[:, 4:7], n.real[:, 4:7], atol=1e-12, rtol=0)
    # not vacuous: the factors move the real computer and the platform
    assert np.max(np.abs(r[:, 4:7] - r[0, 4:7])) > 1e-6
    assert np.max(np.abs(r[:, 2:4] - sh[:, 12:14])) > 0.1


def test_members_and_ignored_track_input():
    sc = _manoeuvre("heun")
    a = ALL_FACTORS.packed()
    b = ALL_FACTORS.with_component("track_input", None, 0.0).packed()
    c = (0.5 * ALL_FACTORS.packed())
    many = run_geographic(sc, np.stack([a, b, c]))
    one = run_geographic(sc, c[None, :])
    np.testing.assert_array_equal(many.members[0], many.members[1])  # track_input ignored
    np.testing.assert_array_equal(many.members[2], one.members[0])
    np.testing.assert_array_equal(many.shared, one.shared)


# -- (b) ----------------------------------------------------------------------------------
@pytest.mark.parametrize("integrator", ["rectangle", "rk4"])
def test_parked_no_errors_is_an_equilibrium(integrator):
    sc = Scenario(run=RunSettings(4 * 3600.0, 0.1, 10.0, integrator),
                  start=StartPoint(math.radians(55.75), math.radians(37.62), math.radians(45.0), 0.0))
    res = simulate_geographic(sc)
    s = res.summary()["max_abs"]
    assert max(s.values()) < 1e-9
    assert np.max(np.abs(res["vn_mps"])) < 1e-12 and np.max(np.abs(res["ve_mps"])) < 1e-12
    assert np.ptp(res["lat_deg"]) < 1e-12 and np.ptp(res["lon_deg"]) < 1e-12
    assert np.max(np.abs(res["cmd_up_degph"] - U_DEGPH * math.sin(math.radians(55.75)))) < 1e-9


# -- (c) ----------------------------------------------------------------------------------
def _cruise_method_error(integrator, step):
    sc = Scenario(run=RunSettings(3600.0, step, 10.0, integrator),
                  start=StartPoint(math.radians(55.75), math.radians(37.62), math.radians(45.0), 0.0),
                  motion=Motion("cruise", speed=250.0))
    res = simulate_geographic(sc)
    assert np.max(np.abs([res[c] for c in ("err_north_m", "err_east_m", "err_vn_mps")])) == 0.0
    pos = np.hypot(res["method_north_m"], res["method_east_m"]).max()
    vel = np.hypot(res["method_vn_mps"], res["method_ve_mps"]).max()
    return pos, vel


def test_cruise_no_errors_follows_truth():
    # rectangle: first order, ~2.5 m after 900 km at tau = 0.1 s (measured 2.07 / 2.48 m N/E)
    p2, v2 = _cruise_method_error("rectangle", 0.2)
    p1, v1 = _cruise_method_error("rectangle", 0.1)
    assert p1 < 5.0 and v1 < 1e-3
    assert 1.9 < p2 / p1 < 2.1 and 1.9 < v2 / v1 < 2.1
    # heun: second order
    h2, _ = _cruise_method_error("heun", 0.2)
    h1, _ = _cruise_method_error("heun", 0.1)
    assert h1 < 2e-5 and 3.6 < h2 / h1 < 4.4
    # rk4: at round-off
    r1, rv1 = _cruise_method_error("rk4", 0.1)
    assert r1 < 1e-5 and rv1 < 1e-9


# -- (d) ----------------------------------------------------------------------------------
D_CASES = {
    "accel_bias": ErrorFactors(accel_bias=(100 * UG, -60 * UG)),
    "horizontal_drift": ErrorFactors(gyro_drift=(0.01 * DEG_H, -0.02 * DEG_H, 0.0)),
    "tilt": ErrorFactors(tilt=(1 * ARCMIN, -0.5 * ARCMIN)),
}


def _scaled(e: ErrorFactors, s: float) -> ErrorFactors:
    return ErrorFactors.from_packed(s * e.packed())


def _parked_pair(errors, hours=4.0):
    """Orthodromic (chi = 0) and geographic runs of the same parked instrument.

    Axes: with chi = 0, xi = north, eta = west, zeta = up, so geographic (x, y, z) = (east,
    north, up) = (-eta, xi, zeta): alpha_x(geo) = -alpha_y(orth), alpha_y(geo) = alpha_x(orth),
    alpha_z the same; factors are mapped by errors_from_orthodromic.
    """
    sc = Scenario(run=RunSettings(hours * 3600.0, 0.1, 10.0),
                  start=StartPoint(math.radians(55.75), math.radians(37.62), 0.0, 0.0), errors=errors)
    o = simulate(sc).columns
    g = simulate_geographic(sc.replace(errors=errors_from_orthodromic(errors))).columns
    return o, g


def _rel_diffs(o, g):
    pairs = [("err_north_m", "err_north_m", 1), ("err_east_m", "err_east_m", 1),
             ("err_vn_mps", "err_vn_mps", 1), ("err_ve_mps", "err_ve_mps", 1),
             ("alpha_x_arcmin", "alpha_y_arcmin", -1), ("alpha_y_arcmin", "alpha_x_arcmin", 1)]
    out = {cg: np.max(np.abs(g[cg] - s * o[co])) / np.max(np.abs(o[co])) for cg, co, s in pairs}
    heading_o = o["err_track_arcmin"] + o["alpha_z_arcmin"]
    out["heading"] = np.max(np.abs(g["err_track_arcmin"] - heading_o)) / np.max(np.abs(heading_o))
    return out


@pytest.mark.parametrize("name", list(D_CASES))
def test_parked_agrees_with_orthodromic(name):
    # measured (4 h, 55.75 N): position/velocity/tilt differences 3e-5 .. 2e-3 of the peak
    # error at the sizes of D_CASES; the heading error (geo alpha_z; orth err_track +
    # alpha_z) to 5e-5 .. 1e-3. Dividing the factor by 10 divides the relative difference by
    # 10: the two systems have the same first-order errors, they differ only at second order.
    e = D_CASES[name]
    o, g = _parked_pair(e)
    big = _rel_diffs(o, g)
    assert max(big.values()) < 3e-3, big
    small = _rel_diffs(*_parked_pair(_scaled(e, 0.1)))
    for key in big:
        assert small[key] < 0.15 * big[key] + 1e-9, (key, big[key], small[key])
    # the platform azimuths differ by the meridian convergence, the heading errors do not:
    # with an accelerometer bias the geographic alpha_z is delta-lambda sin(phi) (0.87' at
    # 4 h), the orthodromic alpha_z stays ~0 (3e-5') and its err_track carries the 0.87'
    if name == "accel_bias":
        conv = o["err_lon_arcmin"] * math.sin(math.radians(55.75))
        peak = np.max(np.abs(conv))
        assert peak > 0.5
        assert np.max(np.abs(g["alpha_z_arcmin"] - conv)) < 1e-3 * peak
        assert np.max(np.abs(o["alpha_z_arcmin"])) < 1e-3 * peak
        assert np.max(np.abs(o["err_track_arcmin"] - conv)) < 1e-3 * peak


# -- (e) ----------------------------------------------------------------------------------
POLE_DMIN_DEG = 0.2


def _pole_pair(errors, integrator="rectangle", step=0.1):
    """Cruise at 250 m/s from 80 N, lon 0, on the great circle passing 0.2 deg from the pole
    (closest approach after ~4440 s), 2.5 h; the same instrument in both systems."""
    chi0 = math.asin(math.sin(math.radians(POLE_DMIN_DEG)) / math.sin(math.radians(10.0)))
    sc = Scenario(run=RunSettings(9000.0, step, 10.0, integrator),
                  start=StartPoint(math.radians(80.0), 0.0, chi0, 0.0),
                  motion=Motion("cruise", speed=250.0), errors=errors)
    o = simulate(sc)
    g = simulate_geographic(sc.replace(errors=errors_from_orthodromic(errors)))
    return o, g


def test_near_pole_azimuth_drift():
    drift = 0.05 * DEG_H
    o, g = _pole_pair(ErrorFactors(gyro_drift=(0.0, 0.0, drift)))
    assert g["lat_deg"].max() > 90.0 - POLE_DMIN_DEG - 0.01
    # the geographic platform must be torqued in azimuth at up to ~2300 deg/h (0.65 deg/s)
    # near the pole; the orthodromic one at U sin(phi) <= 15 deg/h
    cmd = np.max(np.abs(g["cmd_up_degph"]))
    assert cmd > 100 * U_DEGPH
    # platform azimuth relative to its own trihedron: orthodromic bounded by drift * t
    # (7.5'), geographic 54.7' at the pass (it contains the meridian convergence
    # delta-lambda sin(phi) of the position error, ~ 2 km / 22 km)
    az_o = np.max(np.abs(o["alpha_z_arcmin"]))
    az_g = np.max(np.abs(g["alpha_z_arcmin"]))
    assert az_o < 1.01 * drift * 9000.0 / ARCMIN
    assert az_g > 5.0 * az_o
    # the heading error relative to true north peaks at the same ~55' in both systems (an
    # output in north-referenced angles inherits the convergence in either system) and
    # the position error is the same 2.34 km: the physical first-order errors do not differ
    head_o = np.max(np.abs(o["err_track_arcmin"] + o["alpha_z_arcmin"]))
    head_g = np.max(np.abs(g["err_track_arcmin"]))
    assert head_g > 40.0 and abs(head_g / head_o - 1.0) < 0.05
    pos_o = horizontal_position_error(o)
    pos_g = g["err_pos_m"]
    np.testing.assert_allclose(pos_g, horizontal_position_error(g), rtol=1e-9, atol=1e-6)
    assert abs(pos_g.max() / pos_o.max() - 1.0) < 0.01
    # the method error of the manual's rectangle scheme blows up near the pole in the
    # geographic computer (879 m at tau = 0.1 s; 0.33 m orthodromic), first order in tau
    meth_o = np.max(np.hypot(o["method_north_m"], o["method_east_m"]))
    meth_g = np.max(np.hypot(g["method_north_m"], g["method_east_m"]))
    assert meth_o < 1.0 and meth_g > 500.0
    _, g2 = _pole_pair(ErrorFactors(gyro_drift=(0.0, 0.0, drift)), step=0.05)
    meth_g2 = np.max(np.hypot(g2["method_north_m"], g2["method_east_m"]))
    assert 1.8 < meth_g / meth_g2 < 2.2
    # a higher-order scheme removes it
    _, g4 = _pole_pair(ErrorFactors(gyro_drift=(0.0, 0.0, drift)), integrator="rk4")
    assert np.max(np.hypot(g4["method_north_m"], g4["method_east_m"])) < 1e-3


def test_near_pole_azimuth_correction_gain():
    # a 100 ppm azimuth correction-loop gain error multiplies the huge azimuth command: the
    # geographic position error becomes 455 m, the orthodromic one 70 m
    o, g = _pole_pair(ErrorFactors(correction_gain=(0.0, 0.0, 100e-6)))
    pos_o = horizontal_position_error(o).max()
    pos_g = g["err_pos_m"].max()
    assert pos_o < 100.0 and pos_g > 4.0 * pos_o
