"""Benchmarks of the stochastic part (docs/stochastic.md, "Speed").

    python3 bench/bench_stochastic.py [--quick] [--batch-only] [--rounds N] [--threads N]
                                      [--base DIR] [--parts]

- covariance of 24 h parked with all 26 random constants and every noise state;
- covariance of 8 h of cruise with turns (with and without building the reference trajectory,
  which is one noise-free direct run of the ideal computer);
- the batch kernel (1000 members x 1 h at 0.1 s, rectangle scheme, all cores or --threads)
  without noise, with the gyros' ARW + bias instability (the 802M set: 3 normals per
  member-step), with every sensor's white noise and bias instability (5 normals) and with
  every channel (8 normals): interleaved rounds, the ratio to the noise-free rate as the
  median of the per-round ratios (wall and process CPU time; the spread as min/max), with the
  load average (/proc/loadavg) at the start and the end.

``--parts`` times the batch kernel's noise code alone, one thread, per noise set of the batch
figures: a block's fill of the normals (``noise.block_fill``), its first loop alone (the
SplitMix64 hashes) and the terms (``noise.block_terms``), with the kernel's block size as a
compile-time constant and the kernel's rows of the block buffer (as in the kernel, so that
the loops vectorise the same way);
interleaved rounds, the medians and min/max of the thread CPU time per pair of normals and per
member-step (where the time goes, without the step loop).

``--batch-only`` skips the covariance figures. ``--base DIR`` measures the batch kernel side
by side with another source tree (e.g. ``git archive HEAD | tar -x -C DIR``): every round
runs each tree in its own process (``PYTHONPATH=DIR/src``, its own numba cache), this tree
and the base alternately, and reports each tree's ratios and the base's time over this tree's
per noise set (its median over the rounds, per-round min/max).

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
    out.update(batch(quick, 3 if quick else 5))
    out.update(CPU)
    out["load_average"] = os.getloadavg()[0]
    print(json.dumps(out, indent=1))
    return out


#: the batch kernel's noise sets: name -> (settings, unit normals per member-step)
SETS = (("noise_free", NoiseSettings(), 0), ("arw_bias_instability", COMMON, 3),
        ("white_and_bias_instability", NO_RRW, 5), ("all_noise", NOISE, 8))


def batch_times(quick, rounds):
    """Wall and process CPU times [s] of the batch kernel for every noise set of :data:`SETS`,
    ``rounds`` interleaved rounds (each round runs the sets back to back, so that a change of
    the machine's load affects them alike): {"wall": {set: [s, ...]}, "cpu": ..., "steps": n}."""
    members, dur = (200, 600.0) if quick else (1000, 3600.0)
    sc = Scenario(run=RunSettings(dur, 0.1, 60.0))
    errs = monte_carlo_errors(SIGMAS, members, 1)
    keys = member_keys(1, members)
    for name, ns, _ in SETS:
        run_batch(sc.replace(noise=ns), errs[:16], noise_keys=keys[:16])   # compile
    wall = {n: [] for n, _, _ in SETS}
    cpu = {n: [] for n, _, _ in SETS}
    for _ in range(rounds):
        for name, ns, _ in SETS:
            s = sc.replace(noise=ns)
            t0, c0 = time.perf_counter(), time.process_time()
            run_batch(s, errs, noise_keys=keys)
            wall[name].append(time.perf_counter() - t0)
            cpu[name].append(time.process_time() - c0)
    return {"wall": wall, "cpu": cpu, "steps": members * int(round(dur / 0.1))}


def batch_figures(t):
    """The rates and the ratios to the noise-free rate of :func:`batch_times`' result."""
    out = {}
    steps = t["steps"]
    for name, _, _ in SETS:
        out[f"batch_{name}_member_steps_per_s"] = steps / min(t["wall"][name])
        out[f"batch_{name}_member_steps_per_cpu_s"] = steps / min(t["cpu"][name])
    for name, _, normals in SETS[1:]:
        rw = np.array(t["wall"]["noise_free"]) / np.array(t["wall"][name])
        rc = np.array(t["cpu"]["noise_free"]) / np.array(t["cpu"][name])
        out[f"batch_{name}_normals"] = normals
        out[f"batch_{name}_ratio"] = float(np.median(rw))
        out[f"batch_{name}_ratio_min_max"] = [float(rw.min()), float(rw.max())]
        out[f"batch_{name}_cpu_ratio"] = float(np.median(rc))
        out[f"batch_{name}_cpu_ratio_min_max"] = [float(rc.min()), float(rc.max())]
    return out


def loadavg():
    """The 1, 5 and 15 min load averages of /proc/loadavg (os.getloadavg elsewhere)."""
    try:
        with open("/proc/loadavg") as f:
            return [float(v) for v in f.read().split()[:3]]
    except OSError:
        return list(os.getloadavg())


def batch(quick, rounds):
    """The batch figures of this tree, in this process."""
    load0 = loadavg()
    out = batch_figures(batch_times(quick, rounds))
    out["batch_load_average_start_end"] = [load0, loadavg()]
    return out


def _fail(message):
    """A usage error: one line on stderr, exit code 2."""
    print(f"bench_stochastic: {message}", file=sys.stderr)
    sys.exit(2)


def _child(tree, quick, rounds, threads):
    """One process of :func:`side_by_side`: the batch times of the source tree ``tree``."""
    import subprocess

    env = dict(os.environ, PYTHONPATH=os.path.join(tree, "src"),
               NUMBA_CACHE_DIR=os.path.join(tree, ".numba-cache-bench"))
    cmd = [sys.executable, os.path.abspath(__file__), "--batch-child", "--rounds", str(rounds)]
    cmd += ["--quick"] if quick else []
    cmd += ["--threads", str(threads)] if threads else []
    res = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=1800, check=False)
    if res.returncode != 0:
        # not a usage error: the child's traceback, exit code 1
        sys.exit(f"bench_stochastic: the batch run of {tree} failed:\n{res.stderr[-2000:]}")
    return json.loads(res.stdout)


def side_by_side(base, quick, rounds, threads):
    """This tree and the source tree ``base`` in alternate processes, one round each per
    process (each process compiles or loads its own kernels first, outside the timing)."""
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    if not os.path.isfile(os.path.join(base, "src", "inslab", "__init__.py")):
        _fail(f"--base {base!r} is not a source tree of inslab (no src/inslab/__init__.py)")
    runs = {"this": [], "base": []}
    loads = []
    for _ in range(rounds):
        for name, tree in (("base", base), ("this", here)):
            loads.append(loadavg())
            runs[name].append(_child(tree, quick, 1, threads))
    loads.append(loadavg())
    out = {"base": os.path.abspath(base), "load_average_per_process": loads}
    merged = {}
    for name, rs in runs.items():
        t = {"wall": {n: [r["wall"][n][0] for r in rs] for n, _, _ in SETS},
             "cpu": {n: [r["cpu"][n][0] for r in rs] for n, _, _ in SETS}, "steps": rs[0]["steps"]}
        merged[name] = t
        out[name] = batch_figures(t)
        out[name]["times"] = t   # the per-round times, to pool several runs
    for n, _, normals in SETS:   # base time / this time per round: > 1 when this tree is faster
        for kind in ("wall", "cpu"):
            r = np.array(merged["base"][kind][n]) / np.array(merged["this"][kind][n])
            out[f"speedup_{n}_{kind}"] = float(np.median(r))
            out[f"speedup_{n}_{kind}_min_max"] = [float(r.min()), float(r.max())]
    return out


def parts(quick, rounds):
    """The noise code of the batch kernel alone (``--parts``): {set: {part: [median, min,
    max] ns}} per pair of normals (``*_ns_per_pair``) and per member-step
    (``*_ns_per_member_step``), thread CPU time, ``rounds`` interleaved rounds."""
    from numba import njit

    from inslab._kernels import members as K
    from inslab.noise import BLOCK_STEPS, block_fill, block_setup, block_terms, block_work, groups_on, pack, pair_range
    from inslab.noise.blocked import block_hashes

    # the kernel's block size and rows of its block buffer (members._block_noise): globals of
    # the functions below, so constants when compiling, as in the kernel
    B = K.BLOCK
    r_s, r_c = K._NS, K._NC
    r_d = K._NE + K.ER_DRIFT * BLOCK_STEPS
    r_b = K._NE + K.ER_BIAS * BLOCK_STEPS

    @njit
    def fill(Z, D, HI, LO, WA, WB, p0, reps):
        for _ in range(reps):
            block_fill(Z, D, HI, LO, WA, WB, p0, B)

    @njit
    def hashes(Z, D, HI, LO, reps):   # block_fill's first loop
        for _ in range(reps):
            block_hashes(Z, D, HI, LO)

    @njit
    def terms(p, WA, WB, xb, reps, gyro, rrw, accel):
        for _ in range(reps):
            block_terms(p, WA, WB, xb, B, BLOCK_STEPS, r_s, r_c, r_d, r_b, gyro, rrw, accel)

    reps = 2000 if quick else 20000
    steps = reps * BLOCK_STEPS * B
    keys = member_keys(1, B)
    kk = np.concatenate([keys[:, 0], keys[:, 1]])
    jobs = []
    for name, ns, _ in SETS[1:]:
        p = pack(ns, 0.1)
        p0, npr = pair_range(p)
        gyro, rrw, accel = groups_on(p)
        Z, D, HI, LO, WA, WB = block_work(npr, B)
        block_setup(kk, B, p0, npr, 0, Z, D)
        xb = np.zeros(K._NW * B)
        pairs = steps * npr
        jobs += [(name, "fill", pairs, lambda r, a=(Z, D, HI, LO, WA, WB, p0): fill(*a, r)),
                 (name, "hash", pairs, lambda r, a=(Z, D, HI, LO): hashes(*a, r)),
                 (name, "terms", 0, lambda r, a=(p, WA, WB, xb), g=(gyro, rrw, accel): terms(*a, r, *g))]
    for job in jobs:
        job[3](1)   # compile
    t = {(name, part): [] for name, part, _, _ in jobs}
    for _ in range(rounds):
        for name, part, _, f in jobs:
            c0 = time.thread_time()
            f(reps)
            t[name, part].append((time.thread_time() - c0) * 1e9)
    out = {"block": B, "reps": reps}
    for name, part, pairs, _ in jobs:
        v = np.array(t[name, part])
        o = out.setdefault(name, {})
        for unit, n in (("pair", pairs), ("member_step", steps)):
            if n:
                o[f"{part}_ns_per_{unit}"] = [float(np.median(v)) / n, float(v.min()) / n, float(v.max()) / n]
    return out


def _options(argv):
    """The command line: flags and the values of --rounds, --threads, --base."""
    opts = {"quick": "--quick" in argv, "batch_only": "--batch-only" in argv, "child": "--batch-child" in argv,
            "parts": "--parts" in argv,
            "rounds": None, "threads": 0, "base": None}
    for key, conv in (("rounds", int), ("threads", int), ("base", str)):
        flag = "--" + key
        if flag in argv:
            i = argv.index(flag)
            if i + 1 >= len(argv):
                _fail(f"{flag} needs a value")
            try:
                opts[key] = conv(argv[i + 1])
            except ValueError:
                _fail(f"{flag} takes {'a directory' if conv is str else 'an integer'}, not {argv[i + 1]!r}")
    return opts


if __name__ == "__main__":
    o = _options(sys.argv[1:])
    if o["threads"]:
        import numba

        numba.set_num_threads(o["threads"])
    rounds = o["rounds"] or (3 if o["quick"] else 5)
    if o["parts"]:
        load0 = loadavg()
        res = parts(o["quick"], rounds)
        res["load_average_start_end"] = [load0, loadavg()]
        print(json.dumps(res, indent=1))
    elif o["child"]:
        print(json.dumps(batch_times(o["quick"], rounds)))
    elif o["base"]:
        print(json.dumps(side_by_side(o["base"], o["quick"], rounds, o["threads"]), indent=1))
    elif o["batch_only"]:
        print(json.dumps(batch(o["quick"], rounds), indent=1))
    else:
        main(o["quick"])
