"""Speed of the aided filter (docs/aiding.md, "Speed"): the orthodromic 8-state model with all 26
factor components estimated (+ the Doppler scale), an 8 h flight with turns, Doppler updates every
1 s (28 800 updates) and a position fix every 10 min.

Prints the seconds of each part: the reference trajectory (an error-free direct run, shared with
the covariance analysis), the discretisation (one exponential per 10 s segment), the covariance
pass (gains) and one member's estimates. Target: the filter (discretisation + covariance pass +
estimates) <= 1 s.

    .venv/bin/python bench/aided.py
"""
from __future__ import annotations

import time

import numpy as np

from inslab.aiding import build_aiding
from inslab.aiding.filter import covariance_pass, estimate
from inslab.aiding.measurements import simulate, streams
from inslab.aiding.system import aided_system, build_track
from inslab.config import load_scenario
from inslab.errors import FACTORS

FLIGHT = {"run": {"duration": "8 h", "step": "0.5 s", "output_interval": "1 s", "integrator": "rk4"},
          "motion": {"kind": "legs", "initial_speed": "230 m/s", "legs": [
              {"duration": "1 h"}, {"duration": "4 min", "turn": "90 deg"}, {"duration": "2 h"},
              {"duration": "6 min", "turn": "-135 deg", "speed": "250 m/s"}, {"duration": "2 h"},
              {"duration": "3 min", "turn": "45 deg"}, {"duration": "167 min"}]}}
PRIOR = {"tilt": "1 arcmin", "azimuth": "10 arcmin", "track_input": "1 arcmin", "velocity": "0.3 m/s",
         "position": "0.1 arcmin", "gyro_drift": "0.01 deg/h", "accel_bias": "50 ug", "integrator1_offset": "10 ug",
         "integrator2_offset": "0.001 deg/h", "accel_scale": "100 ppm", "integrator1_gain": "100 ppm",
         "integrator2_gain": "100 ppm", "correction_gain": "100 ppm"}


def main() -> dict:
    sc = load_scenario(FLIGHT)
    ai = build_aiding({"prior": PRIOR, "estimate": list(FACTORS), "feedback": "open_loop",
                       "doppler": {"interval": "1 s", "sigma": "0.1 m/s", "scale_sigma": "500 ppm"},
                       "position_fix": {"interval": "10 min", "sigma": "50 m"}})
    system = aided_system(sc, ai)
    out = {"states": system.nz, "factors": int(system.factor_idx.size)}
    t0 = time.perf_counter()
    ref = system.model.reference_trajectory(sc, 0.5)
    t1 = time.perf_counter()
    track = build_track(sc, system, 1.0, reference=ref)
    t2 = time.perf_counter()
    sl = streams(system, track, ai)
    cov = covariance_pass(system, track, sl)
    t3 = time.perf_counter()
    z, _ = simulate(sl, {c: np.zeros((1, track.t.size)) for c in ("err_north_m", "err_east_m", "err_vn_mps", "err_ve_mps")},
                    track.ground, ai, 1, [0])
    estimate(system, track, cov, z, sl)
    t4 = time.perf_counter()
    out.update(updates=cov.updates, reference_s=t1 - t0, discretise_s=t2 - t1, covariance_pass_s=t3 - t2,
               estimate_s=t4 - t3, filter_s=t4 - t1)
    for k, v in out.items():
        print(f"{k:>18}: {v:.3f}" if isinstance(v, float) else f"{k:>18}: {v}")
    return out


if __name__ == "__main__":
    main()
