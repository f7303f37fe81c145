"""The members' error-column kernel (inslab._kernels.columns) against its NumPy twin (the
column code of inslab.mechanization.orthodromic.output_columns, backend="numpy").

The two compute the same quantities by different operation orders (the kernel takes cos/sin
of the track and sin of the latitude from the direction cosines, the twin from the angles),
so they agree to rounding. Tolerances: 1e-14 rad on the angle errors (about 45 ulp of a
1 rad angle; the errors are differences of angles of about 1 rad), i.e. 3.4e-11 arcmin and
1e-14 rad x 6.4e6 m = 6.4e-8 m on the position errors, and 1e-11 m/s on the velocity errors
(about 200 ulp of 250 m/s). The platform angles are copied and scaled: equal bit for bit.
"""
import dataclasses
import math

import numpy as np
import pytest

from inslab import batch as B
from inslab.errors import ErrorFactors
from inslab.mechanization import orthodromic as O
from inslab.scenario import ComputerModel
from inslab.simulation import ERROR_COLUMNS, run_direct

from conftest import DEG_H, UG, cruise_with_turns

ARCMIN = math.pi / (180 * 60)
TOL = {"arcmin": 1e-14 / ARCMIN, "m": 1e-14 * 6.4e6, "mps": 1e-11}
SIG = ErrorFactors(accel_bias=(300 * UG, 300 * UG), gyro_drift=(0.05 * DEG_H,) * 3, tilt=(1e-3, 1e-3),
                   azimuth=3e-3, position=(1e-4, 1e-4), velocity=(0.5, 0.5), track_input=1e-3,
                   correction_gain=(1e-3,) * 3)


def _tol(name):
    return TOL[name.rsplit("_", 1)[1]]


def _compare(sc, states, alpha_exact=False):
    k = sc_system_columns(sc, states, "kernel")
    n = sc_system_columns(sc, states, "numpy")
    for name in ERROR_COLUMNS:
        assert k[name].shape == n[name].shape
        if name.startswith("alpha"):
            np.testing.assert_array_equal(k[name], n[name], err_msg=name)
        else:
            np.testing.assert_allclose(k[name], n[name], rtol=0, atol=_tol(name), err_msg=name)
        assert np.max(np.abs(n[name])) > 100 * _tol(name), name  # the errors are not trivially small
    return k, n


def sc_system_columns(sc, states, backend):
    alpha = None
    if states.members.shape[-1] == 12:  # the exact platform: its rotation vector
        from inslab._kernels import exact_platform as X

        alpha = X.rotation_vector_from_quaternion(states.members[..., 8:12])
    return O.output_columns(sc, states, None, alpha, backend=backend)


@pytest.mark.parametrize("integrator", ["rectangle", "rk4"])
def test_kernel_equals_the_numpy_twin_in_motion(integrator):
    sc = cruise_with_turns(duration=2400.0, step=1.0, out=30.0)
    sc = sc.replace(run=dataclasses.replace(sc.run, integrator=integrator))
    states = run_direct(sc, B.monte_carlo_errors(SIG, 40, 5))
    _compare(sc, states)
    # one member (the single-run path) is the same kernel: its row of the batch
    one = O.output_columns(sc, states, 7)
    allm = O.output_columns(sc, states, None)
    for name in ERROR_COLUMNS:
        np.testing.assert_array_equal(one[name], allm[name][7])


def test_kernel_equals_the_numpy_twin_across_the_date_line_and_on_a_sphere_computer():
    """Start at 179.9 E heading east: the members' longitude errors wrap through +-180 deg
    (the kernel's wrap branch); the computer on a sphere (its own Earth vector)."""
    sc = cruise_with_turns(duration=1800.0, step=1.0, out=30.0)
    sc = sc.replace(start=dataclasses.replace(sc.start, longitude=math.radians(179.99), track=math.radians(90.0)),
                    model=ComputerModel(earth="sphere"))
    states = run_direct(sc, B.monte_carlo_errors(SIG, 20, 6))
    k, n = _compare(sc, states)
    assert np.max(np.abs(n["err_lon_arcmin"])) < 60.0  # wrapped: small, not 360 deg
    lon = O.output_columns(sc, states, None)["lon_deg"]
    assert np.min(lon) < -179.0 and np.max(lon) > 179.0  # the run crosses the date line


def test_kernel_equals_the_numpy_twin_with_the_exact_platform():
    sc = cruise_with_turns(duration=1200.0, step=1.0, out=60.0)
    sc = sc.replace(model=ComputerModel(platform="exact"))
    states = run_direct(sc, B.monte_carlo_errors(SIG, 10, 7))
    assert states.members.shape[-1] == 12
    _compare(sc, states)
    # ... and the system's own columns (the rotation vector as alpha) are the kernel's
    from inslab.simulation import output_columns

    sys_cols = output_columns(sc, states, member=None)
    k = sc_system_columns(sc, states, "kernel")
    for name in ERROR_COLUMNS:
        np.testing.assert_array_equal(sys_cols[name], k[name])


def test_a_zero_error_member_has_zero_columns_with_the_kernel():
    sc = cruise_with_turns(duration=1200.0, step=0.5, out=60.0)
    states = run_direct(sc, np.zeros((2, SIG.packed().size)))
    cols = O.output_columns(sc, states, None)
    for name in ERROR_COLUMNS:
        assert np.max(np.abs(cols[name])) == 0.0, name
