"""Tests of the refined (second-order) error equations, inslab.errormodel.refined.

Measured (rk4, step 1 s; WGS84, 55.75 deg, parked 24 h, output every 60 s; worst of the
position and velocity columns, max|model - direct| / max|direct|):

=======================  ========  =========  ==========
factor                   linear    refined    full
=======================  ========  =========  ==========
azimuth 5'               0.23 %    0.0002 %   0.0001 %
azimuth 5 deg            14.2 %    0.48 %     0.0001 %
azimuth drift 0.01 deg/h 0.30 %    0.0005 %
azimuth drift 0.1 deg/h  2.94 %    0.047 %    < 1e-5 %
=======================  ========  =========  ==========

and in a 2 h cruise with turns: accelerometer scale 5 %: linear 11.4 %, refined 1e-6; tilt
2 deg: linear 12.7 %, refined 0.04 %. The whole file runs in ~8 s.
"""
import math

import numpy as np
import pytest

from inslab import frames
from inslab.earth import EARTH_RATE as U
from inslab.earth import WGS84, sphere
from inslab.errormodel import linear as L
from inslab.errormodel import refined as Rf
from inslab.errors import N_ERROR_PARAMS, ErrorFactors
from inslab.scenario import ComputerModel, Leg, Motion, RunSettings, Scenario, StartPoint
from inslab.simulation import pack_earth, simulate

AM = math.radians(1.0 / 60.0)
DH = math.radians(1.0) / 3600.0

PARKED = Scenario(run=RunSettings(duration=86400.0, step=1.0, output_interval=60.0, integrator="rk4"))
LEGS = (Leg(1800.0), Leg(600.0, turn=math.radians(90.0)), Leg(1800.0, climb_rate=2.0),
        Leg(600.0, turn=-math.radians(90.0), speed=200.0), Leg(2400.0))
CRUISE = Scenario(run=RunSettings(7200.0, 1.0, 10.0, "rk4"),
                  start=StartPoint(math.radians(55.75), math.radians(37.62), math.radians(45.0), 1000.0),
                  motion=Motion("legs", legs=LEGS, initial_speed=250.0))


def _random_reference(rng, E_t, E_c):
    lat, lon, chi = rng.uniform(-1.3, 1.3), rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)
    u = frames.mat_tg(lat, lon, chi)
    h = rng.uniform(0.0, 1e4)
    re = WGS84.prime_vertical_radius(lat) + h
    V = U * re * np.array([u[1, 0], -u[0, 0]]) + rng.normal(0.0, 250.0, 2)
    a = rng.normal(0.0, 2.0, 3) + np.array([0.0, 0.0, 9.8])
    return L.Reference(t=np.array(0.0), u=u, V=V, h=np.array(h), hdot=np.array(rng.normal(0.0, 10.0)), a=a,
                       E_true=E_t, E_comp=E_c)


MODELS = {
    "same": dict(eps=WGS84.ep2),
    "sphere": None,
    "first_order": dict(eps=WGS84.e2),
    "no_coriolis": dict(eps=WGS84.ep2, coriolis=False),
    "transport_only": dict(eps=WGS84.ep2, coriolis="transport_only"),
    "no_gprojection": dict(eps=WGS84.ep2, gravity_projection=False),
}


@pytest.mark.parametrize("model", list(MODELS))
def test_first_order_terms_are_the_linear_model(model):
    """The s^1 coefficients of the jets are F, B and the forcing f of linear.py (to round-off),
    and the s^2 ones are the whole second-order remainder: what is left is O(s^3)."""
    rng = np.random.default_rng(11)
    E_t = pack_earth(WGS84, eps=WGS84.ep2)
    kw = MODELS[model]
    E_c = pack_earth(sphere(6371e3), eps=0.0) if kw is None else pack_earth(WGS84, **kw)
    for _ in range(2):
        ref = _random_reference(rng, E_t, E_c)
        T = Rf.taylor_coefficients(ref, np.arange(N_ERROR_PARAMS), 2)
        Fm, Bm = L.F(ref), L.B(ref)
        np.testing.assert_allclose(T.J[:, :8], Fm, rtol=0, atol=1e-12 * np.max(np.abs(Fm)))
        np.testing.assert_allclose(T.J[:, 8:], Bm, rtol=0, atol=1e-12 * np.max(np.abs(Bm)))
        np.testing.assert_allclose(T.f0, L.forcing(ref), rtol=0, atol=1e-15)
        z = np.concatenate([rng.normal(size=8) * np.array([1, 1, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3]),
                            rng.normal(size=N_ERROR_PARAMS) * 1e-5])
        T1 = Rf.Taylor(T.f0[None], T.J[None], T.P[None], T.pairs, T.active)
        rem = []
        for s in (1.0, 0.3):
            zs = s * z
            exact = np.array(Rf.error_rhs(ref, list(zs[:8]), list(zs[8:]), exact=True), dtype=float)
            lin = T.f0 + T.J @ zs
            quad = T1(0, zs[None])[0]
            rem.append((np.max(np.abs(exact - lin)), np.max(np.abs(exact - quad))))
        assert rem[1][1] < 1e-2 * rem[1][0]
        # the remainders scale as s^2 (linear) and s^3 (refined): 0.09 and 0.027 for s = 0.3
        assert 0.07 < rem[1][0] / rem[0][0] < 0.11
        assert rem[1][1] < 0.04 * rem[0][1]


def test_rotation_vector_round_trip():
    rng = np.random.default_rng(3)
    b = rng.normal(size=(50, 3)) * np.array([[1e-9], [1e-3], [0.3], [1.0], [2.5]]).repeat(10, 0)
    nb = np.linalg.norm(b, axis=1, keepdims=True)
    b = np.where(nb > 3.0, b * 3.0 / nb, b)  # rotation angles below pi (the vector is unique)
    C = Rf.rotation_matrix(b)
    np.testing.assert_allclose(C @ np.swapaxes(C, -1, -2), np.broadcast_to(np.eye(3), C.shape), atol=1e-14)
    # round-off: C is known to ~1e-16, so tiny angles to ~1e-16 absolute
    np.testing.assert_allclose(Rf.rotation_vector(C), b, rtol=1e-9, atol=1e-15)
    # to first order exp(-[b x]) = I - [b x]
    small = np.array([1e-7, -2e-7, 3e-7])
    np.testing.assert_allclose(Rf.rotation_matrix(small), np.eye(3) - L.cross_matrix(small), atol=1e-13)


def test_order_one_reproduces_solve_linear():
    ef = ErrorFactors(tilt=(AM, -0.6 * AM), azimuth=5 * AM, velocity=(0.1, 0.0), gyro_drift=(0.01 * DH, 0, 0.02 * DH),
                      accel_scale=(1e-4, 0.0), integrator2_gain=(0.0, 1e-4))
    sc = CRUISE.replace(errors=ef)
    ref = L.reference_trajectory(sc)
    lin = L.solve_linear(sc, reference=ref)
    r1 = Rf.solve_refined(sc, 1, reference=ref)
    assert r1.order == 1 and not r1.exact_maps
    for j in range(8):
        np.testing.assert_allclose(r1.x[:, j], lin.x[:, j], rtol=0, atol=1e-12 * np.max(np.abs(lin.x[:, j])))
    for q in L.ERROR_COLUMNS:
        np.testing.assert_allclose(r1[q], lin[q], rtol=0, atol=1e-9 * np.max(np.abs(lin[q])) + 1e-12)


def test_exact_initial_state_agrees_with_linear_to_first_order():
    ef = ErrorFactors(tilt=(AM, 0.0), azimuth=AM, track_input=2 * AM, velocity=(0.1, -0.2), position=(AM, -0.5 * AM))
    sc = CRUISE.replace(errors=ef)
    x_exact = Rf.exact_initial_states(sc, ef.packed())[0]
    x_lin = L.initial_state(sc)
    # second-order differences: angles ~(2 arcmin)^2 ~ 3e-7 rad; dV through the
    # Earth-rotation velocity U R_E (u~21, -u~11): U R_E (1')^2 ~ 1e-4 m/s
    np.testing.assert_allclose(x_exact[2:], x_lin[2:], rtol=0, atol=3e-7)
    assert np.max(np.abs(x_exact[2:] - x_lin[2:])) > 1e-9  # not identical: beta is exact
    np.testing.assert_allclose(x_exact[:2], x_lin[:2], rtol=0, atol=2e-4)


def _columns_rel(a, d, quantities=("err_north_m", "err_east_m", "err_vn_mps", "err_ve_mps")):
    return max(float(np.max(np.abs(a[q] - d[q])) / np.max(np.abs(d[q]))) for q in quantities)


def test_full_order_is_the_direct_model():
    """The nonlinear error equations with nothing dropped reproduce direct modelling: what
    is left is only the integration error (here < 1e-5 of the peak)."""
    sc = PARKED.replace(errors=ErrorFactors(azimuth=math.radians(5.0), gyro_drift=(0.0, 0.01 * DH, 0.1 * DH)))
    d = simulate(sc)
    full = Rf.solve_refined(sc, "full")
    assert _columns_rel(full, d) < 1e-5


@pytest.fixture(scope="module")
def azimuth_study():
    return Rf.refinement_study(PARKED, "azimuth", 0, [5 * AM, math.radians(5.0)])


@pytest.fixture(scope="module")
def azimuth_drift_study():
    return Rf.refinement_study(PARKED, "gyro_drift", 2, [0.01 * DH, 0.1 * DH])


def test_study_structure(azimuth_study):
    s = azimuth_study
    assert s["models"] == ["direct", "linear", "refined", "textbook"]
    assert len(s["magnitudes"]) == 2 and s["key"] == "azimuth"
    for mo in ("linear", "refined", "textbook"):
        assert set(s["rel_diff"][mo]) == set(s["quantities"]) and len(s["worst"][mo]) == 2
    n = len(s["t_s"])
    assert s["series"]["direct"]["err_pos_m"].shape == (2, n)
    assert s["peak"]["direct"]["err_pos_m"][1] > 10 * s["peak"]["direct"]["err_pos_m"][0]


@pytest.mark.parametrize("study", ["azimuth_study", "azimuth_drift_study"])
def test_small_magnitudes_all_agree(study, request):
    """Azimuth 5', azimuth drift 0.01 deg/h over 24 h: linear and refined both within
    0.5 % of direct (measured 0.23 % and 0.30 % linear, < 0.001 % refined)."""
    s = request.getfixturevalue(study)
    assert s["worst"]["linear"][0] < 5e-3
    assert s["worst"]["refined"][0] < 5e-4
    for q in ("err_pos_m", "err_track_arcmin", "alpha_z_arcmin"):
        assert s["rel_diff"]["refined"][q][0] < 1e-3


def test_large_azimuth_refined_much_closer(azimuth_study):
    """Azimuth 5 deg, 24 h: linear off by 14 %, refined by 0.5 % (measured 14.2 %, 0.48 %)."""
    lin, ref = azimuth_study["worst"]["linear"][1], azimuth_study["worst"]["refined"][1]
    assert lin > 0.10
    assert ref < lin / 10.0 and ref < 0.01
    # the textbook (sphere, constant nu) form is no better than linear there
    assert azimuth_study["worst"]["textbook"][1] > 0.10


def test_large_azimuth_drift_refined_much_closer(azimuth_drift_study):
    """Azimuth drift 0.1 deg/h, 24 h: linear off by 2.9 %, refined by 0.05 % (~60x)."""
    lin, ref = azimuth_drift_study["worst"]["linear"][1], azimuth_drift_study["worst"]["refined"][1]
    assert 0.02 < lin < 0.04
    assert ref < lin / 10.0 and ref < 2e-3


def test_cruise_large_factors_refined_much_closer():
    """In the 2 h cruise with turns: a 5 % accelerometer scale error (linear 11 % off: the
    product k x alpha and the velocity-error products) and a 2 deg tilt."""
    s = Rf.refinement_study(CRUISE, "accel_scale", 0, [1e-4, 0.05])
    assert s["worst"]["linear"][0] < 1e-3 and s["worst"]["refined"][0] < 1e-5
    assert s["worst"]["linear"][1] > 0.05 and s["worst"]["refined"][1] < 1e-4
    t = Rf.refinement_study(CRUISE, "tilt", 1, [math.radians(2.0)])
    assert t["worst"]["linear"][0] > 0.05 and t["worst"]["refined"][0] < t["worst"]["linear"][0] / 30.0


def test_linear_model_handles_transport_only_coriolis():
    """``coriolis = "transport_only"`` (W without 2 U x v') was missing from linear.py (it
    used the full W: 93 % off in this cruise, 14-28 % parked); fixed there, and the jets (an
    independent implementation of the same equations) agree with it."""
    ef = ErrorFactors(tilt=(AM, 0.0))
    for sc in (CRUISE, PARKED.replace(run=RunSettings(7200.0, 1.0, 60.0, "rk4"))):
        sc = sc.replace(errors=ef, model=ComputerModel(coriolis="transport_only"))
        d = simulate(sc)
        lin = L.solve_linear(sc)
        # tens of km of error from the omitted Coriolis term: the second-order part is ~1.5 %
        assert _columns_rel(lin, d) < 0.02
        assert _columns_rel(Rf.solve_refined(sc, 2), d) < 1e-4
