"""Task 7 (study ``i21``): the I-21-type system's factor response on tracks other than 0 deg,
and every number of the study's tables and conclusions, against values computed here.

* The physics of the rotation: over the first two minutes of a flight an accelerometer bias b
  along a platform axis gives the position error b t^2 / 2 and an initial velocity error dv
  gives dv t, both along that axis: for the orthodromic platform (xi, eta) at track chi the
  axis xi points at (east, north) = (sin chi, cos chi), eta at (-cos chi, sin chi). The
  geographic system, given the factors by ``rotate_to_geographic``, must show the same error
  in east/north, at tracks 30, 120 and -70 deg (a degrees-for-radians slip turns it away).
* The routes near the pole: each row equals a run of the direct model with the typical factors
  rotated here by hand into east/north by the route's initial track from GeographicLib
  (Karney 2013), not from the study; the route's length from GeographicLib.
* The factor table: each cell of the geographic runs equals a run with the factor rotated by
  hand (parked: chi = 0; cruising east: chi = 90 deg); the conclusions print the table.
"""
import math

import numpy as np
import pytest
from geographiclib.geodesic import Geodesic

from inslab.errors import ErrorFactors
from inslab.scenario import Motion, RunSettings, StartPoint
from inslab.simulation import on_system, simulate
from inslab.studies import STUDIES

from _printed import A_WGS84, ARCMIN, DEG_H, F_WGS84, G_N, U_EARTH, assert_number_in, assert_printed

pytestmark = pytest.mark.slow

SPEED = 250.0
VECTORS = ("tilt", "velocity", "accel_bias", "integrator1_offset")


def _hand_rotate(err: ErrorFactors, chi: float) -> ErrorFactors:
    """The platform-axis pairs (xi, eta) of ``err`` as (east, north): xi = (sin chi, cos chi),
    eta = (-cos chi, sin chi) in (east, north); the horizontal drifts likewise; scalars kept."""
    def en(p):
        return (p[0] * math.sin(chi) - p[1] * math.cos(chi), p[0] * math.cos(chi) + p[1] * math.sin(chi))

    kw = {k: en(getattr(err, k)) for k in VECTORS}
    kw["gyro_drift"] = en(err.gyro_drift[:2]) + (err.gyro_drift[2],)
    return ErrorFactors(azimuth=err.azimuth, position=err.position, **kw)


def _flight(chi_deg, errors, system, duration=120.0):
    sc = STUDIES["i21"].default_scenario(True)
    sc = sc.replace(start=StartPoint(math.radians(50.0), math.radians(10.0), math.radians(chi_deg), 0.0),
                    motion=Motion("cruise", speed=SPEED), run=RunSettings(duration, 0.1, 10.0, "rk4"), errors=errors)
    return simulate(on_system(sc, system))


@pytest.mark.parametrize("chi_deg", [30.0, 120.0, -70.0])
def test_geographic_factor_response_on_tracks_off_zero(chi_deg):
    """b = 1e-4 g along xi, then along eta; dv = 0.1 m/s along xi and eta. At 120 s: b t^2/2 =
    7.06 m, dv t = 12 m, along the axis in east/north. Tolerance 2 % of the size: the Schuler
    term (nu t)^2 / 12 = 2e-3, the transport rotation of the geographic axes V t / R = 5e-3
    and the Earth rate's Coriolis term 2 U V t / dv ~ 3e-3 at these sizes."""
    from inslab.studies.i21 import rotate_to_geographic

    chi = math.radians(chi_deg)
    t = 120.0
    xi, eta = (math.sin(chi), math.cos(chi)), (-math.cos(chi), math.sin(chi))
    b = 1e-4 * G_N
    cases = [(ErrorFactors(accel_bias=(b, 0.0)), 0.5 * b * t * t, xi),
             (ErrorFactors(accel_bias=(0.0, b)), 0.5 * b * t * t, eta),
             (ErrorFactors(velocity=(0.1, 0.0)), 0.1 * t, xi),
             (ErrorFactors(velocity=(0.0, 0.1)), 0.1 * t, eta)]
    for err, size, axis in cases:
        for system, e in (("geographic", rotate_to_geographic(err, chi)), ("orthodromic", err)):
            r = _flight(chi_deg, e, system)
            got = np.array([r["err_east_m"][-1], r["err_north_m"][-1]])
            assert got == pytest.approx(size * np.array(axis), abs=0.02 * size), (system, err)


@pytest.mark.parametrize("chi_deg", [0.0, 30.0, 90.0, 120.0, -70.0])
def test_rotate_to_geographic_is_the_rotation_by_the_track(chi_deg):
    """The vector factors of ``rotate_to_geographic`` are those rotated by hand (to round-off)."""
    from inslab.studies.i21 import rotate_to_geographic

    chi = math.radians(chi_deg)
    err = ErrorFactors(tilt=(1 * ARCMIN, -0.7 * ARCMIN), velocity=(0.1, -0.05), accel_bias=(1e-4 * G_N, -5e-5 * G_N),
                       gyro_drift=(0.01 * DEG_H, -0.02 * DEG_H, 0.05 * DEG_H), integrator1_offset=(3e-4, 2e-4))
    got, want = rotate_to_geographic(err, chi), _hand_rotate(err, chi)
    for k in VECTORS:
        assert getattr(got, k) == pytest.approx(getattr(want, k), rel=1e-12, abs=1e-18), k
    assert got.gyro_drift == pytest.approx(want.gyro_drift, rel=1e-12, abs=1e-18)


@pytest.fixture(scope="module")
def i21(tmp_path_factory):
    return STUDIES["i21"].run(None, tmp_path_factory.mktemp("i21"), quick=True)


def _route(vtx):
    """The study's route (70 N, 0 E to 70 N at the longitude that puts the vertex at ``vtx`` on
    a sphere), its initial track [rad] and length [m] from GeographicLib."""
    lat0 = 70.0
    dl = 2 * math.degrees(math.acos(math.tan(math.radians(lat0)) / math.tan(math.radians(vtx))))
    g = Geodesic(A_WGS84, F_WGS84).Inverse(lat0, 0.0, lat0, dl)
    return lat0, dl, math.radians(g["azi1"]), g["s12"]


def test_polar_rows_against_hand_rotated_runs(i21):
    """Each typical-error row: the I-21 run with the typical factors rotated by hand by the
    GeographicLib initial track (position error, heading error, to 1e-6 relative: the track
    of the truth's first output against the geodesic's, equal to ~1e-9 rad); the route's
    duration from the geodesic's length at 250 m/s (to the output interval, 60 s)."""
    p = i21.tables["i21_polar"]
    typical = ErrorFactors(tilt=(ARCMIN, ARCMIN), azimuth=5 * ARCMIN,
                           gyro_drift=(0.01 * DEG_H, 0.01 * DEG_H, 0.05 * DEG_H), accel_bias=(1e-4 * G_N, 1e-4 * G_N))
    sc0 = STUDIES["i21"].default_scenario(True)
    for i, vtx in enumerate(p["vertex_deg"]):
        lat0, dl, chi0, s12 = _route(vtx)
        assert p["duration_h"][i] == pytest.approx(s12 / SPEED / 3600.0, abs=60.0 / 3600.0)
        if p["errors"][i] != "typical":
            assert p["pos_orth_km"][i] == 0.0 and p["pos_geo_km"][i] == 0.0
            continue
        sc = sc0.replace(start=StartPoint(math.radians(lat0), 0.0, 0.0, 0.0),
                         motion=Motion("route", speed=SPEED, destination=(math.radians(lat0), math.radians(dl))),
                         run=RunSettings(None, sc0.run.step, sc0.run.output_interval, sc0.run.integrator))
        rg = simulate(on_system(sc.replace(errors=_hand_rotate(typical, chi0)), "geographic"))
        assert p["pos_geo_km"][i] == pytest.approx(np.max(rg["err_pos_m"]) / 1e3, rel=1e-6), vtx
        assert p["heading_geo_arcmin"][i] == pytest.approx(np.max(np.abs(rg["err_track_arcmin"])), rel=1e-6), vtx
        ro = simulate(on_system(sc.replace(errors=typical), "orthodromic"))
        # the orthodromic position error as the GeographicLib distance between the real position
        # (ideal + the latitude and longitude errors) and the ideal one (printed to 1e-9 deg
        # by the columns' arcmin: far below 1e-6 of 8 km)
        geod = Geodesic(A_WGS84, F_WGS84)
        dist = [geod.Inverse(la, lo, la + dla / 60.0, lo + dlo / 60.0)["s12"]
                for la, lo, dla, dlo in zip(ro["lat_deg"], ro["lon_deg"], ro["err_lat_arcmin"], ro["err_lon_arcmin"])]
        assert p["pos_orth_km"][i] == pytest.approx(max(dist) / 1e3, rel=1e-6), vtx
        heading = np.abs(ro["err_track_arcmin"] + ro["alpha_z_arcmin"])
        assert p["heading_orth_arcmin"][i] == pytest.approx(np.max(heading), rel=1e-6), vtx


def test_polar_azimuth_command_and_its_conclusions(i21):
    """The conclusions print the table's route numbers; the Earth rate printed is 2 pi / sidereal
    day in deg/h (15.04); the growth of the command ~ V / d (d from the pole) between the two
    vertices: U sin phi + V tg phi / N at the vertex (the existing test checks each against
    GeographicLib); here their ratio against (V tg phi_2 / N_2 + U) / (V tg phi_1 / N_1 + U)."""
    p = i21.tables["i21_polar"]
    cs = i21.conclusions_en
    for i in range(len(p["vertex_deg"])):
        if p["errors"][i] == "none":
            assert_printed(cs, p["max_lat_deg"][i], "°", "vertex latitude")
            assert_printed(cs, p["duration_h"][i], "h", "duration")
            assert_printed(cs, p["max_azimuth_command_degph"][i], "°/h", "azimuth command")
            assert_printed(cs, p["method_orth_m"][i], "m", "orthodromic method error")
            assert_printed(cs, p["method_geo_m"][i], "m", "I-21 method error")
        else:
            for k in ("pos_orth_km", "pos_geo_km"):
                assert_printed(cs, p[k][i], "km", k)
            for k in ("heading_orth_arcmin", "heading_geo_arcmin"):
                assert_printed(cs, p[k][i], "′", k)
    assert_printed(cs, math.degrees(U_EARTH) * 3600, "°/h", "Earth rate")

    def cmd(phi_deg):
        la = math.radians(phi_deg)
        n = A_WGS84 / math.sqrt(1 - F_WGS84 * (2 - F_WGS84) * math.sin(la) ** 2)
        return U_EARTH * math.sin(la) + SPEED * math.tan(la) / n

    c = {v: max(p["max_azimuth_command_degph"][i] for i in range(len(p["vertex_deg"])) if p["vertex_deg"][i] == v)
         for v in p["vertex_deg"]}
    lo, hi = min(c), max(c)
    # each sampled within 60 s of its vertex (tg phi within 0.3 %, checked elsewhere) -> 1 %
    assert c[hi] / c[lo] == pytest.approx(cmd(hi) / cmd(lo), rel=0.01)


@pytest.mark.parametrize("case,chi_deg", [("parked", 0.0), ("cruise_E", 90.0)])
def test_factor_rows_of_the_geographic_system_are_hand_rotated_runs(i21, case, chi_deg):
    """Each vector factor's I-21 cells: a run with the factor (magnitude of the manual's task 1)
    rotated here by the case's track; the ratio column is the quotient of the two position
    cells; parked, the two systems agree (same physics, the axes named differently: measured
    4e-5, tolerance 1e-3)."""
    from inslab.studies import _common as C

    t = i21.tables["i21_factors"]
    sc0 = STUDIES["i21"].default_scenario(True)
    st = sc0.start
    sc = sc0.replace(start=StartPoint(st.latitude, st.longitude, math.radians(chi_deg), st.altitude),
                     motion=Motion("parked") if case == "parked" else Motion("cruise", speed=SPEED))
    chi = math.radians(chi_deg)
    size = {"tilt": ARCMIN, "velocity": 0.1, "accel_bias": 1e-4 * G_N, "integrator1_offset": 1e-4 * G_N}
    for i in range(len(t["case"])):
        if t["case"][i] != case:
            continue
        if t["pos_orth_km"][i] > 0:
            assert t["geo_to_orth"][i] == pytest.approx(t["pos_geo_km"][i] / t["pos_orth_km"][i], rel=1e-12)
        key = t["factor"][i]
        if key not in size:
            continue
        err = ErrorFactors(**{key: (size[key], size[key])})
        rg = simulate(on_system(sc.replace(errors=_hand_rotate(err, chi)), "geographic"))
        assert t["pos_geo_km"][i] == pytest.approx(np.max(rg["err_pos_m"]) / 1e3, rel=1e-9), key
        assert t["speed_geo_mps"][i] == pytest.approx(np.max(C.speed_err_mps(rg.columns)), rel=1e-9), key
        if case == "parked":
            assert t["geo_to_orth"][i] == pytest.approx(1.0, abs=1e-3), key
    # the conclusions: the parked agreement in %, the cruise ratios' range and median
    n = len(t["case"])
    cs = i21.conclusions_en
    caveats = ("track_input", "integrator2_offset")
    for cname in ("parked", "cruise_E"):
        rs = [t["geo_to_orth"][j] for j in range(n) if t["case"][j] == cname and t["factor"][j] not in caveats
              and math.isfinite(t["geo_to_orth"][j])]
        dev = max(abs(r - 1) for r in rs)
        if dev < 0.01:
            assert_printed(cs, 100 * dev, "%", f"{cname}: largest difference")
        else:
            text = next(c for c in cs if c.startswith("Cruising east"))
            for v, what in ((min(rs), "smallest ratio"), (max(rs), "largest ratio"), (float(np.median(rs)), "median")):
                assert_number_in(text, v, what)
