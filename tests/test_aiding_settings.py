"""The ``[aiding]`` table: SI values from engineering units, one clear message per mistake."""
from __future__ import annotations

import math

import numpy as np
import pytest

from inslab._exceptions import ConfigError
from inslab.aiding import build_aiding
from inslab.aiding.measurements import member_noise
from inslab.aiding.settings import AidingSettings


def test_defaults_and_si_values():
    a = build_aiding({})
    assert isinstance(a, AidingSettings) and a.closed_loop and a.streams() == {}
    a = build_aiding({"feedback": "open_loop", "estimate": ["gyro_drift"], "seed": 3,
                      "prior": {"gyro_drift": ["0.01 deg/h", "0.02 deg/h", "0 deg/h"], "azimuth": "10 arcmin"},
                      "position_fix": {"interval": "10 min", "sigma": "0.1 km", "outages": [["1 h", "90 min"]]},
                      "doppler": {"interval": "1 s", "sigma": "10 cm/s", "scale_sigma": "1000 ppm"},
                      "zupt": {"interval": "10 s", "sigma": "1 mm/s"}})
    assert not a.closed_loop and a.seed == 3 and a.estimate == ("gyro_drift",)
    assert a.position_fix.interval == 600.0 and a.position_fix.sigma == pytest.approx(100.0)
    assert a.position_fix.outages == ((3600.0, 5400.0),)
    assert a.doppler.sigma == pytest.approx(0.1) and a.doppler.scale_sigma == pytest.approx(1e-3)
    assert a.zupt.sigma == pytest.approx(1e-3)
    assert a.prior.gyro_drift[1] == pytest.approx(math.radians(0.02) / 3600.0)
    assert a.prior.azimuth == pytest.approx(math.radians(10.0 / 60.0))
    on = a.position_fix.active(np.arange(0.0, 7201.0, 60.0))
    assert on.sum() == 13 - 3   # 0, 10, ..., 120 min without 60, 70, 80 min


@pytest.mark.parametrize("raw, key, words", [
    ({"feedback": "closed"}, "aiding.feedback", "closed_loop"),
    ({"estimate": ["gyro_drfit"]}, "aiding.estimate[0]", "factor key"),
    ({"estimate": ["tilt", "tilt"]}, "aiding.estimate", "once"),
    ({"seed": -1}, "aiding.seed", "non-negative"),
    ({"prior": {"gyro_drift": "5 m"}}, "aiding.prior.gyro_drift", "angular rate"),
    ({"prior": {"gyro_drift": ["1 deg/h"]}}, "aiding.prior.gyro_drift", "exactly 3"),
    ({"prior": {"drift": "1 deg/h"}}, "aiding.prior.drift", "valid keys"),
    ({"position_fix": {"sigma": "10 m"}}, "aiding.position_fix.interval", "missing"),
    ({"position_fix": {"interval": "1 min"}}, "aiding.position_fix.sigma", "missing"),
    ({"position_fix": {"interval": "0 s", "sigma": "10 m"}}, "aiding.position_fix.interval", "positive"),
    ({"position_fix": {"interval": "1 min", "sigma": "10 m/s"}}, "aiding.position_fix.sigma", "length"),
    ({"position_fix": {"interval": "1 min", "sigma": "10 m", "outages": [["2 h", "1 h"]]}},
     "aiding.position_fix.outages[0]", "end after the start"),
    ({"position_fix": {"interval": "1 min", "sigma": "10 m", "outages": "2 h"}}, "aiding.position_fix.outages", "pairs"),
    ({"doppler": {"interval": "1 s", "sigma": "-1 m/s"}}, "aiding.doppler.sigma", "positive"),
    ({"doppler": {"interval": "1 s", "sigma": "1 m/s", "scale": "1 ppm"}}, "aiding.doppler.scale", "scale_sigma"),
    ({"zupt": {"interval": "1 s", "sigma": "1 m"}}, "aiding.zupt.sigma", "speed"),
    ({"altitude": {"interval": "1 s"}}, "aiding.altitude", "valid keys"),
    ({"estimate": "gyro_drift"}, "aiding.estimate", "a list of factor keys"),
    ({"feedback": 1}, "aiding.feedback", "a string"),
    ({"zupt": "on"}, "aiding.zupt", "a table"),
])
def test_mistakes_name_the_key(raw, key, words):
    with pytest.raises(ConfigError) as e:
        build_aiding(raw)
    msg = str(e.value)
    assert key in msg and words in msg, msg
    assert e.value.exit_code == 2


def test_measurement_noise_stream_is_per_member_and_reproducible():
    k0, n0 = member_noise(7, 0, 50)
    k0b, n0b = member_noise(7, 0, 50)
    k1, n1 = member_noise(7, 1, 50)
    assert k0 == k0b and all(np.array_equal(n0[k], n0b[k]) for k in n0)
    assert k0 != k1 and not np.array_equal(n0["doppler"], n1["doppler"])
    assert n0["position_fix"].shape == (50, 2)
    # not the member's constants stream (SeedSequence(seed, spawn_key=(i,)), inslab.batch)
    from inslab.batch import member_generator

    assert member_generator(7, 0).standard_normal() != k0


def test_intervals_on_the_output_grid():
    assert build_aiding({"zupt": {"interval": "20 s", "sigma": "1 mm/s"}}, output_interval=10.0).zupt.interval == 20.0
    with pytest.raises(ConfigError, match=r"aiding\.zupt\.interval.*whole multiple of the run's output interval \(10 s\)"):
        build_aiding({"zupt": {"interval": "15 s", "sigma": "1 mm/s"}}, output_interval=10.0)
    with pytest.raises(ConfigError, match=r"aiding\.position_fix\.start"):
        build_aiding({"position_fix": {"interval": "10 min", "sigma": "10 m", "start": "5 s"}}, output_interval=10.0)


def test_to_raw_round_trip():
    from inslab.aiding.settings import aiding_to_raw

    a = build_aiding({"feedback": "open_loop", "estimate": ["gyro_drift", "accel_scale"], "seed": 9,
                      "prior": {"gyro_drift": ["0.01 deg/h", "0.02 deg/h", "0 deg/h"], "accel_scale": "30 ppm",
                                "position": "0.1 arcmin"},
                      "position_fix": {"interval": "10 min", "sigma": "0.1 km", "outages": [["1 h", "90 min"]]},
                      "doppler": {"interval": "1 s", "sigma": "10 cm/s", "scale_sigma": "1000 ppm", "start": "1 min"},
                      "zupt": {"interval": "10 s", "sigma": "1 mm/s"}})
    assert build_aiding(aiding_to_raw(a)) == a
    assert build_aiding(aiding_to_raw(build_aiding({}))) == build_aiding({})
