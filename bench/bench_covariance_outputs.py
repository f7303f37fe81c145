"""Covariance per output (docs/performance.md, "Covariance analysis"): the covariance of 24 h
parked with the 26 random constants and every noise state, output every 10 s (8641 outputs)
and every 60 s, against a plain 24 h simulate at 0.1 s in the same process; and 8 h of
cruise with eight 90° turns (the moving, RK4 method) at 10 s and 60 s outputs.

    python3 bench/bench_covariance_outputs.py [--rounds N] [--base SRC_DIR]

Each version runs in a worker process of its own (``--base``: a second worker with
PYTHONPATH=SRC_DIR, e.g. the previous version unpacked by ``git archive HEAD | tar -x -C
/tmp/cbase``: ``--base /tmp/cbase/src``), warmed up (numba compiled) before the first round;
the rounds are interleaved (one round of each worker in turn), so a change of the machine's
load hits both alike. A round times each case once (wall and process CPU time). Prints one
JSON object: per worker and case the median and minimum over the rounds, the median of the
per-round ratios covariance / simulate and, with ``--base``, base / current; the load average
(/proc/loadavg) at the start and the end. Single-threaded BLAS and numba.
"""
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import select  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

#: the longest a worker may take to start (numba compiles) or to answer a round [s]
START_TIMEOUT_S = 900.0
ROUND_TIMEOUT_S = 300.0
CASES = ("simulate_24h_0.1s", "covariance_parked_24h_out10s", "covariance_parked_24h_out60s",
         "covariance_cruise_8h_out10s", "covariance_cruise_8h_out60s")


def _work():
    """The worker: build the cases, run each once (compile), then answer 'round' lines."""
    from inslab import simulate
    from inslab.errormodel.covariance import covariance
    from inslab.scenario import NoiseSettings, RunSettings, Scenario

    from bench_stochastic import NOISE as noise, SIGMAS as sigmas, cruise_8h   # the same cases (bench/)

    parked = Scenario(run=RunSettings(24 * 3600.0, 0.1, 10.0), noise=noise)
    cruise = cruise_8h().replace(run=RunSettings(8 * 3600.0, 0.1, 10.0))
    plain = parked.replace(noise=NoiseSettings())
    runs = {
        "simulate_24h_0.1s": lambda: simulate(plain),
        "covariance_parked_24h_out10s": lambda: covariance(parked, sigmas),
        "covariance_parked_24h_out60s": lambda: covariance(parked.replace(run=RunSettings(24 * 3600.0, 0.1, 60.0)),
                                                           sigmas),
        "covariance_cruise_8h_out10s": lambda: covariance(cruise, sigmas),
        "covariance_cruise_8h_out60s": lambda: covariance(cruise.replace(run=RunSettings(8 * 3600.0, 0.1, 60.0)),
                                                          sigmas),
    }
    n_out = {"covariance_parked_24h_out10s": covariance(parked, sigmas).t_s.size}
    for f in runs.values():
        f()
    print(json.dumps({"ready": True, "n_out": n_out}), flush=True)
    for line in sys.stdin:
        if line.strip() != "round":
            break
        out = {}
        for name in CASES:
            t0, c0 = time.perf_counter(), time.process_time()
            runs[name]()
            out[name] = (time.perf_counter() - t0, time.process_time() - c0)
        print(json.dumps(out), flush=True)


def _read(proc, timeout):
    """One JSON line from a worker within ``timeout`` seconds (else the worker is stopped)."""
    r, _, _ = select.select([proc.stdout], [], [], timeout)
    if not r:
        proc.kill()
        raise SystemExit(f"bench: a worker did not answer within {timeout:g} s")
    line = proc.stdout.readline()
    if not line:
        raise SystemExit(f"bench: a worker ended early (exit code {proc.wait(timeout=10)})")
    return json.loads(line)


def _start(src=None):
    env = dict(os.environ)
    if src is not None:
        env["PYTHONPATH"] = src + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    proc = subprocess.Popen([sys.executable, __file__, "--worker"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            text=True, env=env)
    return proc, _read(proc, START_TIMEOUT_S)


def _load():
    with open("/proc/loadavg") as f:
        return f.read().split()[:3]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--base", default=None, help="src folder of the version to compare with")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.worker:
        return _work()
    load0 = _load()
    workers = {"current": _start()}
    if a.base:
        workers["base"] = _start(a.base)
    times = {w: {c: [] for c in CASES} for w in workers}
    for _ in range(a.rounds):
        for w, (proc, _) in workers.items():
            proc.stdin.write("round\n")
            proc.stdin.flush()
            got = _read(proc, ROUND_TIMEOUT_S)
            for c in CASES:
                times[w][c].append(got[c])
    for proc, _ in workers.values():
        proc.stdin.write("quit\n")
        proc.stdin.flush()
        proc.wait(timeout=60)
    out = {"rounds": a.rounds, "load_start": load0, "load_end": _load(),
           "n_out": workers["current"][1]["n_out"]}
    for w in workers:
        res = {}
        for c in CASES:
            wall = [t for t, _ in times[w][c]]
            cpu = [t for _, t in times[w][c]]
            res[c] = {"median_ms": 1e3 * statistics.median(wall), "min_ms": 1e3 * min(wall),
                      "cpu_median_ms": 1e3 * statistics.median(cpu)}
        sim = [t for t, _ in times[w]["simulate_24h_0.1s"]]
        par = [t for t, _ in times[w]["covariance_parked_24h_out10s"]]
        res["parked_over_simulate"] = statistics.median(p / s for p, s in zip(par, sim))
        res["parked_over_simulate_range"] = [min(p / s for p, s in zip(par, sim)),
                                             max(p / s for p, s in zip(par, sim))]
        out[w] = res
    if "base" in workers:
        out["base_over_current"] = {
            c: statistics.median(b[0] / n[0] for b, n in zip(times["base"][c], times["current"][c])) for c in CASES}
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
