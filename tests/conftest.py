"""Shared fixtures and scenario builders for the test suite."""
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
