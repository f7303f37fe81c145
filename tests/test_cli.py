"""The command line: outputs, the config contract's bad-input cases, exit codes."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from inslab import cli
from inslab.config import load_scenario
from inslab.simulation import ATTITUDE_COLUMNS, COLUMNS, simulate

from conftest import run_cli, write_file

SHORT = """
[run]
duration = "10 min"
step = "0.5 s"
output_interval = "30 s"

[start]
latitude = "45 deg"
longitude = "10 deg"
track = "0 deg"

[errors]
accel_bias = ["100 ug", "0 ug"]
gyro_drift = ["0 deg/h", "0.01 deg/h", "0 deg/h"]
"""


def test_run_writes_timeseries_summary_and_plots(tmp_path, capsys):
    cfg = write_file(tmp_path, SHORT)
    out = tmp_path / "res"
    code, stdout, _ = run_cli(["run", str(cfg), "--out", str(out)], capsys)
    assert code == 0
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header == list(COLUMNS) + list(ATTITUDE_COLUMNS)
    data = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1)
    assert data.shape == (21, len(COLUMNS) + len(ATTITUDE_COLUMNS))
    np.testing.assert_allclose(data[:, 0], np.arange(0, 601, 30))
    # the file holds exactly what the API computes
    r = simulate(load_scenario(cfg))
    for i, name in enumerate(COLUMNS):
        np.testing.assert_allclose(data[:, i], r[name], rtol=1e-9, atol=1e-12, err_msg=name)
    summ = json.loads((out / "summary.json").read_text())
    assert set(summ) >= {"final", "max_abs", "scenario"}
    assert summ["final"]["err_north_m"] == pytest.approx(r["err_north_m"][-1], rel=1e-12)
    assert summ["max_abs"]["err_north_m"] == pytest.approx(np.max(np.abs(r["err_north_m"])), rel=1e-12)
    assert summ["scenario"]["run"]["step"] == 0.5
    assert summ["scenario"]["errors"]["accel_bias"][0] == pytest.approx(9.80665e-4)
    for name in ("position", "velocity", "angles"):
        png = out / "plots" / f"{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "err_north_m" in stdout
    # no temporary files left behind
    assert not [p for p in out.rglob(".*.tmp")]


BAD = [
    ('[run]\nstep = "0 s"\n', "run.step"),
    ('[run]\nstep = "nan s"\n', "run.step"),
    ('[run]\nstep = "0.3 s"\noutput_interval = "1 s"\n', "run.output_interval"),
    ('[run]\nstpe = "0.1 s"\n', 'did you mean "run.step"'),
    ('[start]\nlatitude = "95 deg"\n', "start.latitude"),
    ('[errors]\naccel_bias = ["5 m", "0 ug"]\n', "errors.accel_bias[0]"),
    ('[motion]\nkind = "route"\nspeed = "250 m/s"\nto = { latitude = "-55.75 deg", longitude = "-142.38 deg" }\n', "antipod"),
    ('[earth]\nmodel = "GRS99"\n', "earth.model"),
    ('[run]\nintegrator = "euler2"\n', "run.integrator"),
    ("[run\nstep=", "invalid TOML"),
]


@pytest.mark.parametrize("text,needle", BAD)
def test_bad_input_exit_2_with_a_clear_message(tmp_path, capsys, text, needle):
    cfg = write_file(tmp_path, text)
    out = tmp_path / "res"
    code, _, err = run_cli(["run", str(cfg), "--out", str(out)], capsys)
    assert code == 2
    assert needle in err
    assert "Traceback" not in err
    assert not out.exists()  # nothing written


def test_missing_file_exit_2(tmp_path, capsys):
    code, _, err = run_cli(["run", str(tmp_path / "nope.toml")], capsys)
    assert code == 2 and "not found" in err


def test_failed_run_keeps_previous_results(tmp_path, capsys):
    """A bad config must not clobber results already in the output folder."""
    out = tmp_path / "res"
    code, _, _ = run_cli(["run", str(write_file(tmp_path, SHORT)), "--out", str(out)], capsys)
    before = (out / "timeseries.csv").read_bytes()
    code, _, _ = run_cli(["run", str(write_file(tmp_path, '[run]\nstep = "-1 s"\n', "bad.toml")), "--out", str(out)], capsys)
    assert code == 2
    assert (out / "timeseries.csv").read_bytes() == before


def test_sweep_and_montecarlo(tmp_path, capsys):
    cfg = write_file(tmp_path, SHORT)
    out = tmp_path / "sw"
    code, _, _ = run_cli(["sweep", str(cfg), "--factor", "gyro_drift[1]", "--values", "0 deg/h,0.01 deg/h,0.02 deg/h",
                       "--out", str(out)], capsys)
    assert code == 0
    m = np.genfromtxt(out / "members.csv", delimiter=",", names=True)
    np.testing.assert_allclose(m["gyro_drift1_si"], np.radians([0, 0.01, 0.02]) / 3600)
    assert (out / "stats.csv").exists() and (out / "plots" / "family.png").exists()
    sig = write_file(tmp_path, '[errors]\naccel_bias = ["100 ug", "100 ug"]\n', "sig.toml")
    out = tmp_path / "mc"
    code, _, _ = run_cli(["montecarlo", str(cfg), "--members", "50", "--sigma-file", str(sig), "--seed", "1",
                       "--out", str(out)], capsys)
    assert code == 0
    m = np.genfromtxt(out / "members.csv", delimiter=",", names=True)
    assert m.shape == (50,)
    assert (out / "plots" / "envelope.png").exists()


@pytest.mark.parametrize("args,needle", [
    (["--factor", "gyro_drift", "--values", "1 deg/h"], "gyro_drift[0]"),
    (["--factor", "gyro_drfit[1]", "--values", "1 deg/h"], "did you mean 'gyro_drift'"),
    (["--factor", "gyro_drift[1]", "--values", "1 m"], "errors.gyro_drift[1]"),
])
def test_sweep_bad_factor(tmp_path, capsys, args, needle):
    code, _, err = run_cli(["sweep", str(write_file(tmp_path, SHORT)), *args, "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and needle in err and "Traceback" not in err


def test_console_script_demo_runs_in_a_fresh_process(tmp_path):
    """`inslab demo` as a user types it (the README's first command)."""
    env = dict(os.environ, MPLBACKEND="Agg")
    p = subprocess.run([sys.executable, "-m", "inslab.cli", "demo", "--out", str(tmp_path / "demo")],
                       capture_output=True, text=True, env=env, timeout=300)
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "demo" / "timeseries.csv").exists()
    assert "err_north_m" in p.stdout


CMP = """
[run]
duration = "2 h"
step = "1 s"
output_interval = "60 s"
integrator = "rk4"
[earth]
model = "sphere"
gravity = "9.80665 m/s^2"
[start]
latitude = "45 deg"
track = "0 deg"
[errors]
gyro_drift = ["0 deg/h", "0.01 deg/h", "0 deg/h"]
"""


def test_compare_writes_csv_json_plots(tmp_path, capsys):
    out = tmp_path / "cmp"
    code, stdout, _ = run_cli(["compare", str(write_file(tmp_path, CMP)), "--out", str(out)], capsys)
    assert code == 0
    header = (out / "compare.csv").read_text().splitlines()[0].split(",")
    for name in ("err_north_m", "err_east_m", "err_vn_mps", "err_ve_mps", "err_track_arcmin",
                 "alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin"):
        assert [f"{name}.direct", f"{name}.linear", f"{name}.closed"] == header[header.index(f"{name}.direct"):][:3]
        assert (out / "plots" / f"compare_{name}.png").exists()
    metrics = json.loads((out / "compare.json").read_text())
    # a 0.01 deg/h drift over 2 h: the linear model within 0.1 % of the 2.6 km peak
    assert metrics["metrics"]["err_north_m"]["linear"] < 1e-3
    assert metrics["closed_kind"] == "foucault"


def test_derive_prints_and_writes_the_jacobians(tmp_path, capsys):
    out = tmp_path / "eq.md"
    code, stdout, _ = run_cli(["derive", "--out", str(out)], capsys)
    assert code == 0
    text = out.read_text()
    assert "$$" in text and "F" in stdout


def test_study_cli_quick_and_bad_names(tmp_path, capsys):
    code, stdout, _ = run_cli(["study", "gravity", "--quick", "--out", str(tmp_path / "g")], capsys)
    assert code == 0 and (tmp_path / "g" / "gravity.json").exists()
    code, _, err = run_cli(["study", "gravty", "--quick"], capsys)
    assert code == 2 and "did you mean 'gravity'" in err
    code, _, err = run_cli(["study", "requirements", "--quick", "--spec", str(tmp_path / "nope.toml")], capsys)
    assert code == 2 and "nope.toml" in err and "Traceback" not in err
    code, _, err = run_cli(["study", "sphere", "--spec", "802M"], capsys)
    assert code == 2 and "only the requirements study" in err


def test_progress_bar_appears_only_for_long_work_on_a_terminal(capsys):
    import io

    from rich.console import Console

    def term():
        return Console(file=io.StringIO(), force_terminal=True)

    bar = cli.LazyProgress("work", delay=3600.0, console=term())
    bar(1, 10)
    assert bar._progress is None  # a quick job shows no bar
    bar = cli.LazyProgress("work", delay=0.0, console=Console(file=io.StringIO(), force_terminal=False))
    bar(1, 10)
    assert bar._progress is None  # not a terminal (a pipe, a log file): no bar
    console = term()
    bar = cli.LazyProgress("work", delay=0.0, console=console)
    bar(1, 10)
    assert bar._progress is not None
    bar(5, 10)
    bar.close()
    text = console.file.getvalue()
    assert "work" in text and "50.0%" in text  # the bar with its percentage (and ETA column)


def test_result_plot_api(tmp_path):
    r = simulate(load_scenario({"run": {"duration": "10 min", "step": "1 s", "output_interval": "60 s"},
                                "errors": {"accel_bias": ["100 ug", "0 ug"]}}))
    figs = r.plot()
    assert set(figs) == {"position", "velocity", "angles"}
    ax = figs["position"].axes[0]
    assert ax.get_ylabel() == "position error [m]" and ax.get_xlabel() == "time [min]"
    r.plot(tmp_path)
    assert (tmp_path / "position.png").exists()
    try:
        import pandas  # noqa: F401
    except ImportError:
        with pytest.raises(ImportError, match="pip install pandas"):
            r.to_pandas()
    else:
        df = r.to_pandas()
        assert list(df.columns) == list(COLUMNS) + list(ATTITUDE_COLUMNS)
