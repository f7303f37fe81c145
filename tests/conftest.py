"""Shared fixtures and scenario builders for the test suite."""
import math
import os

import matplotlib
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
