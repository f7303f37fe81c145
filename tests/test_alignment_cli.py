"""Alignment from configs, the API and the command line: the [alignment] table, 'inslab align',
'inslab run' aligning first (navigation from the alignment's end state)."""
import json
import math

import numpy as np
import pytest

from inslab.alignment import align
from inslab.alignment.closed_forms import gyrocompass_azimuth
from inslab.config import ConfigError, load_scenario
from inslab.earth import WGS84
from inslab.simulation import simulate

from conftest import run_cli, write_file

ARCMIN = math.radians(1.0 / 60.0)
DEG_H = math.radians(1.0) / 3600.0

CFG = """
[run]
duration = "10 min"
step = "0.5 s"
output_interval = "30 s"

[start]
latitude = "50 deg"
longitude = "10 deg"
track = "20 deg"

[errors]
gyro_drift = ["0.01 deg/h", "-0.01 deg/h", "0.05 deg/h"]
accel_bias = ["100 ug", "50 ug"]

[alignment]
mode = "normal_10"
initial_tilt = ["30 arcmin", "-20 arcmin"]
initial_azimuth = "3 deg"
output_interval = "5 s"

[alignment.stages.gyrocompass]
duration = "1200 s"
"""


def test_alignment_table_is_parsed_in_si():
    sc = load_scenario({"alignment": {"mode": "double_gyrocompassing", "initial_azimuth": "5 deg",
                                      "initial_tilt": ["1 deg", "-1 deg"], "turn_error": "2 arcmin",
                                      "drift_change": ["0.001 deg/h", "0 deg/h", "0 deg/h"], "model": "small_angle",
                                      "sway": {"amplitude": "1 arcmin", "period": "2 s", "lever": "1.5 m"},
                                      "stages": {"gyrocompass_2": {"azimuth_time_constant": "70 s",
                                                                   "azimuth_damping": 0.8}}}})
    a = sc.alignment
    assert a.mode == "double_gyrocompassing" and a.model == "small_angle"
    assert a.initial_azimuth == pytest.approx(math.radians(5.0))
    assert a.initial_tilt == pytest.approx((math.radians(1.0), -math.radians(1.0)))
    assert a.turn_error == pytest.approx(2 * ARCMIN)
    assert a.drift_change[0] == pytest.approx(0.001 * DEG_H)
    assert (a.sway_amplitude, a.sway_period, a.sway_lever) == pytest.approx((ARCMIN, 2.0, 1.5))
    assert dict(a.stages)["gyrocompass_2"] == (("azimuth_time_constant", 70.0), ("azimuth_damping", 0.8))
    assert load_scenario({}).alignment is None


@pytest.mark.parametrize("table, needle", [
    ({"alignment": {"mode": "normal15"}}, 'did you mean "normal_15"'),
    ({"alignment": {"model": "exakt"}}, "alignment.model"),
    ({"alignment": {"stages": {"gyro": {"duration": "10 s"}}}}, "has the stages level, gyrocompass"),
    ({"alignment": {"stages": {"gyrocompass": {"time_constant": "10 s"}}}}, "alignment.stages.gyrocompass.time_constant"),
    ({"alignment": {"stages": {"gyrocompass": {"level_damping": 1.5}}}}, "damping ratio between 0 and 1"),
    ({"alignment": {"stages": {"level": {"level_order": 4}}}}, "2 or 3"),
    ({"alignment": {"stages": {"level": {"duration": "61.5 s"}}}}, "whole multiple"),
    ({"alignment": {"initial_tilt": "1 deg"}}, "exactly 2 values"),
    ({"alignment": {"initial_azimuth": "5 m"}}, "alignment.initial_azimuth"),
    ({"alignment": {"colour": "red"}}, 'unknown key "alignment.colour"'),
    ({"alignment": {}, "errors": {"azimuth": "5 arcmin"}}, "alignment.initial_azimuth"),
    ({"alignment": {}, "start": {"latitude": "89.5 deg"}}, "start.latitude"),
])
def test_bad_alignment_table_names_the_key(table, needle):
    with pytest.raises(ConfigError) as exc:
        load_scenario(table)
    assert needle in str(exc.value)


def test_emergency_levelling_allowed_near_the_pole():
    sc = load_scenario({"alignment": {"mode": "emergency"}, "start": {"latitude": "89.5 deg"}})
    assert sc.alignment.mode == "emergency"


def test_align_api_and_closed_form(tmp_path):
    sc = load_scenario(write_file(tmp_path, CFG))
    res = align(sc)
    lat, track = math.radians(50.0), math.radians(20.0)
    want = gyrocompass_azimuth(lat, track, sc.errors.gyro_drift, sc.errors.accel_bias,
                               float(WGS84.normal_gravity(lat)))
    # 1200 s of gyrocompassing = 20 azimuth time constants from 3 deg: settled to < 1e-3'
    assert res.final["alpha_z_arcmin"] == pytest.approx(want / ARCMIN, abs=1e-3)
    assert res.alpha_rad[2] == pytest.approx(want, abs=1e-3 * ARCMIN)
    assert set(res.stage_ends) == {"level", "gyrocompass"}
    assert res.columns["t_s"][-1] == pytest.approx(1260.0)
    # the NumPy twin gives the same end state (quaternion vs rotation matrix: < 1e-8 rad)
    tw = align(sc, backend="numpy")
    assert np.allclose(tw.alpha_rad, res.alpha_rad, atol=1e-8)


def test_cli_align_writes_csv_summary_plot(tmp_path, capsys):
    cfg = write_file(tmp_path, CFG)
    out = tmp_path / "al"
    code, stdout, _ = run_cli(["align", str(cfg), "--out", str(out)], capsys)
    assert code == 0 and "gyrocompass" in stdout
    header = (out / "alignment.csv").read_text().splitlines()[0].split(",")
    assert header[:5] == ["t_s", "stage", "alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin"]
    assert "s_east_deg_h" in header and "c_z_deg_h" in header
    data = np.loadtxt(out / "alignment.csv", delimiter=",", skiprows=1)
    summ = json.loads((out / "summary.json").read_text())["alignment"]
    for i, k in enumerate(("alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin")):
        assert summ["final"][k] == pytest.approx(data[-1, 2 + i], rel=1e-9)
    assert (out / "plots" / "alignment.png").read_bytes()[:4] == b"\x89PNG"
    # --mode on a scenario without [alignment]; bad mode: exit 2 with a message
    plain = write_file(tmp_path, CFG.split("[alignment]")[0], "plain.toml")
    code, stdout, _ = run_cli(["align", str(plain), "--mode", "emergency", "--out", str(tmp_path / "e")], capsys)
    assert code == 0 and (tmp_path / "e" / "alignment.csv").exists()
    code, _, err = run_cli(["align", str(plain), "--out", str(tmp_path / "x")], capsys)
    assert code == 2 and "no [alignment] table" in err
    code, _, err = run_cli(["align", str(plain), "--mode", "normal", "--out", str(tmp_path / "x")], capsys)
    assert code == 2 and "--mode" in err


def test_run_aligns_first_and_navigates_from_the_end_state(tmp_path, capsys):
    cfg = write_file(tmp_path, CFG)
    out = tmp_path / "run"
    code, stdout, _ = run_cli(["run", str(cfg), "--out", str(out)], capsys)
    assert code == 0
    summ = json.loads((out / "summary.json").read_text())
    fin = summ["alignment"]["final"]
    ts = np.genfromtxt(out / "timeseries.csv", delimiter=",", names=True)
    # navigation time starts at 0 when the alignment ends, from the alignment's angles
    assert ts["t_s"][0] == 0.0
    for k in ("alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin"):
        assert ts[k][0] == pytest.approx(fin[k], rel=1e-9, abs=1e-12)
    assert (out / "alignment.csv").exists() and (out / "plots" / "alignment.png").exists()
    # the same as navigating from those angles given as factors
    sc = load_scenario(cfg)
    r = simulate(sc)
    base = load_scenario(CFG_NAV(fin))
    r2 = simulate(base)
    for name in ("err_north_m", "err_east_m", "alpha_z_arcmin"):
        # the angles went through a decimal print (10 significant digits) in CFG_NAV
        np.testing.assert_allclose(r[name], r2[name], rtol=1e-7, atol=1e-6)
    assert r.alignment is not None and r2.alignment is None


def CFG_NAV(fin):
    """The scenario of CFG without [alignment], its initial angles those the alignment left."""
    return {"run": {"duration": "10 min", "step": "0.5 s", "output_interval": "30 s"},
            "start": {"latitude": "50 deg", "longitude": "10 deg", "track": "20 deg"},
            "errors": {"gyro_drift": ["0.01 deg/h", "-0.01 deg/h", "0.05 deg/h"],
                       "accel_bias": ["100 ug", "50 ug"],
                       "tilt": [f"{fin['alpha_x_arcmin']:.10g} arcmin", f"{fin['alpha_y_arcmin']:.10g} arcmin"],
                       "azimuth": f"{fin['alpha_z_arcmin']:.10g} arcmin"}}


@pytest.mark.parametrize("mode", ["emergency", "accelerated", "normal_10", "normal_15", "double_gyrocompassing"])
def test_every_mode_runs_from_the_cli(tmp_path, capsys, mode):
    plain = write_file(tmp_path, CFG.split("[alignment]")[0], "plain.toml")
    out = tmp_path / mode
    code, stdout, _ = run_cli(["align", str(plain), "--mode", mode, "--out", str(out)], capsys)
    assert code == 0
    summ = json.loads((out / "summary.json").read_text())["alignment"]
    assert summ["mode"] == mode and summ["duration_s"] == pytest.approx(
        {"emergency": 90, "accelerated": 180, "normal_10": 600, "normal_15": 900, "double_gyrocompassing": 1500}[mode])
    data = np.genfromtxt(out / "alignment.csv", delimiter=",", names=True)
    assert data["t_s"][-1] == pytest.approx(summ["duration_s"])
    assert summ["final"]["alpha_z_arcmin"] == pytest.approx(data["alpha_z_arcmin"][-1], rel=1e-9)
