"""The linear error model of the geographic (I-21 type) system, its closed forms, its
covariance analysis and the comparison, against independent references:

- the hand-written F, B, f (inslab.errormodel.geographic_linear) against the Jacobians of the
  nonlinear equations taken by SymPy (inslab.errormodel.geographic_symbolic);
- the linear solution against the direct geographic run, each of the 13 factors, parked and
  in cruise with turns and a climb: the residual is second order (halving the factor
  quarters it);
- the parked closed forms (derived from the physics of the geographic channels, not from F)
  against the linear solution;
- the covariance against a Monte Carlo of the direct geographic model;
- ``compare`` and ``inslab covariance`` on a geographic scenario.
"""
import json
import math

import numpy as np
import pytest

from inslab._kernels import twin as _k
from inslab.earth import earth_model, sphere
from inslab.errormodel import geographic_linear as GL
from inslab.errormodel import models as M
from inslab.errormodel.comparison import QUANTITIES, compare
from inslab.errormodel.covariance import COLUMNS, covariance
from inslab.errormodel.geographic_closed_forms import closed_form
from inslab.errors import ErrorFactors
from inslab.mechanization.common import pack_earth
from inslab.scenario import ComputerModel, Motion, NoiseSettings, RunSettings, Scenario, SystemSettings
from inslab.simulation import simulate

from conftest import ARCMIN, DEG_H, UG, cruise_with_turns, run_cli, sphere_parked

GEO = SystemSettings("geographic")
U = 7.292115e-5
NU = math.sqrt(9.80665 / 6371.0e3)
ERR_COLS = ("err_north_m", "err_east_m", "err_vn_mps", "err_ve_mps", "alpha_x_arcmin", "alpha_y_arcmin",
            "alpha_z_arcmin", "err_lat_arcmin", "err_lon_arcmin", "err_track_arcmin")

#: one value per factor (typical 802M-scale sizes, a few times larger for the gains so their
#: second-order residual stands above the scheme's floor)
FACTOR_CASES = {
    "1 tilt": dict(tilt=(2 * ARCMIN, -1 * ARCMIN)),
    "2 azimuth": dict(azimuth=5 * ARCMIN),
    "2 track_input": dict(track_input=5 * ARCMIN),
    "3 velocity": dict(velocity=(0.5, -0.3)),
    "4 position": dict(position=(ARCMIN, -ARCMIN)),
    "5 gyro_drift_xy": dict(gyro_drift=(0.01 * DEG_H, -0.02 * DEG_H, 0.0)),
    "6 gyro_drift_z": dict(gyro_drift=(0.0, 0.0, 0.05 * DEG_H)),
    "7 accel_bias": dict(accel_bias=(100 * UG, -60 * UG)),
    "8 integrator1_offset": dict(integrator1_offset=(50 * UG, 30 * UG)),
    "9 integrator2_offset": dict(integrator2_offset=(0.01 * DEG_H, -0.01 * DEG_H)),
    "10 accel_scale": dict(accel_scale=(1e-3, -1e-3)),
    "11 integrator1_gain": dict(integrator1_gain=(1e-3, 2e-3)),
    "12 integrator2_gain": dict(integrator2_gain=(1e-3, 2e-3)),
    "13 correction_gain": dict(correction_gain=(5e-4, 1e-3, 1.5e-3)),
}

#: floors below which a residual could be the direct run's own numerical error rather than the
#: second-order term: position 1 mm, velocity 1e-6 m/s, angles 1e-6 arcmin. (With rk4 at 0.1 s
#: the difference real - ideal of two identical computations is exact with zero factors and
#: the scheme's error on the error dynamics is ~(nu tau)^4: residuals of 1e-8 arcmin still
#: quarter when the factor halves.)
FLOOR = {"_m": 1e-3, "_mps": 1e-6, "_arcmin": 1e-6}
#: columns compared against the peak of their group (a column can be small where its partner
#: is large, e.g. v_N for a correction-gain error that drives v_E)
GROUPS = (("err_north_m", "err_east_m"), ("err_lat_arcmin", "err_lon_arcmin"), ("err_vn_mps", "err_ve_mps"),
          ("alpha_x_arcmin", "alpha_y_arcmin"), ("alpha_z_arcmin",), ("err_track_arcmin",))


def _floor(col):
    return FLOOR["_mps"] if col.endswith("_mps") else FLOOR["_m"] if col.endswith("_m") else FLOOR["_arcmin"]


def _half(kw):
    return {k: tuple(0.5 * x for x in v) if isinstance(v, tuple) else 0.5 * v for k, v in kw.items()}


# -- F, B, f against SymPy ----------------------------------------------------------------------
@pytest.fixture(scope="module")
def symbolic():
    from inslab.errormodel import geographic_symbolic as GS

    return GS.lambdified("F"), GS.lambdified("B"), GS.lambdified("f")


@pytest.mark.parametrize("coriolis", [True, False])
@pytest.mark.parametrize("computer", ["same", "sphere"])
def test_hand_F_B_f_equal_the_sympy_jacobians(symbolic, coriolis, computer):
    fF, fB, ff = symbolic
    ell = earth_model("WGS84", 6371e3)
    ce = ell if computer == "same" else sphere(6371.0e3)
    E_t = pack_earth(ell, eps=ell.ep2)
    E_c = pack_earth(ce, eps=ce.ep2, coriolis=coriolis)
    rng = np.random.default_rng(11)
    for _ in range(8):
        phi = rng.uniform(-1.3, 1.3)
        vE, vN = rng.uniform(-300.0, 300.0, 2)
        h, hd = rng.uniform(0.0, 1e4), rng.uniform(-20.0, 20.0)
        f = rng.uniform(-5.0, 5.0, 3) + np.array([0.0, 0.0, 9.8])
        ref = GL.GeoReference(t=np.array(0.0), x=np.array([phi, 0.4, vE, vN]), h=np.array(h),
                              hdot=np.array(hd), f=f, E_true=E_t, E_comp=E_c)
        args = (phi, vE, vN, h, hd, *f, E_t[_k.E_U], E_t[_k.E_A], E_t[_k.E_E2], E_c[_k.E_A], E_c[_k.E_E2],
                1.0 if coriolis else 0.0)
        F_s = np.array(fF(*args), dtype=float)
        B_s = np.array(fB(*args), dtype=float)
        f_s = np.array(ff(*args), dtype=float).ravel()
        # round-off of the two evaluations: 1e-9 relative per entry; the smallest nonzero
        # entries (1/R^2-type terms times a speed) are ~1e-15, so 1e-24 absolute is far below
        np.testing.assert_allclose(GL.F(ref), F_s, rtol=1e-9, atol=1e-24)
        np.testing.assert_allclose(GL.B(ref), B_s, rtol=1e-9, atol=1e-24)
        # f is a difference of two evaluations of the Coriolis term (~1e-2 m/s^2): round-off
        # 1e-17; the smallest model-difference forcing it must resolve (sphere computer) ~1e-9
        np.testing.assert_allclose(GL.forcing(ref), f_s, rtol=1e-9, atol=1e-15)
        assert np.count_nonzero(F_s) >= 15   # the comparison is not of two zero matrices


# -- linear against direct -------------------------------------------------------------------
def _parked(**errors):
    return Scenario(run=RunSettings(4 * 3600.0, 0.5, 60.0, integrator="rk4"), system=GEO,
                    errors=ErrorFactors(**errors))


def _cruise(**errors):
    sc = cruise_with_turns(duration=7200.0, step=0.1, out=20.0, **errors)
    return sc.replace(system=GEO, run=RunSettings(7200.0, 0.1, 20.0, integrator="rk4"))


def _residuals(sc):
    d = simulate(sc)
    lin = M.solve_linear(sc)
    np.testing.assert_allclose(lin.t_s, d.t_s)
    return {c: (float(np.max(np.abs(d[c]))), float(np.max(np.abs(lin[c] - d[c])))) for c in ERR_COLS}


@pytest.mark.parametrize("motion", ["parked", "cruise"])
@pytest.mark.parametrize("case", list(FACTOR_CASES))
def test_linear_equals_direct_to_second_order(motion, case):
    """Each factor alone: the linear solution differs from the direct geographic run by its
    second-order term, at most 1 % of the peak of the column's group (north/east,
    lat/lon, v_N/v_E, alpha_x/alpha_y, alpha_z, track) at these sizes, and halving the
    factor quarters the residual (ratio 4 within 10 %) wherever the residual stands above the
    direct run's numerical floor."""
    build = _parked if motion == "parked" else _cruise
    kw = FACTOR_CASES[case]
    full = _residuals(build(**kw))
    if case == "2 track_input" or (motion == "parked" and case in ("10 accel_scale", "11 integrator1_gain",
                                                                   "12 integrator2_gain")):
        # no effect: ignored by the geographic computer / multiplies a zero signal at rest
        for c, (peak, res) in full.items():
            assert peak <= _floor(c) and res <= _floor(c), (case, c, peak, res)
        return
    half = _residuals(build(**_half(kw)))
    checked = 0
    for group in GROUPS:
        peak = max(full[c][0] for c in group)
        for c in group:
            res = full[c][1]
            assert res <= 0.01 * peak + _floor(c), (case, c, peak, res)
            if res > 10 * _floor(c):
                ratio = res / half[c][1]
                assert 3.6 <= ratio <= 4.4, (case, c, res, half[c][1], ratio)
                checked += 1
    assert checked >= 3, (case, "too few residuals above the floor to see the second order")


# -- closed forms against the linear solution ------------------------------------------------------
CF_FACTORS = {k: v for k, v in FACTOR_CASES.items() if k != "2 track_input"}


def _sphere_geo(hours, **errors):
    return sphere_parked(lat_deg=50.0, duration=hours * 3600.0, step=1.0, out=60.0, **errors).replace(system=GEO)


@pytest.mark.parametrize("case", list(CF_FACTORS))
def test_foucault_closed_form_is_the_linear_solution_24h(case):
    """At rest on a sphere the Foucault-Schuler solution is the exact solution of the linear
    equations: the two (one from the physics, one from F, B by the matrix exponential) agree
    to 1e-9 of the peak over 24 h, every factor (the gains of the accelerometers and
    integrators have no effect at rest: both give zero)."""
    sc = _sphere_geo(24, **CF_FACTORS[case])
    cf = closed_form(sc, "foucault")
    lin = M.solve_linear(sc)
    assert cf is not None and cf.kind == "foucault"
    for c in ERR_COLS:
        peak = np.max(np.abs(lin[c]))
        assert np.max(np.abs(cf[c] - lin[c])) <= 1e-9 * peak + 1e-12, (case, c)


def test_foucault_closed_form_against_the_direct_run():
    """And against the direct geographic run, 12 h: the second-order terms (< 0.5 %)."""
    sc = _sphere_geo(12, tilt=(ARCMIN, 0.0), gyro_drift=(0.0, 0.01 * DEG_H, 0.0), accel_bias=(0.0, 50 * UG))
    sc = sc.replace(run=RunSettings(12 * 3600.0, 1.0, 60.0, integrator="rk4"))
    cf = closed_form(sc)
    d = simulate(sc)
    for c in ("err_north_m", "err_east_m", "err_vn_mps", "alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin"):
        peak = np.max(np.abs(d[c]))
        assert np.max(np.abs(cf[c] - d[c])) <= 0.005 * peak, c


def _pair_error(a, b, cols):
    """max |a - b| over a pair of columns relative to the larger peak of b in the pair."""
    peak = max(np.max(np.abs(b[c])) for c in cols)
    return max(np.max(np.abs(a[c] - b[c])) for c in cols) / peak


@pytest.mark.parametrize("case", ["1 tilt", "3 velocity", "5 gyro_drift_xy", "7 accel_bias",
                                  "8 integrator1_offset"])
def test_schuler_closed_form_20_min(case):
    """Without the Earth rate in the dynamics: the neglected Foucault rotation turns the
    oscillation by U sin(phi) t (0.064 rad at 20 min, 50 deg) and the Earth rate turns psi by
    U t; so the pairs (north, east), (v_N, v_E), (alpha_x, alpha_y) agree to
    1.5 (U sin phi + U) t of the pair's peak."""
    T = 1200.0
    sc = _sphere_geo(T / 3600.0, **FACTOR_CASES[case])
    cf = closed_form(sc, "schuler")
    lin = M.solve_linear(sc)
    tol = 1.5 * (U * math.sin(math.radians(50.0)) + U) * T
    for pair in (("err_north_m", "err_east_m"), ("err_vn_mps", "err_ve_mps"), ("alpha_x_arcmin", "alpha_y_arcmin")):
        assert _pair_error(cf, lin, pair) <= tol, (case, pair, _pair_error(cf, lin, pair), tol)
    assert closed_form(_sphere_geo(0.3, azimuth=ARCMIN), "schuler") is None


@pytest.mark.parametrize("case", ["2 azimuth", "4 position", "5 gyro_drift_xy", "6 gyro_drift_z",
                                  "9 integrator2_offset", "13 correction_gain"])
def test_earth_rate_closed_form_24h(case):
    """The 24-hour solution drops the free Schuler-Foucault oscillation, whose size relative
    to the 24-hour response of a drift-like forcing is U/nu = 0.059: the position pair and
    the coordinates agree to 1.25 U/nu + 1 % of the pair's peak; alpha_z (psi_z exact plus
    tan(phi) p_E / R) to the same fraction of its two parts' peaks."""
    sc = _sphere_geo(24, **FACTOR_CASES[case])
    cf = closed_form(sc, "earth_rate")
    lin = M.solve_linear(sc)
    tol = 1.25 * U / NU + 0.01
    assert _pair_error(cf, lin, ("err_north_m", "err_east_m")) <= tol
    assert _pair_error(cf, lin, ("err_lat_arcmin", "err_lon_arcmin")) <= tol
    scale = np.max(np.abs(lin["alpha_z_arcmin"])) + math.tan(math.radians(50.0)) * np.max(
        np.abs(lin["err_east_m"])) / 6371.0e3 * GL.RAD2ARCMIN
    assert np.max(np.abs(cf["alpha_z_arcmin"] - lin["alpha_z_arcmin"])) <= tol * scale
    assert closed_form(_sphere_geo(1, accel_bias=(UG, 0.0)), "earth_rate") is None


def test_closed_form_none_when_moving_or_without_coriolis():
    assert closed_form(_cruise(tilt=(ARCMIN, 0.0))) is None
    assert closed_form(_sphere_geo(1, tilt=(ARCMIN, 0.0)).replace(model=ComputerModel(coriolis=False))) is None
    with pytest.raises(ValueError, match="unknown kind"):
        closed_form(_sphere_geo(1), "nope")


def test_registry_dispatch_and_unknown_system():
    assert M.LINEAR_MODELS["geographic"].n_state == 7 and M.LINEAR_MODELS["orthodromic"].n_state == 8
    from inslab.mechanization.systems import SYSTEMS

    assert set(M.LINEAR_MODELS) == set(SYSTEMS)   # every system has its linear model
    lin = M.solve_linear(_sphere_geo(0.5, gyro_drift=(0.0, 0.0, 0.05 * DEG_H)))
    assert lin.system == "geographic" and lin.x.shape[1] == 7
    with pytest.raises(ValueError, match="no linear error model for system 'nope'"):
        M.get_model("nope")


# -- covariance ----------------------------------------------------------------------------------
SIGMAS = ErrorFactors(
    tilt=(1 * ARCMIN, 1 * ARCMIN), azimuth=5 * ARCMIN, velocity=(0.1, 0.1),
    position=(ARCMIN / 60, ARCMIN / 60), gyro_drift=(0.01 * DEG_H, 0.01 * DEG_H, 0.03 * DEG_H),
    accel_bias=(50 * UG, 50 * UG), integrator1_offset=(20 * UG, 20 * UG),
    integrator2_offset=(0.005 * DEG_H, 0.005 * DEG_H), accel_scale=(100e-6, 100e-6),
    integrator1_gain=(50e-6, 50e-6), integrator2_gain=(50e-6, 50e-6),
    correction_gain=(100e-6, 100e-6, 100e-6),
)
ARW = math.radians(0.003) / 60.0
NOISE = NoiseSettings(
    gyro_arw=(ARW, ARW, 2 * ARW), gyro_bias_instability=(0.005 * DEG_H,) * 3,
    gyro_correlation_time=(1800.0, 1800.0, 900.0), gyro_rrw=(0.002 * DEG_H / 60.0,) * 3,
    accel_vrw=(30 * UG, 30 * UG), accel_bias_instability=(20 * UG, 20 * UG),
    accel_correlation_time=(600.0, 300.0),
)


def test_covariance_of_constants_is_the_linear_solutions_spread():
    """Parked: one random constant's sigma is |the linear solution| for that constant at
    1 sigma (the registry routes both to the geographic model), and the expm and rk4
    propagations agree (1e-7 of the peak: RK4 with 10 s steps on 1 h)."""
    sc = _parked().replace(run=RunSettings(3600.0, 0.5, 60.0, integrator="rk4"))
    cov = covariance(sc, SIGMAS)
    cov_rk = covariance(sc, SIGMAS, method="rk4")
    assert cov.method == "expm" and cov.sensitivity.shape[1] == 7
    for c in COLUMNS:
        s1, s2 = cov.std(c), cov_rk.std(c)
        assert np.max(np.abs(s1 - s2)) <= 1e-7 * np.max(s1) + 1e-15, c
    # the variance of err_north from the accelerometer bias alone is the linear solution's square
    one = ErrorFactors(accel_bias=(0.0, SIGMAS.accel_bias[1]))
    lin = M.solve_linear(sc.replace(errors=one))
    np.testing.assert_allclose(covariance(sc, one).std("err_north_m"), np.abs(lin["err_north_m"]),
                               rtol=1e-9, atol=1e-9)
    # the geographic heading error is alpha_z itself
    np.testing.assert_allclose(cov.std("alpha_z_arcmin"), np.sqrt(cov.total_variance("err_heading_arcmin")))


def _band_check(samples, sigma):
    from test_covariance_mc import band_check

    return band_check(samples, sigma)


GEO_MC_CASES = [("parked", "both"), ("cruise", "both"), ("parked", "constants")]


@pytest.mark.parametrize("motion,sources", GEO_MC_CASES)
def test_geographic_covariance_against_monte_carlo(motion, sources):
    """1000 members of the direct geographic model (1 h, 0.2 s steps): the sample standard
    deviation of every error column at every output time lies in its chi-square band around
    the covariance sigma (Bonferroni over all comparisons, total false-failure probability
    1e-5, tests/test_covariance_mc.py::band_check; the band is about +-12 % for 1000
    members); sigma scaled by 1.25 or 0.8 fails."""
    from inslab.batch import monte_carlo

    motion_obj = Motion() if motion == "parked" else Motion("cruise", speed=250.0)
    sc = Scenario(run=RunSettings(3600.0, 0.2, 60.0), motion=motion_obj, system=GEO,
                  noise=NOISE if sources == "both" else NoiseSettings())
    cov = covariance(sc, SIGMAS)
    mc = monte_carlo(sc, SIGMAS, 1000, 7000 + GEO_MC_CASES.index((motion, sources)))
    np.testing.assert_allclose(mc.t_s, cov.t_s)
    sigma = {c: cov.std(c) for c in COLUMNS}
    ok, worst, m, band = _band_check(mc.columns, sigma)
    assert m > 300
    assert ok, f"{motion}/{sources}: {worst} outside {band} ({m} comparisons)"
    for k in (1.25, 0.8):
        bad, _, _, _ = _band_check(mc.columns, {c: k * s for c, s in sigma.items()})
        assert not bad


def test_covariance_is_not_the_orthodromic_one():
    """The bug this replaces: a geographic scenario used to get the orthodromic model's
    covariance. At rest the two systems' position errors agree to first order (the psi-angle
    argument, docs/theory/i21.md), but the platform azimuths differ by the meridian
    convergence dlambda sin(phi): with an east accelerometer bias the orthodromic alpha_z stays
    zero, the geographic one does not."""
    base = Scenario(run=RunSettings(3600.0, 0.5, 60.0))
    sig = ErrorFactors(accel_bias=(50 * UG, 0.0))
    o = covariance(base, sig)
    g = covariance(base.replace(system=GEO), sig)
    assert np.max(o.std("alpha_z_arcmin")) < 1e-9
    assert np.max(g.std("alpha_z_arcmin")) > 0.05
    # the geographic alpha_z is dlambda sin phi: its sigma is that of err_lon times sin(phi)
    np.testing.assert_allclose(g.std("alpha_z_arcmin"), g.std("err_lon_arcmin") * math.sin(base.start.latitude),
                               rtol=1e-9, atol=1e-12)


# -- compare and the CLI -------------------------------------------------------------------------
def test_compare_geographic_api_gives_linear_and_closed():
    sc = _sphere_geo(2, tilt=(ARCMIN, 0.0), gyro_drift=(0.0, 0.01 * DEG_H, 0.0))
    sc = sc.replace(run=RunSettings(7200.0, 1.0, 30.0, integrator="rk4"))
    cmp = compare(sc)
    assert cmp.closed_kind == "foucault" and cmp.info["system"] == "geographic"
    met = cmp.metrics()
    for q in QUANTITIES:
        assert np.all(np.isfinite(cmp.columns[f"{q}.linear"])) and np.all(np.isfinite(cmp.columns[f"{q}.closed"]))
    for q in ("err_north_m", "err_east_m", "alpha_x_arcmin", "alpha_y_arcmin"):
        assert met[q]["linear"] < 0.01 and met[q]["closed"] < 0.01, (q, met[q])
    cm2 = compare(_cruise(tilt=(ARCMIN, 0.0)).replace(run=RunSettings(1800.0, 0.1, 10.0, integrator="rk4")))
    assert cm2.closed_kind is None and np.all(np.isfinite(cm2.columns["err_north_m.linear"]))
    assert cm2.metrics()["err_north_m"]["linear"] < 0.01


def test_compare_exact_platform_gives_the_linear_solution():
    """[model] platform = "exact": the linear equations are the first-order model of the exact
    platform too; compare gives them with a note. (Each system that offers the exact
    platform.)"""
    from inslab.mechanization.systems import SYSTEMS

    for kind, system in SYSTEMS.items():
        if "exact" not in system.platform_models:
            continue
        sc = sphere_parked(duration=3600.0, step=1.0, out=60.0, tilt=(ARCMIN, 0.0)).replace(
            system=SystemSettings(kind), model=ComputerModel(platform="exact"),
            run=RunSettings(3600.0, 1.0, 60.0, integrator="rk4"))
        cmp = compare(sc)
        assert "exact" in cmp.info["note"] and "linearisation" in cmp.info["note"]
        assert cmp.metrics()["err_north_m"]["linear"] < 0.01, kind
        assert np.all(np.isfinite(cmp.columns["alpha_x_arcmin.closed"]))


GEO_TOML = """
[system]
kind = "geographic"

[run]
duration = "1 h"
step = "0.5 s"
output_interval = "60 s"
integrator = "rk4"

[earth]
model = "sphere"
radius = "6371 km"
gravity = "9.80665 m/s**2"

[errors]
tilt = ["1 arcmin", "0 arcmin"]
gyro_drift = ["0 deg/h", "0.01 deg/h", "0 deg/h"]
"""


def test_cli_compare_and_covariance_on_a_geographic_scenario(tmp_path, capsys):
    cfg = tmp_path / "geo.toml"
    cfg.write_text(GEO_TOML, encoding="utf-8")
    code, _, err = run_cli(["compare", str(cfg), "--out", str(tmp_path / "cmp")], capsys)
    assert code == 0, err
    js = json.loads((tmp_path / "cmp" / "compare.json").read_text())
    assert js["closed_kind"] == "foucault" and js["info"]["system"] == "geographic"
    for q in QUANTITIES:
        assert js["metrics"][q]["linear"] is not None and js["metrics"][q]["closed"] is not None
    assert js["metrics"]["err_north_m"]["linear"] < 0.01
    sig = tmp_path / "sig.toml"
    sig.write_text('[errors]\naccel_bias = ["50 ug", "50 ug"]\nazimuth = "5 arcmin"\n', encoding="utf-8")
    code, out, err = run_cli(["covariance", str(cfg), "--sigma-file", str(sig), "--out", str(tmp_path / "cov")], capsys)
    assert code == 0, err
    data = np.genfromtxt(tmp_path / "cov" / "covariance.csv", delimiter=",", names=True)
    from inslab.config import load_scenario, load_sigmas

    api = covariance(load_scenario(cfg), load_sigmas(sig))
    np.testing.assert_allclose(data["alpha_z_arcminstd"], api.std("alpha_z_arcmin"), rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(data["err_north_mtwo_sigma"], api.two_sigma("err_north_m"), rtol=1e-6, atol=1e-9)
    assert np.max(data["alpha_z_arcminstd"]) > 0.1   # the geographic alpha_z (5' azimuth sigma)
