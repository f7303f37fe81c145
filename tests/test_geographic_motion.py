"""The I-21-type (geographic) system in motion against the orthodromic one: a geometric identity.

Kernel == twin (tests/test_geographic.py) cannot catch an error that both were written with.
Here the reference is the other system. In two straight flights the orthodromic trihedron
and the geographic one are the same trihedron up to a constant renaming of the axes, for the
whole flight:

- along the equator towards the east (chi = 90 deg; the equator is a great circle):
  xi = east = x, eta = north = y, zeta = up = z. The relative rates are
  omega'_xi = -v_N/R = -phi', omega'_eta = v_E/R = lambda' cos(phi), so the second integrators
  swap: orthodromic (xi, eta) = geographic (phi, lambda) channels, i.e. geographic
  integrator-2 factors (lambda, phi) = (k_eta, k_xi) for the gains and (b_eta, -b_xi) for the
  offsets (a rate b about east moves the computed up-vector south). Every other factor keeps
  its axis.
- along a meridian towards the north (chi = 0): xi = north = y, eta = west = -x; the factors
  map by :func:`inslab.mechanization.geographic.errors_from_orthodromic`.

The same instrument then has the same first-order errors in both systems. The flights
accelerate (150 -> 300 m/s in the first hour) so that the scale factors and gains act.
Differences are normalised by the peak of their group (position, velocity, tilt, heading):
measured <= 8.3e-4 (the heading with the horizontal drifts on the meridian; the
second-integrator offset's velocity at the equator, 7.7e-4, is second order: it falls 10x
with the factor), mostly 1e-5 .. 3e-4; the tolerance is 2e-3. A swapped or sign-flipped channel in
either system gives differences of order 1.

On the meridian the first-integrator and second-integrator gains (11, 12) are NOT the same
factor in the two systems: the orthodromic first integrator integrates the absolute velocity,
whose Earth-rotation part U R cos(phi) changes as the latitude changes, the geographic one the
ground velocity; they are compared at the equator only (where the Earth-rotation velocity is
constant), and the integrator-2 offset only there (docs/theory/i21.md).
"""
import math

import numpy as np
import pytest

from inslab.errors import ErrorFactors
from inslab.mechanization.geographic import errors_from_orthodromic
from inslab.scenario import Leg, Motion, RunSettings, Scenario, StartPoint
from inslab.simulation import simulate, simulate_geographic
from inslab.studies.i21 import rotate_to_geographic

from conftest import ARCMIN, DEG_H, UG

FACTORS = {
    "1 tilt": ErrorFactors(tilt=(ARCMIN, -0.5 * ARCMIN)),
    "2 azimuth": ErrorFactors(azimuth=5 * ARCMIN),
    "3 velocity": ErrorFactors(velocity=(0.1, -0.05)),
    "4 position": ErrorFactors(position=(ARCMIN, -0.5 * ARCMIN)),
    "5 gyro_drift_xy": ErrorFactors(gyro_drift=(0.01 * DEG_H, -0.02 * DEG_H, 0.0)),
    "6 gyro_drift_z": ErrorFactors(gyro_drift=(0.0, 0.0, 0.05 * DEG_H)),
    "7 accel_bias": ErrorFactors(accel_bias=(100 * UG, -60 * UG)),
    "8 integrator1_offset": ErrorFactors(integrator1_offset=(100 * UG, -60 * UG)),
    "9 integrator2_offset": ErrorFactors(integrator2_offset=(0.01 * DEG_H, -0.02 * DEG_H)),
    "10 accel_scale": ErrorFactors(accel_scale=(1e-3, -2e-3)),
    "11 integrator1_gain": ErrorFactors(integrator1_gain=(1e-3, -2e-3)),
    "12 integrator2_gain": ErrorFactors(integrator2_gain=(1e-3, -2e-3)),
    "13 correction_gain": ErrorFactors(correction_gain=(1e-4, -2e-4, 3e-4)),
}
MERIDIAN_EXCLUDED = ("9 integrator2_offset", "11 integrator1_gain", "12 integrator2_gain")
MOTION = Motion("legs", initial_speed=150.0, legs=(Leg(3600.0, speed=300.0), Leg(3600.0)))
TOL = 2e-3


def equator_map(e: ErrorFactors) -> ErrorFactors:
    """Orthodromic factors -> geographic ones, flying east along the equator (written out
    from the geometry above, independently of the study's mapping)."""
    b, k = e.integrator2_offset, e.integrator2_gain
    return ErrorFactors(tilt=e.tilt, azimuth=e.azimuth, velocity=e.velocity, position=e.position,
                        gyro_drift=e.gyro_drift, accel_bias=e.accel_bias, integrator1_offset=e.integrator1_offset,
                        integrator2_offset=(b[1], -b[0]), accel_scale=e.accel_scale,
                        integrator1_gain=e.integrator1_gain, integrator2_gain=(k[1], k[0]),
                        correction_gain=e.correction_gain)


def _pair(case, e):
    if case == "equator":
        start, ge = StartPoint(0.0, 0.3, math.pi / 2, 0.0), equator_map(e)
        tilt = (("alpha_x_arcmin", 1), ("alpha_y_arcmin", 1))
    else:
        start, ge = StartPoint(math.radians(30.0), 0.3, 0.0, 0.0), errors_from_orthodromic(e)
        tilt = (("alpha_y_arcmin", -1), ("alpha_x_arcmin", 1))  # geo x = -eta, geo y = xi
    sc = Scenario(run=RunSettings(7200.0, 0.5, 10.0, "rk4"), start=start, motion=MOTION, errors=e)
    return simulate(sc).columns, simulate_geographic(sc.replace(errors=ge)).columns, tilt


def _group_diffs(o, g, tilt):
    """max |geo - orth| / group peak, with floors (1 mm, 1 um/s, 1e-5 arcmin) for groups the
    factor does not excite."""
    groups = {
        "position": ([("err_north_m", "err_north_m", 1), ("err_east_m", "err_east_m", 1)], 1e-3),
        "velocity": ([("err_vn_mps", "err_vn_mps", 1), ("err_ve_mps", "err_ve_mps", 1)], 1e-6),
        "tilt": ([("alpha_x_arcmin", tilt[0][0], tilt[0][1]), ("alpha_y_arcmin", tilt[1][0], tilt[1][1])], 1e-5),
    }
    out = {}
    for name, (pairs, floor) in groups.items():
        peak = max(np.max(np.abs(o[co])) for _, co, _ in pairs)
        diff = max(np.max(np.abs(g[cg] - s * o[co])) for cg, co, s in pairs)
        out[name] = diff / max(peak, floor / TOL)
    head_o = o["err_track_arcmin"] + o["alpha_z_arcmin"]
    out["heading"] = np.max(np.abs(g["err_track_arcmin"] - head_o)) / max(np.max(np.abs(head_o)), 1e-5 / TOL)
    return out


@pytest.mark.parametrize("name", list(FACTORS))
def test_equator_flight_east_same_errors(name):
    o, g, tilt = _pair("equator", FACTORS[name])
    d = _group_diffs(o, g, tilt)
    assert max(d.values()) < TOL, d
    # not vacuous: the factor does something in this flight
    assert max(np.max(np.abs(o[c])) for c in ("err_north_m", "err_east_m")) > 10.0


@pytest.mark.parametrize("name", [n for n in FACTORS if n not in MERIDIAN_EXCLUDED])
def test_meridian_flight_north_same_errors(name):
    o, g, tilt = _pair("meridian", FACTORS[name])
    d = _group_diffs(o, g, tilt)
    assert max(d.values()) < TOL, d
    assert max(np.max(np.abs(o[c])) for c in ("err_north_m", "err_east_m")) > 10.0


def test_study_mapping_at_90_degrees_is_the_equator_geometry():
    """The I-21 study's rotation of the factors at chi0 = 90 deg (its cruise_E case) must be
    the geometry above for everything it maps (it drops track_input and the integrator-2
    offsets)."""
    e = ErrorFactors(tilt=(1e-4, -2e-4), velocity=(0.1, -0.3), gyro_drift=(1e-7, -2e-7, 3e-7),
                     accel_bias=(1e-3, -2e-3), integrator1_offset=(3e-4, -4e-4), accel_scale=(1e-4, -3e-4),
                     integrator1_gain=(2e-4, -5e-4), integrator2_gain=(1e-4, -7e-4),
                     correction_gain=(1e-4, -2e-4, 3e-4))
    got = rotate_to_geographic(e, math.pi / 2).packed()
    want = equator_map(e).packed()
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)
