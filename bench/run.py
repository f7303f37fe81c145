"""The benchmark suite: measures the figures of docs/performance.md and rewrites it.

Run: python3 bench/run.py [--quick]

Every figure is the median of several runs; ratios are measured in the same process.
Speed is measured here, never in the unit tests.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def median_time(fn, repeat):
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts)


def machine():
    cpu = "unknown"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import numba

    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "numpy": np.__version__, "numba": numba.__version__, "platform": platform.platform()}


def bench_twin(repeat):
    import numba

    from inslab.scenario import Leg, Motion, RunSettings, Scenario, StartPoint
    from inslab.simulation import run_direct

    numba.set_num_threads(1)
    out = {}
    run_direct(Scenario(run=RunSettings(10.0, 0.01, 10.0)))
    sc = Scenario(run=RunSettings(86400.0, 0.01, 10.0))
    t = median_time(lambda: run_direct(sc, parallel=False), repeat)
    out["parked_24h_tau0.01_s"] = t
    out["parked_steps_per_s"] = 8.64e6 / t
    legs = (Leg(1800.0), Leg(600.0, turn=1.5708), Leg(1800.0), Leg(600.0, turn=-1.5708), Leg(2400.0))
    sc = Scenario(run=RunSettings(7200.0, 0.01, 10.0), motion=Motion("legs", legs=legs, initial_speed=250.0))
    t = median_time(lambda: run_direct(sc, parallel=False), repeat)
    out["cruise_2h_tau0.01_s"] = t
    out["cruise_steps_per_s"] = 7.2e5 / t
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    return out


def bench_numpy_ratio(repeat):
    """Kernel vs NumPy twin on the same scenario and step count, in one process."""
    import numba

    from inslab.errors import ErrorFactors
    from inslab.mechanization.numpy_twin import run_twin
    from inslab.motion import plan_motion
    from inslab.scenario import RunSettings, Scenario
    from inslab.simulation import run_direct

    numba.set_num_threads(1)
    errs = ErrorFactors(gyro_drift=(1e-8, 1e-8, 1e-8), accel_bias=(1e-3, 1e-3))
    sc = Scenario(run=RunSettings(300.0, 0.1, 10.0), errors=errs)  # 3000 steps
    legs = plan_motion(sc).as_dict()
    t_np = median_time(lambda: run_twin(sc, legs), max(1, repeat // 2))
    big = Scenario(run=RunSettings(30000.0, 0.1, 10.0), errors=errs)  # 300000 steps
    run_direct(big)
    t_k = median_time(lambda: run_direct(big, parallel=False), repeat) / 100.0
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    return {"numpy_steps_per_s": 3000 / t_np, "kernel_steps_per_s": 3000 / t_k, "ratio": t_np / t_k}


def bench_batch(repeat):
    import numba

    from inslab.batch import monte_carlo_errors, run_batch
    from inslab.errors import ErrorFactors
    from inslab.scenario import RunSettings, Scenario
    from inslab.simulation import run_direct

    sig = ErrorFactors(gyro_drift=(1e-8, 1e-8, 1e-8), accel_bias=(1e-3, 1e-3), tilt=(3e-4, 3e-4))
    errs = monte_carlo_errors(sig, 1000, seed=1)
    sc = Scenario(run=RunSettings(3600.0, 0.1, 10.0))
    run_direct(Scenario(run=RunSettings(10.0, 0.1, 10.0)), errs[:16])
    t = median_time(lambda: run_direct(sc, errs), repeat)
    t_cols = median_time(lambda: run_batch(sc, errs), max(1, repeat // 2))
    return {"members": 1000, "steps": 36000, "threads": numba.config.NUMBA_NUM_THREADS,
            "kernels_s": t, "member_steps_per_s": 1000 * 36000 / t, "with_output_columns_s": t_cols}


def bench_linear(repeat):
    try:
        from inslab.errormodel.linear import solve_linear
    except ImportError:
        return None
    from inslab.errors import ErrorFactors
    from inslab.scenario import Leg, Motion, RunSettings, Scenario

    errs = ErrorFactors(gyro_drift=(1e-8, 1e-8, 1e-8), accel_bias=(1e-3, 1e-3))
    parked = Scenario(run=RunSettings(86400.0, 0.1, 10.0), errors=errs)
    solve_linear(parked)
    t_p = median_time(lambda: solve_linear(parked), repeat)
    legs = (Leg(1800.0), Leg(600.0, turn=1.5708), Leg(1800.0), Leg(600.0, turn=-1.5708), Leg(2400.0))
    cruise = Scenario(run=RunSettings(7200.0, 0.1, 10.0), motion=Motion("legs", legs=legs, initial_speed=250.0),
                      errors=errs)
    solve_linear(cruise)
    t_c = median_time(lambda: solve_linear(cruise), repeat)
    return {"parked_24h_s": t_p, "cruise_2h_s": t_c}


def bench_cli(repeat):
    exe = shutil.which("inslab")
    cmd = [exe] if exe else [sys.executable, "-m", "inslab.cli"]
    cfg = ROOT / "src" / "inslab" / "data" / "default.toml"
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp) / "numba-cache"), MPLBACKEND="Agg")

        def once():
            t = time.perf_counter()
            subprocess.run(cmd + ["run", str(cfg), "--out", str(Path(tmp) / "o")], env=env, check=True,
                           capture_output=True)
            return time.perf_counter() - t

        first = once()  # empty numba cache: includes compilation
        cached = statistics.median([once() for _ in range(repeat)])
    return {"first_run_s": first, "cached_run_s": cached}


def bench_memory():
    """Peak RSS of a fresh process running the 24 h, 0.01 s run (numba cache warm)."""
    # VmHWM (Linux) is the peak RSS of this program's own address space; ru_maxrss would also
    # count the pages of the benchmark process that the child shares between fork and exec
    code = ("import resource\n"
            "from inslab.scenario import Scenario, RunSettings\n"
            "from inslab.simulation import simulate\n"
            "simulate(Scenario(run=RunSettings(86400.0, 0.01, 10.0)))\n"
            "kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss\n"
            "try:\n"
            "    kb = int([l for l in open('/proc/self/status') if l.startswith('VmHWM')][0].split()[1])\n"
            "except (OSError, IndexError):\n"
            "    pass\n"
            "print(kb)\n")
    for _ in range(2):  # warm the numba cache (a first run after a code change compiles)
        subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)
    p = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    return {"peak_rss_mb": int(p.stdout.strip().splitlines()[-1]) / 1024.0}


TARGETS = [
    ("twin direct, parked, one core", "twin", "parked_steps_per_s", ">=", 30e6, "steps/s"),
    ("24 h at tau = 0.01 s, one core", "twin", "parked_24h_tau0.01_s", "<=", 0.3, "s"),
    ("kernel / NumPy twin", "numpy", "ratio", ">=", 300.0, "x"),
    ("batched, 1000 members x 1 h at 0.1 s, all cores", "batch", "member_steps_per_s", ">=", 150e6, "member-steps/s"),
    ("24 h parked linear solution", "linear", "parked_24h_s", "<=", 0.020, "s"),
    ("cached `inslab run` of the default scenario", "cli", "cached_run_s", "<=", 2.0, "s"),
    ("peak memory, 24 h at 0.01 s, 10 s output", "memory", "peak_rss_mb", "<=", 300.0, "MB"),
    # measured by bench/dask_cluster.py (docs/scale-out.json, docs/scale-out.md)
    ("local cluster of 2 workers / in-process, Monte Carlo", "dask", "ratio", ">=", 0.8, "x"),
    ("client peak memory, Monte Carlo on a local cluster", "dask_memory", "peak_rss_mb", "<=", 500.0, "MB"),
]


def fmt(v, unit):
    if unit in ("steps/s", "member-steps/s"):
        return f"{v / 1e6:.1f} M {unit}" if v >= 1e6 else f"{v / 1e3:.1f} k {unit}"
    if unit == "s":
        return f"{v * 1e3:.1f} ms" if v < 1 else f"{v:.2f} s"
    if unit == "x":
        return f"{v:.2f}x" if v < 10 else f"{v:.0f}x"
    return f"{v:.0f} {unit}"


def write_doc(res, path):
    m = res["machine"]
    lines = ["# Performance", "",
             "Measured by `python3 bench/run.py` (medians of several runs; ratios in one process).", "",
             f"Machine: {m['cpu']}, {m['cores']} cores; Python {m['python']}, NumPy {m['numpy']}, "
             f"numba {m['numba']}; {m['platform']}.", "",
             "| figure | measured | target | met |", "|---|---:|---:|:---:|"]
    for label, sec, key, op, target, unit in TARGETS:
        v = (res.get(sec) or {}).get(key)
        if v is None:
            lines.append(f"| {label} | not measured | {op} {fmt(target, unit)} | — |")
            continue
        ok = v >= target if op == ">=" else v <= target
        lines.append(f"| {label} | {fmt(v, unit)} | {op} {fmt(target, unit)} | {'yes' if ok else 'no'} |")
    t = res["twin"]
    lines += ["", "Other figures:", "",
              f"- cruise with turns, 2 h at 0.01 s, one core: {fmt(t['cruise_2h_tau0.01_s'], 's')} "
              f"({fmt(t['cruise_steps_per_s'], 'steps/s')}): the truth's RK4 (four Poisson evaluations with a "
              "square root each, plus the apparent accelerations) dominates when the vehicle moves; parked legs skip it.",
              f"- NumPy twin: {fmt(res['numpy']['numpy_steps_per_s'], 'steps/s')}; kernel on the same scenario "
              f"{fmt(res['numpy']['kernel_steps_per_s'], 'steps/s')}.",
              f"- batch with the output columns computed: {fmt(res['batch']['with_output_columns_s'], 's')}.",
              f"- `inslab run` with an empty numba cache (compilation included): {fmt(res['cli']['first_run_s'], 's')}."]
    if res.get("linear"):
        lines.append(f"- linear error equations, 2 h cruise: {fmt(res['linear']['cruise_2h_s'], 's')}.")
    lines += ["", "## What bounds the figures", "", NOTES, ""]
    from inslab.io import write_text

    write_text(path, "\n".join(lines))


NOTES = """\
- The single-member step loop advances the truth (skipped at rest), the ideal computer and
  the real computer with its platform in one loop (`twin_chunk`); the two computers'
  dependency chains overlap. Each right-hand side costs one square root and one division
  (R_E), which with the rest of the chain set the ~30 ns per step; it is latency-bound (one
  member cannot be vectorised, each step needs the previous one).
- Batches compute the truth and the ideal solution once per step and then advance the
  members (`members_chunk_rect`) in blocks of 8, each block's states and factors in one flat
  structure-of-arrays buffer: with a single base pointer LLVM proves the accesses
  independent and vectorises the loop over the block's members (AVX2 `vsqrtpd`, 4 members
  per instruction). Before that change (separate state and factor buffers) the same kernel
  ran at ~100 M member-steps/s on 2 cores; the right-hand side is branch-free (the model
  switches multiply their terms) for the same reason.
- Schemes other than the rectangle use the generic per-member kernel (`members_chunk`,
  ~40 M member-steps/s per core per stage).
- When the vehicle moves, the truth's RK4 (four Poisson evaluations with a square root each,
  plus the apparent accelerations) dominates the single run: ~4 M steps/s.
- Both chunk kernels are compiled with `parallel=True`: numba's parallel pipeline made the
  serial step loop 2.5-3x faster on one core, with bit-identical results."""


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="fewer repetitions")
    ap.add_argument("--out", default=str(ROOT / "docs" / "performance.md"))
    a = ap.parse_args(argv)
    repeat = 2 if a.quick else 5
    res = {"machine": machine()}
    for name, fn in [("twin", bench_twin), ("numpy", bench_numpy_ratio), ("batch", bench_batch),
                     ("linear", bench_linear), ("cli", bench_cli)]:
        print(f"measuring {name} ...", flush=True)
        res[name] = fn(repeat)
        print(json.dumps(res[name], indent=1))
    res["memory"] = bench_memory()
    print(res["memory"])
    scale = ROOT / "docs" / "scale-out.json"  # written by bench/dask_cluster.py (slow; run separately)
    if scale.exists():
        sj = json.loads(scale.read_text())
        res["dask"] = sj.get("speed_alternated") or sj.get("speed")
        res["dask_memory"] = sj.get("memory") or sj.get("memory_replay")
    write_doc(res, a.out)
    from inslab.io import write_json

    write_json(Path(a.out).with_suffix(".json"), res)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
