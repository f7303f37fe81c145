"""The run figures drawn in a forked child (inslab.plot_worker): the same files as drawn in the
process itself, and every failure of the child falls back to drawing them in the parent with
nothing of the child left behind.

Every probe forks from a fresh interpreter (``python -c``), as the console script does, never
from the test process (whose threads a fork would copy)."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import child_env

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_TOML = ROOT / "src" / "inslab" / "data" / "default.toml"
FIGURES = ["angles.png", "position.png", "velocity.png"]

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="the plot worker needs os.fork")


def _env(extra=None):
    return {**child_env(), "MPLBACKEND": "Agg", **(extra or {})}


def _python(code: str, *args, env=None, timeout=600):
    return subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True, text=True,
                          env=_env(env), timeout=timeout)


def _cli(out, worker: str):
    """`inslab run` of the default through the console script's entry (``python -m inslab.cli``)."""
    return subprocess.run([sys.executable, "-m", "inslab.cli", "run", str(DEFAULT_TOML), "--out", str(out)],
                          capture_output=True, text=True, env=_env({"INSLAB_PLOT_PROCESS": worker}), timeout=600)


def test_the_console_script_s_figures_are_the_files_drawn_in_process(tmp_path):
    """`inslab run` of the default with the worker and with INSLAB_PLOT_PROCESS=off: the same
    bytes in every PNG, CSV and JSON (matplotlib's Agg output is deterministic)."""
    on, off = _cli(tmp_path / "on", "on"), _cli(tmp_path / "off", "off")
    assert on.returncode == 0, on.stderr
    assert off.returncode == 0, off.stderr
    for name in FIGURES:
        a = (tmp_path / "on" / "plots" / name).read_bytes()
        assert a[:8] == b"\x89PNG\r\n\x1a\n" and len(a) > 10_000
        assert a == (tmp_path / "off" / "plots" / name).read_bytes(), name
    assert sorted(p.name for p in (tmp_path / "on" / "plots").iterdir()) == FIGURES  # no temporary files
    for name in ("timeseries.csv", "summary.json"):
        assert (tmp_path / "on" / name).read_bytes() == (tmp_path / "off" / name).read_bytes()


_PROBE = r"""
import json, os, sys, signal, time
import numpy as np
from inslab import plot_worker
case, out = sys.argv[1], sys.argv[2]
parent = os.getpid()
if case == "draw_raises":  # the child's drawing fails; the parent's must not
    from inslab import plot
    real = plot.plot_error_columns
    def failing(*a, **k):
        if os.getpid() != parent:
            raise ValueError("planted failure in the child")
        return real(*a, **k)
    plot.plot_error_columns = failing
if case == "hangs":
    plot_worker.ANSWER_TIMEOUT_S = 2.0
    from inslab import plot
    def hang(*a, **k):
        if os.getpid() != parent:
            # write a temporary file as a child killed while saving leaves, then hang
            os.makedirs(a[3], exist_ok=True)
            open(os.path.join(a[3], ".position.png.x.tmp"), "wb").close()
            time.sleep(600)
    plot.plot_error_columns = hang
w = plot_worker.PlotWorker.start()
assert w is not None
pid = w.pid
if case == "killed":
    os.kill(pid, signal.SIGKILL)
t = np.linspace(0.0, 3600.0, 361)
cols = {c: np.sin(t / 500.0 + k) for k, c in enumerate(__import__("inslab.plot", fromlist=["x"]).PANEL_COLUMNS)}
t0 = time.monotonic()
if case == "unused":
    w.close()
    drew = None
else:
    drew = w.draw(t, cols, "probe", out)
elapsed = time.monotonic() - t0
try:
    os.waitpid(pid, os.WNOHANG)
    reaped = False
except ChildProcessError:
    reaped = True
print(json.dumps({"drew": drew, "why": w.fallback_reason, "reaped": reaped, "elapsed": elapsed}))
"""


def _probe(case, out):
    p = _python(_PROBE, case, out)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.strip().splitlines()[-1])


def test_the_child_draws_the_figures_and_is_reaped(tmp_path):
    r = _probe("ok", tmp_path / "plots")
    assert r["drew"] is True and r["why"] is None and r["reaped"]
    assert sorted(p.name for p in (tmp_path / "plots").iterdir()) == FIGURES


@pytest.mark.parametrize("case, why", [("killed", "EOFError"), ("draw_raises", "planted failure in the child"),
                                       ("hangs", "TimeoutError")])
def test_a_child_that_cannot_draw_says_so_and_is_reaped(tmp_path, case, why):
    """A child killed before it answers, one whose drawing raises and one that hangs past the
    answer's timeout: draw() returns False with the reason (the caller then draws), the child
    is reaped, and no file of it is left."""
    r = _probe(case, tmp_path / "plots")
    assert r["drew"] is False and why in r["why"] and r["reaped"], r
    left = sorted(p.name for p in (tmp_path / "plots").iterdir()) if (tmp_path / "plots").exists() else []
    assert left == []
    if case == "hangs":
        assert r["elapsed"] < 60.0  # the 2 s timeout, not the child's 600 s sleep


def test_an_unused_worker_is_stopped_and_reaped(tmp_path):
    r = _probe("unused", tmp_path / "plots")
    assert r["reaped"] and not (tmp_path / "plots").exists()


_CLI_CHILD_FAILS = r"""
import os, sys
from inslab import plot
parent = os.getpid()
real = plot.plot_error_columns
def failing(*a, **k):
    if os.getpid() != parent:
        raise ValueError("planted failure in the child")
    return real(*a, **k)
plot.plot_error_columns = failing
from inslab.cli import main
main()  # the console script's call: argv from sys.argv
"""


def test_the_command_draws_its_figures_itself_when_the_child_fails(tmp_path):
    """`inslab run` through the console script's entry point (the worker on) whose child cannot
    draw: exit 0, the same figures as a run without the worker, nothing else in plots/."""
    p = _python(_CLI_CHILD_FAILS, "run", DEFAULT_TOML, "--out", tmp_path / "o")
    assert p.returncode == 0, p.stderr
    ref = _cli(tmp_path / "ref", "off")
    assert ref.returncode == 0, ref.stderr
    assert sorted(p.name for p in (tmp_path / "o" / "plots").iterdir()) == FIGURES
    for name in FIGURES:
        assert (tmp_path / "o" / "plots" / name).read_bytes() == (tmp_path / "ref" / "plots" / name).read_bytes()


@pytest.mark.parametrize("value, expected", [("off", False), ("0", False), ("no", False), ("false", False),
                                             ("OFF", False), ("", True), ("on", True)])
def test_the_worker_can_be_switched_off(monkeypatch, value, expected):
    from inslab import plot_worker

    monkeypatch.setenv(plot_worker.ENV, value)
    monkeypatch.setattr(plot_worker.os, "sched_getaffinity", lambda pid: {0, 1}, raising=False)
    assert plot_worker.enabled() is expected
    monkeypatch.setattr(plot_worker.os, "sched_getaffinity", lambda pid: {0}, raising=False)
    assert plot_worker.enabled() is False  # one CPU: nothing to overlap


def test_in_process_callers_never_fork(tmp_path, monkeypatch):
    """run_cli and main(argv) (tests, scripts) draw in their own process: PlotWorker.start is
    not called, also after a main(argv) call (which must not leave the worker switched on for
    later callers in the same process)."""
    from inslab import cli, plot_worker

    called = []
    monkeypatch.setattr(plot_worker.PlotWorker, "start", classmethod(lambda cls: called.append(1)))
    with pytest.raises(SystemExit) as exc:
        cli.main(["run", str(DEFAULT_TOML), "--out", str(tmp_path / "m")])
    assert exc.value.code == 0
    assert cli.run_cli(["run", str(DEFAULT_TOML), "--out", str(tmp_path / "o")]) == 0
    assert called == []
    assert cli._PLOT_PROCESS is False
    for out in ("m", "o"):
        assert sorted(p.name for p in (tmp_path / out / "plots").iterdir()) == FIGURES
