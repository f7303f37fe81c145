"""Members on Dask: the same bits as in-process for any chunking, a lost worker costs time
not results, the truth once per worker, bounded memory, clear errors for a bad scheduler.

One LocalCluster (2 single-threaded worker processes, everything on 127.0.0.1, dashboard
off) is shared by the module; every wait is bounded.
"""
import dataclasses
import os
import signal
import time
import tracemalloc

import numpy as np
import pytest

from inslab import batch as B
from inslab import io
from inslab.errors import ErrorFactors, N_ERROR_PARAMS

from conftest import DEG_H, UG, cruise_with_turns, free_port, sphere_parked

distributed = pytest.importorskip("distributed")

SIG = ErrorFactors(accel_bias=(100 * UG, 100 * UG), gyro_drift=(0.01 * DEG_H,) * 3, tilt=(1e-4, 1e-4),
                   correction_gain=(1e-4,) * 3)


@pytest.fixture(scope="module")
def client():
    from inslab.distributed import cluster_client

    with cluster_client(workers=2, dashboard=False, connect_timeout=30.0) as c:
        c.wait_for_workers(2, timeout=60)
        yield c


def _scenario():
    return cruise_with_turns(duration=900.0, step=0.5, out=30.0)


def _write(run, folder):
    io.write_csv(folder / "stats.csv", run.stats_columns())
    return (folder / "stats.csv").read_bytes()


def test_member_draws_depend_only_on_seed_and_index():
    e = B.monte_carlo_errors(SIG, 10, seed=7)
    np.testing.assert_array_equal(e[3], B.monte_carlo_errors(SIG, 1, seed=7, start=3)[0])
    np.testing.assert_array_equal(B.monte_carlo_errors(SIG, 4, seed=7, start=6), e[6:])
    g = np.random.Generator(np.random.PCG64(np.random.SeedSequence(7, spawn_key=(3,))))
    np.testing.assert_array_equal(e[3], g.standard_normal(N_ERROR_PARAMS) * SIG.packed())
    assert B.member_seed_sequence(7, 3).spawn_key == (3,)
    assert not np.array_equal(e[3], B.monte_carlo_errors(SIG, 1, seed=8, start=3)[0])


def test_same_bits_in_process_on_a_cluster_and_for_any_chunk(client, tmp_path):
    """stats.csv and members.csv (and the Parquet table) byte for byte: in-process at two
    chunk sizes, the cluster at a third; members = 1500 (not a multiple of any chunk)."""
    from inslab.distributed import DaskExecutor

    sc = _scenario()
    src = B.monte_carlo_members(sc, SIG, 1500, 11)
    ex = DaskExecutor(client)
    runs = {"a": dict(chunk=256), "b": dict(chunk=700), "c": dict(chunk=512, executor=ex),
            "d": dict(chunk=256, executor=ex)}
    stats, tables, parquet = {}, {}, {}
    for name, kw in runs.items():
        d = tmp_path / name
        r = B.run_members(sc, src, table=d / "members", **kw)
        stats[name] = _write(r, d)
        tables[name] = r.table_path.read_bytes()
        rp = B.run_members(sc, src, table=d / "p" / "members", table_fmt="parquet", **kw)
        parquet[name] = rp.table_path.read_bytes()
        assert r.table_path.name == "members.csv" and rp.table_path.name == "members.parquet"
    assert len({*stats.values()}) == 1
    assert len({*tables.values()}) == 1
    assert len({*parquet.values()}) == 1
    # ... and the same numbers as the in-memory batch (independent implementation of the table)
    b = B.run_batch(sc, src.errors(0, 1500))
    st = b.stats()
    for col, s in r.stats().items():
        for k in ("mean", "std", "q9545"):
            np.testing.assert_array_equal(s[k], st[col][k])
    # the statistics against plain NumPy (float64 mean/std over the in-memory members):
    # rounding-level agreement, 1e-9 relative of the largest value of the column
    x = b.columns["err_north_m"]
    scale = np.max(np.abs(x))
    np.testing.assert_allclose(r.stats()["err_north_m"]["mean"], x.mean(axis=0), rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(r.stats()["err_north_m"]["std"], x.std(axis=0, ddof=1), rtol=0, atol=1e-9 * scale)
    q = np.quantile(np.abs(x).astype(np.float32), 0.9545, axis=0, method="inverted_cdf")
    np.testing.assert_array_equal(r.stats()["err_north_m"]["q9545"], q)
    import pyarrow.parquet as pq

    t = pq.read_table(rp.table_path)
    np.testing.assert_array_equal(t.column("err_north_m.final").to_numpy(), x[:, -1])
    assert t.column("member").to_numpy().tolist() == list(range(1500))


def test_truth_is_computed_once_per_worker(client):
    from inslab.distributed import DaskExecutor

    sc = sphere_parked(duration=600.0, step=0.5, out=60.0)  # a scenario no other test uses
    r = B.run_members(sc, B.monte_carlo_members(sc, SIG, 2560, 3), chunk=256, executor=DaskExecutor(client))
    assert len(r.tasks) == 10
    by_host = {}
    for t in r.tasks:
        by_host.setdefault(t["host"], []).append(t["truth_seconds"] > 0)
    assert all(sum(v) <= 1 for v in by_host.values()), by_host
    assert sum(sum(v) for v in by_host.values()) >= 1


def test_a_killed_worker_costs_time_not_results(client):
    """SIGKILL a worker process while it runs a task: the scheduler re-runs its tasks, the
    run completes with the in-process statistics and table, bit for bit."""
    from inslab.distributed import DaskExecutor

    sc = sphere_parked(duration=3600.0, step=0.1, out=60.0, gyro_drift=(0.0, 0.01 * DEG_H, 0.0))
    src = B.monte_carlo_members(sc, SIG, 12 * 512, 5)
    ref = B.run_members(sc, src, chunk=1024)
    killed = {}

    def progress(done, total):
        if killed:
            return
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:  # a worker that is running one of our tasks
            busy = [w for w, keys in client.processing().items() if any("inslab-members" in str(k) for k in keys)]
            if busy:
                break
            time.sleep(0.01)
        assert busy, "no worker was running a task"
        pids = client.run(os.getpid, workers=[busy[0]])
        killed["pid"] = pids[busy[0]]
        os.kill(killed["pid"], signal.SIGKILL)

    run = B.run_members(sc, src, chunk=512, executor=DaskExecutor(client), progress=progress)
    assert killed, "the run never reported progress"
    for col, s in ref.stats().items():
        for k in ("mean", "std", "q9545"):
            np.testing.assert_array_equal(run.stats()[col][k], s[k])
    for k, v in ref.table.items():
        np.testing.assert_array_equal(run.table[k], v)
    assert killed["pid"] not in client.run(os.getpid).values()
    try:  # the nanny restarts it (slow on a loaded machine); later tests work with one worker too
        client.wait_for_workers(2, timeout=90)
    except TimeoutError:
        pass


def test_memory_does_not_grow_with_members():
    """8x the members, same peak of traced (NumPy) memory within 30 % + 2 MB: statistics,
    sketch and table are streamed; only the chunk in flight is held."""
    sc = sphere_parked(duration=60.0, step=1.0, out=10.0)

    def peak(members, folder):
        src = B.monte_carlo_members(sc, SIG, members, 1)
        tracemalloc.start()
        B.run_members(sc, src, chunk=256, quantile="sketch", table=folder / "members", keep=5)
        p = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        return p

    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        small = peak(512, Path(tmp) / "s")
        big = peak(4096, Path(tmp) / "b")
    assert big < 1.3 * small + 2e6, (small, big)


def test_task_memory_does_not_grow_with_its_chunk():
    """A worker's task holds one kernel batch at a time: 16x the chunk, same traced peak
    within 30 % + 2 MB (a table column that was a view of the batch's time series once kept
    every batch alive)."""
    sc = sphere_parked(duration=60.0, step=1.0, out=1.0)
    src = B.monte_carlo_members(sc, SIG, 10 ** 6, 1)
    plan = B.ReducePlan(10 ** 6, "sketch", 0, src.factor_columns(), 256, 1)
    B.run_chunk(sc, src, 0, 256, plan)  # truth cached, kernels loaded

    def peak(m):
        tracemalloc.start()
        B.run_chunk(sc, src, 0, m, plan)
        p = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        return p

    small, big = peak(256), peak(4096)
    assert big < 1.3 * small + 2e6, (small, big)


def _cli(args, capsys):
    from inslab import cli

    with pytest.raises(SystemExit) as exc:
        cli.main(args)
    out = capsys.readouterr()
    return exc.value.code, out.out, out.err


SHORT = """
[run]
duration = "10 min"
step = "0.5 s"
output_interval = "30 s"

[start]
latitude = "45 deg"
longitude = "10 deg"
track = "0 deg"
"""


def test_cli_on_a_scheduler_address_gives_the_in_process_files(client, tmp_path, capsys):
    cfg = tmp_path / "sc.toml"
    cfg.write_text(SHORT, encoding="utf-8")
    sig = tmp_path / "sig.toml"
    sig.write_text('[errors]\naccel_bias = ["100 ug", "100 ug"]\n', encoding="utf-8")
    addr = client.scheduler.address
    assert addr.startswith("tcp://127.0.0.1:")
    common = ["montecarlo", str(cfg), "--members", "600", "--sigma-file", str(sig), "--seed", "4"]
    assert _cli(common + ["--out", str(tmp_path / "a")], capsys)[0] == 0
    code, out, _ = _cli(common + ["--scheduler", addr, "--chunk", "256", "--out", str(tmp_path / "b")], capsys)
    assert code == 0 and "Dask, " in out  # 2 workers, or 1 while a killed one restarts
    for f in ("stats.csv", "members.csv"):
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes()
    sw = ["sweep", str(cfg), "--factor", "gyro_drift[1]", "--values", "0 deg/h,0.01 deg/h,0.02 deg/h"]
    assert _cli(sw + ["--out", str(tmp_path / "c")], capsys)[0] == 0
    assert _cli(sw + ["--scheduler", addr, "--out", str(tmp_path / "d")], capsys)[0] == 0
    for f in ("stats.csv", "members.csv"):
        assert (tmp_path / "c" / f).read_bytes() == (tmp_path / "d" / f).read_bytes()
    assert (tmp_path / "d" / "plots" / "family.png").exists()


def test_unreachable_scheduler_is_a_clear_error_within_seconds(tmp_path, capsys):
    cfg = tmp_path / "sc.toml"
    cfg.write_text(SHORT, encoding="utf-8")
    sig = tmp_path / "sig.toml"
    sig.write_text('[errors]\naccel_bias = ["100 ug", "100 ug"]\n', encoding="utf-8")
    addr = f"tcp://127.0.0.1:{free_port()}"  # nothing listens there
    t = time.monotonic()
    code, _, err = _cli(["montecarlo", str(cfg), "--members", "10", "--sigma-file", str(sig), "--scheduler", addr,
                         "--out", str(tmp_path / "o")], capsys)
    elapsed = time.monotonic() - t
    assert code == 2
    assert addr in err and "cannot reach" in err and "Traceback" not in err
    assert err.count("\n") == 1
    assert elapsed < 10.0  # connect timeout 3 s + start-up
    assert not (tmp_path / "o" / "members.csv").exists()


@pytest.mark.parametrize("args,needle", [
    (["--scheduler", "not an address"], "expected a Dask scheduler address"),
    (["--scheduler", "tcp://127.0.0.1:1", "--workers", "2"], "not both"),
    (["--chunk", "0"], "--chunk 0"),
    (["--table", "xlsx"], "--table 'xlsx'"),
])
def test_cli_rejects_bad_cluster_options(tmp_path, capsys, args, needle):
    cfg = tmp_path / "sc.toml"
    cfg.write_text(SHORT, encoding="utf-8")
    sig = tmp_path / "sig.toml"
    sig.write_text('[errors]\naccel_bias = ["100 ug", "100 ug"]\n', encoding="utf-8")
    code, _, err = _cli(["montecarlo", str(cfg), "--members", "10", "--sigma-file", str(sig), *args,
                         "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and needle in err, err


def test_default_chunk_uses_every_slot_and_long_enough_tasks():
    # 1e5 members x 36000 steps on 2 slots: 4 tasks per slot (12544 members, ~3.6 s each)
    assert B.default_chunk(100_000, 36000, 2) == 12544
    # a tiny run (3000 members x 1200 steps, ~0.1 s in all) is one task, not shorter ones
    assert B.default_chunk(3000, 1200, 2) >= 3000
    # 1000 slots: the 0.5 s floor (~1600 members of 36000 steps) wins over 25 per task
    c = B.default_chunk(100_000, 36000, 1000)
    assert c % 256 == 0 and c * (36000 * B.MEMBER_STEP_S + B.MEMBER_OVERHEAD_S) >= B.MIN_TASK_S
    assert c < 2 * 1600


def test_a_failed_run_leaves_no_partial_table(tmp_path):
    class Failing(B.InProcess):
        def map_unordered(self, fn, tasks):
            for i, res in enumerate(super().map_unordered(fn, tasks)):
                if i == 1:
                    raise RuntimeError("worker lost for good")
                yield res

    sc = sphere_parked(duration=60.0, step=1.0, out=10.0)
    for fmt in ("csv", "parquet"):
        with pytest.raises(RuntimeError, match="for good"):
            B.run_members(sc, B.monte_carlo_members(sc, SIG, 600, 1), chunk=256, executor=Failing(),
                          table=tmp_path / "members", table_fmt=fmt)
        assert list(tmp_path.iterdir()) == []


def test_streamed_members_keep_their_noise_whatever_the_chunk_and_worker(client):
    """With a [noise] table the streamed Monte Carlo (run_members: the CLI's path, in-process
    and on Dask) gives each member the noise stream of its seed and index: the statistics
    equal, bit for bit, those of the in-memory batch (monte_carlo, keys from
    inslab.noise.member_keys) for two chunkings and on the cluster; and the noise is there
    (the statistics differ from the noise-free set's). Also on the generic member kernel
    (heun, run per kernel batch through its own truth)."""
    from test_noise import NOISE

    from inslab.distributed import DaskExecutor

    for integrator in ("rectangle", "heun"):
        sc = _scenario()
        sc = sc.replace(run=dataclasses.replace(sc.run, integrator=integrator), noise=NOISE)
        src = B.monte_carlo_members(sc, SIG, 300, 13)
        ref = B.monte_carlo(sc, SIG, 300, seed=13).stats()
        quiet = B.monte_carlo(sc.replace(noise=type(NOISE)()), SIG, 300, seed=13).stats()
        assert np.max(np.abs(ref["alpha_x_arcmin"]["std"] - quiet["alpha_x_arcmin"]["std"])) > 0
        for kw in (dict(chunk=256), dict(chunk=512), dict(chunk=256, executor=DaskExecutor(client))):
            r = B.run_members(sc, src, **kw).stats()
            for col, s in r.items():
                for k in ("mean", "std"):
                    np.testing.assert_array_equal(s[k], ref[col][k])
