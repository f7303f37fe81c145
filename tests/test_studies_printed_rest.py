"""Tasks 3, 2 and the preparation modes (studies ``sphere``, ``alignment``, ``noise_budget``,
``requirements``): their printed numbers against closed forms written here (published WGS-84
constants, tests/_printed.py) where the physics gives one, else against the table cells they
summarise (each conclusion number is a cell, in the unit it names).

Closed forms here: the computer's sphere radii R1 = (2a + b)/3, a and sqrt(MN) at the row's
latitude; the gyrocompass at 70 deg: the east drift U cos(phi) 0.25 deg, the east bias
g 0.25 deg / tg(phi) (g the local normal gravity, in units of g_n), the turn error 2 x 0.25 deg
and the drift change 2 U cos(phi) 0.25 deg that each alone make the 0.25 deg heading figure;
the noise budget at 1/sqrt(2) of each allowable.
"""
import math

import numpy as np
import pytest


from _printed import quick_study_runs, A_WGS84, F_WGS84, G_N, U_EARTH, assert_number_in, assert_printed, meridian_radius, \
    normal_gravity, normal_radius

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    return quick_study_runs(tmp_path_factory)


# -- task 3 -----------------------------------------------------------------------------------
def test_sphere_radii_and_conclusions(study):
    res = study("sphere")
    t = res.tables["sphere_cases"]
    b = A_WGS84 * (1 - F_WGS84)
    for i in range(len(t["radius"])):
        lat = math.radians(t["latitude_deg"][i])
        want = {"R1": (2 * A_WGS84 + b) / 3, "a": A_WGS84,
                "sqrt(MN)": math.sqrt(meridian_radius(lat) * normal_radius(lat))}[t["radius"][i]]
        assert t["R_km"][i] * 1e3 == pytest.approx(want, rel=1e-12), (t["radius"][i], t["latitude_deg"][i])
        assert t["radial_1h_m"][i] == pytest.approx(math.hypot(t["err_north_1h_m"][i], t["err_east_1h_m"][i]),
                                                    rel=1e-9, abs=1e-9)
        assert t["radial_1h_m"][i] <= t["radial_max_m"][i] * (1 + 1e-12)
    cs = res.conclusions_en
    moving = [i for i in range(len(t["motion"])) if t["motion"][i] != "parked"]
    for name in ("R1", "a", "sqrt(MN)"):
        rows = [i for i in moving if t["radius"][i] == name]
        assert_printed(cs, max(t["radial_max_m"][i] for i in rows), "m", f"largest for {name}")
        assert_printed(cs, float(np.mean([t["radial_max_m"][i] for i in rows])), "m", f"mean for {name}")
    # along the equator towards E the orthodrome is the equator, of radius a: nothing neglected
    i_a = next(i for i in moving if t["latitude_deg"][i] == 0.0 and t["motion"][i] == "E" and t["radius"][i] == "a")
    i_r1 = next(i for i in moving if t["latitude_deg"][i] == 0.0 and t["motion"][i] == "E" and t["radius"][i] == "R1")
    assert t["radial_max_m"][i_a] < 1e-6
    assert_printed(cs, t["radial_max_m"][i_r1], "m", "equator E with R1")
    ratios = [t["radial_max_m"][i] / t["estimate_amp_m"][i] for i in moving if t["estimate_amp_m"][i] > 20.0]
    text = next(c for c in cs if "times the estimate" in c)
    assert_number_in(text, min(ratios), "smallest ratio")
    assert_number_in(text, max(ratios), "largest ratio")


# -- the preparation modes -----------------------------------------------------------------------
def test_alignment_allowables_are_the_closed_forms(study):
    """The allowables of the 0.25 deg heading figure at 70 deg against the closed forms written
    here; the simulated ones to 0.1 % (the exact platform's second-order terms, measured 7e-5)."""
    res = study("alignment")
    al = res.tables["alignment_allowable"]
    phi = math.radians(70.0)
    h = math.radians(0.25)
    u_degh = math.degrees(U_EARTH) * 3600.0
    closed = {("normal_15", "residual east drift"): u_degh * math.cos(phi) * h,
              ("normal_15", "east accelerometer bias"): normal_gravity(phi) * h / math.tan(phi) / G_N * 1e6,
              ("double_gyrocompassing", "turn error"): 2 * 0.25,
              ("double_gyrocompassing", "east drift change between positions"): 2 * u_degh * math.cos(phi) * h}
    seen = 0
    for i in range(len(al["mode"])):
        key = (al["mode"][i], al["quantity"][i])
        if key in closed:
            assert al["allowable_closed_form"][i] == pytest.approx(closed[key], rel=1e-6), key
            assert al["allowable_simulated"][i] == pytest.approx(closed[key], rel=1e-3), key
            seen += 1
        else:
            # double gyrocompassing cancels the constant east terms: no closed-form limit
            assert al["mode"][i] == "double_gyrocompassing" and math.isinf(al["allowable_closed_form"][i])
    assert seen == 4
    cs = res.conclusions_en
    text = next(c for c in cs if c.startswith("What alone gives"))
    for i in range(len(al["mode"])):
        if al["unit"][i] == "ug" and al["mode"][i] == "double_gyrocompassing":
            continue  # not printed (2.4e8 ug: no meaning beyond saying the bias cancels)
        assert_number_in(text, al["allowable_simulated"][i], al["quantity"][i])
        if math.isfinite(al["allowable_closed_form"][i]):
            assert_number_in(text, al["allowable_closed_form"][i], al["quantity"][i] + " (closed form)")


def test_alignment_conclusions_print_the_tables(study):
    res = study("alignment")
    cs = res.conclusions_en
    m = res.tables["alignment_modes"]
    rows = [i for i in range(len(m["mode"])) if m["latitude_deg"][i] == 70.0]
    dg = next(i for i in rows if m["mode"][i] == "double_gyrocompassing")
    assert_printed(cs, m["heading_2sigma_deg"][dg], "°", "double gyrocompassing 2 sigma at 70")
    assert_printed(cs, m["heading_noise_2sigma_deg"][dg], "°", "its noise part")
    assert_printed(cs, m["heading_constants_2sigma_deg"][dg], "°", "its constants part")
    assert_printed(cs, m["heading_mc_2sigma_deg"][dg], "°", "its Monte Carlo")
    # the heading's 2 sigma holds the noise's and the constants' (and, emergency, the stored heading's)
    for i in range(len(m["mode"])):
        assert m["heading_2sigma_deg"][i] >= math.hypot(m["heading_noise_2sigma_deg"][i],
                                                        m["heading_constants_2sigma_deg"][i]) * (1 - 1e-9)
    text = next(c for c in cs if c.startswith("Monte Carlo 2σ"))
    for i in rows:
        assert_number_in(text, m["heading_mc_2sigma_deg"][i] / m["heading_2sigma_deg"][i], m["mode"][i])
    na = res.tables["alignment_noise_allowable"]
    text = next(c for c in cs if c.startswith("What the 0.25° figure"))
    for i in range(len(na["mode"])):
        if na["mode"][i] == "double_gyrocompassing":
            assert_number_in(text, na["allowable_alone"][i], na["noise"][i])
            assert_number_in(text, na["allowable_with_the_rest"][i], na["noise"][i])
    tc = res.tables["alignment_time_constants"]
    text = next(c for c in cs if "time constant that minimises" in c)
    for i in range(len(tc["mode"])):
        for k in ("optimum_s", "preset_s"):
            assert_printed([text], tc[k][i], "s", f"{tc['mode'][i]} {k}")
        for k in ("optimum_heading_2sigma_deg", "preset_heading_2sigma_deg"):
            assert_printed([text], tc[k][i], "°", f"{tc['mode'][i]} {k}")
        # the optimum is no worse than the preset, inside the searched range
        assert tc["optimum_heading_2sigma_deg"][i] <= tc["preset_heading_2sigma_deg"][i] * (1 + 1e-9)
        assert tc["search_from_s"][i] <= tc["optimum_s"][i] <= tc["search_to_s"][i]


# -- task 2 -----------------------------------------------------------------------------------
def test_noise_budget_numbers(study):
    """The budget is 1/sqrt(2) of each allowable (the two noises share the binding figure's
    variance equally); both printed, with the covariance and Monte Carlo use of the figure."""
    res = study("noise_budget")
    t = res.tables["noise_allowable"]
    cs = res.conclusions_en
    for i in range(len(t["kind"])):
        assert t["budget"][i] == pytest.approx(t["allowable_alone"][i] / math.sqrt(2), rel=1e-12)
        assert_number_in(cs[0], t["allowable_alone"][i], t["kind"][i])
    # deg/h^0.5 and deg/h against the SI data [rad/s^0.5, rad/s]
    d = res.data
    assert t["allowable_alone"][0] == pytest.approx(math.degrees(d["allowable"]["gyro_arw"]) * 60.0, rel=1e-12)
    assert t["allowable_alone"][1] == pytest.approx(math.degrees(d["allowable"]["gyro_bias_instability"]) * 3600.0,
                                                    rel=1e-12)
    b = t["binding_figure"][0]
    assert_printed(cs, 100 * d["budget_ratio_covariance"][b], "%", "covariance at the budget")
    assert_printed(cs, 100 * d["budget_ratio_monte_carlo"][b], "%", "Monte Carlo at the budget")
    # each alone uses the whole figure; both at 1/sqrt(2) add to at most the whole (the maxima
    # may fall at different times)
    assert d["budget_ratio_covariance"][b] <= 1.0 + 1e-6


def test_requirements_conclusions_print_the_tables(study):
    res = study("requirements")
    a = res.tables["allocation"]
    v = res.tables["verification"]
    cs = res.conclusions_en
    for i in range(len(v["figure"])):
        f = v["figure"][i]
        text = cs[2]
        assert f in text
        assert_printed([text], 100 * v["mc_ratio"][i], "%", f"{f} Monte Carlo")
        assert_printed([text], 100 * v["cov_ratio"][i], "%", f"{f} covariance")
        assert_printed([cs[3]], 100 * v["equal_split_ratio"][i], "%", f"{f} equal split")
        if v["unit"][i] in ("m/s", "deg"):  # a constant limit (km/h and deg/h: growing with time)
            assert v["cov_ratio"][i] == pytest.approx(v["covariance_two_sigma"][i] / v["limit"][i], rel=1e-9)
            # (the Monte Carlo's largest ratio may fall at another time than its 2 sigma column's)
            assert v["mc_ratio"][i] >= v["mc_two_sigma"][i] / v["limit"][i] * (1 - 1e-9)
    # the allocation's 2 sigma is twice its 1 sigma; the binding figures use the whole limit
    for i in range(len(a["source"])):
        assert a["two_sigma"][i] == pytest.approx(2 * a["sigma"][i], rel=1e-12)
    binding = [v["figure"][i] for i in range(len(v["figure"])) if v["cov_ratio"][i] > 1 - 1e-4]
    assert binding and all(b in cs[0] for b in binding)
    printed_sources = [s for s in a["source"] if f"{s} " in cs[0]]
    assert printed_sources
    for s in printed_sources:
        i = a["source"].index(s)
        assert_number_in(cs[0].split(f"{s} ", 1)[1], a["sigma"][i], s)
    for i in range(len(a["source"])):
        if a["at_cap"][i]:
            assert a["source"][i] in cs[1]
