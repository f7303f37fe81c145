"""Datasheet forms of [noise]: PSD sides, the Allan floor as a Gauss-Markov process, their errors."""
import math

import numpy as np
import pytest
from scipy.integrate import quad

import inslab
from inslab._exceptions import ConfigError
from inslab.noise.datasheet import FLICKER_FLOOR, GM_PEAK_RATIO, GM_PEAK_TAU, floor_from_gm, gm_from_floor, gm_peak

DEG_H = math.pi / 180 / 3600          # 1 deg/h in rad/s
UG = 9.80665e-6                       # 1 ug in m/s^2


def _noise(table):
    return inslab.load_scenario({"noise": table}).noise


def _gm_avar_from_psd(tau, sigma, T):
    """Allan variance of a Gauss-Markov process from its one-sided PSD 4 sigma^2 T / (1 + (2 pi f T)^2)
    and the Allan transfer function 2 sin^4(pi f tau) / (pi f tau)^2 (numerical quadrature: an
    independent route to the closed form used by inslab)."""
    def integrand(u):  # u = pi f tau
        f = u / (math.pi * tau)
        s1 = 4 * sigma ** 2 * T / (1 + (2 * math.pi * f * T) ** 2)
        return 2 * s1 * math.sin(u) ** 4 / u ** 2 / (math.pi * tau)
    edges = np.arange(0.0, 400.0 * math.pi, math.pi)
    return sum(quad(integrand, a, b, limit=200)[0] for a, b in zip(edges[:-1], edges[1:]))


def test_gm_peak_constants_from_the_psd():
    # the stored constants equal the closed-form optimum (x: the maximum is flat, so it is
    # located to ~sqrt(machine eps), 1e-6; the value to 1e-9, its rounding) ...
    x, r = gm_peak()
    assert abs(x - GM_PEAK_TAU) < 1e-6 and abs(r - GM_PEAK_RATIO) < 1e-9
    # ... and the PSD route gives the same peak: value at x* within 1e-5 relative (quadrature
    # to 400 lobes leaves < 1e-6 of the integral), and the neighbours 1 % away are lower
    peak = math.sqrt(_gm_avar_from_psd(GM_PEAK_TAU, 1.0, 1.0))
    assert abs(peak - GM_PEAK_RATIO) < 1e-5
    for k in (0.99, 1.01):
        assert math.sqrt(_gm_avar_from_psd(GM_PEAK_TAU * k, 1.0, 1.0)) < peak
    assert abs(FLICKER_FLOOR - 0.6643) < 1e-4   # sqrt(2 ln 2 / pi), IEEE Std 952


def test_floor_round_trip_and_values():
    s, t = gm_from_floor(0.01 * DEG_H, 100.0)
    assert s == pytest.approx(0.01 * DEG_H / 0.6173642831, rel=1e-9)
    assert t == pytest.approx(100.0 / 1.8926178606, rel=1e-9)
    f, tf = floor_from_gm(s, t)
    assert f == pytest.approx(0.01 * DEG_H, rel=1e-12) and tf == pytest.approx(100.0, rel=1e-12)


def test_psd_one_and_two_sided():
    # white rate noise of two-sided PSD S has N = sqrt(S); one-sided S1 = 2 N^2
    two = _noise({"gyro_arw_psd": "1e-6 (deg/h)**2/Hz", "psd_sided": "two"})
    one = _noise({"gyro_arw_psd": "1e-6 (deg/h)**2/Hz", "psd_sided": "one"})
    assert two.gyro_arw[0] == pytest.approx(1e-3 * DEG_H, rel=1e-12)        # 1e-3 deg/h/sqrt(Hz)
    assert one.gyro_arw[2] == pytest.approx(1e-3 * DEG_H / math.sqrt(2), rel=1e-12)
    acc = _noise({"accel_vrw_psd": ["400 ug**2/Hz", "100 ug**2/Hz"], "psd_sided": "two"})
    assert acc.accel_vrw == pytest.approx((20 * UG, 10 * UG), rel=1e-12)
    # the same as the density written directly
    direct = _noise({"gyro_arw": "0.001 deg/h/Hz**0.5"})
    assert two.gyro_arw == pytest.approx(direct.gyro_arw, rel=1e-12)


def test_one_sided_psd_of_white_samples():
    # an independent check of the factor: the one-sided periodogram of the model's own white
    # rate samples (N / sqrt(tau) w) averages 2 N^2; 64 segments x 2048 bins -> 0.3 % sd, 2 %
    # tolerance (> 6 sd)
    from scipy.signal import welch

    N, tau = 1e-3, 0.01
    w = np.random.default_rng(5).standard_normal(64 * 4096) * N / math.sqrt(tau)
    f, p = welch(w, fs=1 / tau, nperseg=4096, return_onesided=True, detrend=False)
    assert np.mean(p[1:-1]) == pytest.approx(2 * N ** 2, rel=0.02)
    n = _noise({"gyro_arw_psd": f"{np.mean(p[1:-1]) / DEG_H ** 2:.8g} (deg/h)**2/Hz", "psd_sided": "one"})
    assert n.gyro_arw[0] == pytest.approx(N, rel=0.01)


def test_floor_keys_give_gauss_markov():
    n = _noise({"gyro_bias_instability_floor": ["0.01 deg/h", "0.02 deg/h", "0 deg/h"], "gyro_floor_time": "100 s",
                "accel_bias_instability_floor": "50 ug", "accel_floor_time": ["1 h", "30 min"]})
    assert n.gyro_bias_instability[1] == pytest.approx(0.02 * DEG_H / GM_PEAK_RATIO, rel=1e-12)
    assert n.gyro_bias_instability[2] == 0.0
    assert n.gyro_correlation_time == pytest.approx((100 / GM_PEAK_TAU,) * 3, rel=1e-12)
    assert n.accel_bias_instability[0] == pytest.approx(50 * UG / GM_PEAK_RATIO, rel=1e-12)
    assert n.accel_correlation_time == pytest.approx((3600 / GM_PEAK_TAU, 1800 / GM_PEAK_TAU), rel=1e-12)
    # and the Allan deviation of that process peaks at the floor, where it was read
    from inslab.noise.allan import allan_variance_theory

    tau = np.geomspace(1, 1e4, 20001)
    a = np.sqrt(allan_variance_theory(tau, bias_instability=n.gyro_bias_instability[0],
                                      correlation_time=n.gyro_correlation_time[0]))
    assert a.max() == pytest.approx(0.01 * DEG_H, rel=1e-6)
    assert tau[np.argmax(a)] == pytest.approx(100.0, rel=2e-3)   # grid step 0.046 %, flat peak


@pytest.mark.parametrize("table, words", [
    ({"gyro_arw_psd": "1e-6 (deg/h)**2/Hz"}, "noise.psd_sided"),
    ({"gyro_arw_psd": "1e-6 (deg/h)**2/Hz", "psd_sided": "both"}, 'noise.psd_sided = "both"'),
    ({"gyro_arw_psd": "1e-6 deg/h/Hz", "psd_sided": "one"}, "angle squared"),
    ({"accel_vrw_psd": "1e-6 (deg/h)**2/Hz", "psd_sided": "one"}, "noise.accel_vrw_psd"),
    ({"gyro_arw_psd": "1e-6 (deg/h)**2/Hz", "gyro_arw": "0.1 deg/h**0.5", "psd_sided": "one"}, "keep one"),
    ({"gyro_bias_instability_floor": "0.01 deg/h"}, "noise.gyro_floor_time"),
    ({"gyro_bias_instability_floor": "0.01 deg/h", "gyro_floor_time": "1 s", "gyro_correlation_time": "1 h"},
     "keep one"),
    ({"gyro_bias_instability_floor": "0.01 deg/h", "gyro_bias_instability": "0.01 deg/h",
      "gyro_floor_time": "1 s"}, "keep one"),
    ({"accel_floor_time": "1 s"}, "noise.accel_bias_instability_floor"),
    ({"psd_sided": "one"}, "neither"),
    ({"gyro_bias_instability_floor": "-0.01 deg/h", "gyro_floor_time": "1 s"}, "negative"),
    ({"gyro_bias_instability_floor": ["0.01 deg/h"] * 2, "gyro_floor_time": "1 s"}, "exactly 3"),
])
def test_datasheet_errors(table, words):
    with pytest.raises(ConfigError) as e:
        _noise(table)
    assert words in str(e.value)


def test_datasheet_error_exit_code(tmp_path):
    from inslab.cli import run_cli

    p = tmp_path / "s.toml"
    p.write_text('[run]\nduration = "10 s"\n[noise]\ngyro_arw_psd = "1e-6 (deg/h)**2/Hz"\n')
    assert run_cli(["run", str(p), "--out", str(tmp_path / "o")]) == 2


@pytest.mark.parametrize("table, n_deg_sqrt_h, sigma_deg_h, t_s", [
    ({"gyro_arw": "0.002 deg/h**0.5", "gyro_bias_instability_floor": "0.003 deg/h", "gyro_floor_time": "1000 s",
      "gyro_rrw": "0.0005 deg/h**1.5"}, 0.002, 0.00486, 528),
    ({"gyro_arw_psd": "18 (deg/h)**2/Hz", "psd_sided": "one", "gyro_bias_instability_floor": "0.5 deg/h",
      "gyro_floor_time": "100 s"}, 0.05, 0.810, 52.8),
    ({"gyro_arw": "0.005 deg/s/Hz**0.5", "gyro_bias_instability_floor": "5 deg/h", "gyro_floor_time": "50 s"},
     0.3, 8.10, 26.4),
])
def test_sensor_classes_of_the_docs(table, n_deg_sqrt_h, sigma_deg_h, t_s):
    # the three rows of docs/stochastic.md "Datasheet figures", to the digits printed there
    n = _noise(table)
    assert n.gyro_arw[0] == pytest.approx(n_deg_sqrt_h * math.pi / 180 / 60, rel=1e-9)
    assert n.gyro_bias_instability[0] == pytest.approx(sigma_deg_h * DEG_H, rel=1e-3)
    assert n.gyro_correlation_time[0] == pytest.approx(t_s, rel=1e-3)
