"""Tasks 5 and 6 (studies ``coriolis`` and ``gravity``): every number they print against closed
forms written here (published WGS-84 constants, tests/_printed.py).

Both omit a term of the computer that acts on the Schuler loop as an accelerometer bias a
(|W| = U sin(phi) |V_abs|, V_abs = ground velocity + U N cos(phi) east; |g'| = U^2 N cos(phi)
sin(phi)), so parked, with nu^2 = g / R:

* position error (a / nu^2) (1 - cos nu t): after 1 h (a/nu^2)(1 - cos(nu 3600 s)), peak 2 a / nu^2;
* velocity error (a / nu) sin nu t: peak a / nu;
* tilt (a / g)(1 - cos nu t): peak 2 a / g.

The Earth rate couples the two channels (the Foucault turn U sin(phi) t of the oscillation's
plane, 0.19 rad in 1 h at 45 deg, and forced terms of relative size U / nu = 6 %): measured
within 1.5 % of these at 1 h and at the peaks, tolerance 3 %. The coriolis study is run at its
default 55.75 N and at 30 N; the gravity study (own latitudes 0-75 deg) with its base track at
0 and at 60 deg (g' turns with the track, |g'| does not).
"""
import math

import pytest


from _printed import quick_study_runs, G_N, U_EARTH, assert_number_in, assert_printed, meridian_radius, normal_gravity, normal_radius

pytestmark = pytest.mark.slow

MG = 1e-3 * G_N


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    return quick_study_runs(tmp_path_factory)


def _schuler(lat):
    g = normal_gravity(lat)
    r = math.sqrt(meridian_radius(lat) * normal_radius(lat))
    return g, r, math.sqrt(g / r)


def _bias_response(a, lat):
    """(radial after 1 h, radial peak, speed peak, tilt peak [arcmin]) of a bias a [m/s^2]."""
    g, r, nu = _schuler(lat)
    return (a / nu ** 2 * (1 - math.cos(nu * 3600.0)), 2 * a / nu ** 2, a / nu,
            math.degrees(2 * a / g) * 60.0)


@pytest.mark.parametrize("lat_deg", [None, 30.0])
def test_coriolis_cells_against_the_bias_closed_forms(study, lat_deg):
    res = study("coriolis", lat_deg)
    t = res.tables["coriolis_cases"]
    lat = math.radians(55.75 if lat_deg is None else lat_deg)
    n_r = normal_radius(lat)
    ue = U_EARTH * n_r * math.cos(lat)
    g = normal_gravity(lat)
    for i in range(len(t["variant"])):
        v, d = t["speed_mps"][i], t["direction"][i]
        vabs = ue if v == 0 else (math.hypot(v, ue) if d == "N" else v + ue)
        w = U_EARTH * math.sin(lat) * vabs
        # |W| at the start and the estimate 2|W|/nu^2 with nu^2 = g / N (the study's): round-off
        assert t["W_mg"][i] == pytest.approx(w / MG, rel=1e-6), (v, d)
        assert t["estimate_peak_m"][i] == pytest.approx(2 * w * n_r / g, rel=1e-6), (v, d)
        if v == 0 and t["variant"][i] == "all":
            r1, rmax, vmax, tilt = _bias_response(w, lat)
            assert t["radial_1h_m"][i] == pytest.approx(r1, rel=0.03)
            assert t["radial_max_m"][i] == pytest.approx(rmax, rel=0.03)
            assert t["speed_err_max_mps"][i] == pytest.approx(vmax, rel=0.03)
            assert t["tilt_max_arcmin"][i] == pytest.approx(tilt, rel=0.03)
    cs = res.conclusions_en
    allrows = [i for i, x in enumerate(t["variant"]) if x == "all"]
    i0 = next(i for i in allrows if t["speed_mps"][i] == 0)
    assert_printed(cs, t["estimate_peak_m"][i0] / 1e3, "km", "parked estimate")
    assert_printed(cs, t["radial_1h_m"][i0] / 1e3, "km", "parked after 1 h")
    assert_number_in(cs[0], math.degrees(lat), "latitude")
    worst = max(allrows, key=lambda i: t["radial_max_m"][i])
    assert_printed(cs, t["speed_err_max_mps"][worst], "m/s", "largest speed error")
    top = max(t["speed_mps"])
    for d in ("E", "N"):
        i = next(j for j in allrows if t["speed_mps"][j] == top and t["direction"][j] == d)
        assert_printed(cs, t["radial_max_m"][i] / 1e3, "km", f"{top} m/s {d}")
    ratios = [t["radial_max_m"][i] / t["estimate_peak_m"][i] for i in allrows]
    text = next(c for c in cs if "of the estimate" in c)
    assert_number_in(text, min(ratios), "smallest ratio to the estimate")
    assert_number_in(text, max(ratios), "largest ratio to the estimate")
    part = [i for i, x in enumerate(t["variant"]) if x == "coriolis_part"]
    wp = max(part, key=lambda i: t["radial_max_m"][i])
    assert_printed(cs, t["radial_max_m"][wp] / 1e3, "km", "Coriolis part only")
    # the Coriolis part alone is the bias 2 U sin(phi) v eastbound (latitude kept at the start):
    # its peak 2 (2 U sin phi v) / nu^2 to 2 % (as in tests/test_studies.py, here at a second latitude)
    _, r, nu = _schuler(lat)
    ie = next(i for i in part if t["speed_mps"][i] == top and t["direction"][i] == "E")
    assert t["radial_max_m"][ie] == pytest.approx(2 * (2 * U_EARTH * math.sin(lat) * top) / nu ** 2, rel=0.02)


@pytest.mark.parametrize("track_deg", [None, 60.0])
def test_gravity_cells_against_the_bias_closed_forms(study, track_deg):
    res = study("gravity", None, track_deg)
    p = res.tables["gravity_projection"]
    for i in range(len(p["latitude_deg"])):
        la, chi = math.radians(p["latitude_deg"][i]), math.radians(p["track_deg"][i])
        # the axis of the Earth in (xi, eta, up): (cos phi cos chi, cos phi sin chi, sin phi)
        gp = U_EARTH ** 2 * normal_radius(la) * math.cos(la) * math.sin(la)
        assert p["g_xi_mg"][i] * MG == pytest.approx(gp * math.cos(chi), abs=1e-12)
        assert p["g_eta_mg"][i] * MG == pytest.approx(gp * math.sin(chi), abs=1e-12)
        assert p["g_abs_mg"][i] * MG == pytest.approx(abs(gp), abs=1e-12)
    e = res.tables["gravity_errors"]
    for i, la_deg in enumerate(e["latitude_deg"]):
        la = math.radians(la_deg)
        gp = U_EARTH ** 2 * normal_radius(la) * math.cos(la) * math.sin(la)
        assert e["g_abs_mg"][i] * MG == pytest.approx(gp, abs=1e-12)
        assert e["estimate_peak_m"][i] == pytest.approx(2 * gp * normal_radius(la) / normal_gravity(la), rel=1e-6,
                                                        abs=1e-9)
        if la_deg == 0.0:
            assert e["radial_max_m"][i] < 1e-3 and e["speed_err_max_mps"][i] < 1e-6
            continue
        r1, rmax, vmax, tilt = _bias_response(gp, la)
        assert e["radial_1h_m"][i] == pytest.approx(r1, rel=0.03), la_deg
        assert e["radial_max_m"][i] == pytest.approx(rmax, rel=0.03), la_deg
        assert e["speed_err_max_mps"][i] == pytest.approx(vmax, rel=0.03), la_deg
        # the tilt column is the larger of |alpha_x|, |alpha_y|: g' (along xi at track 0) splits
        # between the two platform axes as (cos chi, sin chi), and by the peak (t = pi / nu) the
        # plane of the oscillation has turned by up to d = U sin(phi) pi / nu: the larger
        # component lies between the smallest of max(|cos|, |sin|) over chi -+ d and the norm
        chi = res.data["scenario"]["start"]["track"]
        d = U_EARTH * math.sin(la) * math.pi / _schuler(la)[2]
        lo = min(max(abs(math.cos(c)), abs(math.sin(c))) for c in (chi - d, chi, chi + d))
        assert 0.97 * lo * tilt <= e["tilt_max_arcmin"][i] <= 1.03 * tilt, la_deg
        # the omission is the bias -g' up to second-order terms: < 1 % of the peak
        assert e["bias_equivalence_diff_m"][i] < 0.01 * rmax
    cs = res.conclusions_en
    g45 = U_EARTH ** 2 * normal_radius(math.radians(45.0)) / 2
    assert_printed(cs, g45 / MG, "mg", "largest |g'| (45 deg)")
    assert_printed(cs, g45, "m/s²", "largest |g'| in m/s^2")
    i45 = e["latitude_deg"].index(45.0)
    assert_printed(cs, e["radial_max_m"][i45] / 1e3, "km", "peak at 45")
    assert_printed(cs, e["estimate_peak_m"][i45] / 1e3, "km", "estimate at 45")
    assert_printed(cs, max(e["bias_equivalence_diff_m"]), "m", "bias equivalence")
    assert_printed(cs, e["radial_max_m"][e["latitude_deg"].index(0.0)], "m", "error at the equator")
