"""The benchmark suite: measures the figures of docs/performance.md and rewrites it.

Run: python3 bench/run.py [--quick] [--base REF]

Every figure is the median of several runs. Ratios are measured in one run of this script
on one machine, from interleaved repetitions (A, B, A, B, ...), so that a load that comes
and goes (the machine may be shared) affects both sides alike; the spread of the per-round
ratios is reported as the noise. The comparison with an earlier version (``--base``, a git
revision) runs that version's code from a ``git archive`` copy in a subprocess, with its own
numba cache. Speed is measured here, never in the unit tests.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "bench"))
import startup  # noqa: E402  (bench/startup.py: the start-up figures and their lines of the page)
#: the version the speed-ups are measured against (before the kernel rework of issue 14)
DEFAULT_BASE = "946ad9d"
#: the version the start-up figures are compared with (before issue 26: bench/startup.py)
STARTUP_BASE = "5866e70"
#: the version the alignment batch is compared with (before issue 26's right-hand-side change)
ALIGNMENT_BASE = "d4ed89c"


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

# -- interleaved A/B measurements in subprocesses --------------------------------------------
PROBE = r"""
import json, sys, time
import numba
from inslab.scenario import Leg, Motion, RunSettings, Scenario
from inslab.simulation import run_direct
what, reps = sys.argv[1], int(sys.argv[2])
numba.set_num_threads(1)
legs = (Leg(1800.0), Leg(600.0, turn=1.5708), Leg(1800.0), Leg(600.0, turn=-1.5708), Leg(2400.0))
cruise = Scenario(run=RunSettings(7200.0, 0.01, 10.0), motion=Motion("legs", legs=legs, initial_speed=250.0))
parked = Scenario(run=RunSettings(86400.0, 0.01, 10.0))
if what == "batch":
    from inslab.batch import monte_carlo_errors
    from inslab.errors import ErrorFactors
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    sig = ErrorFactors(gyro_drift=(1e-8, 1e-8, 1e-8), accel_bias=(1e-3, 1e-3), tilt=(3e-4, 3e-4))
    errs = monte_carlo_errors(sig, 1000, seed=1)
    sc = Scenario(run=RunSettings(3600.0, 0.1, 10.0))
    run_direct(Scenario(run=RunSettings(10.0, 0.1, 10.0)), errs[:16])
    fn = lambda: run_direct(sc, errs)
elif what in ("batch_noise", "batch_rk4", "geo", "exact"):
    # the other kernels (bench/run.py --kernels): the blocked kernel with noise, the RK4 member
    # kernel, the geographic kernel, the exact platform's member kernel
    from dataclasses import replace
    from inslab.batch import monte_carlo_errors
    from inslab.errors import ErrorFactors
    from inslab.scenario import ComputerModel, NoiseSettings, SystemSettings
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    sig = ErrorFactors(gyro_drift=(1e-8, 1e-8, 1e-8), accel_bias=(1e-3, 1e-3), tilt=(3e-4, 3e-4))
    n, dur = {"batch_noise": (1000, 3600.0), "batch_rk4": (1000, 600.0), "geo": (64, 3600.0),
              "exact": (1000, 600.0)}[what]
    errs = monte_carlo_errors(sig, n, seed=1)
    sc = Scenario(run=RunSettings(dur, 0.1, 10.0))
    if what == "batch_noise":
        sc = replace(sc, noise=NoiseSettings(gyro_arw=(1.7e-6,) * 3, accel_vrw=(1e-4, 1e-4), seed=1))
    if what in ("batch_rk4", "exact"):
        sc = replace(sc, run=replace(sc.run, integrator="rk4"))
    if what == "exact":
        sc = replace(sc, model=ComputerModel(platform="exact"))
    if what == "geo":
        sc = replace(sc, system=SystemSettings("geographic"))
    run_direct(replace(sc, run=replace(sc.run, duration=10.0)), errs[:16])
    fn = lambda: run_direct(sc, errs)
else:
    sc = {"parked": parked, "cruise": cruise}[what]
    run_direct(Scenario(run=RunSettings(10.0, 0.01, 10.0), motion=sc.motion), parallel=False)
    fn = lambda: run_direct(sc, parallel=False)
out = []
for _ in range(reps):
    t = time.perf_counter()
    fn()
    out.append(time.perf_counter() - t)
print(json.dumps(out))
"""


def probe(src: Path, what: str, reps: int, cache: Path) -> list[float]:
    """Times [s] of ``reps`` runs of figure ``what`` with the package in ``src`` (fresh process)."""
    env = dict(os.environ, PYTHONPATH=str(src), NUMBA_CACHE_DIR=str(cache), MPLBACKEND="Agg")
    p = subprocess.run([sys.executable, "-c", PROBE, what, str(reps)], env=env, check=True,
                       capture_output=True, text=True)
    return json.loads(p.stdout.strip().splitlines()[-1])


#: the per-round noise and the base version's tree: written once, in bench/startup.py
spread, base_tree = startup.spread, startup.base_tree


def interleaved(base: Path, cur: Path, what: str, rounds: int, tmp: Path) -> dict:
    """Figure ``what`` of the trees ``base`` and ``cur``: both numba caches warmed, then
    ``rounds`` interleaved rounds (base, this, base, this, ...) of the median of 2 runs each."""
    for src, name in ((base, "b"), (cur, "c")):  # warm both numba caches
        probe(src, what, 1, tmp / f"cache-{name}")
    tb, tc = [], []
    for _ in range(rounds):
        tb.append(statistics.median(probe(base, what, 2, tmp / "cache-b")))
        tc.append(statistics.median(probe(cur, what, 2, tmp / "cache-c")))
    ratios = [b / c for b, c in zip(tb, tc)]
    return {"base_s": statistics.median(tb), "this_s": statistics.median(tc),
            "speedup": statistics.median(tb) / statistics.median(tc), "round_speedups": ratios,
            "noise": spread(ratios)}


def bench_against_base(ref: str, rounds: int):
    """Single run (24 h parked at 0.01 s, one core) and batch, this tree vs ``ref``, interleaved."""
    out = {"base": ref}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        base = base_tree(ref, tmp)
        for what in ("parked", "batch"):
            out[what] = interleaved(base, ROOT / "src", what, rounds, tmp)
    return out


#: the figures of ``--kernels``: (name, kernel measured, member-steps of one run)
KERNEL_FIGURES = (("parked", "twin_chunk_rect (1 member, 24 h at 0.01 s, one core)", 8.64e6),
                  ("cruise", "twin_chunk_rect (1 member, 2 h with turns at 0.01 s, one core)", 7.2e5),
                  ("batch", "members_chunk_rect (1000 members, 1 h at 0.1 s)", 3.6e7),
                  ("batch_noise", "members_chunk_rect with noise (1000 members, 1 h)", 3.6e7),
                  ("batch_rk4", "shared_chunk + members_chunk, RK4 (1000 members, 600 s)", 6.0e6),
                  ("exact", "shared_chunk + exact_members_chunk, RK4 (1000 members, 600 s)", 6.0e6),
                  ("geo", "geo_chunk (64 members, 1 h at 0.1 s)", 2.304e6))


def bench_kernels(ref: str, rounds: int, figures=None):
    """Every direct-simulation kernel, this tree vs ``ref`` (a git revision), interleaved rounds
    (base, this, base, this, ...), each side in its own processes and numba cache, the
    ahead-of-time module off (INSLAB_NO_AOT: the JIT code of both trees)."""
    out = {"base": ref, "rounds": rounds, "load_before": " ".join(f"{x:.2f}" for x in os.getloadavg())}
    figs = [f for f in KERNEL_FIGURES if figures is None or f[0] in figures]
    os.environ["INSLAB_NO_AOT"] = "1"
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        base = base_tree(ref, tmp)
        for what, label, steps in figs:
            r = interleaved(base, ROOT / "src", what, rounds, tmp)
            out[what] = {"kernel": label, **r, "base_steps_per_s": steps / r["base_s"],
                         "this_steps_per_s": steps / r["this_s"]}
            print(f"{what}: {json.dumps(out[what])}", flush=True)
    out["load_after"] = " ".join(f"{x:.2f}" for x in os.getloadavg())
    return out


def kernels_table(res) -> list[str]:
    """Markdown table of :func:`bench_kernels`: member-steps/s of both trees and their ratio."""
    lines = ["| kernel | before (M member-steps/s) | after | after / before | per-round spread |",
             "|---|---:|---:|---:|---:|"]
    for what, _, _ in KERNEL_FIGURES:
        r = res.get(what)
        if r:
            lines.append(f"| {r['kernel']} | {r['base_steps_per_s'] / 1e6:.2f} | {r['this_steps_per_s'] / 1e6:.2f} | "
                         f"{r['speedup']:.3f} | {100 * r['noise']:.0f} % |")
    return lines


def bench_moving(rounds):
    """Cruise with turns vs parked at tau = 0.01 s on one core: steps/s of each, interleaved."""
    with tempfile.TemporaryDirectory() as tmp:
        cache = Path(tmp) / "cache"
        src = ROOT / "src"
        probe(src, "parked", 1, cache)
        probe(src, "cruise", 1, cache)
        tp, tc, ratios = [], [], []
        for _ in range(rounds):
            p = statistics.median(probe(src, "parked", 2, cache))
            c = statistics.median(probe(src, "cruise", 3, cache))
            tp.append(p)
            tc.append(c)
            ratios.append((7.2e5 / c) / (8.64e6 / p))
    p, c = statistics.median(tp), statistics.median(tc)
    return {"parked_steps_per_s": 8.64e6 / p, "cruise_steps_per_s": 7.2e5 / c,
            "ratio": (7.2e5 / c) / (8.64e6 / p), "round_ratios": ratios, "noise": spread(ratios)}


def bench_startup(ref, rounds):
    """Cold and warm `inslab demo` and a cached `inslab run`, this tree and version ``ref``
    side by side (bench/startup.py)."""
    return startup.measure(base=ref or None, rounds=rounds, jit_rounds=min(rounds, 3))


def bench_alignment(rounds):
    """The alignment batch (bench/alignment.py): 1000 members through the 25 min double
    gyrocompassing, exact model, all cores, this tree (whole run_members call; its kernel time too)."""
    sys.path.insert(0, str(ROOT / "bench"))
    import alignment as bench_al

    res = bench_al.measure(base=ALIGNMENT_BASE, rounds=rounds, members=(1000,), base_members=(1000,),
                           models=("exact",), noises=(False,), verbose=False)
    this, base = res["this"][0], (res.get("base") or [None])[0]
    ratios = ([b / t for t, b in zip(this["round_totals_s"], base["round_totals_s"])] if base else [])
    return dict(this, load_before=res["load_before"], load_after=res["load_after"], base_ref=ALIGNMENT_BASE,
                base_member_steps_per_s=base["member_steps_per_s"] if base else None,
                speedup=(base["total_s"] / this["total_s"]) if base else None,
                noise=(spread(ratios) if ratios else None))


TARGETS = [
    ("cold `inslab demo` (empty numba cache) / warm `inslab demo`", "startup_this", "ratio", "<=", 1.5, "ratio"),
    ("the same, CPU time (user + system)", "startup_this_cpu", "ratio", "<=", 1.5, "ratio"),
    ("cached `inslab run` of the default scenario", "startup_run_this", "run_s", "<=", 1.5, "s"),
    ("the same, CPU time (user + system)", "startup_run_this", "run_cpu_s", "<=", 1.5, "s"),
    ("cached `inslab run`: speed-up over the previous version", "startup_run", "speedup", ">=", 1.0, "ratio"),
    ("the same, CPU time", "startup_run_cpu", "speedup", ">=", 1.0, "ratio"),
    ("warm `inslab demo`: speed-up over the previous version", "startup_warm", "speedup", ">=", 1.0, "ratio"),
    ("cold `inslab demo`: speed-up over the previous version", "startup_cold", "speedup", ">=", 1.0, "ratio"),
    ("cruise with turns / parked, steps/s at tau = 0.01 s, one core", "moving", "ratio", ">=", 0.5, "ratio"),
    ("24 h parked at tau = 0.01 s, one core: speed-up over the base version", "base_parked", "speedup", ">=", 1.5,
     "ratio"),
    ("batch 1000 members x 1 h: speed-up over the base version", "base_batch", "speedup", ">=", 1.0, "ratio"),
    ("twin direct, parked, one core", "twin", "parked_steps_per_s", ">=", 30e6, "steps/s"),
    ("24 h at tau = 0.01 s, one core", "twin", "parked_24h_tau0.01_s", "<=", 0.3, "s"),
    ("kernel / NumPy twin", "numpy", "ratio", ">=", 300.0, "x"),
    ("batched, 1000 members x 1 h at 0.1 s, all cores", "batch", "member_steps_per_s", ">=", 150e6, "member-steps/s"),
    ("alignment batch, 1000 members x 25 min double gyrocompassing at 0.1 s, exact model, all cores", "alignment",
     "member_steps_per_s", ">=", 100e6, "member-steps/s"),
    ("alignment batch: speed-up over the previous version", "alignment", "speedup", ">=", 1.0, "ratio"),
    ("24 h parked linear solution", "linear", "parked_24h_s", "<=", 0.020, "s"),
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
    if unit == "ratio":
        return f"{v:.2f}"
    return f"{v:.0f} {unit}"


def _noise(res, sec):
    n = (res.get(sec) or {}).get("noise")
    return "" if n is None else f"±{50 * n:.0f} %"


def write_doc(res, path):
    m = res["machine"]
    lines = ["# Performance", "",
             "Measured by `python3 bench/run.py` (medians of several runs; each ratio from interleaved "
             "repetitions in one run of the script; noise = half the spread (max - min) of the "
             "per-round ratios, relative to their median).", "",
             f"Machine: {m['cpu']}, {m['cores']} cores; Python {m['python']}, NumPy {m['numpy']}, "
             f"numba {m['numba']}; {m['platform']}. Load while measuring (1, 5, 15 min load averages): "
             f"{m.get('load', 'n/a')} at the start" + (f", {m['load_end']} at the end" if m.get("load_end") else "")
             + ".", "",
             ]
    try:
        load1 = float(str(m.get("load", "")).split()[0])
    except (ValueError, IndexError):
        load1 = 0.0
    if load1 > (m.get("cores") or 1):
        which = "the figures of this run are" if res.get("partial") else "the absolute figures are"
        lines += [f"The machine was shared and loaded (load {load1:.0f} on {m['cores']} cores) while measuring: "
                  f"{which} slower than on an idle machine and not comparable with their "
                  "targets (see the git history of this page for the figures of an idle machine); the ratios, "
                  "measured interleaved (both sides in the same rounds), are, and a CPU time (user + system) "
                  "is closer to what an idle machine's wall clock shows than the wall-clock time.", ""]
    part = res.get("partial")
    if part:
        pm = m.get("previous") or {}
        where = (f", on {pm['cpu']}, {pm.get('cores')} cores" if pm.get("cpu") and pm.get("cpu") != m["cpu"] else "")
        lines += [f"This run of the script measured only {', '.join(part['measured'])} (load {part['load']}); the "
                  f"other figures are those of the previous run (load {part['previous_load']}{where}).", ""]
    lines += ["| figure | measured | noise | target | met |", "|---|---:|---:|---:|:---:|"]
    res = {**res, **startup.sections(res)}
    for label, sec, key, op, target, unit in TARGETS:
        v = (res.get(sec) or {}).get(key)
        if v is None:
            lines.append(f"| {label} | not measured | | {op} {fmt(target, unit)} | — |")
            continue
        ok = v >= target if op == ">=" else v <= target
        lines.append(f"| {label} | {fmt(v, unit)} | {_noise(res, sec)} | {op} {fmt(target, unit)} | "
                     f"{'yes' if ok else 'no'} |")
    lines += ["", "Other figures:", ""]
    t = res.get("twin")
    if t:
        lines.append(f"- cruise with turns, 2 h at 0.01 s, one core: {fmt(t['cruise_2h_tau0.01_s'], 's')} "
                     f"({fmt(t['cruise_steps_per_s'], 'steps/s')}).")
    mv = res.get("moving")
    if mv:
        lines.append(f"- interleaved: parked {fmt(mv['parked_steps_per_s'], 'steps/s')}, cruise "
                     f"{fmt(mv['cruise_steps_per_s'], 'steps/s')}.")
    for what, label in (("base_parked", "24 h parked at 0.01 s, one core"), ("base_batch", "batch 1000 x 1 h")):
        b = res.get(what)
        if b:
            lines.append(f"- {label}: {fmt(b['this_s'], 's')} here, {fmt(b['base_s'], 's')} with the base "
                         f"version ({res['base_ref']}), run side by side.")
    if (res.get("startup") or {}).get("this"):
        lines += startup.other_figures(res["startup"], fmt)
    if res.get("numpy"):
        lines.append(f"- NumPy twin: {fmt(res['numpy']['numpy_steps_per_s'], 'steps/s')}; kernel on the same "
                     f"scenario {fmt(res['numpy']['kernel_steps_per_s'], 'steps/s')}.")
    if res.get("batch"):
        lines.append(f"- batch with the output columns computed: {fmt(res['batch']['with_output_columns_s'], 's')}.")
    if res.get("linear"):
        lines.append(f"- linear error equations, 2 h cruise: {fmt(res['linear']['cruise_2h_s'], 's')}.")
    lines += ["", "## What bounds the figures", "", NOTES, ""]
    lines += kept_sections(path)
    from inslab.io import write_text

    write_text(path, "\n".join(lines))


#: the sections of docs/performance.md this script writes; the others (written by
#: bench/dask_cluster.py, bench/lab.py, bench/bench_stochastic.py or by hand) are kept as they are
OWN_SECTIONS = ("What bounds the figures",)


def kept_sections(path) -> list[str]:
    """The lines of every ``## `` section of the existing page that this script does not write."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        return []
    out, keep = [], False
    for line in text.splitlines():
        if line.startswith("## "):
            keep = line[3:].strip() not in OWN_SECTIONS
        if keep:
            out.append(line)
    return out + ([""] if out and out[-1] != "" else [])


NOTES = """\
- **Single run** (`twin_chunk_rect`, the rectangle scheme's one-member kernel; `twin_chunk`
  for the other schemes): truth, ideal computer and real computer + platform advance in one
  loop, both computers' states in registers. The step is latency-bound: each step needs the
  previous one, and the chain u31 -> R_E -> rates -> Poisson -> u31 sets its length. R_E and
  1/R_E are updated by Newton steps from the previous step's values (no square root or
  division on the chain; `geodesy.earth_radius_newton`), the rates are factored
  (`geodesy.trihedron_rates`), -W + g' is expanded, rho_zeta = 0 is not computed, the gain
  factors are held as 1 + k, and the chain's multiply-adds are explicit fused multiply-adds.
  What is left is ~25 dependent floating-point operations per step plus the ~150 operations
  of the two right-hand sides that the out-of-order core overlaps with them.
- **Moving vehicle**: the truth is integrated by RK4 on its own grid (4 steps of <= 0.5 s
  and <= 0.01 rad of turn per truth step) and its signals (apparent accelerations, h, hdot)
  are interpolated to the computers' steps by the degree-4 polynomial through the 5 nodes
  (`truth_macro`, `truth_interp`): per computer step the truth costs ~20 multiply-adds off
  the computers' chain instead of a full RK4 with 4 square roots, 4 divisions and up to 4
  sine/cosine pairs. The remaining gap to the parked rate is the interpolation and the
  truth steps (one per 200 computer steps at 0.01 s).
- **Cold start**: compiling the kernels of a single run costs several seconds with numba
  (LLVM optimisation of the whole step loop), and calling any JIT kernel, even one loaded from
  numba's cache, first sets up numba's compiler (~150 modules, ~0.5 s). `pip install .`
  compiles every kernel a default run calls ahead of time into one extension module (numba
  `pycc`, this CPU; `inslab._kernels.aot.AOT_KERNELS`: the rectangle step loop
  `twin_chunk_rect` and, for one member, the error columns `error_columns`; `setup.py`'s
  `build_py` hook, in the build tree; `python -m inslab._kernels.aot` in a source checkout):
  with it a first `inslab demo` compiles nothing and never starts numba's compiler, so cold and
  warm take the same time (`tests/test_kernel_aot.py` runs `inslab demo` and `inslab run` on an
  empty numba cache and checks that nothing is written there). The module is used only when its
  stamp (kernel sources, Python, numba and NumPy versions, host CPU) matches the installed
  package at run time: if pip's isolated build environment got another numba or NumPy than the
  installed ones, or the wheel moved to another CPU, the JIT kernels run. Without it the CLI
  says so on one line, with the expected time (of an idle machine: under load it takes longer).
- **Start-up** (issue 26): a command imports only what it uses. `import inslab.cli` imports
  no NumPy; `inslab run` imports no SciPy subpackage (the exact platform's rotations import
  `scipy.spatial` when they are computed), no Dask, babel or uncertainties (pint probes for
  them at import: `inslab._pint` imports pint with them hidden), and matplotlib only to draw
  its plots (`tests/test_startup.py`). pint's registry is built from a disk cache of its parsed
  definitions (~0.2 s -> ~0.03 s; `INSLAB_UNIT_CACHE`, in the user's cache folder by default;
  a broken cache falls back to parsing). What is left of a warm `inslab run` is the import of
  numba (its decorators: the kernel modules are imported even when the compiled module runs
  them), matplotlib, pint, pydantic, typer and rich, and drawing the three plots (about 0.5 s
  on an idle machine, a third of it the constrained layout's extra pass). The console script
  draws those plots in a second process (`inslab/plot_worker.py`): `inslab run` and `inslab
  demo` fork it first thing, it imports matplotlib while the first process loads the scenario,
  imports the kernels and runs, then it draws the three figures while the first writes the CSV
  and JSON files (on two cores the two overlap: the wall-clock time falls, the CPU time does
  not). The figures are the same bytes as drawn in one process (`tests/test_plot_worker.py`);
  a child that dies, fails or does not answer within 120 s makes the first process draw them
  itself, and it is stopped and reaped before the staged output folder is moved into place or
  removed. It needs `os.fork` and two CPUs; `INSLAB_PLOT_PROCESS=off` keeps one process. The
  start-up figures are measured with Python's bytecode cached (in a temporary `PYTHONPYCACHEPREFIX`), as in an
  installed package; the machine sets `PYTHONDONTWRITEBYTECODE`, which would add the
  compilation of every inslab module to each run, on both sides alike.
- **Batch**: the truth and the ideal solution once per step (`shared_chunk`), then the
  members (`members_chunk_rect`) in blocks of 8, each block's states, factors and Newton
  pairs in one flat structure-of-arrays buffer: LLVM vectorises the loop over the block's
  members (4 members per AVX2 instruction, 8 with 512-bit vectors: "Vector width"). Throughput-bound; members equal single runs bit
  for bit (the same operations, explicit fused multiply-adds in both).
- Schemes other than the rectangle use the generic per-member kernel (`members_chunk`)."""


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="fewer repetitions")
    ap.add_argument("--base", default=DEFAULT_BASE, help="git revision to compare the speed-ups with")
    ap.add_argument("--out", default=str(ROOT / "docs" / "performance.md"))
    ap.add_argument("--from-json", help="only rewrite --out from the figures of this performance.json")
    ap.add_argument("--kernels", nargs="*", metavar="FIGURE",
                    help="only the direct-simulation kernels against --base (all, or the FIGUREs named: "
                         + ", ".join(f[0] for f in KERNEL_FIGURES) + "); prints a table, writes nothing")
    ap.add_argument("--rounds", type=int, help="interleaved rounds (default 3 with --quick, else 5)")
    ap.add_argument("--startup-base", default=STARTUP_BASE,
                    help="git revision the start-up figures are compared with ('' for none; bench/startup.py)")
    ap.add_argument("--only", nargs="+", metavar="FIGURE",
                    help="measure only these sections (startup, moving, base, twin, numpy, batch, alignment, "
                         "linear, memory); the other figures are kept from the previous run's JSON")
    a = ap.parse_args(argv)
    if a.kernels is not None:
        bad = sorted(set(a.kernels) - {f[0] for f in KERNEL_FIGURES})
        if bad:
            ap.error(f"--kernels: unknown figure(s) {', '.join(bad)}; expected some of "
                     + ", ".join(f[0] for f in KERNEL_FIGURES))
        res = bench_kernels(a.base, a.rounds or (3 if a.quick else 5), a.kernels or None)
        print("\n".join(kernels_table(res)))
        print(f"load average (1, 5, 15 min): before {res['load_before']}, after {res['load_after']}")
        return
    if a.from_json:
        write_doc(json.loads(Path(a.from_json).read_text()), a.out)
        print(f"wrote {a.out}")
        return
    repeat = 2 if a.quick else 5
    rounds = a.rounds or (3 if a.quick else 5)
    os.environ["PYTHONPATH"] = str(ROOT / "src")  # every subprocess runs this tree's code
    res = {"machine": machine(), "base_ref": a.base}
    try:
        res["machine"]["load"] = " ".join(f"{x:.1f}" for x in os.getloadavg())
    except OSError:
        pass
    steps = {"startup": lambda: bench_startup(a.startup_base, rounds), "moving": lambda: bench_moving(rounds),
             "base": lambda: bench_against_base(a.base, rounds), "twin": lambda: bench_twin(repeat),
             "numpy": lambda: bench_numpy_ratio(repeat), "batch": lambda: bench_batch(repeat),
             "alignment": lambda: bench_alignment(rounds),
             "linear": lambda: bench_linear(repeat), "memory": bench_memory}
    if a.only:
        bad = sorted(set(a.only) - set(steps))
        if bad:
            ap.error(f"--only: unknown figure(s) {', '.join(bad)}; expected some of {', '.join(steps)}")
        prev_path = Path(a.out).with_suffix(".json")
        try:
            prev = json.loads(prev_path.read_text())
        except (OSError, ValueError):
            ap.error(f"--only: {prev_path} (the previous run's figures) is missing or not JSON; run without --only")
        pm = prev.get("machine", {})
        pm = pm.get("previous", pm) if prev.get("partial") else pm  # the run the kept figures come from
        res = {**prev, "machine": dict(res["machine"], previous=pm),
               "partial": {"measured": list(a.only), "load": res["machine"].get("load", "n/a"),
                           "previous_load": pm.get("load", "n/a")}}
    for name, fn in steps.items():
        if a.only and name not in a.only:
            continue
        print(f"measuring {name} ...", flush=True)
        res[name] = fn()
        print(json.dumps(res[name], indent=1), flush=True)
    if "base" in res:
        res["base_parked"] = res["base"]["parked"]
        res["base_batch"] = res["base"]["batch"]
    for old in ("cold", "cli"):  # the start-up figures of the versions before bench/startup.py
        res.pop(old, None)
    scale = ROOT / "docs" / "scale-out.json"  # written by bench/dask_cluster.py (slow; run separately)
    if scale.exists():
        sj = json.loads(scale.read_text())
        res["dask"] = sj.get("speed_alternated") or sj.get("speed")
        res["dask_memory"] = sj.get("memory") or sj.get("memory_replay")
    with contextlib.suppress(OSError):
        res["machine"]["load_end"] = " ".join(f"{x:.1f}" for x in os.getloadavg())
    write_doc(res, a.out)
    from inslab.io import write_json

    write_json(Path(a.out).with_suffix(".json"), res)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
