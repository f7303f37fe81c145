"""Reading track files (CSV, GPX, KML) and the track kind's mistakes: one message naming the
key and the row, exit code 2."""
from __future__ import annotations

import math
import subprocess
import sys
from datetime import datetime, timedelta, timezone

import numpy as np
import pytest
from geographiclib.geodesic import Geodesic

import inslab
from inslab._exceptions import ConfigError
from inslab.track.io import read_track

G = Geodesic.WGS84
T0 = datetime(2026, 12, 22, 5, 0, 0, tzinfo=timezone.utc)


def _points(n=40, dt=10.0, speed=200.0, lon0=37.0):
    line = G.DirectLine(55.0, lon0, 80.0, 1e6)
    return [(i * dt, line.Position(speed * i * dt)["lat2"], line.Position(speed * i * dt)["lon2"],
             1000.0 + 2.0 * i) for i in range(n)]


def _csv(path, pts, header="time [s],latitude [deg],longitude [deg],altitude [m]", fmt=None):
    with open(path, "w") as f:
        f.write(header + "\n")
        for row in pts:
            f.write((fmt(row) if fmt else ",".join(repr(float(x)) for x in row)) + "\n")
    return path


def _iso(t):
    return (T0 + timedelta(seconds=t)).isoformat().replace("+00:00", "Z")


def _check(got, pts, tol_angle=1e-12):
    p = np.array(pts)
    assert got.shape == p.shape
    np.testing.assert_allclose(got[:, 0], p[:, 0], atol=1e-6)
    np.testing.assert_allclose(np.degrees(got[:, 1:3]), p[:, 1:3], atol=tol_angle)
    np.testing.assert_allclose(got[:, 3], p[:, 3], atol=1e-6)


def test_csv_with_units_in_the_header(tmp_path):
    pts = _points()
    _check(read_track(_csv(tmp_path / "a.csv", pts)), pts)
    # minutes, radians and feet in the header: the same points (1 ft = 0.3048 m exactly)
    conv = [(t / 60.0, math.radians(la), math.radians(lo), h / 0.3048) for t, la, lo, h in pts]
    got = read_track(_csv(tmp_path / "b.csv", conv, "t (min), lat [rad], lon [rad], alt [ft]"))
    _check(got, pts, tol_angle=1e-9)
    # no units: s, deg, m; ISO 8601 times
    got = read_track(_csv(tmp_path / "c.csv", pts, "time,latitude,longitude,altitude",
                          fmt=lambda r: f"{_iso(r[0])},{r[1]!r},{r[2]!r},{r[3]!r}"))
    _check(got, pts)


def test_gpx_and_kml(tmp_path):
    pts = _points()
    gpx = ['<?xml version="1.0"?><gpx version="1.1" xmlns="http://www.topografix.com/GPX/1/1"><trk><trkseg>']
    gpx += [f'<trkpt lat="{la!r}" lon="{lo!r}"><ele>{h!r}</ele><time>{_iso(t)}</time></trkpt>' for t, la, lo, h in pts]
    gpx.append("</trkseg></trk></gpx>")
    (tmp_path / "a.gpx").write_text("".join(gpx))
    _check(read_track(tmp_path / "a.gpx"), pts)
    kml = ['<?xml version="1.0"?><kml xmlns="http://www.opengis.net/kml/2.2" '
           'xmlns:gx="http://www.google.com/kml/ext/2.2"><Placemark><gx:Track>']
    kml += [f"<when>{_iso(t)}</when>" for t, *_ in pts]
    kml += [f"<gx:coord>{lo!r} {la!r} {h!r}</gx:coord>" for t, la, lo, h in pts]
    kml.append("</gx:Track></Placemark></kml>")
    (tmp_path / "a.kml").write_text("".join(kml))
    _check(read_track(tmp_path / "a.kml"), pts)


def test_dateline_is_unwrapped(tmp_path):
    pts = _points(lon0=179.5)
    got = read_track(_csv(tmp_path / "a.csv", pts))
    assert np.all(np.abs(np.diff(got[:, 2])) < 0.01)  # no 2 pi jump between neighbours


def _circle(w, radius=500.0):
    """A geodesic circle of ``radius`` [m] flown at ``w`` [rad/s], a point every 0.5 s."""
    pts = []
    for i in range(60):
        p = G.Direct(45.0, 10.0, math.degrees(w * i * 0.5), radius)
        pts.append((0.5 * i, p["lat2"], p["lon2"], 100.0))
    return pts


def test_turn_just_below_10_g_is_accepted(tmp_path):
    """0.42 rad/s on 500 m: 88.2 m/s^2 = 0.9 x 10 g passes (the bound is not tighter than stated)."""
    sc = _load(tmp_path, _circle(0.42), {"smoothing": False})
    from inslab.motion import plan_motion

    # the largest is at an end, where the not-a-knot spline's curvature is ~(w dt)^2 = 4 % off
    assert plan_motion(sc).fit.max_lateral[0] == pytest.approx(0.42 ** 2 * 500.0, rel=0.05)


def _load(tmp_path, pts=None, motion=None, start=None):
    m = {"kind": "track", **(motion or {})}
    if pts is not None:
        m["file"] = str(_csv(tmp_path / "t.csv", pts))
    d = {"motion": m}
    if start:
        d["start"] = start
    return inslab.load_scenario(d)


@pytest.mark.parametrize("case, key, words", [
    ("backwards", "motion.file", ["row 3", "increase strictly"]),
    ("repeated", "motion.file", ["row 3", "increase strictly"]),
    ("gap", "motion.file", ["row 5", "motion.max_gap = 30 s", "40 s"]),
    ("too_few", "motion.file", ["at least 4 points"]),
    ("fast_turn", "motion.file", ["row", "lateral", "10 g"]),
    ("altitude", "motion.file", ["row 2", "altitude"]),
])
def test_bad_tracks_name_the_row(tmp_path, case, key, words):
    pts = _points()
    motion = {}
    if case == "backwards":
        pts[3] = (pts[2][0] - 1.0,) + pts[3][1:]
    elif case == "repeated":
        pts[3] = (pts[2][0],) + pts[3][1:]
    elif case == "gap":
        pts = [(t + (30.0 if i >= 5 else 0.0), *r) for i, (t, *r) in enumerate(pts)]
        motion["max_gap"] = "30 s"
    elif case == "too_few":
        pts = pts[:3]
    elif case == "fast_turn":  # a circle of 500 m radius at 0.46 rad/s: 105.8 m/s^2 = 1.08 x 10 g
        pts = _circle(0.46)
        motion["smoothing"] = False  # interpolate: GCV would smooth a turn this tight away
    elif case == "altitude":
        pts[2] = pts[2][:3] + (150e3,)
    with pytest.raises(ConfigError) as exc:
        _load(tmp_path, pts, motion)
    assert exc.value.key == key
    for w in words:
        assert w in str(exc.value)


def test_other_mistakes(tmp_path):
    pts = _points()
    with pytest.raises(ConfigError, match="exactly one of motion.file"):
        _load(tmp_path)
    with pytest.raises(ConfigError, match="both"):
        _load(tmp_path, pts, {"waypoints": [["0 s", "1 deg", "1 deg", "0 m"]] * 4})
    with pytest.raises(ConfigError, match="start.latitude.*not used"):
        _load(tmp_path, pts, start={"latitude": "10 deg"})
    with pytest.raises(ConfigError, match=r"motion.waypoints\[1\]"):
        _load(tmp_path, None, {"waypoints": [["0 s", "1 deg", "1 deg", "0 m"], ["1 s", "1 deg"]]})
    with pytest.raises(ConfigError, match=r"motion.file = \"x.csv\" is not used with motion.kind = \"cruise\""):
        inslab.load_scenario({"motion": {"kind": "cruise", "speed": "100 m/s", "file": "x.csv"}})
    with pytest.raises(ConfigError, match=r"motion.max_gap = \"1 s\" is not used with motion.kind = \"flight\""):
        inslab.load_scenario({"motion": {"kind": "flight", "max_gap": "1 s"}})
    with pytest.raises(ConfigError, match="file not found"):
        _load(tmp_path, None, {"file": str(tmp_path / "missing.csv")})
    (tmp_path / "x.dat").write_text("")
    with pytest.raises(ConfigError, match=r"\.csv"):
        _load(tmp_path, None, {"file": str(tmp_path / "x.dat")})
    _csv(tmp_path / "h.csv", pts, "time,lat,lon")
    with pytest.raises(ConfigError, match="missing altitude"):
        _load(tmp_path, None, {"file": str(tmp_path / "h.csv")})
    _csv(tmp_path / "u.csv", pts, "time [s],lat [m],lon,alt")
    with pytest.raises(ConfigError, match="not a unit of angle"):
        _load(tmp_path, None, {"file": str(tmp_path / "u.csv")})


def test_cli_exit_code_2_and_relative_file(tmp_path):
    """A relative motion.file is read beside the scenario; a bad row: one line, exit 2."""
    pts = _points()
    pts[7] = (pts[6][0],) + pts[7][1:]
    _csv(tmp_path / "bad.csv", pts)
    (tmp_path / "s.toml").write_text('[motion]\nkind = "track"\nfile = "bad.csv"\n')
    p = subprocess.run([sys.executable, "-m", "inslab.cli", "run", f"{tmp_path.name}/s.toml", "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=300, cwd=tmp_path.parent)
    assert p.returncode == 2
    assert "row 7" in p.stderr + p.stdout and "Traceback" not in p.stderr
    assert not (tmp_path / "o").exists()


def test_splines_fitted_once_for_every_step(monkeypatch):
    """The load's fit (step None) and the run's (its step) share the splines and residuals
    (track.fit._fit): the smoothing spline is fitted once; the legs are the same as when the
    splines are fitted again for the step alone."""
    from inslab.track import fit as F

    pts = tuple(tuple((t, math.radians(la), math.radians(lo), h)) for t, la, lo, h in _points())
    calls = []
    real = F._Splines
    monkeypatch.setattr(F, "_Splines", lambda *a: calls.append(1) or real(*a))
    F._fit.cache_clear()
    F.fit_track.cache_clear()
    a, f = 6378137.0, 1 / 298.257223563
    load, run = F.fit_track(pts, a, f, True), F.fit_track(pts, a, f, True, 0.1)
    assert len(calls) == 1
    F._fit.cache_clear()
    F.fit_track.cache_clear()
    alone = F.fit_track(pts, a, f, True, 0.1)
    assert len(calls) == 2
    assert np.array_equal(run.legs, alone.legs) and run.track == alone.track and run.start == load.start
    assert (run.residual_rms, run.residual_max) == (load.residual_rms, load.residual_max)
    F._fit.cache_clear()
    F.fit_track.cache_clear()


def test_waypoints_read_as_a_file(tmp_path):
    """The scenario's waypoints and the same points in a CSV: the same (n, 4) array (times from
    the first one, the longitude unwrapped across the date line)."""
    from inslab.config.track import _waypoints

    pts = [(100.0 + t, la, lo, h) for t, la, lo, h in _points(lon0=179.0)]
    got = _waypoints([[f"{t!r} s", f"{la!r} deg", f"{lo!r} deg", f"{h!r} m"] for t, la, lo, h in pts])
    want = read_track(_csv(tmp_path / "w.csv", pts))
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    assert got[0, 0] == 0.0 and np.all(np.abs(np.diff(got[:, 2])) < 0.1)
    assert _waypoints([]).shape == (0, 4)
