"""motion.kind = "track": a recorded trajectory as the truth (docs/model.md "Recorded track").

The references are independent of inslab.track: GeographicLib's direct geodesic problem (a
great circle flown at constant speed, a geodesic circle flown at a constant rate) and the
synthetic example written by examples/make_track.py. The truth is read from the kernels' own
state (the true direction cosines and altitude), not from the fit.
"""
from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from geographiclib.geodesic import Geodesic

import inslab
from inslab.frames import angles_from_columns
from inslab.motion import plan_motion

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "track.toml"
G = Geodesic.WGS84


def _wp(pts):
    return [[f"{float(t)!r} s", f"{float(lat)!r} deg", f"{float(lon)!r} deg", f"{float(h)!r} m"]
            for t, lat, lon, h in pts]


def _scenario(pts, step="0.5 s", out="60 s", **motion):
    return inslab.load_scenario({"run": {"step": step, "output_interval": out},
                                 "motion": {"kind": "track", "waypoints": _wp(pts), **motion}})


def _truth(result):
    """Times [s], latitude, longitude [deg] and altitude [m] of the truth's own state."""
    sh = result.states.shared
    lat, lon, _ = angles_from_columns(sh[:, 1:4], sh[:, 4:7])
    return sh[:, 0], np.degrees(lat), np.degrees(lon), sh[:, 7]


def _deviation(result, pts):
    """Largest 3-D distance [m] (geodesic horizontally) between the truth and the points at
    the points' times (which must be output times)."""
    t, lat, lon, h = _truth(result)
    worst = 0.0
    for tp, la, lo, hp in pts:
        i = int(np.argmin(np.abs(t - tp)))
        assert abs(t[i] - tp) < 1e-6
        d = G.Inverse(lat[i], lon[i], la, lo)["s12"]
        worst = max(worst, math.hypot(d, h[i] - hp))
    return worst


def test_great_circle_at_constant_speed_is_reproduced():
    """1 h along a geodesic at 10 km, points every 60 s from GeographicLib: the truth passes
    through them within 5 cm (the brief's bound is 1 m; the cubic spline through points 14 km
    apart is 1e-4 m off the geodesic, the kernels' truth ~1e-6 m; using M + h instead of the
    truth's meridional radius at altitude puts it 1.8 m off, wrong chi would put it km off)."""
    line = G.DirectLine(55.0, 37.0, 60.0, 2e6)
    pts = [(t, line.Position(230.0 * t)["lat2"], line.Position(230.0 * t)["lon2"], 10000.0)
           for t in np.arange(0.0, 3601.0, 60.0)]
    sc = _scenario(pts)
    # the orthodrome starts along the track: the spline's end derivative is ~1e-8 rad off the azimuth
    assert sc.start.track == pytest.approx(math.radians(60.0), abs=1e-7)
    assert plan_motion(sc).duration == 3600.0  # until the last point
    r = inslab.simulate(sc)
    assert _deviation(r, pts) < 0.05


def test_turn_along_a_geodesic_circle_is_reproduced():
    """A full circle of geodesic radius 10 km at 1.2 deg/s (209 m/s, 4.4 m/s^2 lateral) at 1 km,
    points every 5 s: reproduced within 5 cm (spline error (5 s x 0.021 rad/s)^4 R / 384 =
    3 mm); the fit's lateral acceleration is v^2/R to 1 % (v at altitude: x (N + h)/N, and the
    circle on the ellipsoid is within 1e-3 of a plane circle at this size)."""
    c = (45.0, 10.0)
    w = 1.2
    pts = []
    for t in np.arange(0.0, 301.0, 5.0):
        p = G.Direct(*c, w * t, 10e3)
        pts.append((t, p["lat2"], p["lon2"], 1000.0))
    sc = _scenario(pts, step="0.1 s", out="5 s")
    fit = plan_motion(sc).fit
    v = 2.0 * math.pi * 10e3 / 300.0 * (1.0 + 1000.0 / 6.389e6)
    assert fit.max_speed[0] == pytest.approx(v, rel=2e-3)
    assert fit.max_lateral[0] == pytest.approx(v * v / 10e3, rel=1e-2)
    assert fit.accel_step <= 0.1
    r = inslab.simulate(sc)
    assert _deviation(r, pts) < 0.05


def _example_points():
    from inslab.track.io import read_track

    p = read_track(ROOT / "examples" / "track.csv")
    return np.column_stack([p[:, 0], np.degrees(p[:, 1]), np.degrees(p[:, 2]), p[:, 3]])


def test_example_track_runs_with_one_command(tmp_path):
    """`inslab run examples/track.toml --out DIR` writes the run (time series, summary, plots),
    the 802M figures can be computed from it, and its truth passes through the synthetic
    example's points (a climb and a 90 deg turn at 1.5 deg/s) within 5 cm."""
    out = tmp_path / "run"
    p = subprocess.run([sys.executable, "-m", "inslab.cli", "run", str(EXAMPLE), "--out", str(out)],
                       capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert (out / "timeseries.csv").is_file() and (out / "summary.json").is_file()
    assert {f.name for f in (out / "plots").glob("*.png")} >= {"position.png", "velocity.png"}
    sc = inslab.load_scenario(EXAMPLE)
    r = inslab.simulate(sc)
    from inslab.lab.service import spec_lines

    lines = spec_lines(r.t_s, r.columns)
    assert lines["figures"] and all(np.isfinite(f["worst"]) for f in lines["figures"] if f.get("worst") is not None)
    pts = _example_points()
    assert _deviation(r, pts[::2]) < 0.05  # every 10 s: the output interval
    assert np.max(np.abs(r["method_north_m"])) < 1e-3  # the ideal computer follows the fine legs


def test_smoothing_follows_a_noisy_file():
    """The example's points with seeded noise (3 m north and east, 5 m up: 3-D rms 6.56 m),
    smoothed (GCV): the fit is nearer the clean track than the noisy points are (rms 3.5 m,
    < 0.7 x the noise), the reported residual rms is between half the noise and the noise (it is
    biased low by the spline's degrees of freedom: 4.5 m here, sqrt(1 - tr(H)/n) of it; the
    bounds are > 10 times the seed-to-seed scatter of ~3 %), and the truth passes the points
    at that residual: its rms distance to them is the fit's to 5 cm."""
    clean = _example_points()
    rng = np.random.default_rng(20261222)
    noisy = clean.copy()
    n, e, u = rng.normal(0.0, 1.0, (3, len(clean)))
    for i in range(len(clean)):
        az, dist = math.degrees(math.atan2(e[i], n[i])), 3.0 * math.hypot(n[i], e[i])
        p = G.Direct(clean[i, 1], clean[i, 2], az, dist)
        noisy[i, 1:4] = p["lat2"], p["lon2"], clean[i, 3] + 5.0 * u[i]
    sc = _scenario(noisy, step="0.1 s", out="5 s", smoothing=True)
    fit = plan_motion(sc).fit
    noise = math.sqrt(2 * 9 + 25)
    assert fit.smoothed
    assert 0.5 * noise < fit.residual_rms < noise
    from inslab.track.fit import _Splines

    sp = _Splines(np.column_stack([noisy[:, 0], np.radians(noisy[:, 1:3]), noisy[:, 3]]),
                  6378137.0, 0.0066943799901413165, True)
    lat, lon, h = sp.llh(clean[:, 0])
    err = [math.hypot(G.Inverse(math.degrees(a), math.degrees(b), c, d)["s12"], hh - hc)
           for a, b, hh, c, d, hc in zip(lat, lon, h, clean[:, 1], clean[:, 2], clean[:, 3])]
    assert math.sqrt(np.mean(np.square(err))) < 0.7 * noise  # 3.5 m: GCV smooths lightly
    t, la, lo, hh = _truth(inslab.simulate(sc))
    d = []
    for tp, a, b, hp in noisy:
        i = int(np.argmin(np.abs(t - tp)))
        d.append(math.hypot(G.Inverse(la[i], lo[i], a, b)["s12"], hh[i] - hp))
    assert math.sqrt(np.mean(np.square(d))) == pytest.approx(fit.residual_rms, abs=0.05)


def test_scenario_round_trip_and_description():
    """The lab's TOML download of a track scenario reads back to the same points and start
    (13 significant digits: 1e-11 deg, 1 um), and the studies' one-line description names it."""
    from inslab.lab.scenario_io import scenario_to_raw
    from inslab.studies._common import describe

    sc = inslab.load_scenario(EXAMPLE)
    back = inslab.load_scenario(scenario_to_raw(sc))
    np.testing.assert_allclose(np.array(back.motion.points), np.array(sc.motion.points), rtol=0, atol=1e-9)
    assert back.motion.smoothing == sc.motion.smoothing
    assert back.start.latitude == pytest.approx(sc.start.latitude, abs=1e-12)
    assert back.start.track == pytest.approx(sc.start.track, abs=1e-9)
    assert "recorded track (361 points)" in describe(sc)[0]
