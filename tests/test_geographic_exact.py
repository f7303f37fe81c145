"""The exact platform model of the geographic (I-21-type) system, ``[system] kind = "geographic"``
with ``[model] platform = "exact"`` (docs/theory/i21.md, "Exact platform model"):

(a) the quaternion kernel == its NumPy twin (DCM, SciPy rotations) at large angles, every
    scheme, with and without the random sensor errors, members batched;
(b) an independent nonlinear reference at rest (the continuous equations written out below,
    the platform as C_GP, SciPy's adaptive DOP853) over 4 h: tilts, azimuth, drifts, biases;
(c) the small-angle model is its first order: the difference scales as eps^2 and starts as the
    hand-derived second-order accelerometer term g eps^2 / 2;
(d) large angles against hand-derived cases: a 30 deg tilt is a pendulum of Schuler length
    (elliptic period; the accelerometer reads g sin 30 deg at t = 0+), a 10 deg azimuth error
    acts as the drift U sin(psi); the small-angle model warns there;
(e) ``inslab run`` and ``montecarlo`` of a geographic + exact scenario, [noise] included;
(f) the numeric health check names the geographic state that stopped being finite.
"""
import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.special import ellipk

from inslab import noise as nz
from inslab._exceptions import NumericalError
from inslab._kernels.exact_platform import rotation_vector_from_quaternion
from inslab.batch import run_batch
from inslab.config import load_scenario
from inslab.errors import ErrorFactors
from inslab.mechanization.geographic_numpy import run_geographic_twin
from inslab.mechanization.systems import get_system
from inslab.motion import plan_motion
from inslab.scenario import (
    ComputerModel,
    EarthSettings,
    NoiseSettings,
    RunSettings,
    Scenario,
    StartPoint,
    SystemSettings,
)
from inslab.simulation import ATTITUDE_COLUMNS, check_chunk, run_direct, simulate

from conftest import ALL_FACTORS, G0, LEGS, R_SPHERE, oscillation_period, run_cli, sphere_parked

DEG = math.radians(1.0)
DEG_H = DEG / 3600.0
MG = 1e-3 * G0
EXACT = ComputerModel(platform="exact")
GEO = SystemSettings("geographic")
U_EARTH = 7.292115e-5  # WGS-84 Earth rate [rad/s] (NIMA TR8350.2)


def _with(errors: ErrorFactors, **kw) -> ErrorFactors:
    return ErrorFactors(**{**errors.__dict__, **kw})


def _geo(sc: Scenario, exact=True) -> Scenario:
    return sc.replace(system=GEO, model=EXACT if exact else ComputerModel())


def _manoeuvre(integrator, errors, noise=NoiseSettings()):
    return Scenario(run=RunSettings(200.0, 0.1, 5.0, integrator),
                    start=StartPoint(math.radians(60.0), math.radians(30.0), math.radians(20.0), 500.0),
                    motion=LEGS, errors=errors, model=EXACT, system=GEO, noise=noise)


LARGE = _with(ALL_FACTORS, tilt=(30 * DEG, -5 * DEG), azimuth=10 * DEG)


def _assert_twin(k_real, n_real):
    """Kernel (quaternion) vs twin (DCM) tolerances, measured x 5-10. Positions: 1e-12 rad
    (6 um; measured <= 8e-13 with Heun). Velocities reach ~1000 m/s under the 30 deg tilt:
    Heun's predictor stage is off the rotation group by O((tau |w|)^2), where the kernel
    normalises the stage quaternion and the twin uses the raw matrix: 1e-10 relative
    (measured 4.7e-8 m/s at 1051 m/s). Angles: the two re-normalisations (quaternion norm,
    SciPy's nearest rotation) differ by O((tau |w|)^3) per step: 1e-11 rad (measured 1.2e-12)."""
    np.testing.assert_allclose(k_real[:, :2], n_real[:, :2], atol=5e-12, rtol=0)
    np.testing.assert_allclose(k_real[:, 2:4], n_real[:, 2:4], atol=1e-8, rtol=1e-10)
    np.testing.assert_allclose(rotation_vector_from_quaternion(k_real[:, 4:8]), n_real[:, 4:7], atol=1e-11, rtol=0)


# -- (a) ------------------------------------------------------------------------------------
@pytest.mark.parametrize("integrator", ["rectangle", "heun", "rk4"])
def test_kernel_matches_its_numpy_twin_at_large_angles(integrator):
    """All 13 factors, a manoeuvre, a 30 deg tilt and a 10 deg azimuth error."""
    sc = _manoeuvre(integrator, LARGE)
    k = run_direct(sc)
    n = run_geographic_twin(sc, plan_motion(sc).as_dict())
    assert k.members.shape[-1] == 8 and len(get_system("geographic").real_state(sc)) == 8
    np.testing.assert_allclose(k.shared[:, 10:12], n.ideal[:, :2], atol=1e-12, rtol=0)
    np.testing.assert_allclose(k.shared[:, 12:14], n.ideal[:, 2:4], atol=1e-9, rtol=0)
    _assert_twin(k.members[0], n.real)
    # not vacuous: the platform turns by 1 deg, the velocity errors are large
    assert np.max(np.abs(n.real[:, 4:7] - n.real[0, 4:7])) > 1e-2
    assert np.max(np.abs(n.real[:, 2:4] - n.ideal[:, 2:4])) > 100.0
    # the unit quaternion stays a unit quaternion (renormalised every step)
    assert np.max(np.abs(np.linalg.norm(k.members[0][:, 4:8], axis=1) - 1.0)) < 1e-15


NOISE = NoiseSettings(seed=11, gyro_arw=(0.05 * DEG / 60.0,) * 3, gyro_bias_instability=(0.01 * DEG_H,) * 3,
                      gyro_correlation_time=(100.0,) * 3, accel_vrw=(1e-4,) * 2)


@pytest.mark.parametrize("integrator", ["rectangle", "rk4"])
def test_kernel_with_noise_matches_its_numpy_twin(integrator):
    """The random sensor errors (the hooks of the small-angle kernel: drift and bias along the
    platform axes) with the exact platform: the same noise sequence in kernel and twin."""
    sc = _manoeuvre(integrator, LARGE, NOISE)
    k = run_direct(sc)
    # the kernels' own normals (float32 Box-Muller; within 3.4e-6 of the float64 oracle:
    # tests/test_noise.py), so that the comparison stays at round-off
    seq = nz.sequence(NOISE, 0.1, nz.member_keys(NOISE.seed, 1)[0], 2000, normals=nz.normals_kernel)
    n = run_geographic_twin(sc, plan_motion(sc).as_dict(), noise_terms=seq)
    _assert_twin(k.members[0], n.real)
    quiet = run_direct(sc.replace(noise=NoiseSettings())).members[0]
    assert np.max(np.abs(rotation_vector_from_quaternion(k.members[0][:, 4:8])
                         - rotation_vector_from_quaternion(quiet[:, 4:8]))) > 1e-7


def test_members_batch_equals_single_runs_and_config_key():
    sc = load_scenario({"run": {"duration": "10 min", "step": "1 s", "output_interval": "60 s"},
                        "system": {"kind": "geographic"}, "model": {"platform": "exact"},
                        "errors": {"tilt": ["2 deg", "1 deg"], "accel_bias": ["1 mg", "0 mg"]}})
    assert (sc.system.kind, sc.model.platform) == ("geographic", "exact")
    one = simulate(sc)
    errs = np.stack([sc.errors.packed(), ErrorFactors().packed(), sc.errors.packed()])
    b = run_batch(sc, errs)
    for c in ("err_north_m", "alpha_x_arcmin", "err_ve_mps", "err_track_arcmin"):
        np.testing.assert_array_equal(b.columns[c][0], one[c])
        np.testing.assert_array_equal(b.columns[c][2], one[c])
        assert np.max(np.abs(b.columns[c][1])) < 1e-9


# -- (b) the independent nonlinear reference -------------------------------------------------
# WGS-84 (NIMA TR8350.2): a, 1/f, gamma_e, gamma_p
WGS_A = 6378137.0
WGS_F = 1.0 / 298.257223563
WGS_GE = 9.7803253359
WGS_GP = 9.8321849378


def _skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _rodrigues(rv):
    """C_GP of the rotation vector rv: I + sin th / th K + (1 - cos th) / th^2 K^2."""
    th = np.linalg.norm(rv)
    K = _skew(rv)
    if th == 0.0:
        return np.eye(3)
    return np.eye(3) + math.sin(th) / th * K + (1.0 - math.cos(th)) / th ** 2 * K @ K


def _log_map(C):
    """Rotation vectors (n, 3) of rotation matrices (n, 3, 3) (angles below pi)."""
    v = 0.5 * np.stack([C[:, 2, 1] - C[:, 1, 2], C[:, 0, 2] - C[:, 2, 0], C[:, 1, 0] - C[:, 0, 1]], axis=1)
    s = np.linalg.norm(v, axis=1)
    th = np.arctan2(s, 0.5 * (np.trace(C, axis1=1, axis2=2) - 1.0))
    k = np.where(s > 0, th / np.where(s > 0, s, 1.0), 1.0)
    return v * k[:, None]


def _reference_at_rest(sc: Scenario, t_out):
    """The real geographic computer with the exact platform, parked at sc.start (h = 0) on
    WGS-84, written out from the equations: state phi, lambda, v_E, v_N and C_GP (platform ->
    geographic components, 9 numbers), dC_GP/dt = C_GP [w x],
    w = (1 + k_c) omega~ + omega_dr - C_GP^T omega, f_P = C_GP^T (0, 0, gamma(phi0)),
    v' = (1 + k_1)((1 + k_s) f_P + b_a + b_1 - (2 Omega + rho) x v), phi' = v_N / M,
    lambda' = v_E / (N cos phi). The ideal computer is an equilibrium at rest: omega is the
    Earth rate at phi0 and the true specific force is normal gravity along the vertical."""
    e2 = WGS_F * (2.0 - WGS_F)
    b = WGS_A * (1.0 - WGS_F)
    k_som = b * WGS_GP / (WGS_A * WGS_GE) - 1.0
    phi0 = sc.start.latitude
    s0 = math.sin(phi0)
    gamma = WGS_GE * (1.0 + k_som * s0 * s0) / math.sqrt(1.0 - e2 * s0 * s0)
    f_true = np.array([0.0, 0.0, gamma])
    omega = U_EARTH * np.array([0.0, math.cos(phi0), s0])
    e = sc.errors
    ks, ba, b1, k1 = (np.asarray(x) for x in (e.accel_scale, e.accel_bias, e.integrator1_offset, e.integrator1_gain))
    kc, drift = np.asarray(e.correction_gain), np.asarray(e.gyro_drift)

    def rhs(_t, y):
        phi, _lam, vE, vN = y[:4]
        C = y[4:].reshape(3, 3)
        sp = math.sin(phi)
        W = math.sqrt(1.0 - e2 * sp * sp)
        M = WGS_A * (1.0 - e2) / W ** 3
        N = WGS_A / W
        rho = np.array([-vN / M, vE / N, vE * math.tan(phi) / N])
        Om = U_EARTH * np.array([0.0, math.cos(phi), sp])
        f_p = C.T @ f_true
        v3 = np.array([vE, vN, 0.0])
        dv = (1.0 + k1) * ((1.0 + ks) * f_p[:2] + ba + b1 - np.cross(2.0 * Om + rho, v3)[:2])
        w = (1.0 + kc) * (Om + rho) + drift - C.T @ omega
        dC = C @ _skew(w)
        return np.concatenate([[vN / M, vE / (N * math.cos(phi))], dv, dC.ravel()])

    y0 = np.concatenate([[phi0, sc.start.longitude, 0.0, 0.0],
                         _rodrigues(np.array([e.tilt[0], e.tilt[1], e.azimuth])).ravel()])
    sol = solve_ivp(rhs, (0.0, float(t_out[-1])), y0, method="DOP853", t_eval=t_out, rtol=1e-11, atol=1e-14)
    assert sol.success, sol.message
    y = sol.y.T
    return y[:, :4] - y0[:4], _log_map(y[:, 4:].reshape(-1, 3, 3))


REST_CASES = {
    "tilts": ErrorFactors(tilt=(2 * DEG, -1 * DEG)),
    "azimuth": ErrorFactors(azimuth=10 * DEG),
    "drifts": ErrorFactors(gyro_drift=(1 * DEG_H, -1 * DEG_H, 3 * DEG_H)),
    "biases": ErrorFactors(accel_bias=(1 * MG, -0.5 * MG)),
}


@pytest.mark.parametrize("case", list(REST_CASES))
def test_agrees_with_independent_nonlinear_reference_at_rest_over_4h(case):
    """Parked on WGS-84 at 55 deg, 4 h, rk4 at 1 s against the reference above. Tolerance
    1e-8 of each group's peak (the issue asks 1e-3): rk4's global error at nu tau ~ 1e-3 is
    ~1e-12 relative, DOP853's tolerance 1e-11 per step, accumulated over ~3 Schuler periods
    (measured: <= 6e-11 of the peak; the WGS-84 gravity written here and the kernel's agree to
    rounding). The angles reach 6.9, 10, 17.6 and 0.16 deg in the four cases."""
    sc = Scenario(run=RunSettings(4 * 3600.0, 1.0, 60.0, "rk4"),
                  start=StartPoint(math.radians(55.0), math.radians(37.0), math.radians(30.0), 0.0),
                  errors=REST_CASES[case], model=EXACT, system=GEO)
    k = run_direct(sc)
    d_nav, alpha = _reference_at_rest(sc, k.t)
    dk = k.members[0][:, :4] - k.shared[:, 10:14]
    groups = {"position": (dk[:, :2], d_nav[:, :2]), "velocity": (dk[:, 2:4], d_nav[:, 2:4]),
              "alpha": (rotation_vector_from_quaternion(k.members[0][:, 4:8]), alpha)}
    for name, (a, b) in groups.items():
        peak = np.max(np.abs(b))
        assert peak > 0, name
        assert np.max(np.abs(a - b)) <= 1e-8 * peak, (case, name, np.max(np.abs(a - b)) / peak)
    if case in ("azimuth", "drifts"):  # large angles: 10 deg, 12 deg after 4 h
        assert np.max(np.abs(alpha[:, 2])) > 9 * DEG


# -- (c) second order -------------------------------------------------------------------------
SECOND_ORDER_COLUMNS = ("err_ve_mps", "err_east_m", "err_vn_mps", "err_north_m", "alpha_y_arcmin",
                        "alpha_z_arcmin", "err_track_arcmin")


def _pair(eps):
    sc = sphere_parked(lat_deg=45.0, duration=1800.0, step=1.0, out=10.0, tilt=(eps, 0.0), azimuth=eps)
    sc = sc.replace(run=RunSettings(1800.0, 1.0, 10.0, "rk4"))
    return simulate(_geo(sc, exact=False)), simulate(_geo(sc))


def test_small_angle_model_is_the_first_order_of_the_exact_one():
    """exact - small is of second order, and it starts as the hand-derived second-order term.

    With alpha(0) = (eps, 0, eps) (a rotation vector) the exact cosine C_PG[x, U] is
    (1 - cos th) / th^2 alpha_x alpha_z = eps^2 / 2 (1 + O(eps^2)), absent from the small-angle
    matrix I - [alpha x], so the east accelerometer reads an extra g eps^2 / 2 and the east
    velocity errors part as g eps^2 t / 2 until the Schuler and Earth-rate couplings act
    (relative corrections ~ U t, (nu t)^2 / 6 < 2e-3 at t = 30 s).

    Order: the peak difference over 30 min shrinks 4x when the angles halve, to the third-order
    remainder: the ratio is 4 (1 + c eps), so over eps = 0.25, 0.5, 1 deg its departure from 4
    doubles with eps (measured ratios 0.25 -> 0.5 deg: 3.94 (alpha_y) to 4.12 (err_north);
    departures x1.8 to x2.05)."""
    eps_list = (0.25 * DEG, 0.5 * DEG, 1.0 * DEG)
    diffs = {}
    for eps in eps_list:
        s, x = _pair(eps)
        diffs[eps] = {c: np.max(np.abs(x[c] - s[c])) for c in SECOND_ORDER_COLUMNS}
        i = int(np.argmin(np.abs(x.t_s - 30.0)))
        assert (x["err_ve_mps"] - s["err_ve_mps"])[i] == pytest.approx(G0 * eps * eps / 2 * x.t_s[i], rel=3e-3)
    for c in SECOND_ORDER_COLUMNS:
        assert diffs[eps_list[0]][c] > 0, c
        r1 = diffs[eps_list[1]][c] / diffs[eps_list[0]][c]
        r2 = diffs[eps_list[2]][c] / diffs[eps_list[1]][c]
        assert r1 == pytest.approx(4.0, rel=0.04), (c, r1)
        # a first-order discrepancy would give 2, a missing term of the same order no 4 at all
        assert (r2 - 4.0) / (r1 - 4.0) == pytest.approx(2.0, rel=0.15), (c, r1, r2)


# -- (d) large angles -------------------------------------------------------------------------
def test_thirty_degree_tilt_is_a_pendulum_with_the_elliptic_period():
    """Hand-derived: at the equator on a sphere with constant g, parked, a tilt about north (y,
    parallel to the Earth's axis) stays about y: the east accelerometer reads -g sin(alpha_y),
    v_E' = -g sin(alpha_y), and the platform turns at alpha_y' = v_E / R (the commanded
    U + v_E / R less the Earth rate the platform sees, U: the rotation about y leaves it
    unchanged), so alpha_y'' = -(g / R) sin(alpha_y): a pendulum of Schuler length. From 30 deg
    its period is 4 sqrt(R/g) K(sin^2 15 deg) = 1.0174 x 84.4 min; the small-angle model keeps
    the Schuler period (and reads -g alpha_y: 4.7 % more) and warns that it is out of range."""
    a0 = 30 * DEG
    sc = Scenario(run=RunSettings(4 * 3600.0, 1.0, 10.0, "rk4"), earth=EarthSettings("sphere", R_SPHERE, G0),
                  start=StartPoint(0.0, 0.0, 0.0, 0.0), errors=ErrorFactors(tilt=(0.0, a0)), system=GEO)
    small = simulate(sc)
    exact = simulate(sc.replace(model=EXACT))
    # t = 0+: the exact accelerometer reading g sin 30 deg = g / 2 (first sample at 10 s; the
    # Schuler correction (nu t)^2 / 6 = 2.6e-5)
    assert exact.t_s[1] == 10.0
    assert exact["err_ve_mps"][1] == pytest.approx(-G0 * math.sin(a0) * 10.0, rel=1e-4)
    assert small["err_ve_mps"][1] == pytest.approx(-G0 * a0 * 10.0, rel=1e-4)

    def period(res):
        return oscillation_period(res.t_s, res["alpha_y_arcmin"])

    t0 = 2 * math.pi * math.sqrt(R_SPHERE / G0)
    t_pend = 4 * math.sqrt(R_SPHERE / G0) * ellipk(math.sin(a0 / 2) ** 2)
    pe, tz = period(exact)
    ps, _ = period(small)
    assert len(tz) >= 5
    # zero crossings interpolated on a 10 s grid where |alpha''| ~ 0: error << 0.05 s (measured
    # 5e-6 s for both); the two periods differ by 88 s
    assert pe == pytest.approx(t_pend, abs=0.05)
    assert ps == pytest.approx(t0, abs=0.05)
    # energy: the amplitude stays 30 deg, the other angles stay zero, the velocity amplitude is
    # the pendulum's 2 sqrt(g R) sin(15 deg)
    assert np.max(np.abs(exact["alpha_y_arcmin"])) / 60 == pytest.approx(30.0, abs=1e-3)
    assert np.max(np.abs(exact["alpha_x_arcmin"])) < 1e-6 and np.max(np.abs(exact["alpha_z_arcmin"])) < 1e-6
    assert np.max(np.abs(exact["err_ve_mps"])) == pytest.approx(2 * math.sqrt(G0 * R_SPHERE) * math.sin(a0 / 2), rel=1e-3)
    assert small.warnings and "exact" in small.warnings[0] and "30 deg" in small.warnings[0]
    assert not exact.warnings


def test_ten_degree_azimuth_error_is_physically_sensible():
    """A 10 deg azimuth error at rest at the equator: the platform sees the Earth rate
    C_PG (0, U, 0) = U (sin psi, cos psi, 0), so the commanded (0, U, 0) leaves the equivalent
    east drift -U sin(psi) (small-angle: -U psi) and the north velocity error is the Schuler
    response -R U sin(psi) (1 - cos nu t): its peak is 2 R U sin(psi) and the exact/small peak
    ratio sin(psi)/psi = 0.9949 (to the ~1e-2 coupling of the north drift U (1 - cos psi)). The
    exact heading error err_track is the azimuth of the platform's north axis: psi itself at
    t = 0, and it moves only by the slow tilt coupling both models share (to 5 %)."""
    psi = 10 * DEG
    sc = sphere_parked(lat_deg=0.0, duration=5000.0, step=1.0, out=10.0, azimuth=psi)
    sc = _geo(sc.replace(run=RunSettings(5000.0, 1.0, 10.0, "rk4")), exact=False)
    small = simulate(sc)
    exact = simulate(sc.replace(model=EXACT))
    assert exact["err_track_arcmin"][0] == pytest.approx(600.0, rel=1e-12)
    assert exact["alpha_z_arcmin"][0] == pytest.approx(600.0, rel=1e-12)
    peak_s = np.max(np.abs(small["err_vn_mps"]))
    peak_x = np.max(np.abs(exact["err_vn_mps"]))
    assert peak_x / peak_s == pytest.approx(math.sin(psi) / psi, abs=1e-2)
    assert peak_x == pytest.approx(2 * R_SPHERE * U_EARTH * math.sin(psi), rel=0.05)
    assert np.min(exact["err_vn_mps"]) < -0.9 * peak_x  # the sign: south first
    dz_x = exact["err_track_arcmin"] - exact["err_track_arcmin"][0]
    dz_s = small["err_track_arcmin"] - small["err_track_arcmin"][0]
    assert 0 < np.max(np.abs(dz_x)) < 60.0  # under 1 deg of the 10 deg
    assert np.max(np.abs(dz_x - dz_s)) < 0.05 * np.max(np.abs(dz_s))
    assert small.warnings and not exact.warnings


# -- (e) the CLI --------------------------------------------------------------------------------
CFG = """
[run]
duration = "20 min"
step = "1 s"
output_interval = "60 s"
integrator = "rk4"

[start]
latitude = "45 deg"
longitude = "10 deg"
track = "0 deg"

[errors]
tilt = ["5 deg", "-2 deg"]
accel_bias = ["100 ug", "50 ug"]
gyro_drift = ["0.01 deg/h", "0.02 deg/h", "0.05 deg/h"]

[system]
kind = "geographic"

[model]
platform = "exact"
"""


def test_run_and_montecarlo_through_the_cli(tmp_path, capsys):
    cfg = tmp_path / "geo_exact.toml"
    cfg.write_text(CFG, encoding="utf-8")
    code, out, err = run_cli(["run", str(cfg), "--out", str(tmp_path / "run")], capsys)
    assert code == 0, err
    assert "geographic system" in out and "warning:" not in out  # 5 deg: no warning in the exact model
    header = (tmp_path / "run" / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header == list(get_system("geographic").columns) + list(ATTITUDE_COLUMNS)
    summ = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summ["scenario"]["system"]["kind"] == "geographic" and summ["scenario"]["model"]["platform"] == "exact"
    r = simulate(load_scenario(cfg))
    assert summ["final"]["err_north_m"] == pytest.approx(r["err_north_m"][-1], rel=1e-12)
    assert r["alpha_x_arcmin"][0] == pytest.approx(300.0, rel=1e-12)
    # the same file with the small-angle model warns
    small = simulate(load_scenario(cfg).replace(model=ComputerModel()))
    assert small.warnings and "5 deg" in small.warnings[0]
    sig = tmp_path / "sig.toml"
    sig.write_text('[errors]\ntilt = ["1 arcmin", "1 arcmin"]\n', encoding="utf-8")
    code, _, err = run_cli(["montecarlo", str(cfg), "--members", "8", "--sigma-file", str(sig), "--seed", "1",
                         "--out", str(tmp_path / "mc")], capsys)
    assert code == 0, err
    assert any((tmp_path / "mc").iterdir())
    # the random sensor errors are accepted with the exact platform of this system
    cfg.write_text(CFG + '\n[noise]\ngyro_arw = "0.01 deg/h**0.5"\n', encoding="utf-8")
    assert load_scenario(cfg).noise.enabled
    code, _, err = run_cli(["montecarlo", str(cfg), "--members", "8", "--sigma-file", str(sig), "--seed", "2",
                         "--out", str(tmp_path / "mcn")], capsys)
    assert code == 0, err


# -- (f) the numeric health check ----------------------------------------------------------------
@pytest.mark.parametrize("exact,lat,quantity,t_range", [
    (False, 0.0, "real.v_E_mps", (10.0, 30.0)), (False, 45.0, "real.v_N_mps", (0.1, 10.0)),
    (True, 0.0, "real.q0", (0.1, 1.0))])
def test_a_non_finite_geographic_state_is_named(exact, lat, quantity, t_range):
    """An absurd east accelerometer bias (1e307 m/s^2, past the config's bounds, built in
    Python), rectangle scheme, a sample every step, the name from the system's real_state.
    At the equator (no Coriolis coupling of v_E into v_N) v_E itself overflows first, at
    ~1.8e308 / 1e307 = 18 s; at 45 deg the transport term v_E^2 tan(phi) / N drives v_N and
    overflows when v_E ~ 1e154, within the first seconds. Exact platform: the platform rate
    v_E / N turns the quaternion by ~1e298 rad within the first steps, its norm overflows."""
    sc = _geo(Scenario(run=RunSettings(60.0, 0.1, 0.1, "rectangle"),
                       start=StartPoint(math.radians(lat), 0.0, 0.0, 0.0),
                       errors=ErrorFactors(accel_bias=(1e307, 0.0))), exact=exact)
    with pytest.raises(NumericalError) as exc:
        run_direct(sc)
    assert exc.value.quantity == quantity
    assert t_range[0] <= exc.value.t_s < t_range[1], exc.value.t_s
    assert "state column" not in str(exc.value)


def test_health_check_names_every_geographic_column():
    """check_chunk on hand-made rows: each non-finite entry is named by the layout of the
    system's ideal_state and real_state (both platform models)."""
    plain = Scenario(run=RunSettings(10.0, 1.0, 1.0), system=GEO)
    for sc in (plain, plain.replace(model=EXACT)):
        system = get_system("geographic")
        real_names = system.real_state(sc)
        shared = np.zeros((2, 10 + len(system.ideal_state)))
        members = np.zeros((1, 2, len(real_names)))
        plan = plan_motion(sc)
        for j, name in enumerate(real_names):
            m = members.copy()
            m[0, 1, j] = np.nan
            with pytest.raises(NumericalError) as exc:
                check_chunk(sc, plan, shared, m, slice(1, 2), (), 1.0)
            assert exc.value.quantity == f"real.{name}"
        for j, name in enumerate(system.ideal_state):
            s = shared.copy()
            s[1, 10 + j] = np.inf
            with pytest.raises(NumericalError) as exc:
                check_chunk(sc, plan, s, members, slice(1, 2), (), 1.0)
            assert exc.value.quantity == f"ideal.{name}"
    assert "real.alpha_z_rad" in [f"real.{n}" for n in get_system("geographic").real_state(plain)]
