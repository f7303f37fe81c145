"""The exact platform model ([model] platform = "exact"): kernel vs its NumPy twin, against an
independent nonlinear reference, against the small-angle model to second order, and at large
angles against hand-derived cases."""
import math

import numpy as np
import pytest
from scipy.special import ellipk

from inslab._kernels.exact_platform import (
    quaternion_from_rotation_vector,
    rotation_vector_from_quaternion,
)
from inslab.batch import run_batch
from inslab.config import load_scenario
from inslab.errors import ErrorFactors
from inslab.mechanization.exact_numpy import reference_at_rest, run_exact_twin
from inslab.motion import plan_motion
from inslab.scenario import ComputerModel, EarthSettings, RunSettings, Scenario, StartPoint
from inslab.simulation import run_direct, simulate

from conftest import ALL_FACTORS, G0, LEGS, R_SPHERE, oscillation_period, sphere_parked

DEG = math.radians(1.0)
DEG_H = DEG / 3600.0
MG = 1e-3 * G0
EXACT = ComputerModel(platform="exact")


def _with(errors: ErrorFactors, **kw) -> ErrorFactors:
    return ErrorFactors(**{**errors.__dict__, **kw})


def test_rotation_vector_quaternion_round_trip():
    rng = np.random.default_rng(7)
    rv = rng.normal(size=(200, 3)) * np.array([[1.0], [1e-3], [1e-9], [0.0]]).repeat(50, axis=0)
    back = rotation_vector_from_quaternion(quaternion_from_rotation_vector(rv))
    np.testing.assert_allclose(back, rv, atol=1e-15, rtol=1e-12)


@pytest.mark.parametrize("integrator", ["rectangle", "heun", "rk4"])
def test_kernel_matches_its_numpy_twin_at_large_angles(integrator):
    """Every factor, a manoeuvre, a 30 deg tilt and a 10 deg azimuth error: the quaternion
    kernel and the DCM twin (SciPy rotations) agree to rounding (the two re-normalisations
    differ by O((tau |w|)^3) per step, ~1e-17 here)."""
    e = _with(ALL_FACTORS, tilt=(30 * DEG, -5 * DEG), azimuth=10 * DEG)
    sc = Scenario(run=RunSettings(200.0, 0.1, 5.0, integrator),
                  start=StartPoint(math.radians(60.0), math.radians(30.0), math.radians(20.0), 500.0),
                  motion=LEGS, errors=e, model=EXACT)
    k = run_direct(sc)
    n = run_exact_twin(sc, plan_motion(sc).as_dict())
    r = k.members[0]
    np.testing.assert_allclose(k.shared[:, 10:18], n.ideal, atol=1e-9, rtol=0)
    np.testing.assert_allclose(r[:, :6], n.real[:, :6], atol=1e-12, rtol=0)
    # velocities reach ~500 m/s under a 30 deg tilt; Heun's predictor stage is off the rotation
    # group by O((tau |w|)^2) ~ 1e-10, where the kernel normalises the stage quaternion and the
    # twin uses the raw matrix: 1e-10 relative
    np.testing.assert_allclose(r[:, 6:8], n.real[:, 6:8], atol=1e-8, rtol=1e-10)
    np.testing.assert_allclose(rotation_vector_from_quaternion(r[:, 8:12]), n.real[:, 8:11], atol=1e-11, rtol=0)
    assert np.max(np.abs(n.real[:, 8:11] - n.real[0, 8:11])) > 1e-4  # the angles do move


CASES = {
    "tilts": ErrorFactors(tilt=(2 * DEG, -1 * DEG)),
    "azimuth": ErrorFactors(azimuth=10 * DEG),
    "drifts": ErrorFactors(gyro_drift=(1 * DEG_H, -1 * DEG_H, 3 * DEG_H)),
    "biases": ErrorFactors(accel_bias=(1 * MG, -0.5 * MG)),
}


@pytest.mark.parametrize("case", list(CASES))
def test_agrees_with_independent_nonlinear_reference_at_rest_over_4h(case):
    """Parked on WGS-84 at 55 deg, 4 h, rk4 at 1 s against SciPy's adaptive DOP853 on the
    continuous equations (DCM platform). Tolerance 1e-6 of each group's peak: rk4's global error
    at nu tau ~ 1e-3 is ~1e-12 relative, the reference's tolerance 1e-11; the issue asks 1e-3."""
    sc = Scenario(run=RunSettings(4 * 3600.0, 1.0, 60.0, "rk4"),
                  start=StartPoint(math.radians(55.0), math.radians(37.0), math.radians(30.0), 0.0),
                  errors=CASES[case], model=EXACT)
    k = run_direct(sc)
    ref = reference_at_rest(sc, k.t)
    dk = k.members[0][:, :8] - k.shared[:, 10:18]
    dr = ref["real"] - ref["ideal"]
    groups = {"cosines": (dk[:, :6], dr[:, :6]), "velocity": (dk[:, 6:8], dr[:, 6:8]),
              "alpha": (rotation_vector_from_quaternion(k.members[0][:, 8:12]), ref["alpha"])}
    for name, (a, b) in groups.items():
        peak = np.max(np.abs(b))
        assert peak > 0, name
        assert np.max(np.abs(a - b)) <= 1e-6 * peak, (case, name)


def _pair(eps, hours=0.5, lat=45.0):
    sc = sphere_parked(lat_deg=lat, duration=hours * 3600.0, step=1.0, out=10.0,
                       tilt=(eps, 0.0), azimuth=eps)
    sc = sc.replace(run=RunSettings(hours * 3600.0, 1.0, 10.0, "rk4"))
    return simulate(sc), simulate(sc.replace(model=EXACT))


def test_small_angle_model_is_the_first_order_of_the_exact_one():
    """exact - small is of second order: it scales as eps^2 (x4 when eps doubles, within the
    third-order remainder ~eps), and at the start it is the hand-derived second-order term.

    With alpha(0) = (eps, 0, eps) (a rotation vector) the exact platform cosine C_PT[x, zeta]
    is (1 - cos th) / th^2 alpha_x alpha_z = eps^2/2 (1 + O(eps^2)), absent from the small-angle
    matrix, so the x accelerometer reads an extra g eps^2 / 2 and the xi (= north, chi = 0)
    velocity errors part as g eps^2 t / 2 until the Schuler and Earth-rate couplings act
    (relative corrections ~ U t, (nu t)^2 / 6 < 2e-3 at t = 30 s)."""
    diffs = {}
    for eps in (0.5 * DEG, 1.0 * DEG):
        s, x = _pair(eps)
        diffs[eps] = {c: x[c] - s[c] for c in ("err_vn_mps", "err_north_m", "alpha_y_arcmin")}
        i = int(np.argmin(np.abs(x.t_s - 30.0)))
        hand = G0 * eps * eps / 2 * x.t_s[i]
        assert diffs[eps]["err_vn_mps"][i] == pytest.approx(hand, rel=3e-3)
    for c in ("err_vn_mps", "err_north_m", "alpha_y_arcmin"):
        a, b = diffs[0.5 * DEG][c], diffs[1.0 * DEG][c]
        ratio = np.max(np.abs(b)) / np.max(np.abs(a))
        assert ratio == pytest.approx(4.0, rel=0.02), c  # third-order remainder ~ eps = 1.7e-2


def test_thirty_degree_tilt_is_a_pendulum_with_the_elliptic_period():
    """Hand-derived: at the equator with chi = 0 (xi = north, parallel to the Earth's axis), on a
    sphere with constant g, a tilt about x stays about x and obeys exactly
    alpha'' = -(g/R) sin(alpha): a pendulum of Schuler length. From 30 deg its period is
    4 sqrt(R/g) K(sin^2 15 deg) = 1.0174 x 84.4 min; the small-angle model keeps the Schuler
    period (alpha'' = -(g/R) alpha) and warns that it is out of range."""
    a0 = 30 * DEG
    sc = Scenario(run=RunSettings(4 * 3600.0, 1.0, 10.0, "rk4"), earth=EarthSettings("sphere", R_SPHERE, G0),
                  start=StartPoint(0.0, 0.0, 0.0, 0.0), errors=ErrorFactors(tilt=(a0, 0.0)))
    small = simulate(sc)
    exact = simulate(sc.replace(model=EXACT))

    def period(res):
        return oscillation_period(res.t_s, res["alpha_x_arcmin"])

    t0 = 2 * math.pi * math.sqrt(R_SPHERE / G0)
    t_pend = 4 * math.sqrt(R_SPHERE / G0) * ellipk(math.sin(a0 / 2) ** 2)
    pe, tz = period(exact)
    ps, _ = period(small)
    assert len(tz) >= 5
    # zero crossings interpolated on a 10 s grid where |alpha''| ~ 0: error << 1 s; the two
    # periods differ by 88 s
    assert pe == pytest.approx(t_pend, abs=0.5)
    assert ps == pytest.approx(t0, abs=0.5)
    # energy: the amplitude stays 30 deg, the other angles stay zero
    assert np.max(np.abs(exact["alpha_x_arcmin"])) / 60 == pytest.approx(30.0, abs=1e-3)
    assert np.max(np.abs(exact["alpha_y_arcmin"])) < 1e-6 and np.max(np.abs(exact["alpha_z_arcmin"])) < 1e-6
    assert small.warnings and "exact" in small.warnings[0]
    assert not exact.warnings
    assert small.summary()["warnings"] == small.warnings


def test_ten_degree_azimuth_error_is_physically_sensible():
    """A 10 deg azimuth error at rest acts on the north channel as the equivalent drift
    U cos(phi) sin(psi) (the small-angle model: U cos(phi) psi): over the first Schuler period
    the exact north velocity error is the small-angle one scaled by sin(psi)/psi = 0.9949 (to the
    ~1e-2 cross-coupling of the x channel's U cos(phi)(1 - cos psi)); the azimuth changes only
    by the slow tilt coupling U alpha_y that both models share (to 5 %)."""
    psi = 10 * DEG
    sc = sphere_parked(lat_deg=0.0, duration=5000.0, step=1.0, out=10.0, azimuth=psi)
    sc = sc.replace(run=RunSettings(5000.0, 1.0, 10.0, "rk4"))
    small = simulate(sc)
    exact = simulate(sc.replace(model=EXACT))
    peak_s = np.max(np.abs(small["err_vn_mps"]))
    peak_x = np.max(np.abs(exact["err_vn_mps"]))
    assert peak_x / peak_s == pytest.approx(math.sin(psi) / psi, abs=1e-2)
    # Schuler: peak north velocity ~ 2 R U psi for the equivalent drift (here ~100 m/s)
    assert peak_x == pytest.approx(2 * R_SPHERE * 7.292115e-5 * math.sin(psi), rel=0.05)
    assert np.all(np.isfinite(exact["alpha_z_arcmin"]))
    dz_x = exact["alpha_z_arcmin"] - exact["alpha_z_arcmin"][0]
    dz_s = small["alpha_z_arcmin"] - small["alpha_z_arcmin"][0]
    assert 0 < np.max(np.abs(dz_x)) < 60.0  # under 1 deg of the 10 deg
    assert np.max(np.abs(dz_x - dz_s)) < 0.05 * np.max(np.abs(dz_s))
    assert small.warnings and not exact.warnings


def test_members_path_and_config_key():
    sc = load_scenario({"run": {"duration": "10 min", "step": "1 s", "output_interval": "60 s"},
                        "model": {"platform": "exact"},
                        "errors": {"tilt": ["2 deg", "1 deg"], "accel_bias": ["1 mg", "0 mg"]}})
    assert sc.model.platform == "exact"
    one = simulate(sc)
    errs = np.stack([sc.errors.packed(), ErrorFactors().packed(), sc.errors.packed()])
    b = run_batch(sc, errs)
    for c in ("err_north_m", "alpha_x_arcmin", "err_ve_mps"):
        np.testing.assert_array_equal(b.columns[c][0], one[c])
        np.testing.assert_array_equal(b.columns[c][2], one[c])
        assert np.max(np.abs(b.columns[c][1])) < 1e-9


def test_difference_is_second_order_like_the_refined_models_second_order_term():
    """Measured against the refined error equations' own second-order term (order 2 minus
    order 1, :mod:`inslab.errormodel.refined`, an independent expansion of the small-angle
    model): the ratio max|exact - small| / max|refined_2 - refined_1| does not depend on the
    angle (a first-order discrepancy would make it grow as 1/eps). Both are O(eps^2), so the
    ratio changes only by the third-order remainders, ~eps ~ 1 % here (measured: < 0.5 %);
    the refined model itself matches the small-angle run to third order (x8 per doubling)."""
    from inslab.errormodel.refined import solve_refined

    ratios, third = {}, {}
    for eps in (0.5 * DEG, 1.0 * DEG):
        sc = sphere_parked(lat_deg=45.0, duration=1800.0, step=1.0, out=10.0, tilt=(eps, 0.0), azimuth=eps)
        sc = sc.replace(run=RunSettings(1800.0, 1.0, 10.0, "rk4"))
        s = simulate(sc)
        x = simulate(sc.replace(model=EXACT))
        r2 = solve_refined(sc, 2)
        r1 = solve_refined(sc, 1)
        for c in ("err_vn_mps", "err_north_m", "alpha_y_arcmin"):
            ratios[eps, c] = np.max(np.abs(x[c] - s[c])) / np.max(np.abs(r2[c] - r1[c]))
            third[eps, c] = np.max(np.abs(s[c] - r2[c]))
    for c in ("err_vn_mps", "err_north_m", "alpha_y_arcmin"):
        assert ratios[1.0 * DEG, c] == pytest.approx(ratios[0.5 * DEG, c], rel=0.02), c
        assert third[1.0 * DEG, c] / third[0.5 * DEG, c] == pytest.approx(8.0, rel=0.15), c
