"""The instructor's side: variants, the answer key against closed forms written here, the
checker's verdicts (a right answer accepted, each typical mistake named), tokens and the store.

The closed forms use a sphere of R = 6371 km and g = 9.81 m/s² (the manual's numbers), so they
are independent of inslab's ellipsoid; the tolerances say how far the ellipsoid moves them.
"""
from __future__ import annotations

import csv
import hashlib
import hmac
import io
import math

import numpy as np
import pytest

import inslab
from inslab.instructor import InstructorError
from inslab.instructor import answers as A
from inslab.instructor.checking import MISTAKE_TOL, MISTAKES, check_answers, check_one, load_answers
from inslab.instructor.store import ClassFolder, token_for
from inslab.instructor.variants import DEFAULT_RANGES, FIGURES, Variant, check_ranges, draw_class

U = 7.292115e-5          # Earth rate [rad/s]
R_SPHERE = 6371e3        # [m]
G = 9.81                 # [m/s^2]
NU = math.sqrt(G / R_SPHERE)
HOUR = 3600.0
UG = 1e-6 * 9.80665


def var(factor="7", mult=1.0, lat=55.0, speed=250.0, figure="coordinates", lim=1.0):
    return Variant("s01", factor, mult, lat, speed, figure, lim)


# -- variants ------------------------------------------------------------------------------
def test_same_seed_same_class_other_seed_other_class():
    a, b, c = draw_class(30, 11), draw_class(30, 11), draw_class(30, 12)
    assert a.variants == b.variants
    assert a.variants != c.variants


def test_a_class_has_no_two_equal_variants_and_every_factor_before_a_repeat():
    d = draw_class(40, 3)
    ids = [v.identity() for v in d.variants]
    assert len(set(ids)) == 40 and d.shared == []
    first = [v.factor for v in d.variants[:len(DEFAULT_RANGES["factors"])]]
    assert sorted(first) == sorted(DEFAULT_RANGES["factors"])  # 14 factors, each once
    assert "all 40 variants are different" in d.note


def test_narrow_ranges_force_shared_variants_and_say_so():
    r = {"factors": ["7"], "multipliers": [1], "latitudes": ["55 deg", 60], "speeds": [250], "figures": ["vertical"],
         "limit_multipliers": [1]}
    d = draw_class(5, 0, r)
    assert d.distinct == 2
    assert sorted(len(g) for g in d.shared) == [2, 3]
    assert "allow only 2 different variants for 5 students" in d.note


@pytest.mark.parametrize("raw, words", [
    ({"colours": [1]}, "unknown key ranges.colours"),
    ({"latitudes": ["95 deg"]}, "ranges.latitudes[0]"),
    ({"latitudes": ["55 m/s"]}, "ranges.latitudes[0]"),
    ({"factors": ["14"]}, "ranges.factors[0] = '14'"),
    ({"figures": []}, "non-empty list"),
    ({"limit_multipliers": [-1]}, "ranges.limit_multipliers"),
])
def test_bad_ranges_are_named(raw, words):
    with pytest.raises(InstructorError, match=None) as exc:
        check_ranges(raw)
    assert words in exc.value.message


def test_variant_scenario_loads_with_the_factor_and_the_latitude():
    for v in draw_class(14, 5).variants:
        sc = inslab.load_scenario(v.scenario_raw())
        assert sc.errors.nonzero() == [v.manual.key]
        for i in v.manual.components:
            got = getattr(sc.errors, v.manual.key) if i is None else getattr(sc.errors, v.manual.key)[i]
            assert got == pytest.approx(v.factor_value, rel=1e-9)
        assert math.degrees(sc.start.latitude) == pytest.approx(v.latitude_deg, abs=1e-9)
        assert (sc.motion.kind == "legs") == (v.factor in ("10", "11", "12", "13"))


# -- the answer key against closed forms -----------------------------------------------------
@pytest.mark.parametrize("lat", [30.0, 55.0, 70.0])
def test_periods_against_the_closed_forms(lat):
    v = var(lat=lat)
    # Schuler 2π√(R/g) on the sphere: the ellipsoid's √(MN) and normal gravity move it < 0.5 %
    assert A.schuler_period(v) / (2 * math.pi * math.sqrt(R_SPHERE / G)) == pytest.approx(1.0, abs=5e-3)
    # Foucault 2π/(U sin φ): exact up to the digits of U
    assert A.foucault_period(v) == pytest.approx(2 * math.pi / (U * math.sin(math.radians(lat))), rel=1e-6)


@pytest.mark.parametrize("lat", [30.0, 55.0, 70.0])
def test_velocity_error_free_schuler_oscillation(lat):
    """δV(0) = 0.1 m/s on both axes: |δr| = |δV|/ν |sin νt| (the Foucault rotation turns the
    plane, not the size); 2 %: sphere vs ellipsoid radius and gravity (< 0.5 %), coupling U/ν."""
    v = var("3", 1.0, lat)
    dv = 0.1 * math.sqrt(2)
    assert A.error_1h(v) == pytest.approx(dv / NU * abs(math.sin(NU * HOUR)), rel=0.02)
    assert A.max_error(v) == pytest.approx(dv / NU, rel=0.02)


@pytest.mark.parametrize("lat", [30.0, 55.0, 70.0])
def test_accelerometer_bias_error_and_allowable_values(lat):
    """Δa on both axes: |δr| = √2 Δa/ν² (1 − cos νt), |δv| = √2 Δa/ν |sin νt|."""
    da = 200 * UG
    v = var("7", 2.0, lat)
    assert A.error_1h(v) == pytest.approx(math.sqrt(2) * da / NU**2 * (1 - math.cos(NU * HOUR)), rel=0.02)
    # coordinates 3.7 km max(t, 1 h)/1 h: the first peak 2√2 Δa/ν² at π/ν = 42 min decides
    t = np.linspace(0, 24 * HOUR, 20001)
    ratio = np.max(math.sqrt(2) * da / NU**2 * (1 - np.cos(NU * t)) / (3700.0 * np.maximum(t, HOUR) / HOUR))
    assert A.allowable_value(v) == pytest.approx(da / ratio, rel=0.02)
    # ground speed 2 m/s (0.5 × 802M) over the first hour: the peak √2 Δa/ν at 21 min
    v = var("7", 2.0, lat, figure="speed_1h", lim=0.5)
    assert A.allowable_value(v) == pytest.approx(da * 2.0 / (math.sqrt(2) * da / NU), rel=0.02)


@pytest.mark.parametrize("v", [var("10", 5.0, 45.0, figure="vertical"), var("10", 5.0, 45.0, figure="speed_1h"),
                               var("5", 1.0, 60.0, figure="coordinates", lim=0.5)],
                         ids=["vertical", "ground-speed-moving", "coordinates"])
def test_the_key_figures_are_the_802M_figures_of_the_lab(v):
    """The key's figure is the 802M figure of the lab's lines and the report
    (requirements_spec.figure_ratio of SPEC_802M on the same run columns), and, computed here
    from the columns: the vertical √(α_x² + α_y²), the ground-speed error |v + δv| − |v| over
    the first hour (not |δv|), the radial error against 3.7 km per hour of operation."""
    from dataclasses import replace

    from inslab.studies.requirements_spec import SPEC_802M, figure_ratio

    t, cols = A._task1_run(v)
    fig = FIGURES[v.figure]
    spec = {f.key: f for f in SPEC_802M.figures}[fig.spec_key]
    ratio = fig.ratio(t, cols, v.limit)
    assert ratio == float(figure_ratio(replace(spec, limit=v.limit), t, cols))
    assert fig.limit == spec.limit and fig.unit == spec.unit
    arcmin = math.radians(1.0 / 60.0)
    if v.figure == "vertical":
        ax, ay = np.asarray(cols["alpha_x_arcmin"]) * arcmin, np.asarray(cols["alpha_y_arcmin"]) * arcmin
        assert ratio == pytest.approx(np.max(np.hypot(ax, ay)) / v.limit, rel=1e-12)
        assert ratio >= np.max(np.maximum(abs(ax), abs(ay))) / v.limit   # the norm, not the larger component
    elif v.figure == "speed_1h":
        first = t <= HOUR + 1e-9
        vn, ve = np.asarray(cols["vn_mps"])[first], np.asarray(cols["ve_mps"])[first]
        dn, de = np.asarray(cols["err_vn_mps"])[first], np.asarray(cols["err_ve_mps"])[first]
        assert np.all(np.hypot(vn, ve) > 100.0)   # flying: the along-track error, not |δv|
        ground = np.hypot(vn + dn, ve + de) - np.hypot(vn, ve)
        assert ratio == pytest.approx(np.max(np.abs(ground)) / v.limit, rel=1e-12)
        assert ratio <= np.max(np.hypot(dn, de)) / v.limit * (1 + 1e-12)   # | |v+δv| − |v| | <= |δv|
        assert v.limit == 4.0
    else:
        radial = np.hypot(np.asarray(cols["err_north_m"]), np.asarray(cols["err_east_m"]))
        assert v.limit == 0.5 * 3700.0
        assert ratio == pytest.approx(np.max(radial / (v.limit * np.maximum(t, HOUR) / HOUR)), rel=1e-12)


def test_the_802M_names_of_the_figures_are_accepted_in_ranges():
    assert check_ranges({"figures": ["ground_speed", "coordinates", "vertical"]})["figures"] == \
        ["speed_1h", "coordinates", "vertical"]
    assert check_ranges({"figures": ["speed_1h", "ground_speed"]})["figures"] == ["speed_1h"]


@pytest.mark.parametrize("v", [var("10", 5.0, 45.0, figure="vertical"), var("5", 1.0, 60.0, figure="coordinates"),
                               var("1", 2.0, 35.0, figure="speed_1h", lim=2.0)], ids=["scale-vertical",
                                                                                       "drift-coords", "tilt-speed"])
def test_the_allowable_value_meets_its_figure_exactly(v):
    """Run again with the factor at the allowable value: the figure's ratio is 1 (linearity)."""
    from inslab.instructor.variants import MANUAL

    allow = A.allowable_value(v)
    w = Variant(v.student, v.factor, allow / MANUAL[v.factor].value_si, v.latitude_deg, v.speed_mps, v.figure,
                v.limit_multiplier)
    r = inslab.simulate(w.scenario())
    assert FIGURES[v.figure].ratio(r.t_s, r.columns, v.limit) == pytest.approx(1.0, abs=5e-3)


@pytest.mark.parametrize("lat", [30.0, 55.0, 70.0])
def test_coriolis_and_g_prime_against_the_closed_forms(lat):
    phi = math.radians(lat)
    v = var(lat=lat, speed=200.0)
    w = 2 * U * math.sin(phi) * 200.0
    assert A.coriolis_acceleration(v) == pytest.approx(w, rel=1e-6)
    # omitted Coriolis part = a bias W felt through the Schuler loop; 2 %: sphere against the
    # ellipsoid (< 0.5 %); sin φ changes < 1 % as the orthodrome east leaves the latitude in 720 km
    assert A.coriolis_error_1h(v) == pytest.approx(w / NU**2 * (1 - math.cos(NU * HOUR)), rel=0.02)
    a, f = 6378137.0, 1 / 298.257223563
    e2 = f * (2 - f)
    n = a / math.sqrt(1 - e2 * math.sin(phi) ** 2)
    gp = U**2 * n * math.sin(phi) * math.cos(phi)
    assert A.g_horizontal(v) == pytest.approx(gp, rel=1e-6)
    # neglected g' = a bias g' through the Schuler loop; 3 %: sphere radius and g against ν
    assert A.g_error_1h(v) == pytest.approx(gp / NU**2 * (1 - math.cos(NU * HOUR)), rel=0.03)


# -- the checker: a right answer accepted, each typical mistake named -----------------------
@pytest.fixture(scope="module")
def key_55():
    v = var("5", 2.0, 55.0)
    return v, A.answer_key(v)


def _verdict(v, key, q, text, lang="en"):
    return check_one(A.QUANTITIES[q], v, text, key[q], lang)


TASK_CASES = [  # (quantity, how the answer is made from the key value in the sheet's unit, mistake)
    ("schuler_period", lambda x: f"{x * 1.004:.4g} min", None),
    ("schuler_period", lambda x: f"{x / 60:.4g} h", None),                # another unit, right
    ("schuler_period", lambda x: f"{x * 60:.5g}", "minutes_for_hours"),   # seconds in the min field
    ("schuler_period", lambda x: f"{x * 2 * math.pi:.5g} min", "two_pi"),
    ("foucault_period", lambda x: f"{x:.4g} h", None),
    ("foucault_period", lambda x: f"{x * 60:.5g}", "minutes_for_hours"),  # minutes in the h field
    ("foucault_period", lambda x: f"{x / (2 * math.pi):.4g} h", "over_two_pi"),
    ("foucault_period", lambda x: f"{x / 2:.4g} h", "half"),
    ("error_1h", lambda x: f"{x * 0.97:.4g} km", None),
    ("error_1h", lambda x: f"{x * 1000:.5g}", "m_for_km"),                # metres in the km field
    ("error_1h", lambda x: f"{-x:.4g} km", "sign"),
    ("max_error", lambda x: f"{x * 2:.4g} km", "twice"),
    ("max_error", lambda x: f"{x / 1000:.4g}", "km_for_m"),
    ("allowable_value", lambda x: f"{x:.4g} deg/h", None),
    ("allowable_value", lambda x: f"{x:.4g} rad/h", "degrees_for_radians"),
    ("allowable_value", lambda x: f"{x * 60:.4g} deg/h", "arcmin_for_degrees"),
    ("coriolis_acceleration", lambda x: f"{x:.4g} m/s^2", None),
    ("coriolis_acceleration", lambda x: f"{x / 2:.4g} m/s^2", "half"),     # U sin φ V: the 2 forgotten
    ("coriolis_error_1h", lambda x: f"{x:.4g} km", None),
    ("coriolis_error_1h", lambda x: f"{x * 1000:.5g} km", "m_for_km"),
    ("g_horizontal", lambda x: f"{x * 1e3 / 9.80665:.4g} mg", None),      # in mg, right
    ("g_horizontal", lambda x: f"{x * 2:.4g}", "twice"),
    ("g_error_1h", lambda x: f"{x:.4g} km", None),
    ("g_error_1h", lambda x: f"{x * 1.3:.4g} km", "off"),
]


def test_the_mistakes_are_named_in_both_languages(key_55):
    v, key = key_55
    en = _verdict(v, key, "foucault_period", f"{key['foucault_period']['value'] * 60:.5g}", "en")
    ru = _verdict(v, key, "foucault_period", f"{key['foucault_period']['value'] * 60:.5g}", "ru")
    assert "minutes given for hours" in en.reason and "минуты вместо часов" in ru.reason
    off = _verdict(v, key, "error_1h", f"{key['error_1h']['value'] * 1.3:.4g} km", "ru")
    assert "больше верного" in off.reason and "допуск 5 %" in off.reason
    # a Russian decimal comma is read
    assert _verdict(v, key, "error_1h", f"{key['error_1h']['value']:.4f}".replace(".", ","), "ru").ok


def test_no_mistake_ratio_is_inside_a_tolerance():
    """Every mistake ratio is further from 1 (and from the others of its kind) than the largest
    tolerance, so a right answer is never named a mistake and no two mistakes are confused."""
    tol = max(q.rel_tol for q in A.QUANTITIES.values())
    for m in MISTAKES:
        assert abs(m.ratio - 1.0) > tol + MISTAKE_TOL
    for a in MISTAKES:
        for b in MISTAKES:
            same_kind = a.dimensions is None or b.dimensions is None or set(a.dimensions) & set(b.dimensions)
            if a is not b and same_kind:
                assert abs(a.ratio / b.ratio - 1.0) > 2 * MISTAKE_TOL, (a.key, b.key)


def test_wrong_kind_of_unit_and_not_a_number(key_55):
    v, key = key_55
    d = _verdict(v, key, "schuler_period", "84 deg")
    assert not d.ok and d.mistake == "wrong_unit_kind" and "expected a time" in d.reason and "an angle" in d.reason
    with pytest.raises(InstructorError, match=r"answers.schuler_period = 'abc': expected a number with a unit"):
        _verdict(v, key, "schuler_period", "abc")
    with pytest.raises(InstructorError, match=r"unknown answer key 'shuler_period'"):
        check_answers(v, key, {"shuler_period": "84 min"})


def test_answers_file_errors(tmp_path):
    with pytest.raises(InstructorError, match="no such answers file"):
        load_answers(tmp_path / "none.toml")
    p = tmp_path / "a.toml"
    p.write_text("[answers]\nx = 1\n[extra]\n", encoding="utf-8")
    with pytest.raises(InstructorError, match="unknown key 'extra'"):
        load_answers(p)
    p.write_text("variant = 3\n[answers]\nx = 1\n", encoding="utf-8")
    with pytest.raises(InstructorError, match="variant = 3: expected a student id"):
        load_answers(p)


# -- tokens and the store -------------------------------------------------------------------
def test_tokens_are_hmac_of_the_class_secret(tmp_path):
    secret = "ab" * 32
    want = hmac.new(bytes.fromhex(secret), b"student:s03", hashlib.sha256).hexdigest()[:32]
    assert token_for(secret, "s03") == want
    assert token_for(secret, "instructor") != token_for(secret, "s03") != token_for("cd" * 32, "s03")


def test_class_folder_roles_store_and_csv(tmp_path):
    from inslab.instructor import sheets, store

    draw = draw_class(3, 2)
    secret = store.new_secret()
    done = sheets.build_class(tmp_path, draw, seed=2, ranges=DEFAULT_RANGES, secret=secret, pdf=False)
    f = ClassFolder(tmp_path)
    assert f.role(done["tokens"]["instructor"]) == ("instructor", None)
    assert f.role(done["tokens"]["s02"]) == ("student", "s02")
    tok = done["tokens"]["s02"]
    other = "1" if tok[-1] == "0" else "0"
    for near in (tok[:-1] + other, other + tok[1:], tok[:-1], tok + "0", tok.upper() if tok != tok.upper() else "x"):
        assert f.role(near) is None, near  # every character counts, and only the exact token
    assert f.role("x" * 32) is None and f.role("") is None and f.role(None) is None
    v = f.variant("s02")
    key = f.key()["s02"]
    verdicts = check_answers(v, key, {"schuler_period": f"{key['schuler_period']['value']} min",
                                      "error_1h": f"{key['error_1h']['value'] * 1000}"})
    f.record("s02", verdicts, "test")
    rows = list(csv.DictReader(io.StringIO(f.overview_csv())))
    assert [r["student"] for r in rows] == ["s01", "s02", "s03"]
    assert rows[1]["checked"] == "2" and rows[1]["right"] == "1"
    assert rows[1]["schuler_period"] == "right" and rows[1]["error_1h"] == "wrong" and rows[1]["max_error"] == ""
    assert rows[0]["checked"] == "0"
    html = (tmp_path / "s02" / "sheet_ru.html").read_text(encoding="utf-8")
    assert "Ваш вариант" in html and v.factor_text.split()[0].replace(".", ",") in html
    assert f"{v.latitude_deg:g}°" in html
    en = (tmp_path / "s02" / "sheet_en.html").read_text(encoding="utf-8")
    assert v.factor_text in en and "Schuler period" in en and v.limit_text in en
    with pytest.raises(InstructorError, match="no such student"):
        f.variant("s09")


# -- tasks 3, 7, 8, 9: the key against values computed here -------------------------------
A_WGS, F_WGS = 6378137.0, 1 / 298.257223563       # WGS-84, written here
E2 = F_WGS * (2 - F_WGS)
B_WGS = A_WGS * (1 - F_WGS)


def _n(lat):
    """Prime-vertical radius of WGS-84 [m]."""
    return A_WGS / math.sqrt(1 - E2 * math.sin(lat) ** 2)


def _run_toml(tmp_path, body: str):
    """A direct run of a scenario written here as TOML (the factor and the model set by hand)."""
    p = tmp_path / "s.toml"
    p.write_text(body, encoding="utf-8")
    r = inslab.simulate(inslab.load_scenario(p))
    return np.asarray(r.t_s), np.asarray(r["err_north_m"]), np.asarray(r["err_east_m"])


def _sphere_toml(lat, speed, radius, step="1 s"):
    return f"""[run]
duration = "1 h"
step = "{step}"
output_interval = "1 min"
integrator = "rk4"
[earth]
model = "WGS84"
[start]
latitude = "{lat} deg"
longitude = "37.62 deg"
track = "90 deg"
[motion]
kind = "cruise"
speed = "{speed} m/s"
[model]
earth = "sphere"
sphere_radius = "{radius} m"
"""


@pytest.mark.parametrize("lat, speed", [(30.0, 150.0), (55.0, 250.0), (70.0, 300.0)])
def test_task3_sphere_error_against_a_run_written_here_and_the_closed_form(tmp_path, lat, speed):
    v = var("5", 1.0, lat, speed)
    key = A.QUANTITIES["sphere_error_1h"].compute(v)
    r1 = (2 * A_WGS + B_WGS) / 3
    t, n, e = _run_toml(tmp_path, _sphere_toml(lat, speed, r1))
    i = int(np.argmin(abs(t - HOUR)))
    # the same run written by hand: only the TOML reader and the float order differ (1 mm)
    assert key == pytest.approx(math.hypot(n[i], e[i]), abs=1e-3)
    # the Schuler-loop amplitude of a rate error V (1/R~ - 1/N) flying east: V |1 - R~/N| / ν
    # (closed form); the error at 1 h (0.71 of a Schuler period) is 1.0-1.15 of it
    amp = speed * abs(1 - r1 / _n(math.radians(lat))) / math.sqrt(G / r1)
    assert 1.0 < key / amp < 1.15, key / amp
    # the error is linear in the radius difference: the computer's sphere of radius a instead
    # of R1 scales it by (N - a)/(N - R1) within 3 % (the products of errors neglected)
    t, n, e = _run_toml(tmp_path, _sphere_toml(lat, speed, A_WGS))
    ratio = math.hypot(n[i], e[i]) / key
    nn = _n(math.radians(lat))
    assert ratio == pytest.approx((nn - A_WGS) / (nn - r1), rel=0.03)


@pytest.mark.parametrize("lat, speed", [(30.0, 150.0), (70.0, 300.0)])
def test_task7_i21_azimuth_command_closed_form(lat, speed):
    phi = math.radians(lat)
    want = U * math.sin(phi) + speed * math.tan(phi) / _n(phi)
    assert A.QUANTITIES["i21_azimuth_rate"].compute(var("5", 1.0, lat, speed)) == pytest.approx(want, rel=1e-6)
    # the sphere of 6371 km gives the same within the 1 % tolerance the key states
    assert want == pytest.approx(U * math.sin(phi) + speed * math.tan(phi) / R_SPHERE, rel=0.01)


def _refined_toml(lat, psi_deg):
    return f"""[run]
duration = "6 h"
step = "1 s"
output_interval = "1 min"
integrator = "rk4"
[earth]
model = "WGS84"
[start]
latitude = "{lat} deg"
longitude = "37.62 deg"
[motion]
kind = "parked"
[errors]
azimuth = "{psi_deg} deg"
"""


def test_tasks8_9_gaps_against_runs_written_here_and_their_order(tmp_path):
    from inslab.errormodel.models import solve_linear

    v = var("5", 2.0, 55.0)
    lin, ref = A.QUANTITIES["linear_gap"].compute(v), A.QUANTITIES["refined_gap"].compute(v)
    p = tmp_path / "r.toml"
    p.write_text(_refined_toml(55.0, 2.0), encoding="utf-8")
    sc = inslab.load_scenario(p)
    d = inslab.simulate(sc)
    li = solve_linear(sc).columns
    gap = np.max(np.hypot(np.asarray(li["err_north_m"]) - np.asarray(d["err_north_m"]),
                          np.asarray(li["err_east_m"]) - np.asarray(d["err_east_m"])))
    assert lin == pytest.approx(gap, rel=1e-9)
    # what the linear equations drop are products of errors: the gap is quadratic in ψ
    # (halving ψ divides it by 4 within 2 %, the cubic terms at ψ = 2°), what the refined
    # equations leave is cubic (by 8 within 3 %), and much smaller
    half = var("5", 1.0, 55.0)
    assert lin / A.QUANTITIES["linear_gap"].compute(half) == pytest.approx(4.0, rel=0.02)
    assert ref / A.QUANTITIES["refined_gap"].compute(half) == pytest.approx(8.0, rel=0.03)
    assert ref < 0.01 * lin
    # the size of the dropped term: the direct model's position error scales as ψ to first
    # order; the gap is of the order of ψ times the error itself (0.2-2 ψ |δr|max)
    psi = math.radians(2.0)
    big = float(np.max(np.hypot(np.asarray(d["err_north_m"]), np.asarray(d["err_east_m"]))))
    assert 0.2 * psi * big < lin < 2 * psi * big


NEW_TASK_CASES = [
    ("sphere_error_1h", lambda x: f"{x * 1.03:.4g} km", None),
    ("sphere_error_1h", lambda x: f"{x * 1000:.5g}", "m_for_km"),
    ("sphere_error_1h", lambda x: f"{x * 2:.4g} km", "twice"),
    ("sphere_error_1h", lambda x: f"{-x:.4g} km", "sign"),
    ("i21_azimuth_rate", lambda x: f"{x:.4g} deg/h", None),
    ("i21_azimuth_rate", lambda x: f"{x * math.pi / 180 / 3600:.4g} rad/s", None),   # SI, right
    ("i21_azimuth_rate", lambda x: f"{x * math.pi / 180:.4g}", "radians_for_degrees"),  # rad/h in deg/h
    ("i21_azimuth_rate", lambda x: f"{x * 2 * math.pi:.4g} deg/h", "two_pi"),
    ("i21_azimuth_rate", lambda x: f"{x / 60:.4g} deg/h", "degrees_for_arcmin"),
    ("linear_gap", lambda x: f"{x:.4g} km", None),
    ("linear_gap", lambda x: f"{x / 2:.4g} km", "half"),
    ("linear_gap", lambda x: f"{x * 1000:.5g}", "m_for_km"),
    ("refined_gap", lambda x: f"{x * 0.93:.4g} m", None),
    ("refined_gap", lambda x: f"{x / 1000:.4g}", "km_for_m"),
    ("refined_gap", lambda x: f"{x * 1.5:.4g} m", "off"),
]


ALL_TASK_CASES = TASK_CASES + NEW_TASK_CASES


@pytest.mark.parametrize("q, make, mistake", ALL_TASK_CASES, ids=[f"{c[0]}-{c[2]}" for c in ALL_TASK_CASES])
def test_each_task_answer_checked(key_55, q, make, mistake):
    """Every task's right answer is right and each typical mistake is named, with a reason in
    both languages (tasks 1, 2, 5, 6: TASK_CASES; tasks 3, 7, 8, 9: NEW_TASK_CASES)."""
    v, key = key_55
    d = _verdict(v, key, q, make(key[q]["value"]))
    assert d.ok == (mistake is None), d
    assert d.mistake == mistake, d
    if mistake is not None:
        assert d.reason and _verdict(v, key, q, make(key[q]["value"]), "ru").reason != d.reason


def test_every_task_of_the_manual_but_4_has_checked_quantities():
    assert sorted({q.task for q in A.QUANTITIES.values()}) == [1, 2, 3, 5, 6, 7, 8, 9] == sorted(A.TASKS)


def test_the_sheet_gives_the_azimuth_error_of_tasks_8_9():
    from inslab.instructor.sheets import render_sheet

    v = var("5", 0.5, 55.0)
    assert "ψ = 0.5°" in render_sheet(v, "en") and "ψ = 0,5°" in render_sheet(v, "ru")
    assert A.QUANTITIES["linear_gap"].compute(v) == A.QUANTITIES["linear_gap"].compute(var("9", -0.5, 55.0))
