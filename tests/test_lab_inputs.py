"""The lab's real inputs (issue 24): POST /api/allan on an uploaded static log, POST /api/track
on an uploaded track file, and a track scenario through /api/simulate (the 802M lines)."""
import math

import numpy as np
import pytest

pytest.importorskip("fastapi")

from fastapi.testclient import TestClient  # noqa: E402

from inslab.lab import create_app  # noqa: E402

BASE = "http://127.0.0.1:8050"
TAU0 = 0.1          # sample interval [s]
N = 6000            # samples (a ~92 kB body, below the 256 kB bound)
SIGMA = 6.0         # white rate noise per sample [deg/h]
#: the angle random walk of that noise: N = sigma sqrt(tau0) [deg/h * s^0.5] / 60 -> [deg/h^0.5]
ARW = SIGMA * math.sqrt(TAU0) / 60.0


@pytest.fixture(scope="module")
def client():
    with TestClient(create_app(warm=False), base_url=BASE) as c:
        yield c


def white_log(seed=1):
    y = np.random.default_rng(seed).normal(0.0, SIGMA, N)
    text = "t [s],gx [deg/h]\n" + "".join(f"{i * TAU0:.1f},{v:.9f}\n" for i, v in enumerate(y))
    return y, text


def oadev(y, m):
    """Overlapping Allan deviation of rate samples y at averaging factor m (NumPy twin, textbook form)."""
    theta = np.concatenate([[0.0], np.cumsum(y)]) * TAU0
    tau = m * TAU0
    d = theta[2 * m:] - 2.0 * theta[m:-m] + theta[:-2 * m]
    return math.sqrt(np.sum(d * d) / (2.0 * tau * tau * d.size))


def test_allan_table_matches_a_numpy_twin_and_the_arw_is_found(client):
    y, text = white_log()
    r = client.post("/api/allan", json={"csv": text, "bootstrap": 100, "seed": 3})
    assert r.status_code == 200, r.text
    j = r.json()
    assert j["sensor"] == "gyro" and j["samples"] == N and j["rate_unit"] == "deg/h"
    assert j["sample_interval_s"] == pytest.approx(TAU0, rel=1e-9)
    ax = j["axes"][0]
    assert ax["name"] == "gx"
    # the table: the overlapping Allan deviation computed here independently; the CSV keeps 9
    # decimals of deg/h, so 1e-9 relative is round-off only
    for tau, adev in zip(j["tau_s"], ax["adev"]):
        m = round(tau / TAU0)
        assert adev == pytest.approx(oadev(y, m), rel=1e-9), tau
    # white noise: sigma_A(tau) = N / sqrt(tau); at tau0 the point's 95 % interval holds sigma
    assert ax["lo95"][0] <= SIGMA <= ax["hi95"][0]
    rw = ax["terms"]["random_walk"]
    assert rw["unit"] == "deg/h**0.5"
    # the ARW within its 95 % interval for this seed, and within 4.5 of its sigmas (a correct
    # fit fails that less than once in 1e5 seeds) -- ARW's sigma is ~1.3 % here
    assert rw["lo95"] <= ARW <= rw["hi95"], rw
    assert abs(rw["value"] - ARW) < 4.5 * rw["sigma"], rw
    assert 0.005 < rw["sigma"] / ARW < 0.05
    # the fitted model drawn with the table follows the points (within 3 of the widest intervals)
    for a, lo, hi, mdl in zip(ax["adev"], ax["lo95"], ax["hi95"], ax["model"]):
        assert abs(mdl - a) < 3 * (hi - lo), (a, mdl)
    # the snippet: valid TOML whose [noise] table the loader reads back to the fitted ARW
    import tomllib

    from inslab.config import load_scenario

    noise = tomllib.loads(j["noise_toml"])["noise"]
    sc = load_scenario({"noise": noise})
    assert f'{rw["value"]:.6g}' in noise["gyro_arw"]
    arw_si = float(np.atleast_1d(sc.noise.gyro_arw)[0])
    assert arw_si == pytest.approx(ARW * math.radians(1.0) / 60.0, rel=0.05)


def test_allan_units_option_and_increments(client):
    """A header without units takes ``units``; angle increments [deg] are divided by tau0."""
    y, _ = white_log(2)
    inc = y / 3600.0 * TAU0  # deg/h * s -> deg per sample
    text = "time,gx\n" + "".join(f"{i * TAU0:.1f},{v:.15e}\n" for i, v in enumerate(inc))
    r = client.post("/api/allan", json={"csv": text, "units": "deg", "bootstrap": 20})
    assert r.status_code == 200, r.text
    assert r.json()["axes"][0]["adev"][0] == pytest.approx(oadev(y, 1), rel=1e-9)


def track_csv(n=13, dt=50.0):
    """A straight-ish eastward flight, 250 m/s, points every dt [s] (deg, m)."""
    rows = []
    for i in range(n):
        t = i * dt
        rows.append((t, 55.75 + 0.0004 * i, 37.62 + 250.0 * t / (6.38e6 * math.cos(math.radians(55.75))) * 180 / math.pi,
                     3000.0 + 2.0 * i))
    text = "time [s],latitude [deg],longitude [deg],altitude [m]\n" + "".join(
        f"{t:g},{la:.9f},{lo:.9f},{h:.3f}\n" for t, la, lo, h in rows)
    return rows, text


def test_track_upload_gives_waypoints_and_the_truth_passes_through_them(client):
    rows, text = track_csv()
    r = client.post("/api/track", json={"text": text, "format": "csv"})
    assert r.status_code == 200, r.text
    tr = r.json()
    assert tr["points"] == len(rows) and tr["duration_s"] == pytest.approx(600.0)
    for wp, (t, la, lo, h) in zip(tr["waypoints"], rows):
        assert float(wp[0].split()[0]) == pytest.approx(t, abs=1e-6)
        assert float(wp[1].split()[0]) == pytest.approx(la, abs=1e-9)
        assert float(wp[2].split()[0]) == pytest.approx(lo, abs=1e-9)
        assert float(wp[3].split()[0]) == pytest.approx(h, abs=1e-3)
    scenario = {"run": {"duration": "10 min", "step": "0.05 s", "output_interval": "10 s"},
                "motion": {"kind": "track", "waypoints": tr["waypoints"]},
                "errors": {"gyro_drift": ["0.01 deg/h", "0.01 deg/h", "0.05 deg/h"]}}
    r = client.post("/api/simulate", json=scenario)
    assert r.status_code == 200, r.text
    j = r.json()
    cols = j["columns"]
    t = np.array(cols["t_s"])
    for tw, la, lo, h in rows:
        k = int(np.argmin(np.abs(t - tw)))
        assert t[k] == pytest.approx(tw, abs=1e-6)
        # the truth passes through the points within 0.25 m: measured, the truth of this flight
        # (along a parallel, a lateral acceleration) drifts 0.15 m south in 600 s at a 0.05 s step,
        # first order in the step (0.30 m at 0.1 s); a misplaced or mis-scaled point is off by km
        dn = math.radians(cols["lat_deg"][k] - la) * 6.3856e6          # meridional radius at 55.75 deg [m]
        de = math.radians(cols["lon_deg"][k] - lo) * 6.3944e6 * math.cos(math.radians(la))
        assert math.hypot(dn, de) < 0.25, (tw, dn, de)
        assert cols["alt_m"][k] == pytest.approx(h, abs=0.05)
    # the 802M lines of the run: every figure with its limit on the run's grid and a ratio
    figs = j["spec"]["figures"]
    assert figs and all(len(f["limit"]) == len(t) for f in figs)
    assert any(f["ratio"] is not None for f in figs)


GPX = """<?xml version="1.0"?>
<gpx version="1.1" xmlns="http://www.topografix.com/GPX/1/1"><trk><trkseg>
<trkpt lat="55.7500" lon="37.6200"><ele>100</ele><time>2024-05-01T10:00:00Z</time></trkpt>
<trkpt lat="55.7510" lon="37.6250"><ele>110</ele><time>2024-05-01T10:00:20Z</time></trkpt>
<trkpt lat="55.7520" lon="37.6300"><ele>120</ele><time>2024-05-01T10:00:40Z</time></trkpt>
<trkpt lat="55.7530" lon="37.6350"><ele>130</ele><time>2024-05-01T10:01:00Z</time></trkpt>
</trkseg></trk></gpx>"""


def test_track_gpx(client):
    r = client.post("/api/track", json={"text": GPX, "format": "gpx"})
    assert r.status_code == 200, r.text
    wp = r.json()["waypoints"]
    assert [w[0] for w in wp] == ["0.000000 s", "20.000000 s", "40.000000 s", "60.000000 s"]
    assert wp[3][1:] == ["55.7530000000 deg", "37.6350000000 deg", "130.000 m"]


KML = """<?xml version="1.0"?>
<kml xmlns="http://www.opengis.net/kml/2.2" xmlns:gx="http://www.google.com/kml/ext/2.2"><Placemark><gx:Track>
<when>2024-05-01T10:00:00Z</when><when>2024-05-01T10:00:30Z</when><when>2024-05-01T10:01:00Z</when>
<when>2024-05-01T10:01:30Z</when>
<gx:coord>37.62 55.75 200</gx:coord><gx:coord>37.63 55.751 210</gx:coord><gx:coord>37.64 55.752 220</gx:coord>
<gx:coord>37.65 55.753 230</gx:coord>
</gx:Track></Placemark></kml>"""


def test_track_kml(client):
    r = client.post("/api/track", json={"text": KML, "format": "kml"})
    assert r.status_code == 200, r.text
    wp = r.json()["waypoints"]
    assert wp[0] == ["0.000000 s", "55.7500000000 deg", "37.6200000000 deg", "200.000 m"]  # lon lat order of KML
    assert wp[3][0] == "90.000000 s"


@pytest.mark.parametrize("route, body, key, words", [
    ("/api/allan", {}, None, "csv"),
    ("/api/allan", {"csv": "t,gx [deg/h]\n0,1\n0.1,2\n"}, "csv", "too short"),
    ("/api/allan", {"csv": "t,gx\n" + "".join(f"{i},1\n" for i in range(100))}, "csv", "no unit"),
    ("/api/allan", {"csv": "t,gx [furlong]\n" + "".join(f"{i},1\n" for i in range(100))}, "csv", "unknown unit"),
    ("/api/allan", {"csv": "t,gx [deg/h]\n0,1\n", "bootstrap": 5}, None, "bootstrap"),
    ("/api/allan", {"csv": "t,gx [deg/h]\n0,1\n", "colour": 1}, None, "colour"),
    ("/api/allan", '{"csv": "t,g\\ud800x [deg/h]\\n0,1\\n"}', None, "csv"),  # a lone surrogate
    ("/api/track", {"text": "time,lat,lon,alt\n" + "0,55,37,0\n" * 3 + "1e999999,55,37,0\n"}, "text", "row"),
    ("/api/allan", {"csv": "t," + ",".join(f"g{k} [deg/h]" for k in range(7)) + "\n"
                    + "".join(f"{i}" + ",1" * 7 + "\n" for i in range(100))}, "csv", "at most 6"),
    ("/api/track", {"text": "time,lat,lon\n0,55,37\n"}, "text", "missing altitude"),
    ("/api/track", {"text": "time,lat,lon,alt\n0,55,37,0\n1,55,37,0\n2,55,37,0\n"}, "text", "at least 4 points"),
    ("/api/track", {"text": "<gpx", "format": "gpx"}, "text", "not well-formed"),
    ("/api/track", {"text": "x", "format": "shp"}, None, "format"),
    ("/api/simulate", {"motion": {"kind": "track", "file": "/etc/hosts.csv"}}, "motion.file", "reads no file"),
])
def test_bad_inputs_are_422_naming_the_field(client, route, body, key, words):
    if isinstance(body, str):  # raw JSON text (what a JSON encoder here would refuse to write)
        r = client.post(route, content=body.encode(), headers={"Content-Type": "application/json"})
    else:
        r = client.post(route, json=body)
    assert r.status_code == 422, r.text
    j = r.json()
    assert words in j["error"], j
    if key is not None:
        assert j.get("key") == key and j["error"].startswith(key), j
    assert "/tmp" not in j["error"] and "inslab-lab-" not in j["error"]  # no server path shown


def test_a_log_above_the_body_bound_is_413(client):
    r = client.post("/api/allan", json={"csv": "t,gx [deg/h]\n" + "0,1\n" * 100_000})
    assert r.status_code == 413
    assert "error" in r.json()
