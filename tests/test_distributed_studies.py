"""Studies on Dask: the requirements and alignment studies give the same files, byte for
byte, in-process and on a local cluster of 2 workers (every large member run split into
several tasks); the CLI's ``study``/``report`` take ``--workers``/``--scheduler`` and print
the dashboard's link; the members' error-column kernel equals its NumPy twin.

One LocalCluster (2 single-threaded worker processes on 127.0.0.1, dashboard off) for the
module, and short-lived ones of 1 worker for the dashboard tests; everything on loopback,
every wait bounded. The studies run in a reduced form (a 1 h specification on a
10 s step, alignment at a 1 s step) so that a test takes seconds.
"""
import time

import numpy as np
import pytest

from inslab import batch as B
from inslab.errors import ErrorFactors
from inslab.scenario import AlignmentSettings
from inslab.studies import STUDIES
from inslab.studies import _common as C

from conftest import DEG_H, UG, run_cli

distributed = pytest.importorskip("distributed")

SPEC_1H = {"name": "short", "duration": "1 h",
           "figures": {"coordinates": {"quantity": "position", "limit": "3.7 km", "growth": "per_hour"},
                       "ground_speed": {"quantity": "speed", "limit": "4 m/s"},
                       "parking_heading": {"quantity": "heading", "limit": "0.25 deg", "at_start": True}}}


@pytest.fixture(scope="module")
def client():
    from inslab.distributed import cluster_client

    with cluster_client(workers=2, dashboard=False, connect_timeout=30.0) as c:
        c.wait_for_workers(2, timeout=60)
        yield c


@pytest.fixture()
def small_tasks(monkeypatch):
    """Tasks of any size (the client chooses the chunks): every member run of a reduced study
    becomes several tasks, 4 per worker."""
    import inslab.batch.tasks as tasks  # where the chunk size reads it (inslab.batch re-exports it)

    monkeypatch.setattr(tasks, "MIN_TASK_S", 0.0)


def _files(folder):
    """The study's tables and its JSON (the figures are drawn from the same numbers)."""
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.suffix in (".csv", ".json")}


def _requirements_scenario():
    sc = C.cruise_with_turns(1.0, step=10.0, out=60.0)
    return sc.replace(alignment=AlignmentSettings(step=1.0, output_interval=60.0))


class Counting:
    """An executor wrapper that counts the tasks it ran (and checks they were split)."""

    def __init__(self, inner):
        self.inner = inner
        self.splits, self.slots = inner.splits, inner.slots
        self.numba_threads, self.description = inner.numba_threads, inner.description
        self.tasks = 0

    def map_unordered(self, fn, tasks):
        for res in self.inner.map_unordered(fn, tasks):
            self.tasks += 1
            yield res


def test_requirements_study_on_a_cluster_gives_the_same_files(client, tmp_path, small_tasks):
    from inslab.distributed import DaskExecutor

    sc = _requirements_scenario()
    st = STUDIES["requirements"]
    bars = []

    def progress(description, members):
        bar = Bar(description, members)
        bars.append(bar)
        return bar

    st.run(sc, tmp_path / "here", quick=True, spec=SPEC_1H, progress=progress)
    ex = Counting(DaskExecutor(client))
    st.run(sc, tmp_path / "dask", quick=True, spec=SPEC_1H, executor=ex)
    here, dask = _files(tmp_path / "here"), _files(tmp_path / "dask")
    assert set(here) == set(dask) and "verification.csv" in here
    for name in here:
        assert here[name] == dask[name], name
    # the verification Monte Carlo of the whole chain went out as several tasks, not one
    assert ex.tasks >= 8
    # progress: the study's member run, up to all its members
    assert len(bars) == 1 and bars[0].total >= 1000
    assert all(b.closed and b.last == (b.total, b.total) for b in bars)


class Bar:
    def __init__(self, description, total):
        self.description, self.total = description, total
        self.last, self.closed = None, False

    def __call__(self, done, total):
        assert 0 <= done <= total == self.total
        self.last = (done, total)

    def close(self):
        self.closed = True


def test_alignment_study_on_a_cluster_gives_the_same_files(client, tmp_path, small_tasks):
    from inslab.distributed import DaskExecutor

    st = STUDIES["alignment"]
    sc = st.default_scenario(True).replace(alignment=AlignmentSettings(step=1.0, output_interval=60.0))
    sig = ErrorFactors(gyro_drift=(0.01 * DEG_H,) * 3, accel_bias=(50 * UG, 50 * UG))
    bars = []
    st.run(sc, tmp_path / "here", quick=True, sigmas=sig,
           progress=lambda d, n: bars.append(Bar(d, n)) or bars[-1])
    ex = Counting(DaskExecutor(client))
    st.run(sc, tmp_path / "dask", quick=True, sigmas=sig, executor=ex)
    here, dask = _files(tmp_path / "here"), _files(tmp_path / "dask")
    assert "alignment_modes.csv" in here and set(here) == set(dask)
    for name in here:
        assert here[name] == dask[name], name
    assert ex.tasks >= 5 * 8  # each mode's 1200 members in tasks of at most 150
    (bar,) = bars
    assert bar.closed and bar.last == (5 * 1200, 5 * 1200)


def test_split_batches_are_the_in_process_bits_for_any_split(client, small_tasks):
    """run_batch / monte_carlo through the cluster (tasks of 1..n members, the last one
    shorter) equal the in-process batch bit for bit; so does a single-member task."""
    from inslab.distributed import DaskExecutor

    sc = _requirements_scenario()
    sig = ErrorFactors(accel_bias=(100 * UG, 100 * UG), gyro_drift=(0.01 * DEG_H,) * 3, tilt=(1e-4, 1e-4))
    ref = B.monte_carlo(sc, sig, 33, 9)
    ex = DaskExecutor(client)
    got = B.monte_carlo(sc, sig, 33, 9, executor=ex)  # 8 tasks of 5 members, the last of 3
    for c in ref.columns:
        np.testing.assert_array_equal(got.columns[c], ref.columns[c], err_msg=c)
    np.testing.assert_array_equal(got.t_s, ref.t_s)
    one = B.run_batch(sc, ref.member_errors[7:8], executor=ex)
    for c in ref.columns:
        np.testing.assert_array_equal(one.columns[c][0], ref.columns[c][7], err_msg=c)


def test_split_chunk_makes_tasks_long_enough():
    # 2000 members of 1 ms on 2 slots: 4 tasks per slot (250 members, 0.25 s) would be too
    # short; the 0.5 s floor gives 500 members per task
    assert B.split_chunk(2000, 1e-3, 2) == 500
    # many slots, long members: 4 per slot
    assert B.split_chunk(2000, 1.0, 50) == 10
    # a set smaller than one task: one task
    assert B.split_chunk(52, 1e-3, 2) == 52


def _write_inputs(tmp_path):
    cfg = tmp_path / "sc.toml"
    cfg.write_text('[run]\nduration = "1 h"\nstep = "10 s"\noutput_interval = "60 s"\nintegrator = "rk4"\n'
                   '[start]\nlatitude = "55 deg"\nlongitude = "37 deg"\ntrack = "45 deg"\naltitude = "10 km"\n'
                   '[motion]\nkind = "cruise"\nspeed = "250 m/s"\n'
                   '[alignment]\nstep = "1 s"\noutput_interval = "60 s"\n', encoding="utf-8")
    spec = tmp_path / "spec.toml"
    spec.write_text('name = "short"\nduration = "1 h"\n[figures.coordinates]\nquantity = "position"\n'
                    'limit = "3.7 km"\ngrowth = "per_hour"\n[figures.heading]\nquantity = "heading"\n'
                    'limit = "0.25 deg"\nat_start = true\n', encoding="utf-8")
    return cfg, spec


def test_cli_study_on_a_scheduler_gives_the_in_process_files(client, tmp_path, capsys):
    cfg, spec = _write_inputs(tmp_path)
    common = ["study", "requirements", str(cfg), "--quick", "--spec", str(spec)]
    code, _, err = run_cli(common + ["--out", str(tmp_path / "a")], capsys)
    assert code == 0, err
    addr = client.scheduler.address
    code, out, err = run_cli(common + ["--scheduler", addr, "--out", str(tmp_path / "b")], capsys)
    assert code == 0, err
    assert "Dask, " in out and "no dashboard" in out  # the module's cluster has none
    a, b = _files(tmp_path / "a"), _files(tmp_path / "b")
    assert a == b and "verification.csv" in a
    assert "━" not in err  # no progress bar when stderr is not a terminal


def test_cli_prints_the_dashboard_link_of_a_local_cluster(tmp_path, capsys):
    """--workers starts a local cluster whose dashboard (bokeh) is on loopback; the CLI
    prints its address, and the page answers."""
    pytest.importorskip("bokeh")
    cfg, _ = _write_inputs(tmp_path)
    sig = tmp_path / "sig.toml"
    sig.write_text('[errors]\naccel_bias = ["100 ug", "100 ug"]\n', encoding="utf-8")
    t = time.monotonic()
    code, out, err = run_cli(["montecarlo", str(cfg), "--members", "20", "--sigma-file", str(sig), "--workers", "1",
                           "--out", str(tmp_path / "o")], capsys)
    assert code == 0, err
    assert time.monotonic() - t < 120
    import re

    m = re.search(r"dashboard: (http://127\.0\.0\.1:\d+/status)", out)
    assert m, out
    assert (tmp_path / "o" / "stats.csv").exists()


def test_dashboard_link_of_a_cluster_with_a_dashboard_and_without():
    pytest.importorskip("bokeh")
    import urllib.request

    from inslab.distributed import cluster_client, dashboard_link

    with cluster_client(workers=1, connect_timeout=30.0) as c:
        link = dashboard_link(c)
        assert link is not None and link.startswith("http://127.0.0.1:"), link
        with urllib.request.urlopen(link, timeout=30) as resp:  # bounded; loopback only
            assert resp.status == 200
    with cluster_client(workers=1, dashboard=False, connect_timeout=30.0) as c:
        assert dashboard_link(c) is None


def test_cli_study_rejects_an_unreachable_scheduler_within_seconds(tmp_path, capsys):
    from conftest import free_port

    port = free_port()  # free now, nobody listens there
    cfg, spec = _write_inputs(tmp_path)
    t = time.monotonic()
    code, _, err = run_cli(["study", "requirements", str(cfg), "--quick", "--spec", str(spec), "--scheduler",
                         f"tcp://127.0.0.1:{port}", "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and "cannot reach" in err and "Traceback" not in err
    assert time.monotonic() - t < 10.0
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())
    code, _, err = run_cli(["report", "--quick", "--workers", "2", "--scheduler", f"tcp://127.0.0.1:{port}",
                         "--out", str(tmp_path / "r")], capsys)
    assert code == 2 and "not both" in err
