"""The [noise] table: units at the boundary (independent conversions written out here), one
value for every axis or a list per axis, and one clear message for bad input."""
import math

import pytest

from inslab.config import ConfigError, load_scenario
from inslab.scenario import NoiseSettings

G0 = 9.80665


def test_noise_units_and_axes():
    sc = load_scenario({"noise": {
        "gyro_arw": "0.002 deg/h**0.5", "gyro_bias_instability": ["0.003 deg/h", "0.004 deg/h", "0 deg/h"],
        "gyro_correlation_time": "30 min", "gyro_rrw": "0.001 deg/h/h**0.5",
        "accel_vrw": ["20 ug/Hz**0.5", "0.01 m/s/h**0.5"], "accel_bias_instability": "20 ug",
        "accel_correlation_time": ["10 min", "1 h"], "seed": 7}})
    n = sc.noise
    deg = math.pi / 180.0
    assert n.gyro_arw == pytest.approx((0.002 * deg / 60.0,) * 3, rel=1e-12)          # deg/sqrt(h)
    assert n.gyro_bias_instability == pytest.approx((0.003 * deg / 3600, 0.004 * deg / 3600, 0.0), rel=1e-12)
    assert n.gyro_correlation_time == (1800.0,) * 3
    assert n.gyro_rrw == pytest.approx((0.001 * deg / 3600 / 60,) * 3, rel=1e-12)    # deg/h/sqrt(h)
    assert n.accel_vrw == pytest.approx((20e-6 * G0, 0.01 / 60.0), rel=1e-12)         # ug/sqrt(Hz), m/s/sqrt(h)
    assert n.accel_bias_instability == pytest.approx((20e-6 * G0,) * 2, rel=1e-12)
    assert n.accel_correlation_time == (600.0, 3600.0)
    assert n.seed == 7 and n.enabled
    assert not load_scenario({}).noise.enabled
    # a density per sqrt(Hz) of a rate equals the angle random walk: 1 deg/h/sqrt(Hz) = 1/60 deg/sqrt(h)
    a = load_scenario({"noise": {"gyro_arw": "0.12 deg/h/Hz**0.5"}}).noise.gyro_arw[0]
    assert a == pytest.approx(n.gyro_arw[0], rel=1e-12)


@pytest.mark.parametrize("noise,key,text", [
    ({"gyro_arw": "0.002 /h**0.5"}, "noise.gyro_arw", "angle unit"),
    ({"gyro_arw": "0.002 deg/h"}, "noise.gyro_arw", "angle random walk"),
    ({"gyro_rrw": "1 deg/h"}, "noise.gyro_rrw", "rate random walk"),
    ({"accel_vrw": "1 m/s"}, "noise.accel_vrw", "velocity random walk"),
    ({"accel_vrw": "-20 ug/Hz**0.5"}, "noise.accel_vrw", "negative"),
    ({"gyro_arw": 0.002}, "noise.gyro_arw", "string"),
    ({"gyro_correlation_time": "0 s"}, "noise.gyro_correlation_time", "positive"),
    ({"gyro_bias_instability": "5 m"}, "noise.gyro_bias_instability", "angular rate"),
    ({"accel_bias_instability": ["1 ug"]}, "noise.accel_bias_instability", "exactly 2"),
    ({"accel_vrw": ["1 ug/Hz**0.5", "1 m"]}, "noise.accel_vrw[1]", "velocity random walk"),
    ({"seed": -1}, "noise.seed", "non-negative"),
    ({"gyro_arv": "1 deg/h**0.5"}, "noise.gyro_arv", "gyro_arw"),
])
def test_bad_noise_values(noise, key, text):
    with pytest.raises(ConfigError) as ex:
        load_scenario({"noise": noise})
    assert ex.value.key == key
    assert text in str(ex.value)


def test_noise_settings_validation():
    with pytest.raises(ValueError):
        NoiseSettings(gyro_arw=(-1.0, 0.0, 0.0))
    with pytest.raises(ValueError):
        NoiseSettings(accel_correlation_time=(0.0, 1.0))
    assert NoiseSettings(gyro_arw=2e-6).gyro_arw == (2e-6,) * 3
