"""The 13 error factors: sign and size against closed forms and physical reasoning.

Closed-form conditions: parked on a sphere R = 6371 km, constant g = 9.80665 m/s^2,
latitude 45 deg, track 0 (xi = north, eta = west, platform x north, y west). The Schuler-only
single-channel forms neglect the Earth-rate couplings (terms of relative size ~ U t and
U sin(phi) / nu); over 1 h those reach a few per cent of the peak, hence the tolerances below,
each stated in metres or m/s of the quantity compared.
"""
import math

import numpy as np
import pytest

from inslab.scenario import EarthSettings, Leg, Motion, RunSettings, Scenario, StartPoint
from inslab.errors import ErrorFactors
from inslab.simulation import ERROR_COLUMNS, simulate

from conftest import ARCMIN, DEG_H, G0, NU, R_SPHERE, UG, sphere_parked

T = 3600.0
U = 7.292115e-5


def _final(**errors):
    return simulate(sphere_parked(**errors))


def test_accel_bias_schuler():
    da = 100 * UG
    r = _final(accel_bias=(da, 0.0))
    t = r.t_s
    # bias on x (north): position (da/nu^2)(1 - cos nu t), velocity (da/nu) sin nu t;
    # Earth-rate coupling < 0.5 % of the 1.6 km peak here: tolerance 10 m, 5 mm/s
    np.testing.assert_allclose(r["err_north_m"], da / NU**2 * (1 - np.cos(NU * t)), atol=10.0)
    np.testing.assert_allclose(r["err_vn_mps"], da / NU * np.sin(NU * t), atol=0.03)
    # the cross channel comes only from the Foucault rotation of the oscillation plane at
    # U sin(phi): bounded by sin(U sin(phi) T) of the peak (18 % at 1 h)
    foucault = math.sin(U * math.sin(math.radians(45)) * T)
    assert 0 < np.max(np.abs(r["err_east_m"])) < foucault * np.max(r["err_north_m"])


def test_horizontal_gyro_drift_schuler():
    eps = 0.01 * DEG_H
    r = _final(gyro_drift=(0.0, eps, 0.0))
    t = r.t_s
    # drift about y (west) moves the position south: -R eps (t - sin(nu t)/nu);
    # tolerance 2 % of the 1.35 km final value (Earth-rate coupling over 1 h)
    closed = -R_SPHERE * eps * (t - np.sin(NU * t) / NU)
    np.testing.assert_allclose(r["err_north_m"], closed, atol=0.02 * abs(closed[-1]))
    # drift about x (north) moves it west
    r = _final(gyro_drift=(eps, 0.0, 0.0))
    np.testing.assert_allclose(r["err_east_m"], closed, atol=0.02 * abs(closed[-1]))


def test_initial_velocity_schuler():
    dv = 0.1
    r = _final(velocity=(dv, 0.0))
    t = r.t_s
    np.testing.assert_allclose(r["err_north_m"], dv / NU * np.sin(NU * t), atol=3.0)  # 3 % of 78 m
    assert r["err_vn_mps"][0] == pytest.approx(dv, abs=1e-12)


def test_tilt_schuler():
    a = ARCMIN
    r = _final(tilt=(0.0, a))
    t = r.t_s
    # tilt about y: the x accelerometer senses -alpha_y g: position -R alpha (1 - cos nu t);
    # tolerance 5 % of the 2.3 km peak (the tilt also excites the azimuth through U cos phi)
    closed = -R_SPHERE * a * (1 - np.cos(NU * t))
    np.testing.assert_allclose(r["err_north_m"], closed, atol=0.05 * np.max(np.abs(closed)))


def test_azimuth_error_acts_as_a_drift_of_u_cos_phi():
    """At rest an azimuth error alpha_z feeds the y channel through U cos(phi) alpha_z."""
    az = 5 * ARCMIN
    r = _final(azimuth=az)
    d = _final(gyro_drift=(0.0, U * math.cos(math.radians(45)) * az, 0.0))
    # equal to first order; the difference is the slow change of alpha_z itself: 1 % of peak
    np.testing.assert_allclose(r["err_north_m"], d["err_north_m"], atol=0.01 * np.max(np.abs(d["err_north_m"])))
    assert r["alpha_z_arcmin"][0] == pytest.approx(5.0)


def test_track_input_error_equals_azimuth_error_in_position():
    """psi = alpha - beta: a computer track error and a platform azimuth error of the same
    size give the same psi, hence the same position errors; only the track output differs."""
    r = _final(track_input=5 * ARCMIN)
    a = _final(azimuth=5 * ARCMIN)
    np.testing.assert_allclose(r["err_north_m"], a["err_north_m"], atol=1.0)  # m, of 2 km
    np.testing.assert_allclose(r["err_east_m"], a["err_east_m"], atol=2.0)
    assert r["err_track_arcmin"][0] == pytest.approx(5.0)
    assert a["err_track_arcmin"][0] == 0.0


def test_longitude_error_stays_constant_at_rest():
    """Nothing at rest depends on longitude: dlambda stays, every other error is zero."""
    r = _final(position=(0.0, ARCMIN))
    np.testing.assert_allclose(r["err_lon_arcmin"], 1.0, atol=1e-9)
    np.testing.assert_allclose(r["err_east_m"], R_SPHERE * math.cos(math.radians(45)) * ARCMIN, rtol=1e-9)
    for name in ("err_north_m", "err_vn_mps", "err_ve_mps", "alpha_x_arcmin", "alpha_y_arcmin"):
        assert np.max(np.abs(r[name])) < 1e-9


def test_latitude_error_starts_at_r_dphi():
    """A latitude error: the position starts off by R dphi, then the wrong Earth-rate command
    U (u~ - u) acts like drifts of size U dphi. Its effect over the hour (-77.2 m north,
    412 m east) against the Foucault-coupled closed form (exact for the linear equations at
    rest on this sphere; inslab.errormodel.closed_forms, no direct simulation involved):
    measured agreement 0.03 m / 0.2 m; tolerances 0.5 m / 1 m (1 % and 0.25 %), while a
    flipped sign of the effect is off by 154 m / 820 m."""
    from inslab.errormodel.closed_forms import closed_form

    sc = sphere_parked(position=(ARCMIN, 0.0))
    r = simulate(sc)
    assert r["err_north_m"][0] == pytest.approx(R_SPHERE * ARCMIN, rel=1e-9)
    cf = closed_form(sc, "foucault")
    change = r["err_north_m"] - R_SPHERE * ARCMIN
    assert change[-1] == pytest.approx(-77.2, abs=0.5)  # value of the closed form below
    np.testing.assert_allclose(change, cf["err_north_m"] - R_SPHERE * ARCMIN, atol=0.5)
    np.testing.assert_allclose(r["err_east_m"], cf["err_east_m"], atol=1.0)
    assert np.max(np.abs(r["err_east_m"])) > 400.0


def test_azimuth_gyro_drift_grows_alpha_z_linearly():
    eps = 0.05 * DEG_H
    r = _final(gyro_drift=(0.0, 0.0, eps))
    t = r.t_s
    np.testing.assert_allclose(np.radians(r["alpha_z_arcmin"] / 60), eps * t, rtol=0.01, atol=1e-9)
    # through U cos(phi) alpha_z it is a ramp of y drift U cos(phi) eps t: the Schuler response
    # to it is -R U cos(phi) eps (t^2/2 - (1 - cos nu t)/nu^2), -451.7 m at 1 h; the
    # neglected Earth-rate couplings are U t-small here (measured 3.6 m): tolerance 2 % (9 m)
    closed = -R_SPHERE * U * math.cos(math.radians(45)) * eps * (t**2 / 2 - (1 - np.cos(NU * t)) / NU**2)
    assert closed[-1] == pytest.approx(-451.7, abs=0.1)
    np.testing.assert_allclose(r["err_north_m"], closed, atol=0.02 * abs(closed[-1]))


def test_integrator1_offset_equals_accelerometer_bias():
    """An offset at the first integrator's input is an accelerometer bias (to round-off)."""
    b = _final(accel_bias=(100 * UG, -50 * UG))
    o = _final(integrator1_offset=(100 * UG, -50 * UG))
    for name in ERROR_COLUMNS:
        np.testing.assert_allclose(o[name], b[name], rtol=1e-9, atol=1e-9)


def test_integrator2_offset_moves_the_computed_position():
    """A rate offset at the Poisson integrator rotates the computed trihedron: about xi
    (north) it moves the computed position east at R b (0.8 % coupling over 1 h)."""
    b = 0.01 * DEG_H
    r = _final(integrator2_offset=(b, 0.0))
    np.testing.assert_allclose(r["err_east_m"], R_SPHERE * b * r.t_s, rtol=0.02, atol=1.0)


def test_correction_gain_equals_drift_of_k_u():
    """At rest the torquing command is the Earth rate: a gain error k on x is a drift k U u11."""
    k = 100e-6
    c = _final(correction_gain=(k, 0.0, 0.0))
    d = _final(gyro_drift=(k * U * math.cos(math.radians(45)), 0.0, 0.0))
    np.testing.assert_allclose(c["err_east_m"], d["err_east_m"], rtol=1e-3, atol=0.01)
    c = _final(correction_gain=(0.0, 0.0, k))
    d = _final(gyro_drift=(0.0, 0.0, k * U * math.sin(math.radians(45))))
    np.testing.assert_allclose(c["err_north_m"], d["err_north_m"], rtol=1e-3, atol=0.01)


@pytest.mark.parametrize("key", ["accel_scale", "integrator1_gain", "integrator2_gain"])
def test_scale_and_gain_errors_are_silent_at_rest(key):
    r = _final(**{key: (100e-6, 100e-6)})
    for name in ERROR_COLUMNS:
        assert np.max(np.abs(r[name])) < 1e-9, name


def _accelerate(**errors):
    """0 -> 100 m/s north in 100 s, then 100 s of cruise (sphere, constant g)."""
    legs = (Leg(100.0, speed=100.0), Leg(100.0))
    sc = Scenario(run=RunSettings(200.0, 0.01, 1.0), earth=EarthSettings("sphere", R_SPHERE, G0),
                  start=StartPoint(math.radians(45.0), 0.0, 0.0, 0.0),
                  motion=Motion("legs", legs=legs), errors=ErrorFactors(**errors))
    return simulate(sc)


@pytest.mark.parametrize("key", ["accel_scale", "integrator1_gain"])
def test_scale_errors_scale_the_velocity_change(key):
    """A 100 ppm scale error on x turns a 100 m/s speed-up into a 1 cm/s velocity error;
    Schuler feedback over 100-200 s changes it by < 3 % (cos(nu 200 s) = 0.94 at most)."""
    k = 100e-6
    r = _accelerate(**{key: (k, 0.0)})
    i = np.searchsorted(r.t_s, 100.0)
    assert r["err_vn_mps"][i] == pytest.approx(k * 100.0, rel=0.03)
    # and the along-track position error follows k * distance (5 km at 200 s): 5 %
    assert r["err_north_m"][-1] == pytest.approx(k * (0.5 * 100 * 100 + 100 * 100), rel=0.05)


def test_integrator2_gain_scales_the_distance_flown():
    """Rates into the Poisson integrator scaled by (1 + k): the computed position runs ahead
    by k times the distance; with the platform unaffected, 250 km * 100 ppm = 25 m (2 %)."""
    k = 100e-6
    sc = Scenario(run=RunSettings(1000.0, 0.1, 10.0), earth=EarthSettings("sphere", R_SPHERE, G0),
                  start=StartPoint(math.radians(45.0), 0.0, 0.0, 0.0), motion=Motion("cruise", 250.0),
                  errors=ErrorFactors(integrator2_gain=(0.0, k)))
    r = simulate(sc)
    assert r["err_north_m"][-1] == pytest.approx(k * 250e3, rel=0.02)
