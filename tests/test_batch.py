"""Batched runs: members equal single runs, sweeps, Monte Carlo statistics."""
import math

import numpy as np
import pytest

from inslab.batch import monte_carlo, monte_carlo_errors, parse_factor, run_batch, sweep
from inslab.errors import ErrorFactors, flat_index
from inslab.simulation import ERROR_COLUMNS, simulate

from conftest import DEG_H, UG, cruise_with_turns, sphere_parked


def test_members_equal_single_runs_in_parallel():
    """The parallel batch kernel gives each member exactly its own single run."""
    base = cruise_with_turns(duration=1200.0, step=0.2, out=60.0)
    sig = ErrorFactors(gyro_drift=(0.01 * DEG_H,) * 3, accel_bias=(100 * UG,) * 2, tilt=(1e-4, 1e-4),
                       accel_scale=(1e-4, 1e-4), correction_gain=(1e-4,) * 3)
    errs = monte_carlo_errors(sig, 5, seed=3)
    b = run_batch(base, errs, parallel=True)
    for m in (0, 4):
        r = simulate(base.replace(errors=ErrorFactors.from_packed(errs[m])))
        for name in ERROR_COLUMNS:
            np.testing.assert_array_equal(b.columns[name][m], r[name], err_msg=name)


def test_sweep_of_a_drift_is_linear_for_small_values():
    sc = sphere_parked(duration=3600.0, step=0.5, out=60.0)
    b = sweep(sc, "gyro_drift", 1, [0.0, 0.01 * DEG_H, 0.02 * DEG_H])
    n = b.columns["err_north_m"]
    assert np.max(np.abs(n[0])) == 0.0
    # doubling a 0.01 deg/h drift doubles the error to 1e-6 relative (second-order terms)
    np.testing.assert_allclose(n[2], 2 * n[1], rtol=1e-5, atol=1e-6)
    tab = b.member_table()
    np.testing.assert_allclose(tab["gyro_drift[1]_si"], [0.0, 0.01 * DEG_H, 0.02 * DEG_H])


def test_monte_carlo_sigma_matches_linear_propagation():
    """For one random factor the error is (to first order) proportional to it: the sample
    sigma of the final error equals |error of a 1-sigma run| within the sampling error of
    a standard deviation, 1/sqrt(2 (M - 1)) = 3.2 % for M = 500 (test at 4 sigma: 13 %)."""
    sc = sphere_parked(duration=1800.0, step=0.5, out=60.0)
    s = 100 * UG
    b = monte_carlo(sc, ErrorFactors(accel_bias=(s, 0.0)), 500, seed=42)
    one = simulate(sc.replace(errors=ErrorFactors(accel_bias=(s, 0.0))))
    st = b.stats()["err_north_m"]
    assert st["std"][-1] == pytest.approx(abs(one["err_north_m"][-1]), rel=0.13)
    assert abs(st["mean"][-1]) < 4 * st["std"][-1] / math.sqrt(500)


def test_monte_carlo_is_reproducible_with_a_seed():
    sig = ErrorFactors(accel_bias=(1e-3, 1e-3))
    np.testing.assert_array_equal(monte_carlo_errors(sig, 10, 7), monte_carlo_errors(sig, 10, 7))
    e = monte_carlo_errors(sig, 10, 7)
    j = flat_index("accel_bias", 0)
    assert np.all(e[:, j] != 0) and np.all(np.delete(e, [j, j + 1], axis=1) == 0)


@pytest.mark.parametrize("spec,expected", [("gyro_drift[1]", ("gyro_drift", 1)), ("azimuth", ("azimuth", None)),
                                           (" accel_bias [0] ", ("accel_bias", 0))])
def test_parse_factor(spec, expected):
    assert parse_factor(spec) == expected


@pytest.mark.parametrize("spec", ["gyro_drift", "gyro_drift[3]", "azimuth[1]", "bias[0]", "x y"])
def test_parse_factor_rejects(spec):
    with pytest.raises(ValueError):
        parse_factor(spec)
