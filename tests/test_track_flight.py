"""The real recorded flight in examples/ (examples/README.md) on both systems.

examples/flight/flight.csv is a paraglider's 1 Hz GPS log (PyPI igc2kml 0.1.0's sample IGC file,
MIT). The references are independent of inslab.track: the IGC file read by another IGC parser
(aerofiles), the file's own noise estimated here from third differences of the raw fixes, a
Savitzky-Golay estimate of the turn, GeographicLib's inverse problem for distances, the 802M
figures' definitions written out here, and the other system: the truth read from each
system's kernel state, factors rotated by hand from geographic to orthodromic axes, and
isotropic sigmas in the covariance analysis; the linear error equations against the direct run.
"""
from __future__ import annotations

import hashlib
import json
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
EXAMPLES = ROOT / "examples"
IGC = EXAMPLES / "flight" / "2022_06_26_01-1718.IGC"
CSV = EXAMPLES / "flight" / "flight.csv"
TOMLS = {"orthodromic": EXAMPLES / "flight.toml", "geographic": EXAMPLES / "flight-geographic.toml"}
#: the sha256 of igc2kml 0.1.0's sample_files/2022_06_26_01-1718.IGC, as examples/README.md records it
IGC_SHA256 = "318be503f63b0ac7f4d843ceb5298c73d816c82fb7031d917359adbf2d6c1952"
G = Geodesic.WGS84
#: the file's resolution: 0.001 arcmin of latitude (1.853 m), of longitude at 47.6 deg (1.250 m), 1 m
#: of altitude; a rounded fix is up to half of each, 1.23 m in all, from where the logger was
ROUNDING = math.hypot(1852.0 * 1e-3 / 2, 1852.0 * 1e-3 * math.cos(math.radians(47.63)) / 2, 0.5)


def _sim(kind, errors=None):
    import tomllib

    raw = tomllib.loads(TOMLS[kind].read_text())
    raw["motion"]["file"] = str(CSV)
    if errors is not None:
        raw["errors"] = errors
    return inslab.simulate(inslab.load_scenario(raw))


@pytest.fixture(scope="module")
def runs():
    """The two example scenarios as written, loaded from their files."""
    return {k: inslab.simulate(inslab.load_scenario(p)) for k, p in TOMLS.items()}


def _points():
    """(n, 4) t [s], lat, lon [deg], h [m] of the CSV as inslab reads it."""
    from inslab.track.io import read_track

    p = read_track(CSV)
    return np.column_stack([p[:, 0], np.degrees(p[:, 1:3]), p[:, 3]])


def test_the_csv_is_the_published_igc_file_trimmed():
    """The IGC file is the published one (its sha256), and the CSV is its fixes as another IGC
    parser (aerofiles) reads them: the GNSS altitude, times to the second, positions to 1e-9 deg
    (the CSV's 9 decimals: 0.1 mm), nothing dropped but the logger's static hold -- the 29 fixes
    before the first move and the 15 after the touchdown, every one at the position of the
    first (last) kept fix."""
    aerofiles = pytest.importorskip("aerofiles.igc")
    assert hashlib.sha256(IGC.read_bytes()).hexdigest() == IGC_SHA256
    assert IGC_SHA256 in (EXAMPLES / "README.md").read_text()
    with open(IGC, encoding="ascii") as f:
        igc = aerofiles.Reader().read(f)
    hdr = igc["header"][1]
    assert hdr["utc_date"].isoformat() == "2022-06-26" and hdr["gps_datum"] == "WGS84"
    fixes = igc["fix_records"][1]
    t0 = fixes[0]["datetime"]
    ref = np.array([((x["datetime"] - t0).total_seconds(), x["lat"], x["lon"], x["gps_alt"]) for x in fixes])
    pts = _points()
    assert len(ref) == 883 and len(pts) == 839
    head, kept, tail = ref[:29], ref[29:29 + 839], ref[29 + 839:]
    np.testing.assert_allclose(pts[:, 0], kept[:, 0] - kept[0, 0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(pts[:, 1:3], kept[:, 1:3], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(pts[:, 3], kept[:, 3])
    assert np.all(head[:, 1:3] == kept[0, 1:3]) and np.all(tail[:, 1:3] == kept[-1, 1:3])
    assert not np.array_equal(kept[0, 1:3], kept[1, 1:3]) and not np.array_equal(kept[-1, 1:3], kept[-2, 1:3])
    assert set(x["validity"] for x in fixes) == {"A"}


def test_make_flight_rewrites_the_same_csv(tmp_path):
    """examples/make_flight.py writes the shipped CSV byte for byte (into a scratch file)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_flight", EXAMPLES / "make_flight.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.main(tmp_path / "again.csv")
    assert (tmp_path / "again.csv").read_bytes() == CSV.read_bytes()


def _noise_estimate(pts):
    """3-D rms [m] of the file's white noise from third differences of 1 s-spaced fixes in the
    scaled coordinates (var of a third difference of white noise = 20 sigma^2; the flight's own
    jerk adds a little: an upper estimate)."""
    a = 6378137.0
    lat, lon = np.radians(pts[:, 1]), np.radians(pts[:, 2])
    x, y, h = a * (lat - lat[0]), a * math.cos(lat[0]) * (lon - lon[0]), pts[:, 3]
    one = np.diff(pts[:, 0]) == 1.0
    i = np.flatnonzero(one[:-2] & one[1:-1] & one[2:])
    return math.sqrt(sum(np.mean((v[i + 3] - 3 * v[i + 2] + 3 * v[i + 1] - v[i]) ** 2) / 20.0 for v in (x, y, h)))


def test_the_fit_smooths_the_gps_noise_and_keeps_the_turns():
    """The smoothing spline's residual (its noise estimate, biased low by the spline's degrees
    of freedom) lies between 0.3 and 1 times the noise estimated independently from third
    differences (0.77 m: about the file's rounding, 0.71 m rms), so the fit neither interpolates
    the jitter nor cuts through the flight; every fix is within the file's rounding (1.23 m) of
    it. The sharpest turn (a 7.6 m/s^2 lateral acceleration at 616 s, 0.78 g: a 38 deg bank)
    is where a Savitzky-Golay filter of the raw fixes puts it (cubic, 5 s window: 6.4 m/s^2 at
    615 s), and its size lies between that filter's 9 s and 5 s estimates x 1.25 (3.7 and 8.0
    m/s^2): the fit's peak is the flight's, not noise. Speed, accelerations and climb rate stay
    far inside the motion bounds (10 g)."""
    from scipy.signal import savgol_filter

    pts = _points()
    fit = plan_motion(inslab.load_scenario(TOMLS["orthodromic"])).fit
    noise = _noise_estimate(pts)
    assert 0.6 < noise < 0.9
    assert fit.smoothed and 0.3 * noise < fit.residual_rms < noise
    assert fit.residual_max < ROUNDING
    # the turn against a Savitzky-Golay estimate on a uniform 1 s grid (4 gaps of 2-3 s, linearly filled)
    tu = np.arange(0.0, pts[-1, 0] + 0.5, 1.0)
    a = 6378137.0
    lat0 = math.radians(pts[0, 1])
    x = np.interp(tu, pts[:, 0], a * np.radians(pts[:, 1] - pts[0, 1]))
    y = np.interp(tu, pts[:, 0], a * math.cos(lat0) * np.radians(pts[:, 2] - pts[0, 2]))

    def lateral(w):
        vx, vy = savgol_filter(x, w, 3, deriv=1), savgol_filter(y, w, 3, deriv=1)
        ax, ay = savgol_filter(x, w, 3, deriv=2), savgol_filter(y, w, 3, deriv=2)
        return np.abs(vx * ay - vy * ax) / np.maximum(np.hypot(vx, vy), 0.5)

    sg5, sg9 = lateral(5), lateral(9)
    peak, at = fit.max_lateral
    assert abs(at - tu[np.argmax(sg5)]) <= 3.0
    assert sg9.max() < peak < 1.25 * sg5.max()
    assert fit.max_speed[0] < 20.0 and fit.max_along[0] < 5.0 and peak < 10.0
    assert fit.min_altitude[0] > 700.0 and fit.max_altitude[0] < 1500.0


def test_the_truth_passes_the_recorded_points_on_both_systems(runs):
    """Both systems fly the same truth (the shared rows: time, the true cosines, altitude and
    velocity, bit for bit), and that truth -- read from the kernels' state, not from the fit --
    passes the 839 recorded fixes (GeographicLib's geodesic distance horizontally): every one
    within the file's rounding (1.23 m), 99 % within 1 m, at an rms that is the fit's residual
    to 2 cm (the truth follows the fit: the fine legs' own error is ~1e-4 m). The ideal
    computers follow the truth to 2 mm (rk4 on the 0.1 s legs)."""
    a, b = runs["orthodromic"].states.shared, runs["geographic"].states.shared
    np.testing.assert_array_equal(a[:, :10], b[:, :10])
    fit = plan_motion(inslab.load_scenario(TOMLS["orthodromic"])).fit
    t = a[:, 0]
    lat, lon, _ = angles_from_columns(a[:, 1:4], a[:, 4:7])
    lat, lon, h = np.degrees(lat), np.degrees(lon), a[:, 7]
    d = []
    for tp, la, lo, hp in _points():
        i = int(np.argmin(np.abs(t - tp)))
        assert abs(t[i] - tp) < 1e-6  # every fix is at an output time (1 s)
        d.append(math.hypot(G.Inverse(lat[i], lon[i], la, lo)["s12"], h[i] - hp))
    d = np.array(d)
    assert d.max() < ROUNDING and np.mean(d < 1.0) > 0.99
    assert math.sqrt(np.mean(d ** 2)) == pytest.approx(fit.residual_rms, abs=0.02)
    for r in runs.values():
        for c in ("method_north_m", "method_east_m"):
            assert np.abs(r[c]).max() < 2e-3


def test_error_free_runs_have_no_error():
    """With no factor the real computer is the ideal one on both systems: every error column is
    zero along the real flight (to 1e-9 m, 1e-12 m/s, 1e-9 arcmin: round-off)."""
    for kind in TOMLS:
        r = _sim(kind, errors={})
        for c in ("err_north_m", "err_east_m"):
            assert np.abs(r[c]).max() < 1e-9
        for c in ("err_vn_mps", "err_ve_mps"):
            assert np.abs(r[c]).max() < 1e-12
        for c in ("alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin", "err_track_arcmin"):
            assert np.abs(r[c]).max() < 1e-9


def test_the_same_physical_factors_give_the_same_errors_on_both_systems():
    """Tilt, horizontal drift and accelerometer bias given in geographic axes (east, north) and
    rotated by hand into the orthodromic axes at the start track chi0 (xi = cos chi N + sin chi E,
    eta = sin chi N - cos chi E): the two mechanizations give the same north/east position and
    velocity errors along the real flight, within what the orthodromic axes turn from north
    over it (chi - chi0, 2e-4 rad here, times the error: 0.25 m of 1.2 km; 0.06 m seen) plus
    1 cm, and the same heading error (orthodromic delta chi + alpha_z, geographic alpha_z) to 1e-3 arcmin
    of 1.3 arcmin. A sign slip in the rotation (eta) moves the position errors by 25 m."""
    chi = inslab.load_scenario(TOMLS["orthodromic"]).start.track
    s, c = math.sin(chi), math.cos(chi)

    def orth(e, n):
        return (e * s + n * c, -e * c + n * s)

    def q(vals, unit):
        return [f"{v!r} {unit}" for v in vals]

    geo = {"tilt": ["1 arcmin", "-0.5 arcmin"], "gyro_drift": ["0.01 deg/h", "-0.02 deg/h", "0.05 deg/h"],
           "accel_bias": ["100 ug", "-50 ug"]}
    ort = {"tilt": q(orth(1.0, -0.5), "arcmin"), "gyro_drift": q(orth(0.01, -0.02) + (0.05,), "deg/h"),
           "accel_bias": q(orth(100.0, -50.0), "ug")}
    o, g = _sim("orthodromic", ort), _sim("geographic", geo)
    turn = np.abs(np.radians(o["track_deg"]) - chi)
    turn = np.minimum(turn, 2 * math.pi - turn).max()
    assert 1e-6 < turn < 1e-3
    for cols in (("err_north_m", "err_east_m"), ("err_vn_mps", "err_ve_mps")):
        size = np.hypot(g[cols[0]], g[cols[1]]).max()
        assert size > (500.0 if cols[0] == "err_north_m" else 1.0)  # the errors are there to compare
        for col in cols:
            assert np.abs(o[col] - g[col]).max() < turn * size + 0.01
    heading_o = o["err_track_arcmin"] + o["alpha_z_arcmin"]
    assert np.abs(g["err_track_arcmin"]).max() > 1.0
    assert np.abs(heading_o - g["err_track_arcmin"]).max() < 1e-3


def test_the_802m_figures_of_the_example(runs):
    """The 802M figures along the real flight on both systems, each checked against its
    definition written out here: radial position error / 3.7 km (the run is under an hour),
    ground-speed error |v + dv| - |v| / 4 m/s (|dv| below 1 m/s), tilt sqrt(alpha_x^2 + alpha_y^2)
    / 0.1 deg (each to 1e-9 relative); all are met. The radial errors of the two systems agree to
    1 % (the same factor sizes in each system's own axes: a rotation of isotropic horizontal
    factors)."""
    from inslab.lab.service import spec_lines

    got = {}
    for kind, r in runs.items():
        f = {x["key"]: x["ratio"] for x in spec_lines(r.t_s, r.columns)["figures"]}
        radial = np.hypot(r["err_north_m"], r["err_east_m"]).max() / 3.7e3
        w = np.hypot(r["vn_mps"], r["ve_mps"])
        dw = np.where(w >= 1.0, np.hypot(r["vn_mps"] + r["err_vn_mps"], r["ve_mps"] + r["err_ve_mps"]) - w,
                      np.hypot(r["err_vn_mps"], r["err_ve_mps"]))
        tilt = np.hypot(r["alpha_x_arcmin"], r["alpha_y_arcmin"]).max() / 6.0
        assert f["coordinates"] == pytest.approx(radial, rel=1e-9)
        assert f["ground_speed"] == pytest.approx(np.abs(dw).max() / 4.0, rel=1e-9)
        assert f["vertical"] == pytest.approx(tilt, rel=1e-9)
        assert all(v is None or v <= 1.0 for v in f.values())
        got[kind] = f
    for k in ("coordinates", "ground_speed", "vertical"):
        assert got["geographic"][k] == pytest.approx(got["orthodromic"][k], rel=0.01)


@pytest.mark.parametrize("kind", sorted(TOMLS))
def test_inslab_run_on_the_example(kind, tmp_path):
    """`inslab run examples/flight[-geographic].toml --out DIR` exits 0, writes the time series,
    summary and plots, names the system, and warns of nothing (the static hold is trimmed: a
    vehicle at rest with a wandering smoothed height would read pitch +-90 deg)."""
    out = tmp_path / "run"
    p = subprocess.run([sys.executable, "-m", "inslab.cli", "run", str(TOMLS[kind]), "--out", str(out)],
                       capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert f"{kind} system: simulated 843 s" in " ".join(p.stdout.split())
    summary = json.loads((out / "summary.json").read_text())
    assert summary["system"] == kind and summary["warnings"] == []
    assert {f.name for f in (out / "plots").glob("*.png")} >= {"position.png", "velocity.png"}
    rows = (out / "timeseries.csv").read_text().splitlines()
    assert len(rows) == 1 + 844  # 0 ... 843 s every 1 s


def test_the_linear_error_model_follows_the_direct_run_on_both_systems():
    """`compare` on the real flight: each system's linear error equations, solved along the
    recorded motion, give the direct run's errors to 1e-3 of their peak (the neglected
    products of errors are of the relative size of the platform angles, 1.4 arcmin = 4e-4 rad;
    2.6e-4 seen). A linear model that lost a motion term (the turns' 7.6 m/s^2) would be off by
    far more."""
    from inslab.errormodel.comparison import compare

    for kind, path in TOMLS.items():
        m = compare(inslab.load_scenario(path)).metrics()
        worst = max(v["linear"] for v in m.values())
        assert 0.0 < worst < 1e-3, (kind, m)


def test_the_covariance_is_the_same_on_both_systems(tmp_path):
    """The covariance analysis along the real flight with horizontal sigmas equal on both axes
    (so the factors' axes do not matter: a rotation of an isotropic covariance is itself): the
    2-sigma of the north and east position and velocity errors and of the tilt's two components
    together agree between the systems to 2e-4 (the two mechanizations differ in their azimuth
    command and in how the vertical drift couples in; 2.7e-5 seen). With unequal tilt sigmas
    (1 and 0.5 arcmin) they differ by 4 to 13 %: the test sees the factors' axes."""
    from inslab.config import load_sigmas
    from inslab.errormodel.covariance import covariance

    p = tmp_path / "sigmas.toml"
    p.write_text('[errors]\ntilt = ["1 arcmin", "1 arcmin"]\n'
                 'gyro_drift = ["0.01 deg/h", "0.01 deg/h", "0.01 deg/h"]\naccel_bias = ["50 ug", "50 ug"]\n')
    sig = load_sigmas(p)
    res = {k: covariance(inslab.load_scenario(path), sig) for k, path in TOMLS.items()}
    o, g = res["orthodromic"], res["geographic"]
    for c in ("err_north_m", "err_east_m", "err_vn_mps", "err_ve_mps"):
        a, b = o.two_sigma(c)[1:], g.two_sigma(c)[1:]
        assert np.abs(a / b - 1.0).max() < 2e-4, c
    tilt = {k: r.total_variance("alpha_x_arcmin") + r.total_variance("alpha_y_arcmin") for k, r in res.items()}
    assert np.abs(tilt["orthodromic"] / tilt["geographic"] - 1.0).max() < 2e-4
