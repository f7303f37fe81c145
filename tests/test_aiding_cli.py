"""``inslab run`` with an ``[aiding]`` table: the aided solution beside the free one (docs/aiding.md)."""
from __future__ import annotations

import re

import numpy as np

from _aiding import PRIOR_AND_FIX
from _aiding import read_csv as _csv
from conftest import run_cli, write_file
from inslab.errormodel.models import COLUMNS

AIDED = """
[run]
duration = "1 h"
step = "0.1 s"
output_interval = "30 s"
integrator = "rk4"

[errors]
tilt = ["1 arcmin", "-0.5 arcmin"]
azimuth = "20 arcmin"
gyro_drift = ["0.01 deg/h", "-0.01 deg/h", "0.01 deg/h"]
accel_bias = ["50 ug", "-30 ug"]

[aiding]
estimate = ["gyro_drift", "accel_bias"]
seed = 4
""" + PRIOR_AND_FIX


def test_run_writes_the_aided_solution(tmp_path, capsys):
    cfg = write_file(tmp_path, AIDED)
    out = tmp_path / "res"
    code, stdout, err = run_cli(["run", str(cfg), "--out", str(out)], capsys)
    assert code == 0, err
    assert "aided (" in stdout
    ts = _csv(out / "timeseries.csv")
    ad = _csv(out / "aided.csv")
    st = _csv(out / "aided_states.csv")
    nu = _csv(out / "innovations.csv")
    np.testing.assert_array_equal(ad["t_s"], ts["t_s"])
    for c in COLUMNS:
        np.testing.assert_array_equal(ad[c], ts[c])          # the free solution, as written
        assert f"{c}.aided" in ad and f"{c}.filter_two_sigma" in ad
    # the fixes bound the aided position: inside the filter's 2 sigma (a few samples outside at most),
    # far below the free error after the first fixes
    for c in ("err_north_m", "err_east_m"):
        late = ad["t_s"] >= 600.0
        assert np.mean(np.abs(ad[f"{c}.aided"][late]) <= ad[f"{c}.filter_two_sigma"][late]) > 0.8
        assert np.max(ad[f"{c}.filter_two_sigma"][late]) < 100.0        # m: 2 x 30 m fixes + 2 min growth
        assert np.max(np.abs(ts[c])) > 4.0 * np.max(ad[f"{c}.filter_two_sigma"][late])
    # the estimated factors: the true drift x (0.01 deg/h = 4.85e-8 rad/s) is the column's scale
    assert set(st) >= {"gyro_drift_x", "gyro_drift_x.filter_two_sigma", "accel_bias_y"}
    # innovations: one per fix (every 4th sample), empty (NaN) elsewhere
    n = nu["position_fix.north_m"]
    assert np.isfinite(n[::4]).all() and np.isnan(n[1::4]).all()
    assert np.mean(np.abs(n[::4]) <= nu["position_fix.north_m.two_sigma"][::4]) > 0.8


_AIDED_LINE = re.compile(r"aided \((\d+) updates, .*?\): final radial error (\d+\.\d) m \(free (\d+\.\d) m\), "
                         r"filter 2 sigma (\d+\.\d) m")


def test_printed_aided_line_is_the_written_files(tmp_path, capsys):
    """The console line of an aided run (updates, final aided and free radial error, filter 2 sigma)
    recomputed from the files it says it wrote: the hypot of the last row's north/east columns of
    aided.csv (and of timeseries.csv for the free one), the count of finite innovations per stream
    in innovations.csv; each to the 0.1 m printed."""
    cfg = write_file(tmp_path, AIDED)
    out = tmp_path / "res"
    code, stdout, err = run_cli(["run", str(cfg), "--out", str(out)], capsys)
    assert code == 0, err
    m = _AIDED_LINE.search(" ".join(stdout.split()))          # rich may wrap the line
    assert m, stdout
    updates, radial, free, two = int(m.group(1)), float(m.group(2)), float(m.group(3)), float(m.group(4))
    ad = _csv(out / "aided.csv")
    ts = _csv(out / "timeseries.csv")
    nu = _csv(out / "innovations.csv")
    streams = {k.split(".")[0] for k in nu if k != "t_s"}
    assert streams == {"position_fix"}
    want_updates = 0
    for s in streams:
        comps = [k for k in nu if k.startswith(s + ".") and not k.endswith(".two_sigma")]
        finite = np.isfinite(np.stack([nu[k] for k in comps]))
        assert (finite == finite[0]).all()                     # a stream updates both components or none
        want_updates += int(finite[0].sum())
    assert updates == want_updates == 31                       # fixes every 2 min at t = 0, 2, ..., 60 min
    half = 0.05 + 1e-6                                         # half the last printed digit (+ the CSV's 10 digits)
    assert abs(radial - np.hypot(ad["err_north_m.aided"][-1], ad["err_east_m.aided"][-1])) <= half
    assert abs(free - np.hypot(ad["err_north_m"][-1], ad["err_east_m"][-1])) <= half
    assert abs(free - np.hypot(ts["err_north_m"][-1], ts["err_east_m"][-1])) <= half
    assert abs(two - np.hypot(ad["err_north_m.filter_two_sigma"][-1], ad["err_east_m.filter_two_sigma"][-1])) <= half
    assert radial < two < free                                 # the fixes bound the error (the check can fail)


def test_aiding_mistake_is_one_message_exit_2(tmp_path, capsys):
    cfg = write_file(tmp_path, AIDED.replace('interval = "2 min"', 'interval = "45 s"'))
    code, _, err = run_cli(["run", str(cfg), "--out", str(tmp_path / "res")], capsys)
    assert code == 2
    assert "aiding.position_fix.interval" in err and "whole multiple" in err
    assert "Traceback" not in err
    cfg = write_file(tmp_path, AIDED.replace("[aiding.position_fix]", "[aiding.position_fixes]"))
    code, _, err = run_cli(["run", str(cfg), "--out", str(tmp_path / "res")], capsys)
    assert code == 2 and "aiding.position_fixes" in err and "Traceback" not in err
