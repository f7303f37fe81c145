"""Alignment of the parked platform (inslab.alignment): kernel vs NumPy twin, steady states vs
closed forms, double gyrocompassing, measured time constants and damping, the linear
state-space model vs the direct simulation, large initial azimuth in the exact model."""
import math

import numpy as np
import pytest

from inslab.alignment import MODES, design, linear
from inslab.alignment.closed_forms import (double_gyrocompass_residual, east, gyrocompass_azimuth,
                                           level_tilt)
from inslab.alignment.modes import resolve_mode
from inslab.alignment.rotations import euler_zyx, matrix_zyx, quat_from_zyx, quat_to_matrix
from inslab.alignment.run import run_members
from inslab.earth import EARTH_RATE, WGS84
from inslab.errors import ErrorFactors
from inslab.scenario import AlignmentSettings

DEG = math.radians(1.0)
ARCMIN = DEG / 60.0
DEG_H = DEG / 3600.0
UG = 1e-6 * 9.80665
U = EARTH_RATE
LATS = (0.0, 30.0, 55.75, 70.0, 80.0)


def _errs(**kw):
    return ErrorFactors(**kw).packed()[None, :]


def _g(lat_deg):
    return float(WGS84.normal_gravity(math.radians(lat_deg)))


# -- the modes --------------------------------------------------------------------------------
def test_modes_registry_and_sheet_durations():
    # the 802M sheet: emergency 1.5 min, accelerated 3, normal 10 / 15, double gyrocompassing 25
    want = {"emergency": 90, "accelerated": 180, "normal_10": 600, "normal_15": 900, "double_gyrocompassing": 1500}
    assert set(MODES) == set(want)
    for name, sec in want.items():
        assert MODES[name].duration == pytest.approx(sec, abs=1e-9)
    assert not MODES["emergency"].aligns_azimuth and MODES["double_gyrocompassing"].double
    m = resolve_mode("normal_15", {"gyrocompass": {"azimuth_time_constant": 120.0}})
    assert m.stages[1].azimuth_time_constant == 120.0 and MODES["normal_15"].stages[1].azimuth_time_constant == 90.0
    with pytest.raises(ValueError, match="no stage"):
        resolve_mode("normal_15", {"gyro": {"duration": 1.0}})
    with pytest.raises(ValueError, match="unknown parameter"):
        resolve_mode("normal_15", {"gyrocompass": {"gain": 1.0}})


def test_rotation_helpers_agree():
    rng = np.random.default_rng(3)
    ang = rng.uniform(-1.2, 1.2, (50, 3))
    R1 = quat_to_matrix(quat_from_zyx(ang[:, 0], ang[:, 1], ang[:, 2]))
    R2 = matrix_zyx(ang[:, 0], ang[:, 1], ang[:, 2])
    assert np.abs(R1 - R2).max() < 1e-14  # two constructions of the same rotation: round-off
    back = np.stack(euler_zyx(R2), -1)
    assert np.abs(back - ang).max() < 1e-12


# -- kernel vs twin ---------------------------------------------------------------------------
ALL = dict(gyro_drift=(0.01 * DEG_H, -0.02 * DEG_H, 0.05 * DEG_H), accel_bias=(100 * UG, -200 * UG),
           integrator1_offset=(30 * UG, 10 * UG), accel_scale=(1e-4, 2e-4), integrator1_gain=(1e-4, -1e-4),
           correction_gain=(1e-4, 2e-4, 3e-4), position=(1e-4, 2e-4), track_input=1e-3)


@pytest.mark.parametrize("model", ["small_angle", "exact"])
def test_kernel_matches_numpy_twin(model):
    errs = np.tile(_errs(**ALL), (3, 1))
    lat = np.radians([0.0, 55.0, 75.0])
    init = np.radians([[1.0, -1.0, 20.0], [0.5, 0.2, -40.0], [0.0, 0.0, 60.0]])
    st = AlignmentSettings(mode="double_gyrocompassing", model=model, sway_amplitude=1e-3, sway_period=3.0,
                           step=0.1, output_interval=30.0, turn_error=1e-3, drift_change=(1e-8, 2e-8, 0.0),
                           stages=(("gyrocompass_1", (("duration", 300.0),)), ("gyrocompass_2", (("duration", 300.0),))))
    a = run_members(st, errs, lat, track=0.3, initial=init)
    b = run_members(st, errs, lat, track=0.3, initial=init, backend="numpy")
    # small-angle: the same equations in scalar and in vector form: round-off (1e-12 rad = 3e-9').
    # exact: a quaternion (kernel) and a rotation matrix (twin) under RK4 differ by the method's
    # truncation, O((|lambda| tau)^5) per step with |lambda| tau < 0.1: measured 6e-10 rad; 1e-8 rad
    # (3e-5 arcmin) bounds it.
    tol = 1e-12 if model == "small_angle" else 1e-8
    assert np.abs(a.alpha - b.alpha).max() < tol
    scale = np.abs(a.states[..., 4:]).max(axis=(0, 1))
    assert np.all(np.abs(a.states[..., 4:] - b.states[..., 4:]).max(axis=(0, 1)) <= tol * 1e3 * np.maximum(scale, 1e-30))
    assert np.allclose(a.double["D"], b.double["D"], atol=tol)


# -- steady states vs closed forms --------------------------------------------------------------
@pytest.mark.parametrize("model", ["small_angle", "exact"])
def test_levelling_tilt_is_bias_over_g(model):
    """Third-order levelling: alpha_y = da_x/g, alpha_x = -da_y/g whatever the drifts (the
    second integrator holds the torque that cancels them)."""
    bias = (150 * UG, -250 * UG)
    st = AlignmentSettings(mode="emergency", model=model, output_interval=10.0,
                           stages=(("level", (("duration", 600.0), ("level_order", 3), ("level_time_constant", 10.0))),))
    for lat in LATS:
        errs = _errs(accel_bias=bias, gyro_drift=(0.02 * DEG_H, -0.01 * DEG_H, 0.0))
        r = run_members(st, errs, math.radians(lat), initial=(30 * ARCMIN, -20 * ARCMIN, 0.0))
        ax, ay = level_tilt(bias, _g(lat))
        # settled: e^(-600/10) of the initial 30'; the exact model's second-order terms are
        # (1e-4 rad)^2 ~ 1e-8 rad. 1e-5 arcmin = 3e-9 rad is far above both and far below the
        # tilt itself (0.5', 0.86').
        assert r.alpha[0, -1, 0] == pytest.approx(ax, abs=1e-5 * ARCMIN)
        assert r.alpha[0, -1, 1] == pytest.approx(ay, abs=1e-5 * ARCMIN)


def test_second_order_levelling_tilt_and_its_drift_term():
    """Second-order levelling leaves K1 d / (K2 g) from a drift on top of bias/g: with the azimuth
    drift zero and no azimuth error, the x channel is alpha_y = da_x/g + K1 d'_y/(K2 g) with
    d'_y = d_y + omega_xi alpha_z (= d_y here)."""
    bias = (100 * UG, 0.0)
    dy = 0.01 * DEG_H
    T, zeta = 8.0, 0.707
    st = AlignmentSettings(mode="emergency", model="small_angle", output_interval=10.0,
                           stages=(("level", (("duration", 300.0),)),))
    lat = 40.0
    r = run_members(st, _errs(accel_bias=bias, gyro_drift=(0.0, dy, 0.0)), math.radians(lat))
    g = _g(lat)
    k = design.level_gains(2, T, zeta, g)
    # the tilts couple through omega x alpha at U ~ 7e-5 rad/s: relative 1e-3 of the drift term
    want = bias[0] / g + k.k1 * dy / (k.k2 * g)
    assert r.alpha[0, -1, 1] == pytest.approx(want, rel=2e-3)


@pytest.mark.parametrize("model", ["small_angle", "exact"])
@pytest.mark.parametrize("track_deg", [0.0, 35.0])
def test_gyrocompass_azimuth_closed_form(model, track_deg):
    """alpha_z = d_E/(U cos phi) + tg(phi) da_E/g at several latitudes and two tracks."""
    drift = (0.01 * DEG_H, -0.015 * DEG_H, 0.05 * DEG_H)
    bias = (100 * UG, -80 * UG)
    st = AlignmentSettings(mode="normal_15", model=model, output_interval=30.0,
                           stages=(("gyrocompass", (("duration", 1800.0),)),))
    track = math.radians(track_deg)
    for lat in LATS:
        r = run_members(st, _errs(gyro_drift=drift, accel_bias=bias), math.radians(lat), track=track,
                        initial=(10 * ARCMIN, 10 * ARCMIN, 1 * DEG))
        want = gyrocompass_azimuth(math.radians(lat), track, drift, bias, _g(lat))
        # settled (1800 s = 20 azimuth time constants: e^-20 of the initial 60'); the exact
        # model differs from the linear steady state by second-order terms ~ alpha^2 ~ 1e-6 of
        # the azimuth. 1e-3 arcmin against answers of 2' to 14'.
        assert r.alpha[0, -1, 2] == pytest.approx(want, abs=1e-3 * ARCMIN), lat
        # the tilts are bias/g in gyrocompassing too
        ax, ay = level_tilt(bias, _g(lat))
        assert r.alpha[0, -1, 0] == pytest.approx(ax, abs=1e-4 * ARCMIN)
        assert r.alpha[0, -1, 1] == pytest.approx(ay, abs=1e-4 * ARCMIN)


def test_gyrocompass_finds_the_meridian_whatever_track_the_computer_is_given():
    """An error dchi of the stored track: the platform settles at alpha_z = -dchi + the sensor
    terms, so the heading error H = dchi + alpha_z is that of a correct track."""
    drift = (0.01 * DEG_H, -0.015 * DEG_H, 0.0)
    bias = (100 * UG, -80 * UG)
    st = AlignmentSettings(mode="normal_15", model="exact", output_interval=60.0,
                           stages=(("gyrocompass", (("duration", 1800.0),)),))
    lat, track, dchi = 45.0, 0.3, 1 * DEG
    r = run_members(st, _errs(gyro_drift=drift, accel_bias=bias, track_input=dchi), math.radians(lat), track=track)
    want = gyrocompass_azimuth(math.radians(lat), track, drift, bias, _g(lat), track_input=dchi)
    # first order in dchi = 0.017: the neglected products dchi * (sensor terms ~ 2') are < 0.04';
    # the track alone (-60') is reproduced to 1e-3'
    assert r.alpha[0, -1, 2] == pytest.approx(want, abs=0.01 * ARCMIN)
    r0 = run_members(st, _errs(track_input=dchi), math.radians(lat), track=track)
    assert r0.alpha[0, -1, 2] == pytest.approx(-dchi, abs=1e-3 * ARCMIN)


def test_linear_steady_state_equals_closed_form():
    drift = (0.02 * DEG_H, 0.01 * DEG_H, 0.03 * DEG_H)
    bias = (-50 * UG, 120 * UG)
    st = AlignmentSettings(mode="normal_10", model="small_angle", output_interval=60.0)
    for lat in LATS:
        r = run_members(st, _errs(gyro_drift=drift, accel_bias=bias), math.radians(lat), track=0.7,
                        decimation="stages")
        x = linear.steady_state(r.stages[-1].P[0], _errs(gyro_drift=drift, accel_bias=bias)[0])
        want = gyrocompass_azimuth(math.radians(lat), 0.7, drift, bias, _g(lat))
        # a linear solve: round-off relative to the azimuth
        assert x[2] == pytest.approx(want, rel=1e-9)


# -- double gyrocompassing ---------------------------------------------------------------------
DOUBLE = AlignmentSettings(mode="double_gyrocompassing", model="exact", output_interval=30.0)


def test_double_gyrocompassing_removes_constant_east_drift_and_bias():
    drift = (0.02 * DEG_H, -0.03 * DEG_H, 0.05 * DEG_H)
    bias = (100 * UG, 100 * UG)
    for lat in LATS[:-1]:
        errs = _errs(gyro_drift=drift, accel_bias=bias)
        r = run_members(DOUBLE, errs, math.radians(lat), track=0.4, initial=(1 * DEG, -1 * DEG, 2 * DEG))
        single = gyrocompass_azimuth(math.radians(lat), 0.4, drift, bias, _g(lat))
        # the first position's azimuth is the single-gyrocompass value of the turned platform
        # (factors fixed to the platform change sign in the reference frame)
        assert r.double["alpha_z1"][0] == pytest.approx(-single, abs=0.02 * ARCMIN)
        assert r.double["alpha_z2"][0] == pytest.approx(single, abs=0.02 * ARCMIN)
        # the east terms cancel: what is left is the positions' unsettled transients, e^-11.5 of
        # the initial 2 deg with the polynomial factor of the double pole, measured < 0.01'
        assert abs(r.alpha[0, -1, 2]) < 0.02 * ARCMIN < 0.1 * abs(single)
        d_e = east(0.4, drift[0], drift[1]) + U * math.sin(math.radians(lat)) * east(0.4, *bias) / _g(lat)
        assert r.double["drift_east"][0] == pytest.approx(d_e, rel=2e-3)


def test_double_gyrocompassing_residual_turn_error_and_drift_change():
    eps = 6 * ARCMIN
    ddrift = (0.004 * DEG_H, 0.006 * DEG_H, 0.0)
    track = 0.4
    for lat in LATS[:-1]:
        base = _errs(gyro_drift=(0.02 * DEG_H, -0.03 * DEG_H, 0.05 * DEG_H), accel_bias=(100 * UG, 100 * UG))
        r0 = run_members(DOUBLE, base, math.radians(lat), track=track)
        r1 = run_members(DOUBLE, base, math.radians(lat), track=track, turn_error=eps)
        r2 = run_members(DOUBLE, base, math.radians(lat), track=track, drift_change=ddrift)
        phi = math.radians(lat)
        # differences against the run without them: the settling residual (< 0.01') cancels;
        # what remains is linear in eps and in the drift change (the exact model's second-order
        # terms ~ (2e-3 rad)^2): 1e-4 arcmin against 3' and 0.3'-1'
        assert r1.alpha[0, -1, 2] - r0.alpha[0, -1, 2] == pytest.approx(
            double_gyrocompass_residual(phi, track, eps, (0, 0, 0)), abs=1e-4 * ARCMIN)
        want = double_gyrocompass_residual(phi, track, 0.0, ddrift)
        assert r2.alpha[0, -1, 2] - r0.alpha[0, -1, 2] == pytest.approx(want, abs=1e-3 * abs(want) + 1e-4 * ARCMIN)


# -- time constants and damping ----------------------------------------------------------------
@pytest.mark.parametrize("lat", [0.0, 55.0, 80.0])
def test_measured_levelling_time_constant_and_damping(lat):
    """Second-order levelling from an initial tilt: poles of the simulated response (Prony, no
    guess) against the design T = 8 s, zeta = 0.707 of the emergency mode."""
    st = AlignmentSettings(mode="emergency", model="small_angle", output_interval=0.5,
                           stages=(("level", (("duration", 120.0),)),))
    r = run_members(st, _errs(), math.radians(lat), initial=(1e-3, 0.0, 0.0))
    T, zeta = design.time_constant_damping(design.measured_poles(r.t_s, r.alpha[0, :, 0], 2))
    s = MODES["emergency"].stages[0]
    # the tilt channels couple through omega x alpha at U = 7e-5 rad/s against a loop rate of
    # 0.18 rad/s: relative 4e-4 at most; measured 1e-7
    assert T == pytest.approx(s.level_time_constant, rel=1e-4)
    assert zeta == pytest.approx(s.level_damping, rel=1e-4)


@pytest.mark.parametrize("name", ["accelerated", "normal_10", "normal_15", "double_gyrocompassing"])
def test_measured_gyrocompass_poles_match_design(name):
    """The azimuth response in a gyrocompass stage has the five designed poles (third-order
    levelling about east and the azimuth pair)."""
    st = AlignmentSettings(mode=name, model="small_angle", output_interval=1.0)
    mode = MODES[name]
    for lat in (10.0, 60.0):
        r = run_members(st, _errs(), math.radians(lat), initial=(0.0, 0.0, 1e-3))
        k = [i for i, s in enumerate(mode.stages) if s.kind == "gyrocompass"][-1]
        s = mode.stages[k]
        a, b = r.stages[k].rows
        got = design.measured_poles(r.t_s[a:b + 1], r.alpha[0, a:b + 1, 2], 5)
        want = np.roots(design.gyrocompass_poly(s.level_time_constant, s.level_damping,
                                                s.azimuth_time_constant, s.azimuth_damping))
        # the design neglects the couplings U sin(phi) (to the north channel) and U cos(phi) alpha_E
        # (into the azimuth): relative ~ U/|p| ~ 1e-3
        for w in want:
            assert np.min(np.abs(got - w)) < 2e-3 * abs(w), (lat, w, got)
        T, zeta = design.time_constant_damping(got[np.abs(got) < 1.5 / s.azimuth_time_constant])
        assert T == pytest.approx(s.azimuth_time_constant, rel=5e-3)
        assert zeta == pytest.approx(s.azimuth_damping, rel=5e-3)


def test_linear_model_poles_contain_design():
    for name, mode in MODES.items():
        st = AlignmentSettings(mode=name, model="small_angle", output_interval=mode.stages[0].duration)
        r = run_members(st, _errs(), math.radians(45.0), decimation="stages")
        for rec, s in zip(r.stages, mode.stages):
            p = linear.poles(rec.P[0])
            want = (np.roots(design.gyrocompass_poly(s.level_time_constant, s.level_damping,
                                                     s.azimuth_time_constant, s.azimuth_damping))
                    if s.kind == "gyrocompass" else design.design_poles(s.level_order, s.level_time_constant,
                                                                         s.level_damping))
            for w in want:
                assert np.min(np.abs(p - w)) < 2e-3 * abs(w), (name, s.name)
            assert np.all(p.real < 1e-7), (name, s.name)  # stable (alpha_z free in levelling: 0)


# -- linear model vs direct simulation ---------------------------------------------------------
@pytest.mark.parametrize("name", list(MODES))
def test_linear_model_agrees_with_direct_simulation(name):
    errs = _errs(**ALL)
    init = np.array([2 * ARCMIN, -1 * ARCMIN, 3 * ARCMIN])
    eps = 2 * ARCMIN
    small = AlignmentSettings(mode=name, model="small_angle", output_interval=10.0, turn_error=eps)
    r = run_members(small, errs, math.radians(50.0), track=0.2, initial=init)
    t, x = linear.linear_run(r, errs, init, turn_error=eps)
    # the small-angle platform is this linear system: RK4 against the matrix exponential,
    # (|lambda| tau)^4 ~ 1e-7 relative per unit time at most; 1e-6 arcmin absolute
    assert np.abs(r.alpha[0] - x[:, 0:3]).max() < 1e-6 * ARCMIN
    # exact model: it departs from the linear one by terms of second order in the angles and
    # factors (amplified by the azimuth gain K4 ~ 1/(U T_az) in the transients). Scaling every
    # input by 1/10 must scale the departure by ~1/100: a first-order discrepancy (a wrong sign,
    # a missing term) would scale by 1/10. Third-order terms push the ratio above 100.
    exact = AlignmentSettings(mode=name, model="exact", output_interval=10.0, turn_error=eps)
    dev = []
    for k in (1.0, 0.1):
        r = run_members(exact, errs * k, math.radians(50.0), track=0.2, initial=init * k,
                        turn_error=eps * k)
        t, x = linear.linear_run(r, errs * k, init * k, turn_error=eps * k)
        dev.append(np.abs(r.alpha[0] - x[:, 0:3]).max())
        assert dev[-1] < 0.35 * np.abs(x[:, 0:3]).max() * k
    assert 70.0 < dev[0] / dev[1] < 200.0


# -- large initial azimuth, exact model --------------------------------------------------------
@pytest.mark.parametrize("az_deg", [-60.0, 30.0, 60.0, 90.0])
def test_exact_model_converges_from_large_azimuth(az_deg):
    drift = (0.01 * DEG_H, 0.01 * DEG_H, 0.05 * DEG_H)
    bias = (100 * UG, 100 * UG)
    lat = 55.75
    # normal_15 with its gyrocompass stage doubled to 1800 s (20 azimuth time constants): the
    # preset's 840 s leave 0.4'-0.7' of a 60-90 deg start (see the alignment study)
    st = AlignmentSettings(mode="normal_15", model="exact", output_interval=10.0,
                           stages=(("gyrocompass", (("duration", 1800.0),)),))
    r = run_members(st, _errs(gyro_drift=drift, accel_bias=bias), math.radians(lat),
                    initial=(1 * DEG, 1 * DEG, az_deg * DEG))
    want = gyrocompass_azimuth(math.radians(lat), 0.0, drift, bias, _g(lat))
    # once inside the linear range the transient decays as (t/T) e^(-t/T): < 1e-5 of 90 deg
    # after 15 T; 0.01 arcmin against the 4.6' answer
    assert r.alpha[0, -1, 2] == pytest.approx(want, abs=0.01 * ARCMIN)
    # and the small-angle model is wrong on the way: it sees sin(az) as az
    rs = run_members(st.__class__(**{**st.__dict__, "model": "small_angle"}), _errs(gyro_drift=drift, accel_bias=bias),
                     math.radians(lat), initial=(1 * DEG, 1 * DEG, az_deg * DEG))
    mid = len(r.t_s) // 8
    assert abs(rs.alpha[0, mid, 2] - r.alpha[0, mid, 2]) > 1 * ARCMIN


def test_gyrocompass_refuses_the_pole():
    st = AlignmentSettings(mode="normal_10")
    with pytest.raises(ValueError, match="latitude"):
        run_members(st, _errs(), math.radians(89.5))
    run_members(AlignmentSettings(mode="emergency"), _errs(), math.radians(89.5), decimation="stages")


# -- base sway ---------------------------------------------------------------------------------
def test_sway_response_is_the_loops_frequency_response():
    """Sway accelerations A sin(w t) along xi enter the x channel like a time-varying bias: after
    the transient the tilt alpha_y oscillates with amplitude |G(jw)| A, G the transfer function
    of the linear model from the velocity-integrator input to alpha_y."""
    amp, period, lever = 2 * ARCMIN, 4.0, 2.0
    st = AlignmentSettings(mode="emergency", model="small_angle", step=0.02, output_interval=0.1,
                           sway_amplitude=amp, sway_period=period, sway_lever=lever,
                           stages=(("level", (("duration", 300.0), ("level_order", 3))),))
    lat = 45.0
    r = run_members(st, _errs(), math.radians(lat))
    w = 2 * math.pi / period
    A = lever * amp * w * w
    sel = r.t_s > 200.0  # 25 time constants: the transient is gone
    t, y = r.t_s[sel], r.alpha[0, sel, 1]
    # least squares on the known frequency (linear: no guess involved)
    M = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    c, *_ = np.linalg.lstsq(M, y, rcond=None)
    got = math.hypot(c[0], c[1])
    Amat, _ = linear.system(r.stages[0].P[0], _errs()[0])
    B = np.zeros(linear.N)
    B[3] = 1.0
    G = np.linalg.solve(1j * w * np.eye(linear.N) - Amat, B)
    # RK4 at w tau = 0.03: amplitude error ~ (w tau)^4 / 120 ~ 1e-8; the alpha_z a_eta term of the
    # sensed acceleration is second order (alpha_z ~ 1e-8 rad here): 1e-4 relative
    assert got == pytest.approx(abs(G[1]) * A, rel=1e-4)
    assert got > 1e-3 * ARCMIN  # the check is not vacuous


# -- the tilt limit of gyrocompassing (exact model) ---------------------------------------------
def test_exact_gyrocompass_tilt_limit_and_its_warning():
    """The exact platform's gyrocompass loop has a nonlinear limit: its azimuth gain K4 times the
    levelled east tilt da_E / g (kappa, run.tilt_coupling). Normal 15 min at 55 deg, track 90 deg
    (an x bias is an east bias): below kappa = 0.5 the azimuth is the closed form's
    (tg phi da_E / g, 0.3 % with the second-order terms of a 0.1 deg tilt), at kappa = 1 it is
    far from it (> 10 x, step-independent: the same at 0.1 s and 0.05 s, the loop's own
    instability); the small-angle model, which drops the coupling, stays on the closed form. A
    GyrocompassStabilityWarning names kappa above 0.25."""
    import warnings

    from inslab.alignment.run import GyrocompassStabilityWarning, tilt_coupling

    lat, track = math.radians(55.0), math.pi / 2
    g = _g(55.0)
    st = AlignmentSettings(mode="normal_15", model="exact", step=0.1, output_interval=60.0)
    base = run_members(st, _errs(), lat, track=track)
    k4 = max(rec.P[0, 12] for rec in base.stages if rec.kind == "gyrocompass")
    for kappa, ok in ((0.2, True), (0.45, True), (1.0, False)):
        b = kappa * g / k4
        errs = _errs(accel_bias=(b, 0.0))
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            r = run_members(st, errs, lat, track=track)
        assert tilt_coupling(r, errs, np.array([g])) == pytest.approx([kappa], rel=1e-3)
        assert any(issubclass(w.category, GyrocompassStabilityWarning) for w in caught) == (kappa > 0.25)
        want = gyrocompass_azimuth(lat, track, (0.0, 0.0, 0.0), (b, 0.0), g)
        got = r.alpha[0, -1, 2]
        if ok:
            assert got == pytest.approx(want, rel=3e-3), kappa
        else:
            assert abs(got - want) > 10 * abs(want), kappa
            fine = run_members(AlignmentSettings(mode="normal_15", model="exact", step=0.05, output_interval=60.0),
                               errs, lat, track=track)
            assert abs(fine.alpha[0, -1, 2] - want) > 10 * abs(want)
        small = run_members(AlignmentSettings(mode="normal_15", model="small_angle", step=0.1, output_interval=60.0),
                            errs, lat, track=track)
        assert small.alpha[0, -1, 2] == pytest.approx(want, rel=1e-3)
