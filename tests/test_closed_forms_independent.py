"""The classical single-factor closed forms, derived on their own
(:func:`inslab.errormodel.closed_forms.classical`: two Schuler channels written out from the
physics, no matrix of :mod:`inslab.errormodel.linear`), on the WGS-84 ellipsoid and at a track
other than 0, against

(a) the direct simulation (an independent reference: the nonlinear equations of
    docs/model.md integrated by the kernels), and
(b) the closed forms built from linear.py's matrices (``closed_form(..., "schuler")``) on a
    sphere, where both make the same approximations: they must agree to round-off, so an
    error in linear.py's B, initial matrix or output matrix (the part "closed form == expm"
    does not test) shows here.

Tolerances of (a): the classical forms neglect the Earth-rate couplings other than the
effective drifts; at the equator (no Foucault rotation) their relative size is (U t)^2 / 2 =
3.4 % at 1 h (test_errormodel.py), plus the cross curvature e'^2 sin(2 chi)/2 < 0.3 %: 4 % of
the peak of each group of quantities. The azimuth error and the correction gains act only through the
Earth rate; what the classical form neglects for them is the same O(U t) relative to their
own effect: 4 % too at 1 h (measured 0.4-2.1 %).
"""
import math

import numpy as np
import pytest

from inslab.errormodel.closed_forms import classical, closed_form
from inslab.errors import ErrorFactors
from inslab.scenario import ComputerModel, EarthSettings, Motion, RunSettings, Scenario, StartPoint
from inslab.simulation import simulate

from conftest import ARCMIN, DEG_H, UG

CASES = {
    "tilt": ErrorFactors(tilt=(ARCMIN, -0.6 * ARCMIN)),
    "velocity": ErrorFactors(velocity=(0.1, -0.07)),
    "gyro_drift": ErrorFactors(gyro_drift=(0.01 * DEG_H, -0.02 * DEG_H, 0.0)),
    "accel_bias": ErrorFactors(accel_bias=(100 * UG, -60 * UG)),
    "integrator1_offset": ErrorFactors(integrator1_offset=(-50 * UG, 80 * UG)),
    "azimuth": ErrorFactors(azimuth=5 * ARCMIN),
    "correction_gain": ErrorFactors(correction_gain=(2e-4, -3e-4, 0.0)),
}
GROUPS = (("err_north_m", "err_east_m"), ("err_vn_mps", "err_ve_mps"), ("alpha_x_arcmin", "alpha_y_arcmin"))
QUANTITIES = tuple(q for g in GROUPS for q in g)


def _scenario(errors, lat_deg=0.0, track_deg=30.0, earth=EarthSettings()):
    return Scenario(run=RunSettings(3600.0, 1.0, 10.0, "rk4"), earth=earth,
                    start=StartPoint(math.radians(lat_deg), 0.4, math.radians(track_deg), 0.0), errors=errors)


@pytest.mark.parametrize("track_deg", [30.0, 120.0])
@pytest.mark.parametrize("name", list(CASES))
def test_classical_forms_match_the_direct_model_on_the_ellipsoid(name, track_deg):
    sc = _scenario(CASES[name], track_deg=track_deg)
    cf = classical(sc)
    assert cf is not None and cf.kind == "classical"
    d = simulate(sc)
    np.testing.assert_allclose(cf.t_s, d.t_s)
    # relative to the peak of the quantity's group (north/east, v_N/v_E, alpha_x/alpha_y): the
    # neglected terms are relative to the whole horizontal error, not to each component (an
    # azimuth error at the equator moves the position north only; the classical channels give
    # the east component 0.14 % of the north one through the neglected cross curvature)
    for group in GROUPS:
        peak = max(np.max(np.abs(d[q])) for q in group)
        for q in group:
            assert np.max(np.abs(cf[q] - d[q])) < 0.04 * peak, (q, np.max(np.abs(cf[q] - d[q])) / peak)
    # not vacuous: the factor moves the position by more than a kilometre or so
    assert max(np.max(np.abs(d[q])) for q in ("err_north_m", "err_east_m")) > 50.0


@pytest.mark.parametrize("name", ["tilt", "velocity", "gyro_drift", "accel_bias", "integrator1_offset",
                                  "correction_gain"])
def test_linear_schuler_closed_form_equals_the_classical_derivation(name):
    """On a sphere with constant g both are the same approximation (U only in the effective
    drifts): agreement to 1e-9 of the peak (round-off of different formulas)."""
    sph = EarthSettings("sphere", 6371e3, 9.80665)
    for lat, trk in ((0.0, 30.0), (50.0, -70.0)):
        sc = _scenario(CASES[name], lat_deg=lat, track_deg=trk, earth=sph)
        a = classical(sc)
        b = closed_form(sc, "schuler")
        assert a is not None and b is not None
        for q in QUANTITIES:
            peak = max(np.max(np.abs(b[q])), 1e-12)
            assert np.max(np.abs(a[q] - b[q])) <= 1e-9 * peak, (lat, trk, q)


def test_classical_is_none_outside_its_assumptions():
    assert classical(_scenario(ErrorFactors(gyro_drift=(0.0, 0.0, 1e-7)))) is None
    assert classical(_scenario(ErrorFactors(position=(1e-5, 0.0)))) is None
    assert classical(_scenario(CASES["tilt"]).replace(motion=Motion("cruise", speed=100.0))) is None
    assert classical(_scenario(CASES["tilt"]).replace(model=ComputerModel(earth="sphere"))) is None


@pytest.mark.parametrize("name", ["azimuth", "correction_gain", "gyro_drift"])
def test_classical_forms_off_the_equator(name):
    """At 50 deg the Foucault rotation U sin(phi) t of the Schuler oscillation, neglected by the
    classical forms, adds a relative error of about U sin(phi) t (5.6 % over 20 min); the
    effective drifts of an azimuth error and of the correction gains carry cos(phi) = 0.64.
    Tolerance U sin(phi) t + 2 %. (A tilt is left out: U sin(phi) also turns psi itself, the
    velocity error then differs by 10 %.)"""
    lat = 50.0
    sc = _scenario(CASES[name], lat_deg=lat, track_deg=-70.0)
    sc = sc.replace(run=RunSettings(1200.0, 1.0, 10.0, "rk4"))
    cf = classical(sc)
    d = simulate(sc)
    tol = 7.292115e-5 * math.sin(math.radians(lat)) * 1200.0 + 0.02
    for group in GROUPS[:2]:
        peak = max(np.max(np.abs(d[q])) for q in group)
        for q in group:
            assert np.max(np.abs(cf[q] - d[q])) < tol * peak, (q, np.max(np.abs(cf[q] - d[q])) / peak)


def test_psi_solution_equals_the_matrix_exponential():
    """psi(t) of psi' = eps - U c x psi (Rodrigues form in closed_forms.psi_solution) against
    scipy's expm of the augmented 4 x 4 system [[-U [c x], eps], [0, 0]]: an independent
    evaluation of the same linear ODE, to round-off (1e-12 of |psi|)."""
    from scipy.linalg import expm

    from inslab.errormodel.closed_forms import psi_solution

    rng = np.random.default_rng(5)
    U = 7.292115e-5
    t = np.linspace(0.0, 86400.0, 49)
    for _ in range(3):
        c = rng.normal(size=3)
        c /= np.linalg.norm(c)
        psi0 = rng.normal(size=3) * 1e-3
        eps = rng.normal(size=3) * 1e-7
        A = np.zeros((4, 4))
        A[:3, :3] = -U * np.array([[0, -c[2], c[1]], [c[2], 0, -c[0]], [-c[1], c[0], 0]])
        A[:3, 3] = eps
        want = np.array([(expm(A * tk) @ np.append(psi0, 1.0))[:3] for tk in t])
        got = psi_solution(t, psi0, eps, c, U)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * np.max(np.abs(want)))
