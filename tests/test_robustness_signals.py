"""Ctrl-C with a real signal: ``inslab run``, ``sweep``, ``montecarlo`` and ``report`` in a
child process get SIGINT while they work; the previous contents of ``--out`` stay as they
were, no partial or temporary file is left, and the exit code is 130 (docs/robustness.md).

Each child is started with SIGINT at its default disposition (a test runner started as a
background job inherits it ignored, and Python then keeps ignoring it). The signal is sent
once the command has created its staging folder (the work has begun) plus a moment, while
the work is far from done (each job is sized to take well over a minute).
"""
import signal
import subprocess
import sys
import time

import pytest

from inslab import io

from conftest import child_env, sigint_default

LONG_RUN = """
[run]
duration = "10 h"
step = "0.0005 s"
output_interval = "60 s"
[errors]
accel_bias = ["100 ug", "0 ug"]
"""


def _previous(out):
    """A folder with earlier results (and a file of the user's) to be kept as it is."""
    (out / "plots").mkdir(parents=True)
    files = {"timeseries.csv": b"t_s\n0\n", "summary.json": b"{}\n", "plots/position.png": b"old png",
             "members.csv": b"member\n0\n", "report.html": b"<html>old</html>", "notes.txt": b"mine"}
    for name, data in files.items():
        (out / name).write_bytes(data)
    return files


def _tree(path):
    return {str(p.relative_to(path)): p.read_bytes() for p in sorted(path.rglob("*")) if p.is_file()}


def _staging(parent):
    return [p for p in parent.iterdir() if p.name.endswith(io.STAGING_SUFFIX)]


def _interrupt(args, out, cwd, settle=1.0, wait_start=240.0):
    """Start ``python -m inslab.cli ARGS``, SIGINT it once its work has begun; return
    (exit code, stderr)."""
    p = subprocess.Popen([sys.executable, "-m", "inslab.cli", *args], cwd=cwd, env=child_env(),
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=sigint_default)
    try:
        deadline = time.monotonic() + wait_start
        while not _staging(out.parent) and p.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert p.poll() is None, p.communicate()[1]
        assert _staging(out.parent), "the command never started its work"
        time.sleep(settle)
        assert p.poll() is None, "the job finished before it could be interrupted; make it longer"
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    return p.returncode, err


def _check(code, err, out, before):
    assert code == 130, err
    assert "interrupted" in err and "Traceback" not in err
    assert _tree(out) == before           # the previous contents, byte for byte
    assert not _staging(out.parent)       # no staging folder left
    assert not list(out.rglob("*.tmp"))   # no half-written file


@pytest.fixture
def cfg(tmp_path):
    p = tmp_path / "long.toml"
    p.write_text(LONG_RUN, encoding="utf-8")
    return p


def test_sigint_run(tmp_path, cfg):
    out = tmp_path / "res"
    before = _previous(out)
    code, err = _interrupt(["run", str(cfg), "--out", str(out)], out, tmp_path)
    _check(code, err, out, before)


def test_sigint_sweep(tmp_path, cfg):
    out = tmp_path / "sw"
    before = _previous(out)
    code, err = _interrupt(["sweep", str(cfg), "--factor", "gyro_drift[0]", "--values",
                            "0 deg/h,0.01 deg/h,0.02 deg/h", "--out", str(out)], out, tmp_path)
    _check(code, err, out, before)


def test_sigint_montecarlo(tmp_path, cfg):
    sig = tmp_path / "sig.toml"
    sig.write_text('[errors]\naccel_bias = ["100 ug", "100 ug"]\n', encoding="utf-8")
    out = tmp_path / "mc"
    before = _previous(out)
    code, err = _interrupt(["montecarlo", str(cfg), "--members", "50", "--sigma-file", str(sig),
                            "--seed", "1", "--out", str(out)], out, tmp_path)
    _check(code, err, out, before)


def test_sigint_report(tmp_path):
    """The report's quick form still takes a minute or more: interrupt it early."""
    out = tmp_path / "report"
    before = _previous(out)
    code, err = _interrupt(["report", "--quick", "--out", str(out)], out, tmp_path, settle=2.0)
    _check(code, err, out, before)
