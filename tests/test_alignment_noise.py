"""Alignment under sensor noise and what it hands to navigation (issue 21, direct side):
the noise acts in the alignment kernels of both platform models, from each member's one
stream; navigation goes on from the noise states, the second position's drifts and the
compensated east drift that the alignment leaves (docs/alignment.md, "The hand-off")."""
import math

import numpy as np
import pytest

from inslab import noise as nz
from inslab.alignment.handoff import navigation_start
from inslab.alignment.run import align, run_members
from inslab.batch import run_batch
from inslab.config import load_scenario
from inslab.earth import WGS84
from inslab.errors import N_ERROR_PARAMS, ErrorFactors
from inslab.scenario import AlignmentSettings, NoiseSettings
from inslab.simulation import simulate

from conftest import ARCMIN, DEG_H, UG

#: every noise channel on (gyro ARW, bias instability, RRW; accelerometer VRW, bias instability)
ALL_NOISE = NoiseSettings(gyro_arw=(2e-6, 3e-6, 1e-6), gyro_bias_instability=(3e-8, 2e-8, 1e-8),
                          gyro_correlation_time=(300.0, 600.0, 900.0), gyro_rrw=(1e-9, 2e-9, 1e-9),
                          accel_vrw=(2e-4, 1e-4), accel_bias_instability=(5e-4, 3e-4),
                          accel_correlation_time=(200.0, 400.0), seed=11)
#: a double gyrocompassing shortened to 140 s (the stage changes, the turn and the correction all happen)
SHORT_DOUBLE = (("level", (("duration", 10.0),)), ("gyrocompass_1", (("duration", 60.0),)),
                ("level_2", (("duration", 10.0),)), ("gyrocompass_2", (("duration", 60.0),)))


def _errs(n, rng=None, scale=1e-7):
    rng = np.random.default_rng(3) if rng is None else rng
    return rng.standard_normal((n, N_ERROR_PARAMS)) * scale


@pytest.mark.parametrize("model", ["small_angle", "exact"])
def test_noisy_alignment_kernel_matches_numpy_twin(model):
    """The kernel (step_terms at generator steps ALIGNMENT_STEP0 + k, in the RK4 loop) against
    the NumPy twin fed by noise.sequence (lfilter, cumulative sums, same stream): small-angle
    round-off 1e-12 rad; exact, quaternion vs rotation matrix, the RK4 truncation: with these
    short stages the platform swings through 150 deg in the turned position and the two
    representations differ by 1.9e-8 rad with or without the noise (measured), so 5e-8 rad
    (1.7e-4 arcmin). The end noise states agree to round-off of the recursions."""
    st = AlignmentSettings(mode="double_gyrocompassing", model=model, step=0.1, output_interval=10.0,
                           stages=SHORT_DOUBLE)
    errs = _errs(3)
    lat = np.radians([10.0, 45.0, 70.0])
    keys = nz.member_keys(ALL_NOISE.seed, 3)
    init = np.radians([[0.5, -0.5, 5.0], [0.2, 0.1, -3.0], [0.0, 0.0, 1.0]])
    a = run_members(st, errs, lat, initial=init, noise=ALL_NOISE, noise_keys=keys)
    b = run_members(st, errs, lat, initial=init, noise=ALL_NOISE, noise_keys=keys, backend="numpy")
    quiet = run_members(st, errs, lat, initial=init)
    tol = 1e-12 if model == "small_angle" else 5e-8
    assert np.abs(a.alpha - b.alpha).max() < tol
    # the noise moved the platform far more than the tolerance (it was not dropped)
    assert np.abs(a.alpha[:, -1] - quiet.alpha[:, -1]).max() > 1e4 * tol
    np.testing.assert_allclose(a.noise_state, b.noise_state, rtol=1e-9, atol=1e-20)
    assert a.noise_step == 0.1


def test_members_are_the_same_bits_alone_or_together_on_any_thread_count():
    """A member's noisy alignment is a pure function of its factors and key: 20 members at once
    (the parallel path, >= 16 members) equal each member run alone (the serial path), bit for bit."""
    st = AlignmentSettings(mode="double_gyrocompassing", model="exact", step=0.1, output_interval=10.0,
                           stages=SHORT_DOUBLE)
    n = 20
    errs = _errs(n)
    lat = np.radians(np.linspace(0.0, 70.0, n))
    keys = nz.member_keys(5, n)
    together = run_members(st, errs, lat, noise=ALL_NOISE, noise_keys=keys)
    for i in (0, 7, 19):
        alone = run_members(st, errs[i:i + 1], lat[i:i + 1], noise=ALL_NOISE, noise_keys=keys[i:i + 1])
        np.testing.assert_array_equal(alone.states[0], together.states[i])
        np.testing.assert_array_equal(alone.noise_state[0], together.noise_state[i])


def test_levelled_tilt_follows_the_random_accelerometer_bias():
    """Closed form under noise: levelling settles at alpha_y = b_x / g, alpha_x = -b_y / g with
    b the accelerometer's bias instability at that moment (correlation time 1 h against a 90 s
    levelling with an 8 s time constant). Over 4000 members: std(alpha_y) g / sigma within the
    chi-square band of its sample (|ratio - 1| < 5 sqrt(1/(2n)) = 0.056), and alpha_y g against
    the member's own bias state at the end (its predictor is the bias itself without white
    noise): the tilt lags the bias by the loop's ~8 s, in which a 1 h Gauss-Markov process
    moves by sigma sqrt(2 * 8 s / 3600 s) = 0.067 sigma rms; bound 0.15 sigma rms (a bias not
    applied, or applied with the wrong sign, gives ~1 or ~2 sigma)."""
    sigma = 100 * UG
    noise = NoiseSettings(accel_bias_instability=(sigma, sigma), accel_correlation_time=(3600.0, 3600.0), seed=2)
    st = AlignmentSettings(mode="emergency", model="small_angle", step=0.1, output_interval=90.0)
    n = 4000
    lat = math.radians(45.0)
    g = float(WGS84.normal_gravity(lat))
    r = run_members(st, np.zeros((n, N_ERROR_PARAMS)), lat, noise=noise)
    ay = r.alpha[:, -1, 1]
    ax = r.alpha[:, -1, 0]
    ratio = np.std(ay) * g / sigma
    assert abs(ratio - 1.0) < 5.0 * math.sqrt(1.0 / (2 * n)), ratio
    bx = r.noise_state[:, nz.S_ACCEL]
    by = r.noise_state[:, nz.S_ACCEL + 1]
    assert math.sqrt(np.mean((ay * g - bx) ** 2)) < 0.15 * sigma
    assert math.sqrt(np.mean((ax * g + by) ** 2)) < 0.15 * sigma


def test_gyrocompass_azimuth_follows_the_random_east_drift():
    """Closed form under noise: gyrocompassing settles at alpha_z = d_E / (U cos phi) with d_E
    the east component of the gyros' bias instability (correlation time 10 h against a 540 s
    gyrocompass whose slowest pole is 60 s): over 2000 members, alpha_z U cos phi against each
    member's east drift state at the end: the loop lags the drift by ~60-120 s, in which the
    process moves by sigma sqrt(2 * 120 s / 36000 s) = 0.08 sigma rms; bound 0.2 sigma rms (the
    east drift not applied gives ~1 sigma)."""
    sigma = 0.01 * DEG_H
    noise = NoiseSettings(gyro_bias_instability=(sigma, sigma, sigma), gyro_correlation_time=(36000.0,) * 3, seed=4)
    st = AlignmentSettings(mode="normal_10", model="small_angle", step=0.1, output_interval=60.0)
    n = 2000
    lat, track = math.radians(55.75), 0.4
    r = run_members(st, np.zeros((n, N_ERROR_PARAMS)), lat, track=track, noise=noise)
    d = r.noise_state[:, nz.S_GYRO:nz.S_GYRO + 2]
    d_east = math.sin(track) * d[:, 0] - math.cos(track) * d[:, 1]
    U = WGS84.omega
    az = r.alpha[:, -1, 2]
    assert math.sqrt(np.mean((az * U * math.cos(lat) - d_east) ** 2)) < 0.2 * sigma
    assert np.std(az) > 0.5 * sigma / (U * math.cos(lat))   # the azimuth did move with the drift


# -- the hand-off of the noise states --------------------------------------------------------
def _innovations_run(white, sigma, T, tau, x0, rng, n):
    """d_k = x_k + s e_k, x_(k+1) = phi x_k + g e_k over members (rows of x0): the test's own
    recursion of the innovations form. Returns (d (members, n), x after the last step)."""
    phi, s, g, _ = nz.innovations(white, sigma, T, tau)
    x = x0.copy()
    d = np.empty((x.size, n))
    for k in range(n):
        e = rng.standard_normal(x.size)
        d[:, k] = x + s * e
        x = phi * x + g * e
    return d, x


def _held_covariance(times, taus, white, sigma, T):
    """Exact covariance of the held samples d_k = N / sqrt(tau_k) w_k + b(t_k) of a white noise
    plus a stationary Gauss-Markov process (the continuous model, independent of the
    innovations form)."""
    t = np.asarray(times)
    C = sigma ** 2 * np.exp(-np.abs(t[:, None] - t[None, :]) / T)
    return C + np.diag(white ** 2 / np.asarray(taus))


@pytest.mark.parametrize("tau1, n1, tau2, n2", [(0.01, 600, 1.0, 6), (1.0, 20, 0.01, 300)])
def test_continue_states_keeps_the_joint_law_across_a_change_of_step(tau1, n1, tau2, n2):
    """Alignment at one step, navigation at another: the process after the hand-off
    (continue_states) against the covariance of the continuous model with its past.
    Statistics over 10000 members of block means (the last second before, the first second
    after, and the first five steps after): each variance within 5 sqrt(2/n) of its expected
    value and the cross covariance within 5/sqrt(n) in correlation (a correct hand-off fails
    < 1e-5 of the time). To a finer step (P2 < P1) the law is exact (a copy of the predictor
    fails by 13 %); to a coarser step (P2 > P1) the predictor is kept and the bias's variance is
    overstated by (P2 - P1) phi^(2k) at step k after the hand-off, the documented behaviour."""
    white, sigma, T = 0.3, 1.0, 5.0
    m = 10000
    rng = np.random.default_rng(1234)
    noise = NoiseSettings(gyro_arw=(white, 0.0, 0.0), gyro_bias_instability=(sigma, 0.0, 0.0),
                          gyro_correlation_time=(T, 1.0, 1.0))
    v1 = nz.innovations(white, sigma, T, tau1)[3]
    d1, x1 = _innovations_run(white, sigma, T, tau1, v1 * rng.standard_normal(m), rng, n1)
    states = np.zeros((m, nz.N_STATE))
    states[:, nz.S_GYRO] = x1
    keys = nz.member_keys(77, m)
    x2 = nz.continue_states(noise, tau1, tau2, keys, states)[:, nz.S_GYRO]
    d2, _ = _innovations_run(white, sigma, T, tau2, x2, rng, n2)
    t1 = tau1 * np.arange(n1)
    t2 = tau1 * n1 + tau2 * np.arange(n2)
    C = _held_covariance(np.concatenate([t1, t2]), [tau1] * n1 + [tau2] * n2, white, sigma, T)
    L1 = int(round(1.0 / tau1))
    L2 = min(int(round(1.0 / tau2)), n2)
    blocks = {"before": np.arange(n1 - L1, n1), "after": n1 + np.arange(L2), "first": n1 + np.arange(min(5, n2))}
    d = np.concatenate([d1, d2], axis=1)
    means = {k: d[:, idx].mean(axis=1) for k, idx in blocks.items()}
    P1 = nz.prediction_variance(white, sigma, T, tau1)
    P2 = nz.prediction_variance(white, sigma, T, tau2)
    # the excess variance of b after the hand-off to a coarser step: (P2 - P1) phi2^(i + j)
    phi2 = math.exp(-tau2 / T)
    excess = np.zeros(n1 + n2)
    excess[n1:] = phi2 ** np.arange(n2)
    C = C + max(P2 - P1, 0.0) * np.outer(excess, excess)
    assert (P2 > P1) == (tau2 > tau1)
    var_exact = {k: C[np.ix_(idx, idx)].mean() for k, idx in blocks.items()}
    for k in blocks:
        ratio = np.var(means[k]) / var_exact[k]
        assert abs(ratio - 1.0) < 5.0 * math.sqrt(2.0 / m), (k, ratio)
    cov_exact = C[np.ix_(blocks["before"], blocks["after"])].mean()
    rho_exact = cov_exact / math.sqrt(var_exact["before"] * var_exact["after"])
    rho = np.corrcoef(means["before"], means["after"])[0, 1]
    assert abs(rho - rho_exact) < 5.0 / math.sqrt(m), (rho, rho_exact)


def test_continue_states_is_the_identity_at_the_same_step():
    """Same step before and after: the predictor goes on unchanged (no fresh draw)."""
    states = np.random.default_rng(0).standard_normal((4, nz.N_STATE))
    out = nz.continue_states(ALL_NOISE, 0.1, 0.1, nz.member_keys(1, 4), states)
    np.testing.assert_array_equal(out, states)


# -- navigation after the alignment ------------------------------------------------------------
def _scenario(motion=None, duration="8 h", compensate=True, noise=None, **errors):
    d = {"run": {"duration": duration, "step": "0.5 s", "output_interval": "300 s"},
         "start": {"latitude": "45 deg", "longitude": "30 deg", "track": "23 deg"},
         "alignment": {"mode": "double_gyrocompassing", "model": "small_angle", "compensate_drift": compensate},
         "errors": errors}
    if motion is not None:
        d["motion"] = motion
    if noise is not None:
        d["noise"] = noise
    return load_scenario(d)


def _radial(res):
    return np.hypot(res["err_north_m"], res["err_east_m"])


@pytest.mark.parametrize("motion", [None, {"kind": "cruise", "speed": "250 m/s"}],
                         ids=["parked", "cruise"])
def test_compensated_east_drift_leaves_at_most_a_tenth_of_the_radial_error(motion):
    """A constant east gyro drift of 0.01 deg/h: double gyrocompassing estimates it (the bias
    term is zero here); subtracted from the gyro in navigation, its 8 h radial error falls by
    >= 90 % against the uncompensated navigation (which keeps the whole drift)."""
    chi = math.radians(23.0)
    d_e = 0.01
    drift = [f"{d_e * math.sin(chi)} deg/h", f"{-d_e * math.cos(chi)} deg/h", "0 deg/h"]
    on = simulate(_scenario(motion, compensate=True, gyro_drift=drift))
    off = simulate(_scenario(motion, compensate=False, gyro_drift=drift))
    r_on, r_off = _radial(on), _radial(off)
    assert r_off.max() > 1000.0                     # the drift matters without compensation (km)
    assert r_on.max() <= 0.1 * r_off.max()
    assert r_on[-1] <= 0.1 * r_off.max()
    est = on.alignment.double["east_drift_estimate_deg_h"]
    assert est == pytest.approx(d_e, rel=2e-3)       # the estimate is the drift (settled positions)


def test_navigation_goes_on_in_the_second_position_with_the_compensated_drift():
    """inslab run after double gyrocompassing equals a plain run started from what the hand-off
    gives, computed here by hand: tilt and azimuth of the alignment's end, drifts = drifts +
    drift_change - d_E (sin chi~, -cos chi~, 0) with d_E the reported estimate and chi~ the
    computer's track (the track_input error added). To the decimal print of the end state."""
    drift = ("0.01 deg/h", "-0.02 deg/h", "0.03 deg/h")
    sc = _scenario(duration="1 h", gyro_drift=list(drift), accel_bias=["50 ug", "-30 ug"], track_input="2 arcmin")
    dd = (0.002 * DEG_H, -0.001 * DEG_H, 0.004 * DEG_H)
    from dataclasses import replace

    sc = sc.replace(alignment=replace(sc.alignment, drift_change=dd))
    res = simulate(sc)
    fin = res.alignment.final
    d_e = res.alignment.double["east_drift_estimate_deg_h"] * DEG_H
    chi_c = sc.start.track + sc.errors.track_input
    e = sc.errors
    want = ErrorFactors(**{**{k: getattr(e, k) for k in e.__dataclass_fields__},
                           "tilt": (fin["alpha_x_arcmin"] * ARCMIN, fin["alpha_y_arcmin"] * ARCMIN),
                           "azimuth": fin["alpha_z_arcmin"] * ARCMIN,
                           "gyro_drift": (e.gyro_drift[0] + dd[0] - d_e * math.sin(chi_c),
                                          e.gyro_drift[1] + dd[1] + d_e * math.cos(chi_c),
                                          e.gyro_drift[2] + dd[2])})
    plain = simulate(sc.replace(alignment=None, errors=want))
    for c in ("err_north_m", "err_east_m", "alpha_z_arcmin", "alpha_x_arcmin"):
        scale = max(np.abs(plain[c]).max(), 1e-9)
        np.testing.assert_allclose(res[c], plain[c], rtol=0, atol=1e-7 * scale, err_msg=c)


NOISE_TABLE = {"gyro_arw": ["0.003 deg/h^0.5"] * 3, "gyro_bias_instability": ["0.003 deg/h"] * 3,
               "accel_bias_instability": ["30 ug", "30 ug"], "seed": 9}


def test_batch_members_align_with_their_own_noise_stream():
    """run_batch with [alignment] and [noise]: member 0 is `inslab run` of the scenario (its
    seed's member 0), and every member is the same bits alone or in the batch (its own key)."""
    sc = _scenario(duration="20 min", noise=NOISE_TABLE)
    n = 3
    errs = np.tile(sc.errors.packed(), (n, 1))
    keys = nz.member_keys(sc.noise.seed, n)
    b = run_batch(sc, errs, noise_keys=keys)
    one = simulate(sc)
    np.testing.assert_array_equal(b.columns["err_north_m"][0], one["err_north_m"])
    np.testing.assert_array_equal(b.columns["alpha_z_arcmin"][0], one["alpha_z_arcmin"])
    alone = run_batch(sc, errs[2:3], noise_keys=keys[2:3])
    np.testing.assert_array_equal(alone.columns["alpha_z_arcmin"][0], b.columns["alpha_z_arcmin"][2])
    # the members' noise differs (one stream each), so their aligned azimuths do
    assert np.ptp(b.columns["alpha_z_arcmin"][:, 0]) > 0.01


def test_navigation_start_hands_over_the_alignment_noise_states():
    """The navigation's noise states are the alignment's end states continued at the
    navigation step (the bias instability goes on: navigation's first drift term is
    correlated with the alignment's last one, not drawn afresh)."""
    sc = _scenario(duration="10 min", noise=NOISE_TABLE)
    keys = nz.member_keys(sc.noise.seed, 2)
    s = navigation_start(sc, np.tile(sc.errors.packed(), (2, 1)), keys)
    want = nz.continue_states(sc.noise, sc.alignment.step, sc.run.step, keys, s.run.noise_state)
    np.testing.assert_array_equal(s.noise_states, want)
    fresh = np.empty((2, nz.N_STATE))
    nz.init_states(nz.pack(sc.noise, sc.run.step), keys, fresh)
    assert not np.allclose(s.noise_states, fresh)


def test_single_alignment_uses_the_scenario_noise():
    """`inslab align` of a scenario with [noise]: the result differs from the noise-free one and
    equals run_members with member 0's key."""
    sc = _scenario(duration="10 min", noise=NOISE_TABLE)
    res = align(sc)
    quiet = align(sc.replace(noise=NoiseSettings()))
    assert abs(res.final["alpha_z_arcmin"] - quiet.final["alpha_z_arcmin"]) > 1e-3
    r = run_members(sc.alignment, sc.errors.packed()[None, :], sc.start.latitude, lon=sc.start.longitude,
                    track=sc.start.track, noise=sc.noise, noise_keys=nz.member_keys(sc.noise.seed, 1))
    assert res.alpha_rad[2] == r.alpha[0, -1, 2]


CLI_SCENARIO = """
[run]
duration = "20 min"
step = "0.5 s"
output_interval = "60 s"
[start]
latitude = "50 deg"
[alignment]
mode = "normal_10"
model = "small_angle"
[noise]
gyro_arw = ["0.003 deg/h^0.5", "0.003 deg/h^0.5", "0.003 deg/h^0.5"]
gyro_bias_instability = ["0.003 deg/h", "0.003 deg/h", "0.003 deg/h"]
"""


def test_cli_align_run_and_montecarlo_carry_the_noise_through_the_alignment(tmp_path, capsys):
    """inslab align says the result is one realisation of the noise; inslab run starts navigation
    from that realisation's end (the same azimuth); inslab montecarlo aligns every member with its
    own noise (the members' initial azimuths differ with no constant sigma at all)."""
    import csv
    import json

    from conftest import run_cli, write_file

    cfg = write_file(tmp_path, CLI_SCENARIO)
    code, out, err = run_cli(["align", str(cfg), "--out", str(tmp_path / "al")], capsys)
    assert code == 0, err
    assert "one realisation of the sensor noise" in " ".join(out.split())
    summ = json.loads((tmp_path / "al" / "summary.json").read_text())["alignment"]
    assert summ["noise"]["gyro_arw"][0] > 0
    code, out, err = run_cli(["run", str(cfg), "--out", str(tmp_path / "run")], capsys)
    assert code == 0, err
    with open(tmp_path / "run" / "timeseries.csv") as f:
        first = next(csv.DictReader(f))
    assert float(first["alpha_z_arcmin"]) == pytest.approx(summ["final"]["alpha_z_arcmin"], rel=1e-9)
    sig = write_file(tmp_path, "[errors]\n", "sig.toml")
    code, out, err = run_cli(["montecarlo", str(cfg), "--members", "8", "--sigma-file", str(sig), "--seed", "3",
                              "--out", str(tmp_path / "mc")], capsys)
    assert code == 0, err
    with open(tmp_path / "mc" / "members.csv") as f:
        rows = list(csv.DictReader(f))
    az0 = {r[k] for r in rows for k in r if k.startswith("alpha_z") and "final" in k}
    assert len(rows) == 8 and len(az0) > 1
