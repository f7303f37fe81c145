"""Benchmarks of the stochastic part (docs/stochastic.md, "Speed").

    python3 bench/bench_stochastic.py [--quick]

- covariance of 24 h parked with all 26 random constants and every noise state;
- covariance of 8 h of cruise with turns (with and without building the reference trajectory,
  which is one noise-free direct run of the ideal computer);
- the batch kernel (1000 members x 1 h at 0.1 s, rectangle scheme, all cores) without noise,
  with every noise channel on, with the gyros' ARW + bias instability (the 802M set), and
  with every sensor's white noise and bias instability (no rate random walk): interleaved
  rounds, the ratio to the noise-free rate as the median of the per-round ratios (wall and
  process CPU time; the spread as min/max), with the load average at the start and the end.

Single-threaded BLAS (the small matrices of the covariance analysis lose time to OpenBLAS's
threads on a shared machine). Prints one JSON object.
"""
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import dataclasses  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from inslab.batch import monte_carlo_errors, run_batch  # noqa: E402
from inslab.errormodel import linear as L  # noqa: E402
from inslab.errormodel.covariance import covariance  # noqa: E402
from inslab.errors import FACTORS, ErrorFactors  # noqa: E402
from inslab.noise import member_keys  # noqa: E402
from inslab.scenario import Leg, Motion, NoiseSettings, RunSettings, Scenario, StartPoint  # noqa: E402

DEG_H = math.radians(1.0) / 3600.0
ARCMIN = math.radians(1.0 / 60.0)
UG = 9.80665e-6
TYPICAL = {"angle": ARCMIN, "angle_or_length": ARCMIN / 60, "speed": 0.1, "angular_rate": 0.01 * DEG_H,
           "acceleration": 50 * UG, "ratio": 1e-4}
SIGMAS = ErrorFactors(**{k: (TYPICAL[f.dimension] if f.size == 1 else (TYPICAL[f.dimension],) * f.size)
                         for k, f in FACTORS.items()})
NOISE = NoiseSettings(gyro_arw=(math.radians(0.002) / 60,) * 3, gyro_bias_instability=(0.005 * DEG_H,) * 3,
                      gyro_correlation_time=(1800.0,) * 3, gyro_rrw=(0.001 * DEG_H / 60,) * 3,
                      accel_vrw=(20 * UG,) * 2, accel_bias_instability=(20 * UG,) * 2,
                      accel_correlation_time=(600.0, 600.0))
COMMON = NoiseSettings(gyro_arw=NOISE.gyro_arw, gyro_bias_instability=NOISE.gyro_bias_instability,
                       gyro_correlation_time=NOISE.gyro_correlation_time)
#: every sensor's white noise and bias instability, without the gyros' rate random walk
NO_RRW = dataclasses.replace(NOISE, gyro_rrw=(0.0, 0.0, 0.0))


CPU = {}


def best(f, n, name=None):
    """Best wall time of n runs; the best CPU time (process_time: a single-threaded job's time
    on its core, less sensitive to other jobs on a shared machine) into CPU[name]."""
    t, c = [], []
    for _ in range(n):
        t0, c0 = time.perf_counter(), time.process_time()
        f()
        t.append(time.perf_counter() - t0)
        c.append(time.process_time() - c0)
    if name:
        CPU[name + "_cpu_s"] = min(c)
    return min(t)


def cruise_8h():
    legs = []
    for i in range(8):   # per hour: 50 min straight, a 90 deg turn in 2 min, 8 min straight
        legs += [Leg(3000.0), Leg(120.0, turn=math.radians(90.0 if i % 2 == 0 else -90.0)), Leg(480.0)]
    return Scenario(run=RunSettings(8 * 3600.0, 0.1, 60.0),
                    start=StartPoint(math.radians(55.75), math.radians(37.62), math.radians(45.0), 1000.0),
                    motion=Motion("legs", legs=tuple(legs), initial_speed=250.0), noise=NOISE)


def main(quick=False):
    rep = 3 if quick else 7
    out = {}
    parked = Scenario(run=RunSettings(24 * 3600.0, 0.1, 60.0), noise=NOISE)
    covariance(parked, SIGMAS)
    out["covariance_parked_24h_s"] = best(lambda: covariance(parked, SIGMAS), rep, "covariance_parked_24h")
    p10 = parked.replace(run=RunSettings(24 * 3600.0, 0.1, 10.0))
    out["covariance_parked_24h_out10s_s"] = best(lambda: covariance(p10, SIGMAS), rep, "covariance_parked_24h_out10s")
    cr = cruise_8h()
    covariance(cr, SIGMAS)
    out["covariance_cruise_8h_s"] = best(lambda: covariance(cr, SIGMAS), rep, "covariance_cruise_8h")
    ref = L.reference_trajectory(cr, 5.0)
    out["covariance_cruise_8h_given_reference_s"] = best(lambda: covariance(cr, SIGMAS, reference=ref), rep,
                                                          "covariance_cruise_8h_given_reference")
    out["reference_cruise_8h_s"] = best(lambda: L.reference_trajectory(cr, 5.0), rep)
    members, dur = (200, 600.0) if quick else (1000, 3600.0)
    sc = Scenario(run=RunSettings(dur, 0.1, 60.0))
    errs = monte_carlo_errors(SIGMAS, members, 1)
    keys = member_keys(1, members)
    steps = members * int(round(dur / 0.1))
    sets = (("noise_free", NoiseSettings()), ("all_noise", NOISE), ("arw_bias_instability", COMMON),
            ("white_and_bias_instability", NO_RRW))
    for name, ns in sets:
        run_batch(sc.replace(noise=ns), errs[:16], noise_keys=keys[:16])   # compile
    # interleaved rounds (each round runs the three sets back to back), so that a change of
    # the machine's load affects the three alike: per-round ratios of wall and CPU time
    wall = {n: [] for n, _ in sets}
    cpu = {n: [] for n, _ in sets}
    rounds = 3 if quick else 5
    load0 = os.getloadavg()[0]
    for _ in range(rounds):
        for name, ns in sets:
            s = sc.replace(noise=ns)
            t0, c0 = time.perf_counter(), time.process_time()
            run_batch(s, errs, noise_keys=keys)
            wall[name].append(time.perf_counter() - t0)
            cpu[name].append(time.process_time() - c0)
    for name, _ in sets:
        out[f"batch_{name}_member_steps_per_s"] = steps / min(wall[name])
        out[f"batch_{name}_member_steps_per_cpu_s"] = steps / min(cpu[name])
    for name in ("all_noise", "arw_bias_instability", "white_and_bias_instability"):
        rw = np.array(wall["noise_free"]) / np.array(wall[name])
        rc = np.array(cpu["noise_free"]) / np.array(cpu[name])
        out[f"batch_{name}_ratio"] = float(np.median(rw))
        out[f"batch_{name}_ratio_min_max"] = [float(rw.min()), float(rw.max())]
        out[f"batch_{name}_cpu_ratio"] = float(np.median(rc))
        out[f"batch_{name}_cpu_ratio_min_max"] = [float(rc.min()), float(rc.max())]
    out["batch_load_average_start_end"] = [load0, os.getloadavg()[0]]
    out.update(CPU)
    out["load_average"] = os.getloadavg()[0]
    print(json.dumps(out, indent=1))
    return out


if __name__ == "__main__":
    main("--quick" in sys.argv)
