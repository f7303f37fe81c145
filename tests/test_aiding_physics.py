"""The physics of aiding (docs/aiding.md, "What the aids can and cannot find").

- zero-velocity updates on the parking find the azimuth as gyrocompassing does, with its
  ambiguity: east drift d_E and azimuth alpha_z enter only as U cos(phi) alpha_z - d_E, so the
  steady azimuth 1 sigma is sigma(d_E) / (U cos phi) (closed form, two latitudes, both systems);
- a turn separates them: the observability Gramian of each phase (parked, straight, turn) has
  the combination in its null space only while parked, and its rank rises;
- position fixes every 10 min bound the 8 h radial error to about the fix sigma plus the free
  growth over one interval.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from inslab.aiding import build_aiding
from inslab.aiding.filter import covariance_pass
from inslab.aiding.measurements import streams
from inslab.aiding.system import aided_system, build_track
from inslab.errormodel.models import ROWS

U = 7.292115e-5  # rad/s, WGS-84 Earth rate
DEG_H = math.radians(1.0) / 3600.0


def _load(d):
    from inslab.config import load_scenario

    return load_scenario(d)


@pytest.mark.parametrize("kind", ["orthodromic", "geographic"])
@pytest.mark.parametrize("lat", [30.0, 60.0])
def test_zupt_azimuth_ambiguity_with_east_drift(kind, lat):
    """6 h parked (platform x east: orthodromic track 90 deg), ZUPT every 60 s at 1 mm/s. With
    the east drift in the filter (prior 0.01 deg/h) the azimuth's steady 1 sigma is the closed
    form sigma_a sigma_d / sqrt(sigma_d^2 + (U cos phi sigma_a)^2) (the posterior of alpha_z when
    only U cos phi alpha_z - d_E is known; = sigma_d / (U cos phi) = 2.6' at 30 deg, 4.6' at 60
    deg for a wide azimuth prior) within 2 % (what is left of the estimation of the known
    combination: its variance falls as 1/t); |correlation| of alpha_z and d_E is 1 to 1e-3. Without
    an east drift the ZUPTs find the azimuth to well under 1/10 of it."""
    sc = _load({"run": {"duration": "6 h", "output_interval": "60 s"}, "system": {"kind": kind},
                "start": {"latitude": f"{lat} deg", "track": "90 deg"}})
    sd = 0.01 * DEG_H
    sa = math.radians(2.0)
    prior = {"tilt": "1 arcmin", "azimuth": "2 deg", "gyro_drift": ["0.01 deg/h", "0 deg/h", "0 deg/h"]}
    ai = build_aiding({"prior": prior, "estimate": ["gyro_drift"], "zupt": {"interval": "60 s", "sigma": "0.001 m/s"}})
    system = aided_system(sc, ai)
    assert system.names[-1] == "gyro_drift_x"
    track = build_track(sc, system, 60.0)
    cov = covariance_pass(system, track, streams(system, track, ai), keep=True)
    iaz = system.names.index("alpha_z")
    idr = system.names.index("gyro_drift_x")
    a = U * math.cos(math.radians(lat))
    closed = sa * sd / math.sqrt(sd ** 2 + (a * sa) ** 2)
    P = cov.P_post[-1]
    s_az = math.sqrt(P[iaz, iaz])
    assert abs(s_az / closed - 1.0) < 0.02, (s_az, closed)
    rho = P[iaz, idr] / math.sqrt(P[iaz, iaz] * P[idr, idr])
    assert abs(abs(rho) - 1.0) < 1e-3
    # the drift's own sigma: the same ambiguity from the other side (sigma_d a sigma_a / ...)
    assert abs(math.sqrt(P[idr, idr]) / (a * closed) - 1.0) < 0.02
    # no east drift: ZUPT gyrocompassing finds the azimuth
    ai0 = build_aiding({"prior": {"tilt": "1 arcmin", "azimuth": "2 deg"}, "estimate": [],
                        "zupt": {"interval": "60 s", "sigma": "0.001 m/s"}})
    s0 = aided_system(sc, ai0)
    t0 = build_track(sc, s0, 60.0)
    c0 = covariance_pass(s0, t0, streams(s0, t0, ai0))
    assert math.sqrt(c0.P_post_diag[-1, s0.names.index("alpha_z")]) < 0.1 * closed


def _gramian(track, sl, k0, k1, D):
    """The observability Gramian of the states (scaled by D) over steps k0..k1 of the track."""
    nz = D.size
    Phi = np.eye(nz)
    W = np.zeros((nz, nz))
    for k in range(k0, k1 + 1):
        if k > k0:
            Phi = track.Phi[k - 1] @ Phi
        for s in sl:
            if s.active[k]:
                HP = s.H[k] @ Phi * D / s.sigma
                W += HP.T @ HP
    return W


def test_turn_separates_east_drift_and_azimuth():
    """Parked 20 min (ZUPT), accelerate and fly straight 12 min, turn 90 deg in 3 min (Doppler),
    the orthodromic system at track 90 deg. The states scaled by their priors; the direction
    (d alpha_z, d d_x) = (1, U cos phi) [rad, rad/s] (the parked ambiguity: alpha_z U cos phi
    - d_x is what the ZUPTs see) has v^T W v / |W| < 1e-8 while parked (measured 1e-18), > 1e-5
    in the turn (measured 1.3e-2; 5.6e-4 straight at 200 m/s); the numerical rank (singular
    values above 1e-10 of the largest) rises from the parked phase to the turn (7 -> 8)."""
    sc = _load({"run": {"duration": "40 min", "step": "0.5 s", "output_interval": "10 s", "integrator": "rk4"},
                "start": {"latitude": "50 deg", "track": "90 deg"},
                "motion": {"kind": "legs", "initial_speed": "0 m/s", "legs": [
                    {"duration": "20 min"}, {"duration": "2 min", "speed": "200 m/s"}, {"duration": "10 min"},
                    {"duration": "3 min", "turn": "90 deg"}, {"duration": "5 min"}]}})
    prior = {"tilt": "1 arcmin", "azimuth": "30 arcmin", "velocity": "0.3 m/s", "position": "0.1 arcmin",
             "gyro_drift": "0.01 deg/h", "accel_bias": "50 ug"}
    ai = build_aiding({"prior": prior, "zupt": {"interval": "10 s", "sigma": "0.005 m/s"},
                       "doppler": {"interval": "10 s", "sigma": "0.05 m/s", "start": "22 min"}})
    system = aided_system(sc, ai)
    track = build_track(sc, system, 10.0)
    sl = streams(system, track, ai)
    # ZUPTs only while parked (20 min), the Doppler from 22 min
    zupt, dop = sl[1], sl[0]      # streams in KINDS order: doppler, zupt
    assert zupt.kind.name == "zupt" and zupt.active[:121].all() and not zupt.active[121:].any()
    assert not dop.active[:132].any() and dop.active[132:].all()
    P0 = system.initial_covariance(track.G)
    D = np.sqrt(np.diag(P0))
    D = np.where(D > 0, D, 1.0)
    phases = {"parked": (0, 120), "straight": (132, 192), "turn": (192, 210)}
    iaz, idr = system.names.index("alpha_z"), system.names.index("gyro_drift_x")
    a = U * math.cos(math.radians(50.0))
    v = np.zeros(system.nz)
    v[iaz], v[idr] = 1.0 / D[iaz], a / D[idr]
    v /= np.linalg.norm(v)
    ranks, amb = {}, {}
    for name, (k0, k1) in phases.items():
        W = _gramian(track, sl, k0, k1, D)
        sv = np.linalg.svd(W, compute_uv=False)
        ranks[name] = int(np.sum(sv > 1e-10 * sv[0]))
        amb[name] = float(v @ W @ v / sv[0])
    print("Gramian ranks per phase:", ranks, "ambiguity direction / |W|:", amb)
    assert amb["parked"] < 1e-8
    assert amb["turn"] > 1e-5
    assert ranks["turn"] > ranks["parked"]


def test_position_fixes_bound_the_radial_error():
    """8 h parked, fixes every 10 min at sigma 30 m per axis: the radial 1 sigma (north, east)
    just before every fix after the first hour stays below sqrt(2) sigma_fix plus the free
    radial growth over 10 min from the start's prior (the interval's free growth), and after
    each fix below sqrt(2) sigma_fix; the free 8 h radial sigma is many times larger."""
    sc = _load({"run": {"duration": "8 h", "output_interval": "60 s"}})
    prior = {"tilt": "1 arcmin", "azimuth": "10 arcmin", "velocity": "0.3 m/s", "gyro_drift": "0.01 deg/h",
             "accel_bias": "50 ug"}
    ai = build_aiding({"prior": prior, "position_fix": {"interval": "10 min", "sigma": "30 m", "start": "10 min"}})
    system = aided_system(sc, ai)
    track = build_track(sc, system, 60.0)
    sl = streams(system, track, ai)
    cov = covariance_pass(system, track, sl, keep=True)
    free = covariance_pass(system, track, [])
    iN, iE = ROWS.index("err_north_m"), ROWS.index("err_east_m")
    rows = track.out_rows[:, [iN, iE], :system.n]
    pred = np.array([np.trace(r @ P[:system.n, :system.n] @ r.T) for r, P in zip(rows, cov.P_pred)]) ** 0.5
    post = np.sqrt(cov.out_var[:, iN] + cov.out_var[:, iE])
    free_r = np.sqrt(free.out_var[:, iN] + free.out_var[:, iE])
    fix = np.flatnonzero(sl[0].active)
    growth = free_r[10]              # free radial sigma 10 min after the start
    bound = math.sqrt(2.0) * 30.0 + growth
    late = fix[fix >= 60]
    print(f"radial 1 sigma before fixes (1-8 h): max {pred[late].max():.1f} m; bound {bound:.1f} m; "
          f"after fixes max {post[late].max():.1f} m; free at 8 h {free_r[-1]:.0f} m")
    assert np.all(pred[late] <= bound)
    assert np.all(post[late] <= math.sqrt(2.0) * 30.0)
    assert free_r[-1] > 20.0 * bound
