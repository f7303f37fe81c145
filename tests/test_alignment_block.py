"""The blocked alignment kernel (inslab.alignment._kernel: advance_block, B members at once in a
structure-of-arrays buffer) against the member kernel (advance_member, the reference): the same
bits for every member, whatever the number of members, the block they fall in, the chunking and
the thread count; and the vectorised gains of stage_parameters against the scalar design."""
import math

import numba
import numpy as np
import pytest

from inslab import noise as nz
from inslab.alignment import _kernel as K
from inslab.alignment import design
from inslab.alignment.modes import MAX_GYROCOMPASS_LATITUDE, resolve_mode
from inslab.alignment.run import run_members, stage_parameters
from inslab.earth import WGS84
from inslab.errors import FACTOR_OFFSET, ErrorFactors
from inslab.scenario import AlignmentSettings, NoiseSettings

DEG = math.radians(1.0)
DEG_H = DEG / 3600.0
UG = 1e-6 * 9.80665
#: the sigmas of every factor the alignment feels (the members draw them: zero sigmas give
#: zeros of either sign, as a Monte Carlo does)
SIGMA = ErrorFactors(gyro_drift=(0.01 * DEG_H, 0.02 * DEG_H, 0.05 * DEG_H), accel_bias=(30 * UG, 50 * UG),
                     integrator1_offset=(30 * UG, 0.0), accel_scale=(1e-4, 2e-4), integrator1_gain=(1e-4, 0.0),
                     correction_gain=(1e-4, 2e-4, 3e-4), position=(1e-4, 2e-4), track_input=1e-3).packed()
#: the 802M gyro noise: ARW 0.0059 deg/sqrt(h), bias instability 0.003 deg/h over 3600 s, 3 axes
NOISE = NoiseSettings(gyro_arw=(1.716e-6,) * 3, gyro_bias_instability=(0.003 * DEG_H,) * 3,
                      gyro_correlation_time=(3600.0,) * 3, seed=11)
#: double gyrocompassing (four stages: levelling, gyrocompassing, the turn, re-levelling,
#: gyrocompassing, the correction), outputs every 5 s and at every stage end
DOUBLE = dict(mode="double_gyrocompassing", step=0.1, output_interval=5.0, turn_error=1e-3,
              drift_change=(1e-8, -2e-8, 0.0))


def _members(n, seed=3):
    """n members with their own latitude, track, factors and initial misalignment; the last one
    (n > 1) is degenerate: no factor, no misalignment, track 0 (exact zeros in the quaternion and
    in the specific force r20 g, r21 g, for which the blocked kernel does its stage again with the
    whole formula)."""
    rng = np.random.default_rng(seed)
    errs = rng.standard_normal((n, SIGMA.size)) * SIGMA
    lat = rng.uniform(-1.2, 1.2, n)
    track = rng.uniform(-math.pi, math.pi, n)
    init = rng.normal(0.0, [1.0 * DEG, 1.0 * DEG, 20.0 * DEG], (n, 3))
    if n > 1:
        errs[-1] = 0.0
        track[-1] = 0.0
        init[-1] = 0.0
    return errs, lat, track, init


def _run(kernel, monkeypatch, model, n, noisy, sway=0.0, seed=3, **kw):
    errs, lat, track, init = _members(n, seed)
    st = AlignmentSettings(model=model, sway_amplitude=sway, sway_period=3.0, **DOUBLE)
    with monkeypatch.context() as mp:
        if kernel is not None:
            mp.setattr(K, "run_stage", kernel)
        return run_members(st, errs, lat, track=track, initial=init, noise=NOISE if noisy else None, **kw)


def _same(a, b):
    """Bit for bit: every output state, the noise states, the two positions' azimuths."""
    assert a.states.shape == b.states.shape
    assert a.states.tobytes() == b.states.tobytes(), np.argwhere(a.states != b.states)[:5]
    if a.noise_state is not None or b.noise_state is not None:
        assert a.noise_state.tobytes() == b.noise_state.tobytes()
    for k in ("alpha_z1", "alpha_z2", "D", "drift_east"):
        assert a.double[k].tobytes() == b.double[k].tobytes(), k


@pytest.mark.parametrize("noisy", [False, True], ids=["quiet", "noise"])
@pytest.mark.parametrize("model", ["exact", "small_angle"])
@pytest.mark.parametrize("n", [1, 7, 8, 9, 37])
def test_blocked_kernel_equals_member_kernel(monkeypatch, model, n, noisy):
    """Double gyrocompassing (stage changes, the turn, the correction), every member its own
    latitude, track, factors and misalignment, with and without the gyro noise: the blocked
    kernel (forced, whatever the number of members: full and partial blocks, one thread below 16
    members, all cores above) gives the member kernel's bits at every output and stage end, and
    so does run_stage's own choice."""
    ref = _run(K.run_stage_members, monkeypatch, model, n, noisy)
    blocked = _run(K.run_stage_blocks, monkeypatch, model, n, noisy)
    auto = _run(None, monkeypatch, model, n, noisy)
    _same(blocked, ref)
    _same(auto, ref)
    ends = [rec.rows[1] for rec in ref.stages]
    assert len(ends) == 4 and ref.t_s[ends[-1]] == 1500.0
    assert np.ptp(ref.alpha[:, -1, 2]) > 0 or n == 1   # the members did differ


@pytest.mark.parametrize("model", ["exact", "small_angle"])
def test_blocked_kernel_with_sway_equals_member_kernel(monkeypatch, model):
    """Base sway on (the exact model's whole specific-force formula, the sines once per step)."""
    _same(_run(K.run_stage_blocks, monkeypatch, model, 11, True, sway=1e-3),
          _run(K.run_stage_members, monkeypatch, model, 11, True, sway=1e-3))


@pytest.mark.parametrize("model", ["exact", "small_angle"])
def test_lanes_with_their_own_sway(model):
    """Members of one block with different sway frequencies, amplitudes, or none (run_stage on
    hand-made parameter rows): each lane its own sines, the member kernel's bits."""
    n = 13
    errs, lat, track, init = _members(n, seed=5)
    st = AlignmentSettings(mode="normal_10", model=model, sway_amplitude=1e-3, sway_period=3.0)
    r = run_members(st, errs, lat, track=track, initial=init, decimation="stages")
    P = r.stages[1].P.copy()
    P[:, K.P_SWW] = np.where(np.arange(n) % 3 == 0, 0.0, P[:, K.P_SWW] * (1.0 + 0.1 * np.arange(n)))
    P[:, K.P_SWX] *= np.linspace(0.5, 2.0, n)
    x0 = r.states[:, 1].copy()
    outs = []
    for kernel in (K.run_stage_blocks, K.run_stage_members):
        x = x0.copy()
        out = np.zeros((n, 11, K.N_X))
        kernel(model == "exact", x, P, errs, 60.0, 0.1, 1000, 100, out, 0)
        outs.append((x, out))
    assert outs[0][0].tobytes() == outs[1][0].tobytes()
    assert outs[0][1].tobytes() == outs[1][1].tobytes()


@pytest.mark.parametrize("model", ["exact", "small_angle"])
def test_a_member_does_not_depend_on_chunking_or_threads(monkeypatch, model):
    """A member's bits do not depend on the members it runs with (its block, the chunking of the
    batch) nor on the number of threads."""
    errs, lat, track, init = _members(37)
    st = AlignmentSettings(model=model, **DOUBLE)
    keys = nz.member_keys(NOISE.seed, 37)

    def run(sl, threads=None):
        saved = numba.get_num_threads()
        if threads:
            numba.set_num_threads(threads)
        try:
            return run_members(st, errs[sl], lat[sl], track=track[sl], initial=init[sl], noise=NOISE,
                               noise_keys=keys[sl])
        finally:
            numba.set_num_threads(saved)

    whole = run(slice(0, 37))
    one = run(slice(0, 37), threads=1)
    assert one.states.tobytes() == whole.states.tobytes()
    parts = [run(slice(0, 5)), run(slice(5, 21)), run(slice(21, 37))]
    assert np.concatenate([p.states for p in parts]).tobytes() == whole.states.tobytes()
    assert np.concatenate([p.noise_state for p in parts]).tobytes() == whole.noise_state.tobytes()


# -- the vectorised gains -------------------------------------------------------------------------
def test_member_gains_equal_the_scalar_design():
    """design.*_members: the scalar functions' numbers member by member (the roots once)."""
    rng = np.random.default_rng(7)
    lat = rng.uniform(-1.55, 1.55, 300)
    g = np.asarray(WGS84.normal_gravity(lat))
    w = WGS84.omega * np.array([math.cos(v) for v in lat])
    for T, z, Ta, za in ((10.0, 0.707, 60.0, 0.707), (6.0, 0.707, 30.0, 0.707), (15.0, 0.5, 90.0, 0.9)):
        got = design.gyrocompass_gains_members(T, z, Ta, za, g, w)
        want = np.array([design.gyrocompass_gains(T, z, Ta, za, g[m], w[m]).as_array() for m in range(300)])
        assert got.tobytes() == want.tobytes()
    for order in (2, 3):
        got = design.level_gains_members(order, 8.0, 0.707, g)
        want = np.array([design.level_gains(order, 8.0, 0.707, g[m]).as_array() for m in range(300)])
        assert got.tobytes() == want.tobytes()


def _gains_member_loop(stage, lat, errs, g_comp, U):
    """The gains of stage_parameters as they were computed, member by member (the reference)."""
    lat_c = lat + errs[:, FACTOR_OFFSET["position"]]
    out = np.zeros((lat.shape[0], 5))
    for m in range(lat.shape[0]):
        if stage.kind == "gyrocompass":
            if abs(lat_c[m]) > MAX_GYROCOMPASS_LATITUDE:
                raise ValueError(f"gyrocompassing at latitude {math.degrees(lat_c[m]):.3f} deg")
            gains = design.gyrocompass_gains(stage.level_time_constant, stage.level_damping,
                                             stage.azimuth_time_constant, stage.azimuth_damping,
                                             g_comp[m], U * math.cos(lat_c[m]))
        else:
            gains = design.level_gains(stage.level_order, stage.level_time_constant, stage.level_damping, g_comp[m])
        out[m] = gains.as_array()
    return out


def test_stage_parameters_gains_equal_the_member_loop():
    """stage_parameters' gains are the per-member loop's, bit for bit, in every stage of every
    mode; a member beyond the gyrocompassing latitude raises the loop's error."""
    rng = np.random.default_rng(9)
    n = 200
    errs = rng.standard_normal((n, SIGMA.size)) * SIGMA
    lat = rng.uniform(-1.5, 1.5, n)
    lon = rng.uniform(-3.0, 3.0, n)
    track = rng.uniform(-3.0, 3.0, n)
    g_true = np.asarray(WGS84.normal_gravity(lat))
    g_comp = np.asarray(WGS84.normal_gravity(lat + errs[:, FACTOR_OFFSET["position"]]))
    for mode in ("emergency", "accelerated", "normal_10", "normal_15", "double_gyrocompassing"):
        for stage in resolve_mode(mode, {}).stages:
            P = stage_parameters(stage, lat, lon, track, errs, g_true, g_comp, WGS84.omega, (0.0, 3.0, 1.5))
            want = _gains_member_loop(stage, lat, errs, g_comp, WGS84.omega)
            assert P[:, K.P_K:K.P_K + 5].tobytes() == want.tobytes(), (mode, stage.name)
    stage = resolve_mode("normal_10", {}).stages[1]
    bad = lat.copy()
    bad[[17, 40]] = math.radians(89.5)
    with pytest.raises(ValueError, match="gyrocompassing at latitude 89.5"):
        stage_parameters(stage, bad, lon, track, errs * 0.0, g_true, g_comp, WGS84.omega, (0.0, 3.0, 1.5))
