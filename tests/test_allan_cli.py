"""``inslab allan``: the deviation against allantools, the outputs, the snippet, bad files."""
import json
import math
import tomllib

import numpy as np
import pytest

from inslab.cli import run_cli
from inslab.noise.allan import allan_deviation, octave_factors
from inslab.noise.allan_fit import simulate

DEG_H = math.pi / 180 / 3600
TAU0 = 0.1


def test_oadev_equals_allantools():
    allantools = pytest.importorskip("allantools")
    rng = np.random.default_rng(1)
    y = simulate([1e-4, 1e-6, 1e-9, 1e-12, 1e-15], TAU0, 5000, rng)[0] + 3.0   # an offset too
    m = octave_factors(y.size)
    ours = allan_deviation(y, TAU0, m)
    taus, dev, _err, _n = allantools.oadev(y, rate=1 / TAU0, data_type="freq", taus=m * TAU0)
    assert np.allclose(taus, ours.tau, rtol=1e-12)
    # the same estimator in two codes: round-off of sums of 5000 terms, 1e-10 relative
    np.testing.assert_allclose(ours.adev, dev, rtol=1e-10)
    # and for increments (phase data) turned into rates by the log reader's division
    x = np.concatenate([[0.0], np.cumsum(y * TAU0)])
    _t, dev_x, _e, _n = allantools.oadev(x, rate=1 / TAU0, data_type="phase", taus=m * TAU0)
    np.testing.assert_allclose(ours.adev, dev_x, rtol=1e-9)


def _write_log(path, y, header=("time [s]", "gx [deg/h]", "gy [deg/h]", "gz [deg/h]"), scale=1 / DEG_H):
    t = np.arange(y.shape[1]) * TAU0
    rows = [",".join(header)] + [",".join([f"{t[i]:.4f}"] + [f"{v:.12g}" for v in y[:, i] * scale])
                                 for i in range(y.shape[1])]
    path.write_text("\n".join(rows) + "\n")


@pytest.fixture(scope="module")
def run_out(tmp_path_factory):
    d = tmp_path_factory.mktemp("allan")
    # 0.002 deg/sqrt(h) and a flicker floor of 0.664 * 0.05 deg/h: the random walk dominates
    # below ~10 s, the floor above, both visible in 2^14 samples of 0.1 s
    y = simulate([0.0, (0.002 * math.pi / 180 / 60) ** 2, (0.05 * DEG_H) ** 2, 0.0, 0.0], TAU0, 2 ** 14,
                 np.random.default_rng(2), 3)
    _write_log(d / "log.csv", y)
    code = run_cli(["allan", str(d / "log.csv"), "--out", str(d / "out"), "--bootstrap", "40"])
    return d, y, code


def test_outputs(run_out):
    d, y, code = run_out
    assert code == 0
    out = d / "out"
    assert {p.name for p in out.iterdir()} >= {"allan.csv", "fit.json", "allan.png", "noise.toml"}
    assert (out / "allan.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the CSV's deviation is the estimator's on the same series, in deg/h (values written
    # to 10 digits -> 1e-9 relative)
    rows = np.loadtxt(out / "allan.csv", delimiter=",", skiprows=1)
    ref = allan_deviation(y[1], TAU0)
    np.testing.assert_allclose(rows[:, 0], ref.tau, rtol=1e-9)
    np.testing.assert_allclose(rows[:, 4], ref.adev / DEG_H, rtol=2e-9)
    assert np.all(rows[:, 5] < rows[:, 4]) and np.all(rows[:, 4] < rows[:, 6])
    fit = json.loads((out / "fit.json").read_text())
    gx = fit["axes"]["gx"]
    # ARW sd ~2 % at 2^14 samples: 15 % is > 6 sd; the floor (0.0332 deg/h) sd ~15 %: a factor 1.6
    assert gx["terms"]["random_walk"]["value"] == pytest.approx(0.002, rel=0.15)
    assert 0.0332 / 1.6 < gx["floor"]["value"] < 0.0332 * 1.6
    assert gx["terms"]["random_walk"]["lo95"] < gx["terms"]["random_walk"]["value"] < \
        gx["terms"]["random_walk"]["hi95"]
    # the 'determined' flag is what the interval says: a term is determined exactly when its lower
    # bound is above 0; one that is not has [0, upper bound] (the random walk, dominant, is)
    for axis in fit["axes"].values():
        for name, term in axis["terms"].items():
            assert term["determined"] == (term["lo95"] > 0), (name, term)
            if not term["determined"]:
                assert term["lo95"] == 0 and term["hi95"] >= term["value"], (name, term)
    assert gx["terms"]["random_walk"]["determined"]


def test_snippet_loads_as_noise(run_out):
    import inslab
    from inslab.noise.datasheet import GM_PEAK_RATIO, GM_PEAK_TAU

    d, _y, _code = run_out
    text = (d / "out" / "noise.toml").read_text()
    noise = inslab.load_scenario(tomllib.loads(text)).noise
    fit = json.loads((d / "out" / "fit.json").read_text())
    for i, ax in enumerate(("gx", "gy", "gz")):
        a = fit["axes"][ax]
        # the snippet's 6 significant digits: 1e-5 relative
        assert noise.gyro_arw[i] == pytest.approx(a["terms"]["random_walk"]["si"], rel=1e-5)
        assert noise.gyro_bias_instability[i] == pytest.approx(a["floor"]["value"] * DEG_H / GM_PEAK_RATIO, rel=1e-5)
        assert noise.gyro_correlation_time[i] == pytest.approx(a["floor"]["tau_s"] / GM_PEAK_TAU, rel=1e-5)
        assert noise.gyro_rrw[i] == pytest.approx(a["terms"]["rate_random_walk"]["si"], rel=1e-5, abs=1e-20)


def test_units_option_and_increments(tmp_path):
    # angle increments [arcsec] without header units, by --units: rates = increment / tau0
    y = simulate([0.0, 1e-8, 0.0, 0.0, 0.0], TAU0, 512, np.random.default_rng(4), 1)
    arcsec = math.pi / 180 / 3600
    _write_log(tmp_path / "inc.csv", y, header=("t", "dtheta"), scale=TAU0 / arcsec)
    assert run_cli(["allan", str(tmp_path / "inc.csv"), "--out", str(tmp_path / "o"), "--units", "arcsec",
                    "--bootstrap", "20"]) == 0
    rows = np.loadtxt(tmp_path / "o" / "allan.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(rows[:, 1], allan_deviation(y[0], TAU0).adev / DEG_H, rtol=1e-8)


def test_parquet(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    y = simulate([0.0, 1e-6, 0.0, 0.0, 0.0], TAU0, 256, np.random.default_rng(6), 2)
    g = 9.80665e-6
    pq.write_table(pa.table({"time [s]": np.arange(256) * TAU0, "ax [ug]": y[0] / g, "ay [ug]": y[1] / g}),
                   tmp_path / "a.parquet")
    assert run_cli(["allan", str(tmp_path / "a.parquet"), "--out", str(tmp_path / "o"), "--bootstrap", "20"]) == 0
    text = (tmp_path / "o" / "noise.toml").read_text()
    assert "accel_vrw" in text and "accel_bias_instability_floor" in text


@pytest.mark.parametrize("content, words", [
    ("time [s],gx [deg/h]\n" + "".join(f"{i * 0.1:.1f},{i % 3}\n" for i in range(20)), "too short: 20 samples"),
    ("gx [deg/h],gy [deg/h]\n" + "1,2\n" * 100, "no time column"),
    ("time [s]\n" + "".join(f"{i}\n" for i in range(100)), "no sensor columns"),
    ("time [s],gx [furlong]\n" + "".join(f"{i},1\n" for i in range(100)), 'unknown unit "furlong"'),
    ("time [s],gx [m]\n" + "".join(f"{i},1\n" for i in range(100)), 'unknown unit "m"'),
    ("time [s],gx\n" + "".join(f"{i},1\n" for i in range(100)), "has no unit"),
    ("time [s],gx [deg/h]\n" + "".join(f"{i if i != 50 else 48},1\n" for i in range(100)),
     "time is not increasing at row 51"),
    ("time [s],gx [deg/h]\n" + "".join(f"{i if i != 30 else 29},1\n" for i in range(100)),
     "time is not increasing at row 31"),
    ("time [s],gx [deg/h]\n" + "".join(f"{i if i < 60 else i + 5},1\n" for i in range(100)),
     "not uniformly sampled: the interval before row 61"),
    ("time [s],gx [deg/h]\n" + "".join(f"{i},{'x' if i == 7 else 1}\n" for i in range(100)), "line 9"),
    ("time [s],gx [deg/h],ax [ug]\n" + "".join(f"{i},1,2\n" for i in range(100)), "one sensor kind"),
    ("time [s],gx [deg/h]\n" + "".join(f"{i},{'nan' if i == 9 else 1}\n" for i in range(100)), "row 10"),
])
def test_bad_files(tmp_path, capsys, content, words):
    p = tmp_path / "bad.csv"
    p.write_text(content)
    assert run_cli(["allan", str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert words in err and str(p) in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("args, words", [
    (["missing.csv"], "no such file"),
    (["x.xlsx"], "unknown file type"),
    (["ok.csv", "--bootstrap", "5"], "--bootstrap"),
])
def test_bad_arguments(tmp_path, capsys, monkeypatch, args, words):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "x.xlsx").write_text("a")
    (tmp_path / "ok.csv").write_text("time [s],gx [deg/h]\n" + "".join(f"{i},1\n" for i in range(100)))
    assert run_cli(["allan", *args, "--out", str(tmp_path / "o")]) == 2
    assert words in capsys.readouterr().err
