"""Shared fixtures and scenario builders for the test suite."""
import contextlib
import math
import os

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from inslab.errors import ErrorFactors
from inslab.scenario import EarthSettings, Leg, Motion, RunSettings, Scenario, StartPoint

G0 = 9.80665
R_SPHERE = 6371.0e3
NU = math.sqrt(G0 / R_SPHERE)
DEG_H = math.radians(1.0) / 3600.0
ARCMIN = math.radians(1.0 / 60.0)
UG = 1e-6 * G0
#: INSLAB_FULL=1 runs the long forms of the slow studies
FULL = os.environ.get("INSLAB_FULL") == "1"


def sphere_parked(lat_deg=45.0, track_deg=0.0, duration=3600.0, step=0.1, out=10.0, **errors):
    """Parked on a sphere R = 6371 km with constant g = 9.80665 (closed-form conditions)."""
    return Scenario(
        run=RunSettings(duration, step, out),
        earth=EarthSettings("sphere", R_SPHERE, G0),
        start=StartPoint(math.radians(lat_deg), 0.0, math.radians(track_deg), 0.0),
        errors=ErrorFactors(**errors),
    )


def cruise_with_turns(duration=7200.0, step=0.1, out=10.0, **errors):
    """2 h at 250 m/s on WGS84 with two 90-degree turns and a climb."""
    legs = (Leg(1800.0), Leg(600.0, turn=math.radians(90.0)), Leg(1800.0, climb_rate=2.0),
            Leg(600.0, turn=-math.radians(90.0), speed=200.0), Leg(2400.0))
    return Scenario(run=RunSettings(duration, step, out),
                    start=StartPoint(math.radians(55.75), math.radians(37.62), math.radians(45.0), 1000.0),
                    motion=Motion("legs", legs=legs, initial_speed=250.0),
                    errors=ErrorFactors(**errors))


@pytest.fixture
def tmp_out(tmp_path):
    return tmp_path / "out"


# -- helpers shared by several test files ----------------------------------------------------
#: every one of the 13 factors at a small, distinct, realistic value (SI)
ALL_FACTORS = ErrorFactors(
    tilt=(1 * ARCMIN, -0.7 * ARCMIN), azimuth=5 * ARCMIN, track_input=-2 * ARCMIN,
    velocity=(0.1, -0.05), position=(1 * ARCMIN / 60, -0.5 * ARCMIN / 60),
    gyro_drift=(0.01 * DEG_H, -0.02 * DEG_H, 0.05 * DEG_H), accel_bias=(100 * UG, -50 * UG),
    integrator1_offset=(30 * UG, 20 * UG), integrator2_offset=(0.01 * DEG_H, -0.01 * DEG_H),
    accel_scale=(100e-6, -80e-6), integrator1_gain=(50e-6, 60e-6), integrator2_gain=(70e-6, -40e-6),
    correction_gain=(100e-6, -100e-6, 200e-6),
)

#: 200 s of legs with speed changes, turns both ways and a climb
LEGS = Motion("legs", initial_speed=200.0,
              legs=(Leg(40.0, speed=250.0), Leg(60.0, turn=math.radians(60), climb_rate=5.0),
                    Leg(50.0, speed=180.0, turn=-math.radians(30)), Leg(50.0)))


def run_cli(args, capsys):
    """Run ``inslab ARGS`` in-process; return (exit code, stdout, stderr)."""
    from inslab import cli

    with pytest.raises(SystemExit) as exc:
        cli.main(args)
    out = capsys.readouterr()
    return exc.value.code, out.out, out.err


def write_file(tmp_path, text, name="sc.toml"):
    """Write ``text`` to ``tmp_path / name`` (UTF-8) and return the path."""
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def child_env():
    """The environment of a child ``python -m inslab`` process: this one, with PYTHONPATH made
    absolute (the child runs in another folder); inslab as the tests import it: installed, or
    PYTHONPATH=src."""
    path = os.environ.get("PYTHONPATH", "")
    env = dict(os.environ, MPLBACKEND="Agg")
    env.pop("INSLAB_CLASS_DIR", None)  # a class folder only where a test asks for one (--class)
    if path:
        env["PYTHONPATH"] = os.pathsep.join(os.path.abspath(p) for p in path.split(os.pathsep) if p)
    return env


def free_port() -> int:
    """A TCP port free on 127.0.0.1 now (the OS's choice)."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_lab(*options, token=None, env=None, wait_s=120):
    """``inslab lab --port <free> --no-browser OPTIONS`` in a child process (:func:`child_env`,
    or ``env``; its own process group, so that its study/report workers stop with it), once
    ``/api/health`` answers 200 (with ``token``: sent as a bearer token); (process, base URL).
    Its output goes to a file (read when it fails to start: no pipe to fill); every wait bounded."""
    import subprocess
    import sys
    import tempfile
    import time

    import httpx

    port = free_port()
    log = tempfile.TemporaryFile()
    proc = subprocess.Popen([sys.executable, "-m", "inslab.cli", "lab", "--port", str(port), "--no-browser", *options],
                            env=child_env() if env is None else env, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)
    proc.log = log
    base = f"http://127.0.0.1:{port}"
    headers = {"Authorization": f"Bearer {token}"} if token else {}
    t_end = time.monotonic() + wait_s
    try:
        while True:
            if proc.poll() is not None:
                log.seek(0)
                raise AssertionError(f"inslab lab exited with {proc.returncode}:\n"
                                     + log.read().decode(errors="replace"))
            try:
                if httpx.get(base + "/api/health", timeout=2, headers=headers).status_code == 200:
                    return proc, base
            except httpx.HTTPError:
                pass
            assert time.monotonic() < t_end, f"inslab lab did not answer within {wait_s} s"
            time.sleep(0.2)
    except BaseException:
        stop_lab(proc)
        raise


def stop_lab(proc):
    """Stop a :func:`start_lab` server and its process group: SIGTERM, then SIGKILL after 20 s."""
    import signal
    import subprocess

    try:
        os.killpg(proc.pid, signal.SIGTERM)
    except ProcessLookupError:
        pass
    try:
        proc.wait(20)
    except subprocess.TimeoutExpired:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(10)
    log = getattr(proc, "log", None)
    if log is not None:
        log.close()


@pytest.fixture(scope="module")
def server():
    """``inslab lab`` in a child process for one test module (:func:`start_lab`): its base URL;
    stopped with the module (a module that needs another server defines its own ``server``)."""
    proc, base = start_lab()
    try:
        yield base
    finally:
        stop_lab(proc)


#: the Chromium of the browser tests (INSLAB_CHROMIUM overrides) and its headless flags
CHROMIUM = os.environ.get("INSLAB_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = ["--no-sandbox", "--headless", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-dev-shm-usage"]


@pytest.fixture(scope="module")
def browser():
    """A headless :data:`CHROMIUM` driven by playwright, one per test module."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield b
        b.close()


@contextlib.contextmanager
def watched_page(browser, server, wait_ms, schemes=("data:",), **context):
    """A 1440x1000 page of a new context of ``browser`` (``context``: more options), every wait
    bounded by ``wait_ms``; on leaving: no request outside ``server`` and ``schemes``, no script error."""
    ctx = browser.new_context(viewport={"width": 1440, "height": 1000}, **context)
    pg = ctx.new_page()
    pg.set_default_timeout(wait_ms)
    pg.external, pg.errors = [], []
    pg.on("request", lambda r: None if r.url.startswith((server, *schemes)) else pg.external.append(r.url))
    pg.on("pageerror", lambda e: pg.errors.append(str(e)))
    yield pg
    assert pg.external == [], f"the page fetched from the network: {pg.external}"
    assert pg.errors == [], f"script errors: {pg.errors}"
    ctx.close()


def sigint_default():
    """In a child process (``preexec_fn``): SIGINT as in an interactive shell (a background
    job inherits it ignored)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)


def oscillation_period(t, a):
    """(period, zero-crossing times) of an oscillating series a(t): the crossings linearly
    interpolated between samples, the period twice their mean spacing [units of t]."""
    i = np.nonzero(np.sign(a[:-1]) != np.sign(a[1:]))[0]
    tz = t[i] - a[i] * (t[i + 1] - t[i]) / (a[i + 1] - a[i])
    return 2 * np.mean(np.diff(tz)), tz
