"""Speed of the alignment batch: member-steps per second of ``inslab.alignment.run.run_members``
through the 25 min double gyrocompassing (15 000 steps of 0.1 s) for 1, 1000 and 10 000 members,
exact and small-angle models, without and with the noise (the 802M gyro set: ARW 0.0059
deg/sqrt(h) and bias instability 0.003 deg/h over 3600 s on 3 axes), this tree and a previous
version side by side.

Each version runs in its own process (the previous one from a ``git archive`` copy of ``--base``,
with its own numba cache, as bench/run.py does), in interleaved rounds (base, this, base, this,
...), so that a load that comes and goes affects both alike; a figure is the median over the
rounds of each round's median run (the best round beside it). Besides the whole call, the time
inside the kernel (``_kernel.run_stage``) is reported. The members' noise keys are made before the timed call
(a Monte Carlo has them). The machine's load average is printed before and after.

Run: python3 bench/alignment.py [--quick] [--base REV] [--rounds N] [--members N ...] [--models M ...]
[--json PATH]
(prints the Markdown table of docs/performance.md, "Alignment batch").
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: the version before the blocked alignment kernel (per-member RK4, gains member by member)
DEFAULT_BASE = "cfbcc6e"
MEMBERS = (1, 1000, 10000)
MODELS = ("exact", "small_angle")
STEPS = 15000   # double gyrocompassing: 1500 s at 0.1 s

#: run in a fresh process with the package under test on PYTHONPATH: argv = configs (JSON), reps
PROBE = r"""
import json, statistics, sys, time
import numpy as np
from inslab.alignment import _kernel as K
from inslab.alignment.run import run_members
from inslab.errors import N_ERROR_PARAMS
from inslab.scenario import AlignmentSettings, NoiseSettings
from inslab import noise as nz

configs, reps = json.loads(sys.argv[1]), int(sys.argv[2])
DEG_H = np.pi / 180.0 / 3600.0
NOISE = NoiseSettings(gyro_arw=(1.716e-6,) * 3, gyro_bias_instability=(0.003 * DEG_H,) * 3,
                      gyro_correlation_time=(3600.0,) * 3, seed=1)
kernel_t = []
run_stage = K.run_stage


def timed_stage(*a, **k):
    t = time.perf_counter()
    run_stage(*a, **k)
    kernel_t.append(time.perf_counter() - t)


K.run_stage = timed_stage
out = []
for n, model, noisy in configs:
    st = AlignmentSettings(mode="double_gyrocompassing", model=model, step=0.1)
    rng = np.random.default_rng(1)
    errs = rng.standard_normal((n, N_ERROR_PARAMS)) * 1e-7
    lat = rng.uniform(0.0, 1.2, n)
    keys = nz.member_keys(NOISE.seed, n)
    kw = dict(noise=NOISE, noise_keys=keys) if noisy else {}
    w = min(n, 32)   # compile / load and warm up the same kernels (serial below 16 members, else parallel)
    run_members(st, errs[:w], lat[:w], initial=(0.01, 0.01, 0.1), decimation="stages",
                **(dict(noise=NOISE, noise_keys=keys[:w]) if noisy else {}))
    tot, ker = [], []
    for _ in range(reps):
        kernel_t.clear()
        t = time.perf_counter()
        run_members(st, errs, lat, initial=(0.01, 0.01, 0.1), decimation="stages", **kw)
        tot.append(time.perf_counter() - t)
        ker.append(sum(kernel_t))
    out.append({"members": n, "model": model, "noise": noisy, "total_s": statistics.median(tot),
                "kernel_s": statistics.median(ker)})
print(json.dumps(out))
"""


def probe(src: Path, configs, reps: int, cache: Path) -> list[dict]:
    """One process of ``src``'s package timing ``configs`` ([members, model, noise], ...)."""
    env = dict(os.environ, PYTHONPATH=str(src), NUMBA_CACHE_DIR=str(cache), MPLBACKEND="Agg")
    p = subprocess.run([sys.executable, "-c", PROBE, json.dumps(configs), str(reps)], env=env,
                       capture_output=True, text=True)
    if p.returncode:
        raise RuntimeError(f"the probe of {src} failed:\n{p.stderr}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def base_tree(ref: str, tmp: Path) -> Path:
    """``src/`` of git revision ``ref`` extracted into ``tmp`` (git archive: the tree and index are
    not touched)."""
    arch = subprocess.run(["git", "-C", str(ROOT), "archive", ref, "src"], check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(tmp)], input=arch, check=True)
    return tmp / "src"


def reps_for(n: int) -> int:
    return 7 if n == 1 else (3 if n <= 1000 else 1)


def load() -> str:
    try:
        return " ".join(f"{v:.2f}" for v in os.getloadavg())
    except OSError:
        return "n/a"


def measure(base: str | None = DEFAULT_BASE, rounds: int = 3, members=MEMBERS, base_members=MEMBERS,
            models=MODELS, noises=(False, True), verbose=True) -> dict:
    """The figures: {"this": [...], "base": [...] or None, "load_before", "load_after", "base_ref"}
    (each row: members, model, noise, total_s, kernel_s, member_steps_per_s, kernel_member_steps_per_s:
    medians over the rounds)."""
    res = {"base_ref": base, "load_before": load(), "rounds": rounds, "cpus": os.cpu_count()}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        sides = {"this": (ROOT / "src", [[n, m, z] for n in members for m in models for z in noises])}
        if base:
            sides["base"] = (base_tree(base, tmp), [[n, m, z] for n in base_members for m in models for z in noises])
        runs = {k: [] for k in sides}
        for r in range(rounds):
            for name, (src, configs) in sides.items():
                rows = []
                for n in sorted({c[0] for c in configs}):   # one process per member count (its reps)
                    rows += probe(src, [c for c in configs if c[0] == n], reps_for(n), tmp / f"cache-{name}")
                runs[name].append(rows)
                if verbose:
                    print(f"round {r + 1}/{rounds}, {name}: load {load()}", flush=True)
        for name, rr in runs.items():
            rows = []
            for i, row in enumerate(rr[0]):
                tot = statistics.median(x[i]["total_s"] for x in rr)
                ker = statistics.median(x[i]["kernel_s"] for x in rr)
                steps = STEPS * row["members"]
                rows.append({**{k: row[k] for k in ("members", "model", "noise")}, "total_s": tot, "kernel_s": ker,
                             "member_steps_per_s": steps / tot, "kernel_member_steps_per_s": steps / ker,
                             "best_member_steps_per_s": steps / min(x[i]["total_s"] for x in rr),
                             "round_totals_s": [x[i]["total_s"] for x in rr]})
            res[name] = rows
    res.setdefault("base", None)
    res["load_after"] = load()
    return res


def _m(v):
    return f"{v / 1e6:.1f} M" if v >= 1e6 else f"{v / 1e3:.0f} k"


def table(res) -> list[str]:
    """Markdown table: this tree (whole call and kernel) and the base side by side."""
    base = {(r["members"], r["model"], r["noise"]): r for r in (res.get("base") or [])}
    lines = ["| members | model | noise | member-steps/s (best round) | in the kernel | previous version | speed-up |",
             "|---:|---|---|---:|---:|---:|---:|"]
    for r in res["this"]:
        b = base.get((r["members"], r["model"], r["noise"]))
        prev = _m(b["member_steps_per_s"]) if b else "—"
        ratio = r['member_steps_per_s'] / b['member_steps_per_s'] if b else None
        up = "—" if ratio is None else (f"{ratio:.2f}x" if ratio < 10 else f"{ratio:.0f}x")
        lines.append(f"| {r['members']} | {r['model'].replace('_', '-')} | {'on' if r['noise'] else 'off'} | "
                     f"{_m(r['member_steps_per_s'])} ({_m(r['best_member_steps_per_s'])}) | "
                     f"{_m(r['kernel_member_steps_per_s'])} | {prev} | {up} |")
    return lines


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--base", default=DEFAULT_BASE, help="git revision of the previous version ('' for none)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="one round; the previous version without 10 000 members")
    ap.add_argument("--json", help="also write the figures to this file")
    ap.add_argument("--members", type=int, nargs="+", metavar="N",
                    help=f"member counts to measure (default {' '.join(map(str, MEMBERS))})")
    ap.add_argument("--models", nargs="+", choices=MODELS, help="platform models (default both)")
    a = ap.parse_args(argv)
    if a.rounds < 1:
        ap.error(f"--rounds: {a.rounds} is not a number of rounds; expected an integer >= 1")
    if a.members and min(a.members) < 1:
        ap.error(f"--members: {min(a.members)} is not a member count; expected integers >= 1")
    rounds = 1 if a.quick else a.rounds
    members = tuple(a.members) if a.members else MEMBERS
    base_members = members if a.members else (MEMBERS[:2] if a.quick else MEMBERS)
    res = measure(a.base or None, rounds, members=members, base_members=base_members,
                  models=tuple(a.models) if a.models else MODELS)
    for line in table(res):
        print(line)
    print(f"load average (1, 5, 15 min): before {res['load_before']}, after {res['load_after']}")
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
