"""Benchmarks of Monte Carlo on Dask: local cluster vs in-process, task overheads, client memory.

Run: python3 bench/dask_cluster.py [--members 100000] [--step 0.1] [--memory-members 1000000]
     [--memory-step 1.0] [--skip-memory] [--out docs/scale-out.json]

- speed: the same Monte Carlo (parked 1 h, output every 10 s) in-process (numba on all
  cores) and on a LocalCluster of 2 single-threaded worker processes; member-steps/s of the
  whole streamed run (kernels, output columns, statistics, Parquet table), cluster start and
  a warm-up excluded (both sides are warm);
- overheads: per-task scheduler round trip of no-op tasks; per-task bytes sent back, task
  times, truth time, client time per task (inputs of the scaling model in docs/scale-out.md);
- memory: peak RSS (VmHWM) of a fresh client process running ``--memory-members`` members
  (1 h, 10 s output) on a LocalCluster of 2 workers, the table to Parquet.
Speed is measured here, never in the tests.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))


def _scenario(step: float, duration: float = 3600.0, out: float = 10.0):
    from inslab.scenario import RunSettings, Scenario

    return Scenario(run=RunSettings(duration, step, out))


def _sigmas():
    from inslab.errors import ErrorFactors

    return ErrorFactors(gyro_drift=(1e-8, 1e-8, 1e-8), accel_bias=(1e-3, 1e-3), tilt=(3e-4, 3e-4))


def _run(sc, members, executor, folder, chunk=None):
    from inslab import batch as B

    src = B.monte_carlo_members(sc, _sigmas(), members, 1)
    return B.run_members(sc, src, executor=executor, chunk=chunk, table=Path(folder) / "members", table_fmt="parquet")


def _summary(run):
    secs = [t["seconds"] for t in run.tasks]
    return {"members": run.members, "member_steps": run.member_steps, "seconds": run.seconds,
            "member_steps_per_s": run.member_steps / run.seconds, "tasks": len(run.tasks), "chunk": run.chunk,
            "task_s_median": statistics.median(secs), "task_s_max": max(secs),
            "truth_s": max(t["truth_seconds"] for t in run.tasks),
            "bytes_per_task": statistics.median([t["bytes"] for t in run.tasks]),
            "client_s": run.client_seconds, "client_s_per_task": run.client_seconds / len(run.tasks)}


def bench_speed(members: int, step: float, repeat: int = 1):
    """In-process and cluster runs alternated ``repeat`` times (the machine's load drifts;
    alternating exposes both to the same conditions); the medians are reported."""
    from inslab.batch import InProcess
    from inslab.distributed import DaskExecutor, cluster_client

    sc = _scenario(step)
    res = {"scenario": f"parked 1 h, step {step} s, output 10 s", "members": members, "repeat": repeat}
    runs = {"in_process": [], "cluster2": []}
    with tempfile.TemporaryDirectory() as tmp, \
            cluster_client(workers=2, dashboard=False, connect_timeout=30.0) as client:
        client.wait_for_workers(2, timeout=120)
        ex = DaskExecutor(client)
        _run(_scenario(step, 60.0), 512, InProcess(), tmp)  # numba caches loaded
        _run(_scenario(step, 60.0), 1024, ex, tmp, chunk=256)  # ... on the workers too
        for i in range(repeat):
            for name, executor in (("in_process", InProcess()), ("cluster2", ex)):
                print(f"{name} {i + 1}/{repeat} ...", flush=True)
                runs[name].append(_summary(_run(sc, members, executor, tmp)))
                print(json.dumps(runs[name][-1]), flush=True)
        res["overhead"] = bench_overhead(client)
    for name, rs in runs.items():
        best = sorted(rs, key=lambda r: r["member_steps_per_s"])[len(rs) // 2]
        res[name] = dict(best, all_member_steps_per_s=[r["member_steps_per_s"] for r in rs])
    res["ratio"] = res["cluster2"]["member_steps_per_s"] / res["in_process"]["member_steps_per_s"]
    res["ratios_paired"] = [c["member_steps_per_s"] / p["member_steps_per_s"]
                            for p, c in zip(runs["in_process"], runs["cluster2"])]
    res["load_avg"] = os.getloadavg()
    return res


def _noop(i):
    return i


def bench_overhead(client, n: int = 400):
    """Scheduler + transfer round trip per task of no-op tasks (submitted at once)."""
    client.gather(client.map(_noop, range(20), pure=False))
    t = time.perf_counter()
    client.gather(client.map(_noop, range(n), pure=False))
    batch_s = (time.perf_counter() - t) / n
    t = time.perf_counter()
    for i in range(50):
        client.submit(_noop, i, pure=False).result()
    return {"per_task_s_batched": batch_s, "per_task_s_round_trip": (time.perf_counter() - t) / 50}


_MEMORY_CHILD = """
import json, sys, time, tempfile
sys.path.insert(0, {src!r})
from pathlib import Path
from inslab import batch as B
from inslab.distributed import DaskExecutor, cluster_client
from inslab.errors import ErrorFactors
from inslab.scenario import RunSettings, Scenario

def main():
    sc = Scenario(run=RunSettings(3600.0, {step}, 10.0))
    src = B.monte_carlo_members(sc, ErrorFactors(gyro_drift=(1e-8,) * 3, accel_bias=(1e-3, 1e-3), tilt=(3e-4, 3e-4)),
                                {members}, 1)
    with tempfile.TemporaryDirectory() as tmp, cluster_client(workers=2, dashboard=False, connect_timeout=30.0) as c:
        c.wait_for_workers(2, timeout=120)
        t = time.perf_counter()
        run = B.run_members(sc, src, executor=DaskExecutor(c), table=Path(tmp) / "members")
        dt = time.perf_counter() - t
        size = run.table_path.stat().st_size
    kb = int([l for l in open("/proc/self/status") if l.startswith("VmHWM")][0].split()[1])
    print(json.dumps({{"members": {members}, "step": {step}, "peak_rss_mb": kb / 1024, "seconds": dt,
                      "tasks": len(run.tasks), "chunk": run.chunk, "quantile": run.quantile,
                      "member_steps_per_s": run.member_steps / dt, "table": run.table_path.name,
                      "table_mb": size / 2**20, "client_s": run.client_seconds}}))

if __name__ == "__main__":
    main()
"""


_REPLAY_CHILD = """
import json, pickle, sys, tempfile, copy
sys.path.insert(0, {src!r})
import numpy as np
from pathlib import Path
from inslab import batch as B
from inslab.errors import ErrorFactors
from inslab.scenario import RunSettings, Scenario

sc = Scenario(run=RunSettings(3600.0, {step}, 10.0))
src = B.monte_carlo_members(sc, ErrorFactors(gyro_drift=(1e-8,) * 3, accel_bias=(1e-3, 1e-3), tilt=(3e-4, 3e-4)),
                            {members}, 1)
if sys.argv[1] == "template":  # one real task of the run, as a worker would send it back
    plan = B.ReducePlan({members}, "sketch", 0, src.factor_columns(), 512, 1)
    r = B.run_chunk(sc, src, 0, {chunk}, plan)
    Path(sys.argv[2]).write_bytes(pickle.dumps(r, protocol=5))
else:  # the client: every task's result replayed (shifted member numbers) through run_members
    blob = Path(sys.argv[2]).read_bytes()

    class Replay(B.InProcess):
        slots = 2

        def map_unordered(self, fn, tasks):
            for _sc, _src, i0, i1, plan in tasks:
                r = pickle.loads(blob)  # deserialised as if it came over the network
                r.i0, r.i1 = i0, i1
                r.table["member"] = np.arange(i0, i1, dtype=float)
                r.traj = None
                yield r

    with tempfile.TemporaryDirectory() as tmp:
        run = B.run_members(sc, src, executor=Replay(), chunk={chunk}, table=Path(tmp) / "members")
        size = run.table_path.stat().st_size
    kb = int([l for l in open("/proc/self/status") if l.startswith("VmHWM")][0].split()[1])
    print(json.dumps({{"members": {members}, "step": {step}, "chunk": {chunk}, "tasks": len(run.tasks),
                      "peak_rss_mb": kb / 1024, "result_mb": len(blob) / 2**20, "quantile": run.quantile,
                      "table": run.table_path.name, "table_mb": size / 2**20, "client_s": run.client_seconds}}))
"""


def bench_memory_replay(members: int, step: float, chunk: int):
    """Client peak memory of a ``members`` run whose task results are one real task's result
    replayed (the workers' compute skipped; the client's merging and table writing real)."""
    with tempfile.TemporaryDirectory() as tmp:
        script = Path(tmp) / "replay.py"
        script.write_text(_REPLAY_CHILD.format(src=str(ROOT / "src"), step=step, members=members, chunk=chunk))
        env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
        blob = str(Path(tmp) / "task.pkl")
        subprocess.run([sys.executable, str(script), "template", blob], check=True, env=env)
        p = subprocess.run([sys.executable, str(script), "replay", blob], check=True, capture_output=True,
                           text=True, env=env)
    return json.loads(p.stdout.strip().splitlines()[-1])


def bench_memory(members: int, step: float):
    with tempfile.TemporaryDirectory() as tmp:
        script = Path(tmp) / "child.py"
        script.write_text(_MEMORY_CHILD.format(src=str(ROOT / "src"), step=step, members=members))
        p = subprocess.run([sys.executable, str(script)], check=True, capture_output=True, text=True,
                           env=dict(os.environ, PYTHONPATH=str(ROOT / "src")))
    return json.loads(p.stdout.strip().splitlines()[-1])


def scaling_model(speed: dict, workers=(2, 10, 100, 1000), members=(100_000, 1_000_000),
                  bandwidth_bps: float = 1.0e9):
    """Estimated wall time of a run on W single-threaded workers (docs/scale-out.md).

    T(W) = truth + max(compute, serial) + one task (the tail), where
    compute = N c / min(W, tasks) with c the measured seconds per member on one worker,
    serial = tasks (o + t_c + b / bandwidth) the client and scheduler's share per task
    (o: measured scheduler round trip per task, t_c: measured client merge time per task,
    b: bytes a task sends back, scaled with the chunk; bandwidth: client ingress [B/s]).
    """
    import math

    from inslab.batch import EXACT_TASKS_PER_SLOT, default_chunk
    from inslab.stats import quantile_mode

    c2 = speed["cluster2"]
    c = c2["task_s_median"] / c2["chunk"]  # s per member on one worker
    o = speed["overhead"]["per_task_s_batched"]
    tc_per_member = c2["client_s"] / c2["members"]
    b_per_member = c2["bytes_per_task"] / c2["chunk"]
    steps = 36000 if "0.1 s" in speed["scenario"] else int(3600 / float(speed["scenario"].split("step ")[1].split(" ")[0]))
    rows = []
    for n in members:
        for w in workers:
            # as run_members chooses it: fewer, larger tasks with the exact quantile
            per_slot = EXACT_TASKS_PER_SLOT if quantile_mode(n, "auto") == "exact" else 4
            chunk = default_chunk(n, steps, w, per_slot)
            tasks = math.ceil(n / chunk)
            compute = n * c / min(w, tasks)
            serial = tasks * o + n * tc_per_member + n * b_per_member / bandwidth_bps
            t_task = chunk * c
            total = c2["truth_s"] + max(compute, serial) + t_task
            rows.append({"members": n, "workers": w, "chunk": chunk, "tasks": tasks, "compute_s": compute,
                         "serial_s": serial, "task_s": t_task, "total_s": total,
                         "efficiency": n * c / w / total})
    return {"c_member_s": c, "o_task_s": o, "client_s_per_member": tc_per_member,
            "bytes_per_member": b_per_member, "bandwidth_Bps": bandwidth_bps, "rows": rows}


def measurements_markdown(res: dict) -> str:
    """The measurements section of docs/scale-out.md from the results."""
    lines = []
    sp = res.get("speed")
    load = res.get("machine", {}).get("load_avg_at_end")
    if sp:
        ip, c2 = sp["in_process"], sp["cluster2"]
        busy = load[0] > res["machine"]["cores"]
        cond = (f"shared: load average {load[0]:.1f} at the end of the run, so absolute rates are low and noisy; "
                "the ratio is the figure of merit" if busy else
                f"otherwise idle: load average {load[0]:.1f} at the end of the run, i.e. the two processes of the "
                "benchmark itself")
        lines += [f"Measured by `python3 bench/dask_cluster.py` on this machine ({res['machine']['cores']} cores, "
                  f"{cond}).", "",
                  f"**Speed**, {sp['members']} members, {sp['scenario']} (whole streamed run: kernels, output columns, "
                  "statistics, Parquet table; warm numba caches, cluster start excluded):", "",
                  "| | member-steps/s | wall | tasks x members | median task | client time |",
                  "|---|---:|---:|---:|---:|---:|"]
        for name, r in (("in-process (numba on all cores)", ip), ("LocalCluster, 2 workers x 1 thread", c2)):
            lines.append(f"| {name} | {r['member_steps_per_s'] / 1e6:.1f} M | {r['seconds']:.1f} s | "
                         f"{r['tasks']} x {r['chunk']} | {r['task_s_median']:.2f} s | {r['client_s']:.2f} s |")
        ok = "met" if sp["ratio"] >= 0.8 else "NOT met"
        lines += ["", f"Cluster / in-process: **{sp['ratio']:.2f}** (target >= 0.80: {ok}).", "",
                  f"Scheduler round trip per task (no-op tasks): {sp['overhead']['per_task_s_batched'] * 1e3:.1f} ms "
                  f"submitted together, {sp['overhead']['per_task_s_round_trip'] * 1e3:.1f} ms one at a time; "
                  f"a task sends back {c2['bytes_per_task'] / 2**20:.1f} MB (block moments, its k largest |errors|, "
                  f"its table rows); truth {c2['truth_s'] * 1e3:.0f} ms once per worker.", ""]
    mem = res.get("memory")
    if mem:
        ok = "met" if mem["peak_rss_mb"] < 500 else "NOT met"
        lines += [f"**Memory**: {mem['members']} members, 1 h at a {mem['step']} s step, 10 s output, LocalCluster of "
                  f"2 workers: peak RSS of the client process (VmHWM, includes the in-process scheduler) "
                  f"**{mem['peak_rss_mb']:.0f} MB** (target < 500 MB: {ok}); {mem['tasks']} tasks of {mem['chunk']} "
                  f"members, quantile {mem['quantile']}, {mem['member_steps_per_s'] / 1e6:.1f} M member-steps/s, "
                  f"{mem['seconds']:.0f} s; table {mem['table']} {mem['table_mb']:.0f} MB.", ""]
    rep = res.get("memory_replay")
    if rep:
        ok = "met" if rep["peak_rss_mb"] < 500 else "NOT met"
        lines += [f"**Memory, client side at full size** ({rep['members']:,} members, 1 h at a {rep['step']} s step, "
                  f"10 s output): one real task's result ({rep['chunk']} members, {rep['result_mb']:.0f} MB pickled) "
                  f"replayed for each of the {rep['tasks']} tasks through the client's merge and the Parquet writer "
                  f"(the workers' compute skipped): peak RSS **{rep['peak_rss_mb']:.0f} MB** (target < 500 MB: {ok}); "
                  f"quantile {rep['quantile']}, table {rep['table']} {rep['table_mb']:.0f} MB, client time "
                  f"{rep['client_s']:.0f} s.", ""]
    part = res.get("memory_partial")
    if part:
        lines += [f"**Memory, real run (partial)**: {part['text']}", ""]
    mo = res.get("model")
    if mo:
        lines += ["### Scaling model", "",
                  "Per run: the truth once per worker, then the tasks; the client and the scheduler handle the "
                  "tasks one after another. With N members, W single-threaded workers, chunk C "
                  "(`default_chunk`) and T = ceil(N / C) tasks:", "",
                  "    T(W) = t_truth + max(N c / min(W, T), T o + N t_c + N b / B) + C c", "",
                  f"- c = {mo['c_member_s'] * 1e3:.2f} ms per member on one worker (measured median task time / chunk);",
                  f"- o = {mo['o_task_s'] * 1e3:.1f} ms scheduler overhead per task (measured, no-op tasks);",
                  f"- t_c = {mo['client_s_per_member'] * 1e6:.1f} us client merge + table time per member (measured);",
                  f"- b = {mo['bytes_per_member'] / 1e3:.1f} kB sent back per member (measured; less once chunks exceed "
                  "k, or with the sketch), B = 1 GB/s client ingress (10 GbE; assumed);",
                  "- C c: the last task (the tail).", "",
                  "| members | workers | chunk | tasks | compute | serial | total | efficiency |",
                  "|---:|---:|---:|---:|---:|---:|---:|---:|"]
        for r in mo["rows"]:
            lines.append(f"| {r['members']:,} | {r['workers']} | {r['chunk']} | {r['tasks']} | {r['compute_s']:.1f} s | "
                         f"{r['serial_s']:.1f} s | {r['total_s']:.1f} s | {r['efficiency']:.0%} |")
        lines += ["", "Reading: the compute term falls as 1/W until the tasks run out (the 0.5 s minimum task "
                  "size caps the useful workers at T); beyond ~100 workers the client's serial share (merging "
                  "every task's k largest values and writing the table) dominates; the 1000-worker case is "
                  "bounded by it and by too few tasks. Larger runs keep more workers busy."]
    return "\n".join(lines)


def write_doc(res: dict, path=ROOT / "docs" / "scale-out.md"):
    import re

    from inslab.io import write_text

    text = Path(path).read_text(encoding="utf-8")
    new = re.sub(r"(<!-- measurements: written by bench/dask_cluster.py -->\n).*?(\n<!-- /measurements -->)",
                 lambda m: m.group(1) + measurements_markdown(res) + m.group(2), text, flags=re.S)
    write_text(path, new)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--members", type=int, default=100_000)
    ap.add_argument("--step", type=float, default=0.1)
    ap.add_argument("--repeat", type=int, default=1, help="alternate in-process and cluster runs this many times")
    ap.add_argument("--memory-members", type=int, default=1_000_000)
    ap.add_argument("--memory-step", type=float, default=1.0)
    ap.add_argument("--memory-replay", action="store_true",
                    help="memory: replay one real task's result for every task (client side only; fast)")
    ap.add_argument("--skip-speed", action="store_true")
    ap.add_argument("--skip-memory", action="store_true")
    ap.add_argument("--out", default=str(ROOT / "docs" / "scale-out.json"))
    ap.add_argument("--no-doc", dest="doc", action="store_false", help="do not rewrite docs/scale-out.md")
    a = ap.parse_args(argv)
    out = Path(a.out)
    res = json.loads(out.read_text()) if out.exists() else {}
    if not a.skip_speed:
        res["speed"] = bench_speed(a.members, a.step, a.repeat)
        print(json.dumps(res["speed"], indent=1), flush=True)
    if "speed" in res:
        res["model"] = scaling_model(res["speed"])
        for r in res["model"]["rows"]:
            print(r)
    if not a.skip_memory:
        print("memory ...", flush=True)
        if a.memory_replay:
            res["memory_replay"] = bench_memory_replay(a.memory_members, a.memory_step, 16384)
        else:
            res["memory"] = bench_memory(a.memory_members, a.memory_step)
        print(json.dumps(res.get("memory_replay") or res.get("memory"), indent=1), flush=True)
    from inslab.io import write_json

    res["machine"] = {"cores": os.cpu_count(), "load_avg_at_end": os.getloadavg()}
    write_json(out, res)
    if a.doc:
        write_doc(res)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
