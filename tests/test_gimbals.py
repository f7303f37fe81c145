"""Gimbals and attitude output (inslab.gimbals; docs/model.md "Gimbals and attitude output").

The decomposition against an independent construction (SciPy's rotations), the output errors
of a misaligned platform against closed forms, the first-order map against the exact one, the
pick-offs, the gimbal-lock warning, both systems, the [attitude] table and the columns of a run.
"""
import json
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import inslab
from inslab import gimbals as G
from inslab.batch import run_batch
from inslab.config import ConfigError, load_attitude_sigmas, load_scenario, load_sigmas
from inslab.errors import ErrorFactors, flat_index
from inslab.mechanization.systems import SYSTEMS
from inslab.motion import plan_motion, vehicle_attitude
from inslab.scenario import AttitudeOutput
from inslab.simulation import validity_warnings

from conftest import ARCMIN, run_cli, write_file

DEG = math.radians(1.0)

#: a flight with turns both ways, a climb and a descent in the cruise (about 20 min)
FLIGHT = {
    "run": {"step": "0.5 s", "output_interval": "10 s"},
    "start": {"latitude": "50 deg", "longitude": "30 deg", "track": "60 deg"},
    "motion": {"kind": "flight", "cruise_altitude": "3 km",
               "legs": [{"duration": "2 min", "turn": "90 deg"},
                        {"duration": "3 min", "climb_rate": "5 m/s"},
                        {"duration": "2 min", "turn": "-120 deg", "climb_rate": "-5 m/s"}]},
}


def _flight(system="orthodromic", **sections):
    raw = json.loads(json.dumps(FLIGHT))
    raw["system"] = {"kind": system}
    raw.update(sections)
    return load_scenario(raw)


def _outputs(err):
    return np.stack([err["err_roll"], err["err_pitch"], err["err_heading_output"]], axis=-1)


# -- the decomposition ---------------------------------------------------------------------------
def test_decomposition_recovers_angles_built_by_scipy():
    """C_PB built by SciPy from known gimbal angles (intrinsic Z-Y-X: azimuth about the
    platform's vertical, pitch about the inner gimbal's axis, roll about the airframe's
    longitudinal axis; signs: heading clockwise = -z, nose up = -y in x-forward/y-left/z-up
    axes, right wing down = +x) is decomposed back to them at random angles away from lock."""
    rng = np.random.default_rng(7)
    n = 2000
    roll = rng.uniform(-math.pi, math.pi, n)
    pitch = rng.uniform(-80 * DEG, 80 * DEG, n)
    az = rng.uniform(-math.pi, math.pi, n)
    c = Rotation.from_euler("ZYX", np.column_stack([-az, -pitch, roll])).as_matrix()
    np.testing.assert_allclose(G.body_rotation(roll, pitch, az), c, atol=1e-15)
    g = G.gimbal_angles(c)
    np.testing.assert_allclose(g.roll, roll, atol=1e-12)
    np.testing.assert_allclose(g.pitch, pitch, atol=1e-12)
    np.testing.assert_allclose(g.azimuth, az, atol=1e-12)
    # and back: the round trip through the matrix
    g2 = G.gimbal_angles(G.body_rotation(g.roll, g.pitch, g.azimuth))
    for a, b in ((g2.roll, roll), (g2.pitch, pitch), (g2.azimuth, az)):
        np.testing.assert_allclose(a, b, atol=1e-12)


def test_signs_of_the_gimbal_angles_are_the_aeronautical_ones():
    # nose up: the longitudinal axis (column 0) rises
    assert G.body_rotation(0.0, 10 * DEG, 0.0)[2, 0] == pytest.approx(math.sin(10 * DEG))
    # right wing down: the left wing (column 1) rises
    assert G.body_rotation(10 * DEG, 0.0, 0.0)[2, 1] == pytest.approx(math.sin(10 * DEG))
    # heading 90 deg clockwise: the nose points to the right of the reference axis (-y)
    np.testing.assert_allclose(G.body_rotation(0.0, 0.0, 90 * DEG)[:, 0], [0.0, -1.0, 0.0], atol=1e-16)
    # the coordinated turn of motion.vehicle_attitude banks into a right turn with positive roll
    sc = load_scenario({"motion": {"kind": "legs", "initial_speed": "200 m/s",
                                   "legs": [{"duration": "60 s", "turn": "30 deg"}]}, "run": {"duration": "60 s"}})
    bank, _, _ = vehicle_attitude(plan_motion(sc), [30.0])
    assert bank[0] > 0


def test_rotation_vector_matrix_equals_scipy():
    rng = np.random.default_rng(3)
    for scale in (1.0, 1e-3, 1e-6, 0.0):
        v = scale * rng.normal(size=(500, 3))
        np.testing.assert_allclose(G.rotation_from_vector(v), Rotation.from_rotvec(v).as_matrix(), atol=2e-16)


# -- output errors: closed forms, the first-order map ---------------------------------------------
@pytest.mark.parametrize("theta_deg", [0.0, 30.0, 90.0, 135.0, -120.0])
def test_level_flight_errors_are_the_tilt_about_the_body_axes_and_the_heading_error(theta_deg):
    """Level: err_roll = -alpha . x_B, err_pitch = alpha . y_B (x_B forward, y_B the left wing,
    in trihedron axes), err_heading = alpha_z + delta chi = H, to second order; also at bank."""
    th = theta_deg * DEG
    alpha = np.array([1.0, -2.0, 3.0]) * ARCMIN
    dchi = 0.5 * ARCMIN
    xb = np.array([math.cos(th), -math.sin(th), 0.0])
    yb = np.array([math.sin(th), math.cos(th), 0.0])
    for bank in (0.0, 25 * DEG):
        att = G.VehicleAttitude(np.array([bank]), np.array([0.0]), np.array([th]), np.array([th]))
        _, err = G.exact_output_errors(att, alpha[None, :], np.array([dchi]))
        second = 2.0 * float(alpha @ alpha)
        assert abs(err["err_roll"][0] + alpha @ xb) < second
        assert abs(err["err_pitch"][0] - alpha @ yb) < second
        assert abs(err["err_heading_output"][0] - (alpha[2] + dchi)) < second


def test_banked_and_pitched_tilt_couples_into_heading_first_order_vs_exact():
    """In a climbing turn the tilt about the longitudinal axis enters the heading error as
    -tan(P) alpha . x_B; the first-order map J matches the exact map to O(|alpha|^2) (the
    residual over |alpha|^2 stays constant), and agrees with central differences of the exact map."""
    roll, pitch, th = 30 * DEG, 20 * DEG, 40 * DEG
    u = np.array([0.6, -0.8, 0.3, -0.5])  # (alpha_x, alpha_y, alpha_z, delta chi) direction
    att = G.VehicleAttitude(*(np.array([x]) for x in (roll, pitch, th, th)))
    J = G.error_jacobian(roll, pitch, th)
    ratios = []
    for eps in (1e-2, 1e-3, 1e-4):
        x = eps * u
        _, err = G.exact_output_errors(att, x[None, :3], np.array([x[3]]))
        res = np.abs(_outputs(err)[0] - J @ x).max()
        ratios.append(res / eps**2)
    assert ratios[0] > 0.01
    assert max(ratios) / min(ratios) < 1.1
    # the coupling: heading error minus H is -tan(P) alpha . x_B
    x = 1e-4 * u
    _, err = G.exact_output_errors(att, x[None, :3], np.array([x[3]]))
    xb = np.array([math.cos(th), -math.sin(th)])
    coupling = -math.tan(pitch) * (xb @ x[:2])
    assert abs(coupling) > 1e-5
    assert err["err_heading_output"][0] - (x[2] + x[3]) == pytest.approx(coupling, rel=1e-3)
    # J is the derivative of the exact map (central differences), and the roll does not enter it
    h = 1e-6
    num = np.empty((3, 4))
    for k in range(4):
        dx = np.zeros(4)
        dx[k] = h
        _, ep = G.exact_output_errors(att, dx[None, :3], np.array([dx[3]]))
        _, em = G.exact_output_errors(att, -dx[None, :3], np.array([-dx[3]]))
        num[:, k] = (_outputs(ep)[0] - _outputs(em)[0]) / (2 * h)
    np.testing.assert_allclose(J, num, atol=1e-8)
    np.testing.assert_array_equal(J, G.error_jacobian(-50 * DEG, pitch, th))


def test_geographic_jacobian_against_its_exact_map():
    rng = np.random.default_rng(11)
    roll, pitch, psi = rng.uniform(-1, 1, 50), rng.uniform(-1.2, 1.2, 50), rng.uniform(-3, 3, 50)
    att = G.VehicleAttitude(roll, pitch, psi, psi)
    u = rng.normal(size=(50, 3))
    J = G.error_jacobian(roll, pitch, psi, "geographic")
    assert np.all(J[..., 3] == 0.0)
    res = []
    for eps in (1e-3, 1e-4):
        _, err = G.exact_output_errors(att, eps * u, 0.0, system="geographic")
        lin = (J[..., :3] @ (eps * u)[..., None])[..., 0]
        res.append(np.abs(_outputs(err) - lin).max() / eps**2)
    assert res[1] == pytest.approx(res[0], rel=0.05)
    # level, heading north: (east, north) tilts are roll about north and pitch about west
    J0 = G.error_jacobian(0.0, 0.0, 0.0, "geographic")
    np.testing.assert_allclose(J0[:, :3], [[0, -1, 0], [-1, 0, 0], [0, 0, 1]], atol=1e-16)


# -- runs: zero misalignment, parked, both systems ------------------------------------------------
@pytest.mark.parametrize("system", ["orthodromic", "geographic"])
def test_zero_misalignment_gives_zero_output_error_on_a_flight(system):
    sc = _flight(system)
    r = inslab.simulate(sc)
    p = plan_motion(sc)
    bank, pitch, theta = vehicle_attitude(p, r.t_s)
    assert np.max(np.abs(bank)) > 15 * DEG and np.max(pitch) > 5 * DEG and np.min(pitch) < -1 * DEG
    for name in G.OUTPUT_ERROR_COLUMNS:
        assert np.max(np.abs(r[name])) < 1e-9, name
    np.testing.assert_allclose(r["roll_deg"], np.degrees(bank), atol=1e-12)
    np.testing.assert_allclose(r["pitch_deg"], np.degrees(pitch), atol=1e-12)
    chi = G.true_track(r.states)
    np.testing.assert_allclose(np.radians(r["heading_deg"]), np.mod(chi + theta, 2 * math.pi), atol=1e-12)
    np.testing.assert_allclose(r["gimbal_roll_deg"], r["roll_deg"], atol=1e-10)
    np.testing.assert_allclose(r["gimbal_pitch_deg"], r["pitch_deg"], atol=1e-10)
    ref = theta if system == "orthodromic" else chi + theta
    d = np.radians(r["gimbal_azimuth_deg"]) - ref
    np.testing.assert_allclose(np.angle(np.exp(1j * d)), 0.0, atol=1e-12)
    assert r.warnings == []


def test_parked_outputs_are_the_start_track_and_the_platform_angles():
    """Parked: roll = pitch = 0, heading = the start track; the errors are, to first order,
    -alpha_x (a platform rolled right wing down makes the level vehicle read left wing down),
    alpha_y and H = err_track + alpha_z."""
    sc = load_scenario({"run": {"duration": "30 min", "output_interval": "60 s"}, "start": {"track": "30 deg"},
                        "errors": {"tilt": ["1 arcmin", "-2 arcmin"], "azimuth": "4 arcmin", "track_input": "1 arcmin",
                                   "gyro_drift": ["0.01 deg/h", "0.01 deg/h", "0.02 deg/h"]}})
    r = inslab.simulate(sc)
    assert np.all(r["roll_deg"] == 0.0) and np.all(r["pitch_deg"] == 0.0)
    np.testing.assert_allclose(r["heading_deg"], 30.0, atol=1e-9)
    second = 3 * (5 * ARCMIN) ** 2 * G.RAD2ARCMIN  # |alpha|^2 [arcmin]: 5' -> 6e-3'
    np.testing.assert_allclose(r["err_roll_arcmin"], -r["alpha_x_arcmin"], atol=second)
    np.testing.assert_allclose(r["err_pitch_arcmin"], r["alpha_y_arcmin"], atol=second)
    np.testing.assert_allclose(r["err_heading_output_arcmin"], r["err_track_arcmin"] + r["alpha_z_arcmin"], atol=second)
    assert np.max(np.abs(r["err_heading_output_arcmin"])) > 4.0


def test_known_tilts_on_a_flight_follow_the_first_order_map():
    """Along the flight (turns, climbs) with 1' tilts, 3' azimuth: the run's output errors are
    J(roll, pitch, theta) (alpha, delta chi) of its own columns to second order."""
    sc = _flight(errors={"tilt": ["1 arcmin", "1 arcmin"], "azimuth": "3 arcmin"})
    r = inslab.simulate(sc)
    p = plan_motion(sc)
    bank, pitch, theta = vehicle_attitude(p, r.t_s)
    J = G.error_jacobian(bank, pitch, theta)
    x = np.stack([r["alpha_x_arcmin"], r["alpha_y_arcmin"], r["alpha_z_arcmin"], r["err_track_arcmin"]], -1)
    lin = (J @ x[..., None])[..., 0]
    out = np.stack([r["err_roll_arcmin"], r["err_pitch_arcmin"], r["err_heading_output_arcmin"]], -1)
    peak = np.max(np.abs(x)) * ARCMIN
    assert np.max(np.abs(out - lin)) < 5 * peak**2 * G.RAD2ARCMIN
    assert np.max(np.abs(out[:, :2])) > 0.5


@pytest.mark.parametrize("system", ["orthodromic", "geographic"])
def test_member_output_errors_equal_the_single_runs(system):
    """gimbals.output_errors on a batch's (members, n_out) error columns gives each member's
    simulate() output errors (the Monte Carlo path of the requirements study)."""
    sc = _flight(system, attitude={"roll_pickoff": ["2 arcmin", "1 arcmin"]},
                 errors={"tilt": ["2 arcmin", "-1 arcmin"], "azimuth": "5 arcmin"})
    errs = np.repeat(sc.errors.packed()[None, :], 3, axis=0)
    errs[1, flat_index("tilt", 0)] = -3 * ARCMIN
    errs[2, flat_index("gyro_drift", 2)] = math.radians(0.05) / 3600
    b = run_batch(sc, errs)
    r0 = inslab.simulate(sc)
    track = G.true_track(r0.states)
    out = G.output_errors(b.columns, plan_motion(sc), sc.attitude, t_s=b.t_s, track=track, system=system)
    for m in range(3):
        r = r0 if m == 0 else inslab.simulate(sc.replace(errors=ErrorFactors.from_packed(errs[m])))
        for name in G.OUTPUT_ERROR_COLUMNS:
            assert out[name].shape == b.columns["alpha_x_arcmin"].shape
            np.testing.assert_allclose(out[name][m], r[name], rtol=1e-9, atol=1e-9, err_msg=f"{m} {name}")
    if system == "geographic":
        with pytest.raises(ValueError, match="true track"):
            G.output_errors(b.columns, plan_motion(sc), t_s=b.t_s, system=system)


def test_geographic_parked_heading_error_is_alpha_z():
    sc = load_scenario({"system": {"kind": "geographic"}, "run": {"duration": "20 min", "output_interval": "60 s"},
                        "start": {"track": "45 deg"},
                        "errors": {"tilt": ["1 arcmin", "2 arcmin"], "azimuth": "3 arcmin"}})
    r = inslab.simulate(sc)
    np.testing.assert_allclose(r["heading_deg"], 45.0, atol=1e-9)
    np.testing.assert_allclose(r["gimbal_azimuth_deg"], 45.0, atol=0.1)
    second = 3 * (3 * ARCMIN) ** 2 * G.RAD2ARCMIN
    c, s = math.cos(45 * DEG), math.sin(45 * DEG)
    ax, ay = r["alpha_x_arcmin"], r["alpha_y_arcmin"]  # east, north
    np.testing.assert_allclose(r["err_heading_output_arcmin"], r["alpha_z_arcmin"], atol=second)
    # in the reference frame (north, west, up) alpha = (alpha_N, -alpha_E, alpha_U); the body's
    # x_B = (cos psi, -sin psi), y_B (left wing) = (sin psi, cos psi) there
    np.testing.assert_allclose(r["err_roll_arcmin"], -(c * ay + s * ax), atol=second)
    np.testing.assert_allclose(r["err_pitch_arcmin"], s * ay - c * ax, atol=second)


# -- pick-offs ------------------------------------------------------------------------------------
def test_pickoffs_add_to_their_channel():
    base = {"run": {"duration": "10 min", "output_interval": "60 s"}, "errors": {"tilt": ["1 arcmin", "1 arcmin"]}}
    r0 = inslab.simulate(load_scenario(base))
    sc = load_scenario(dict(base, attitude={"roll_pickoff": ["2 arcmin", "0.5 arcmin"],
                                            "pitch_pickoff": ["-1 arcmin", "30 arcsec"],
                                            "heading_pickoff": ["0.1 deg", "-3 arcmin"]}))
    assert sc.attitude.roll_pickoff == pytest.approx((2 * ARCMIN, 0.5 * ARCMIN))
    r = inslab.simulate(sc)
    expect = {"roll": (2.0, 2.5), "pitch": (-1.0, -0.5), "heading_output": (6.0, 3.0)}
    for ch, (ea, ed) in expect.items():
        np.testing.assert_allclose(r[f"err_{ch}_arcmin"] - r0[f"err_{ch}_arcmin"], ea, atol=1e-12)
        np.testing.assert_allclose(r[f"err_{ch}_digital_arcmin"] - r0[f"err_{ch}_arcmin"], ed, atol=1e-12)
    # navigation is untouched: the pick-offs are no error factor
    for c in ("err_north_m", "alpha_x_arcmin", "err_track_arcmin", "gimbal_roll_deg"):
        np.testing.assert_array_equal(r[c], r0[c])
    np.testing.assert_allclose(G.channel_pickoffs(sc.attitude) * G.RAD2ARCMIN,
                               [[2.0, -1.0, 6.0], [2.5, -0.5, 3.0]], atol=1e-12)


def test_attitude_output_rejects_bad_values():
    with pytest.raises(ValueError, match="attitude.pitch_pickoff"):
        AttitudeOutput(pitch_pickoff=(1.0,))
    with pytest.raises(ValueError, match="attitude.roll_pickoff"):
        AttitudeOutput(roll_pickoff=(math.nan, 0.0))


# -- gimbal lock ------------------------------------------------------------------------------------
def _climb(rate):
    return load_scenario({"run": {"output_interval": "10 s"},
                          "motion": {"kind": "legs", "initial_speed": "10 m/s",
                                     "legs": [{"duration": "60 s", "climb_rate": rate}]}})


def test_gimbal_lock_warning_within_ten_degrees_of_vertical():
    assert G.GIMBAL_LOCK_MARGIN == pytest.approx(math.radians(10.0))
    r = inslab.simulate(_climb("100 m/s"))  # pitch atan(10) = 84.3 deg
    assert r["pitch_deg"].max() == pytest.approx(math.degrees(math.atan(10.0)))
    assert any("gimbal lock" in w for w in r.warnings)
    assert all(np.isfinite(r[c]).all() for c in G.ATTITUDE_COLUMNS)
    r = inslab.simulate(_climb("50 m/s"))  # 78.7 deg: no warning
    assert not any("gimbal lock" in w for w in r.warnings)
    assert G.gimbal_lock_warning({"pitch_deg": np.array([0.0, -80.5])}) is not None
    assert G.gimbal_lock_warning({"err_north_m": np.zeros(3)}) is None
    assert validity_warnings(r.scenario, {"alpha_x_arcmin": np.zeros(2), "alpha_y_arcmin": np.zeros(2),
                                          "alpha_z_arcmin": np.zeros(2), "gimbal_pitch_deg": np.array([85.0])})


# -- config and CLI -----------------------------------------------------------------------------------
SHORT = """
[run]
duration = "5 min"
step = "0.5 s"
output_interval = "30 s"

[errors]
tilt = ["1 arcmin", "0.5 arcmin"]
"""


@pytest.mark.parametrize("table, key", [
    ('roll_pickoff = "1 arcmin"', "attitude.roll_pickoff"),
    ('pitch_pickoff = ["1 arcmin", "5 m"]', "attitude.pitch_pickoff[1]"),
    ('heading_pickoff = ["1 arcmin"]', "attitude.heading_pickoff"),
    ('rol_pickoff = ["1 arcmin", "0 arcmin"]', "attitude.rol_pickoff"),
])
def test_bad_attitude_table_exits_2_naming_the_key(tmp_path, capsys, table, key):
    cfg = write_file(tmp_path, SHORT + "\n[attitude]\n" + table + "\n")
    code, _, err = run_cli(["run", str(cfg), "--out", str(tmp_path / "o")], capsys)
    assert code == 2
    assert key in err
    with pytest.raises(ConfigError) as exc:
        load_scenario(cfg)
    assert exc.value.key == key
    if key.startswith("attitude.rol_"):
        assert 'did you mean "attitude.roll_pickoff"' in err


def test_sigma_file_attitude_table(tmp_path, capsys):
    sig = write_file(tmp_path, '[errors]\ntilt = ["1 arcmin", "1 arcmin"]\n\n[attitude]\n'
                               'roll_pickoff = ["3 arcmin", "4 arcmin"]\nheading_pickoff = ["0.1 deg", "0 deg"]\n',
                     "sig.toml")
    assert load_sigmas(sig).tilt == pytest.approx((ARCMIN, ARCMIN))
    a = load_attitude_sigmas(sig)
    assert a.roll_pickoff == pytest.approx((3 * ARCMIN, 4 * ARCMIN)) and a.pitch_pickoff == (0.0, 0.0)
    np.testing.assert_allclose(G.channel_pickoff_sigmas(a)[:, 0] * G.RAD2ARCMIN, [3.0, 5.0])
    assert load_attitude_sigmas(write_file(tmp_path, '[errors]\ntilt = ["1 arcmin", "1 arcmin"]\n', "e.toml")) \
        == AttitudeOutput()
    bad = write_file(tmp_path, '[attitude]\npitch_pickoff = ["1 arcmin", "-1 arcmin"]\n', "bad.toml")
    with pytest.raises(ConfigError) as exc:
        load_attitude_sigmas(bad)
    assert exc.value.key == "attitude.pitch_pickoff[1]" and str(bad) in str(exc.value)
    typo = write_file(tmp_path, '[attitude]\nroll_pickof = ["1 arcmin", "1 arcmin"]\n', "typo.toml")
    with pytest.raises(ConfigError, match='did you mean "attitude.roll_pickoff"'):
        load_attitude_sigmas(typo)
    with pytest.raises(ConfigError, match="unknown table 'noise'"):
        load_sigmas(write_file(tmp_path, '[noise]\nseed = 1\n', "n.toml"))
    # the Monte Carlo command still takes the file
    cfg = write_file(tmp_path, SHORT)
    code, _, err = run_cli(["montecarlo", str(cfg), "--members", "4", "--sigma-file", str(sig), "--seed", "1",
                            "--out", str(tmp_path / "mc")], capsys)
    assert code == 0, err


@pytest.mark.parametrize("kind", ["orthodromic", "geographic"])
def test_timeseries_csv_has_the_attitude_columns_at_the_end(tmp_path, capsys, kind):
    cfg = write_file(tmp_path, SHORT + f'\n[system]\nkind = "{kind}"\n\n[attitude]\n'
                                       'pitch_pickoff = ["1 arcmin", "0.5 arcmin"]\n')
    out = tmp_path / "res"
    code, _, err = run_cli(["run", str(cfg), "--out", str(out)], capsys)
    assert code == 0, err
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header == list(SYSTEMS[kind].columns) + list(G.ATTITUDE_COLUMNS)
    data = np.genfromtxt(out / "timeseries.csv", delimiter=",", skip_header=1)  # empty = NaN (a parked course)
    r = inslab.simulate(load_scenario(cfg))
    for i, name in enumerate(header):
        np.testing.assert_allclose(data[:, i], r[name], rtol=1e-9, atol=1e-12, equal_nan=True, err_msg=name)
    summ = json.loads((out / "summary.json").read_text())
    for name in G.OUTPUT_ERROR_COLUMNS:
        assert summ["max_abs"][name] == pytest.approx(np.max(np.abs(r[name])), rel=1e-12)
    assert summ["max_abs"]["err_pitch_digital_arcmin"] > 1.0  # the 1.5' digital pick-off shows
    assert summ["scenario"]["attitude"]["pitch_pickoff"][0] == pytest.approx(ARCMIN)


def test_pitch_at_rest_is_not_the_flight_path_angle_of_a_drifting_height():
    """A recorded track parked for a minute whose height wanders by a few millimetres (as a
    smoothed GNSS height does), then a take-off run: at rest the pitch stays within
    atan(|hdot| / 1 m/s) of 0 (the flight-path angle atan2(hdot, s) would read up to 90 deg);
    above motion.PITCH_MIN_SPEED_MPS it is the flight-path angle atan2(hdot, s) exactly."""
    from inslab.motion import PITCH_MIN_SPEED_MPS, profile

    pts = [[f"{t!r} s", "55.0 deg", "37.0 deg", f"{100.0 + 0.004 * math.sin(t / 7.0)!r} m"] for t in range(0, 61, 5)]
    # then a straight run north, the height rising 1 m per 100 m
    for k, t in enumerate(range(65, 186, 5)):
        d_m = 0.5 * 0.2 * (t - 60.0) ** 2
        pts.append([f"{float(t)!r} s", f"{55.0 + d_m / 111_000.0!r} deg", "37.0 deg", f"{100.0 + 0.01 * d_m!r} m"])
    sc = load_scenario({"run": {"step": "0.5 s", "output_interval": "5 s"}, "motion": {"kind": "track", "waypoints": pts}})
    p = plan_motion(sc)
    t = np.arange(0.0, 180.0, 0.5)
    _, pitch, _ = vehicle_attitude(p, t)
    prof = profile(p, t)
    slow = prof.speed < PITCH_MIN_SPEED_MPS
    assert slow[: int(50 / 0.5)].all() and not slow[-10:].any()
    bound = np.arctan(np.abs(prof.climb_rate[slow]) / PITCH_MIN_SPEED_MPS)
    assert np.all(np.abs(pitch[slow]) <= bound + 1e-15)
    rest = t < 50.0
    assert np.max(np.abs(pitch[rest])) < 2e-3  # a few mm of height: ~0.6 mm/s, well under 0.1 deg
    fast = ~slow
    np.testing.assert_array_equal(pitch[fast], np.arctan2(prof.climb_rate[fast], prof.speed[fast]))
    assert np.max(pitch[fast]) > 0.5 * math.atan(0.01)  # the run climbs at 1 %: the pitch sees it
