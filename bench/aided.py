"""Speed of the aided filter (docs/aiding.md, "Speed").

1. **The filter**: the orthodromic 8-state model with all 26 factor components estimated (+ the
   Doppler scale: 35 states), an 8 h flight with turns, Doppler updates every 1 s (28 800
   updates) and a position fix every 10 min. Prints the seconds of each part: the reference
   trajectory (an error-free direct run, shared with the covariance analysis), the
   discretisation (one exponential per 10 s segment), the covariance pass (gains) and one
   member's estimates. Target: the filter (discretisation + covariance pass + estimates) <= 1 s.
   Round 1 includes loading the numba kernels from their cache (a fresh process); the later
   rounds are warm.
2. **The aided Monte Carlo** (``--members M``, default 1000): the same flight on a 10 s grid
   (Doppler every 10 s at 0.1 m/s with its scale error, fixes every 10 min), the members'
   constants drawn from the filter's prior. The free Monte Carlo (:func:`inslab.batch.monte_carlo`,
   in memory, every member kept) against the aided one: the same plus the filter's consistency
   statistics over the members (:func:`inslab.aiding.montecarlo.consistency`, what ``inslab
   montecarlo`` with ``[aiding]`` adds). Target: aided / free <= 10.

    .venv/bin/python bench/aided.py [--rounds 3] [--members 1000] [--skip-mc]
"""
from __future__ import annotations

import argparse
import copy
import os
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
AIDS = {"doppler": {"interval": "1 s", "sigma": "0.1 m/s", "scale_sigma": "500 ppm"},
        "position_fix": {"interval": "10 min", "sigma": "50 m"}}
#: the Monte Carlo's grid and Doppler interval [s]
MC_GRID = "10 s"


def _aiding(aids=AIDS):
    return build_aiding({"prior": PRIOR, "estimate": list(FACTORS), "feedback": "open_loop", **aids})


def _clock():
    return time.perf_counter(), time.process_time()


def filter_round(sc, ai, system, ref) -> dict:
    """One timed run of the filter on the 1 s grid: the parts' wall seconds, and the filter's
    CPU seconds (this process's, all threads: on a loaded host the wall time includes waiting
    for a core)."""
    t1, c1 = _clock()
    track = build_track(sc, system, 1.0, reference=ref)
    t2, _ = _clock()
    sl = streams(system, track, ai)
    cov = covariance_pass(system, track, sl)
    t3, _ = _clock()
    z, _ = simulate(sl, {c: np.zeros((1, track.t.size)) for c in ("err_north_m", "err_east_m", "err_vn_mps", "err_ve_mps")},
                    track.ground, ai, 1, [0])
    estimate(system, track, cov, z, sl)
    t4, c4 = _clock()
    return {"updates": cov.updates, "discretise_s": t2 - t1, "covariance_pass_s": t3 - t2, "estimate_s": t4 - t3,
            "filter_s": t4 - t1, "filter_cpu_s": c4 - c1}


def filter_bench(rounds: int = 3) -> dict:
    sc = load_scenario(FLIGHT)
    ai = _aiding()
    system = aided_system(sc, ai)
    t0 = time.perf_counter()
    ref = system.model.reference_trajectory(sc, 0.5)
    reference_s = time.perf_counter() - t0
    runs = [filter_round(sc, ai, system, ref) for _ in range(rounds)]
    out = {"states": system.nz, "factors": int(system.factor_idx.size), "updates": runs[0]["updates"],
           "reference_s": reference_s}
    for key in ("discretise_s", "covariance_pass_s", "estimate_s", "filter_s", "filter_cpu_s"):
        out[key] = [r[key] for r in runs]
    return out


def mc_bench(members: int = 1000) -> dict:
    """The free and the aided Monte Carlo of ``members`` on the flight's 10 s grid [s]."""
    from inslab.aiding.montecarlo import consistency
    from inslab.batch import monte_carlo

    d = copy.deepcopy(FLIGHT)
    d["run"]["output_interval"] = MC_GRID
    sc = load_scenario(d)
    ai = _aiding({"doppler": {**AIDS["doppler"], "interval": MC_GRID}, "position_fix": AIDS["position_fix"]})
    sc = sc.replace(aiding=ai)
    monte_carlo(sc, ai.prior, 2, seed=1)                 # load the direct kernels
    consistency(sc, monte_carlo(sc, ai.prior, 2, seed=1), ai, seed=1)   # and the filter's
    t0, c0 = _clock()
    batch = monte_carlo(sc, ai.prior, members, seed=1)
    t1, c1 = _clock()
    res = consistency(sc, batch, ai, seed=1)
    t2, c2 = _clock()
    return {"members": members, "free_mc_s": t1 - t0, "filter_over_members_s": t2 - t1,
            "aided_mc_s": t2 - t0, "ratio": (t2 - t0) / (t1 - t0),
            "free_mc_cpu_s": c1 - c0, "filter_over_members_cpu_s": c2 - c1, "cpu_ratio": (c2 - c0) / (c1 - c0),
            "line": res.line()}


def _show(out: dict) -> None:
    for k, v in out.items():
        if isinstance(v, list):
            print(f"{k:>22}: " + "  ".join(f"{x:.3f}" for x in v) + f"   (median {np.median(v):.3f})")
        else:
            print(f"{k:>22}: {v:.3f}" if isinstance(v, float) else f"{k:>22}: {v}")


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--members", type=int, default=1000)
    p.add_argument("--skip-mc", action="store_true")
    a = p.parse_args(argv)
    print(f"load average at the start: {os.getloadavg()[0]:.2f} ({os.cpu_count()} cores)")
    out = filter_bench(a.rounds)
    _show(out)
    if not a.skip_mc:
        mc = mc_bench(a.members)
        _show(mc)
        out.update(mc)
    print(f"load average at the end: {os.getloadavg()[0]:.2f}")
    return out


if __name__ == "__main__":
    main()
