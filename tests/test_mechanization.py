"""Equations of ideal and real operation: equilibrium, twin identity, scheme convergence, memory."""
import math
import tracemalloc

import numpy as np
import pytest

from inslab.mechanization.schemes import METHODS, get_method
from inslab.scenario import Leg, Motion, RunSettings, Scenario, StartPoint
from inslab.simulation import ATTITUDE_COLUMNS, COLUMNS, ERROR_COLUMNS, run_direct, simulate

from conftest import cruise_with_turns


def test_parked_equilibrium_24h_to_round_off():
    """Parked, no errors, WGS84, 24 h at 1 s: ideal = initial, real = ideal, zero errors."""
    sc = Scenario(run=RunSettings(86400.0, 1.0, 600.0))
    r = simulate(sc)
    for name in ERROR_COLUMNS:
        assert np.max(np.abs(r[name])) == 0.0, name
    ideal = r.states.shared[:, 10:18]
    # the ideal state at rest is a fixed point of the rectangle scheme up to round-off:
    # cosines to 1e-15, V (about 261 m/s of Earth rotation) to 1e-9 m/s
    np.testing.assert_allclose(ideal[:, :6], np.broadcast_to(ideal[0, :6], (len(ideal), 6)), atol=1e-15, rtol=0)
    np.testing.assert_allclose(ideal[:, 6:8], np.broadcast_to(ideal[0, 6:8], (len(ideal), 2)), atol=1e-9, rtol=0)
    assert np.max(np.abs(r["method_north_m"])) < 1e-6


@pytest.mark.parametrize("integrator", list(METHODS))
def test_zero_errors_in_motion_real_equals_ideal_exactly(integrator):
    sc = cruise_with_turns(duration=3000.0, step=0.5, out=50.0)
    sc = sc.replace(run=RunSettings(3000.0, 0.5, 50.0, integrator))
    r = simulate(sc)
    for name in ERROR_COLUMNS:
        assert np.max(np.abs(r[name])) == 0.0, name


def _method_error(integrator, step, duration=1200.0):
    legs = (Leg(300.0, speed=300.0), Leg(300.0, turn=math.radians(90.0), climb_rate=5.0),
            Leg(600.0, speed=200.0, turn=-math.radians(60.0)))
    sc = Scenario(run=RunSettings(duration, step, 60.0, integrator),
                  motion=Motion("legs", legs=legs, initial_speed=150.0),
                  start=StartPoint(math.radians(55.0), 0.6, math.radians(30.0), 0.0))
    r = simulate(sc)
    return max(np.max(np.abs(r["method_north_m"])), np.max(np.abs(r["method_east_m"])))


@pytest.mark.parametrize("integrator", ["rectangle", "heun"])
def test_method_error_converges_at_the_scheme_order(integrator):
    """Halving the step divides the ideal solution's method error by 2^order."""
    order = get_method(integrator).order
    e1 = _method_error(integrator, 0.4)
    e2 = _method_error(integrator, 0.2)
    e3 = _method_error(integrator, 0.1)
    assert e1 > 1e-5  # a real, measurable error, not round-off
    for ratio in (e1 / e2, e2 / e3):
        assert ratio == pytest.approx(2.0**order, rel=0.1)


def test_rk4_method_error_is_negligible():
    # classical RK4: at 0.4 s the method error is below 0.1 mm over 20 min of manoeuvres
    assert _method_error("rk4", 0.4) < 1e-4


def test_memory_grows_with_output_samples_not_steps():
    """A 24 h run at 0.05 s (1.7 million steps) with 10 s outputs allocates ~ outputs only."""
    sc = Scenario(run=RunSettings(86400.0, 0.05, 10.0))
    run_direct(Scenario(run=RunSettings(10.0, 0.05, 10.0)))  # compile outside the measurement
    tracemalloc.start()
    st = run_direct(sc)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    n_out = st.shared.shape[0]
    assert n_out == 8641
    per_step_bytes = 1_728_000 * 8  # one float per step would be 13.8 MB
    assert peak < 4e6 < per_step_bytes, f"peak {peak / 1e6:.1f} MB"


def test_columns_contract():
    r = simulate(Scenario(run=RunSettings(60.0, 0.1, 10.0)))
    assert list(r.columns)[:17] == [
        "t_s", "lat_deg", "lon_deg", "track_deg", "alt_m", "vn_mps", "ve_mps",
        "err_lat_arcmin", "err_lon_arcmin", "err_north_m", "err_east_m", "err_track_arcmin",
        "err_vn_mps", "err_ve_mps", "alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin"]
    assert tuple(r.columns) == COLUMNS + ATTITUDE_COLUMNS
    np.testing.assert_allclose(r.t_s, np.arange(0.0, 61.0, 10.0))
    assert r["lat_deg"][0] == pytest.approx(55.75)
    assert r["track_deg"][0] == pytest.approx(45.0)


def test_output_velocities_match_truth_in_cruise():
    """The ideal computer's v_N, v_E agree with the prescribed ground velocity."""
    sc = Scenario(run=RunSettings(600.0, 0.05, 60.0, "rk4"), motion=Motion("cruise", 250.0),
                  start=StartPoint(math.radians(40.0), 0.0, math.radians(30.0), 0.0))
    r = simulate(sc)
    trk = np.radians(r["track_deg"])
    np.testing.assert_allclose(r["vn_mps"], 250.0 * np.cos(trk), atol=1e-6)
    np.testing.assert_allclose(r["ve_mps"], 250.0 * np.sin(trk), atol=1e-6)


def test_omitting_the_coriolis_part_at_rest_acts_as_2u_v():
    """Parked, the computed ground velocity is ~0, so W without 2U x v' equals W to first
    order: errors only from the tiny v' of the errors themselves (second order)."""
    from inslab.errors import ErrorFactors
    from inslab.scenario import ComputerModel

    base = Scenario(run=RunSettings(3600.0, 0.5, 60.0), errors=ErrorFactors(accel_bias=(1e-3, 0.0)))
    full = simulate(base)
    part = simulate(base.replace(model=ComputerModel(coriolis="transport_only")))
    none_ = simulate(base.replace(model=ComputerModel(coriolis=False)))
    d_part = np.max(np.abs(part["err_north_m"] - full["err_north_m"]))
    d_none = np.max(np.abs(none_["err_north_m"] - full["err_north_m"]))
    # omitting all of W at rest removes the Earth-rate centripetal terms (km of error);
    # omitting 2U x v' only acts through the error velocity (~1 m/s): tens of metres
    assert d_none > 1e3 > 1e2 > d_part > 0.1
