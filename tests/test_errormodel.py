"""Tests of the error equations (inslab.errormodel): symbolic vs hand-written, the two
first-order invariants, linear model vs direct simulation per factor, closed forms vs direct.

The direct runs use the rk4 scheme with a 1 s step: the rectangle scheme's own method error
(the Schuler oscillation grows as exp(n nu^2 tau^2 / 2): ~7 % in 24 h at tau = 1 s) is not
an error of the linear model; ``test_scheme_method_reproduces_rectangle_run`` shows that the
error equations discretised by the same scheme reproduce it.

The whole file runs in ~12 s (no test needs the ``slow`` mark): the direct runs put all the
factors of a study into one run as members sharing the truth, and the parked truth is constant.
"""
import json
import math

import numpy as np
import pytest

from inslab import frames
from inslab._kernels import geodesy as _g
from inslab.earth import EARTH_RATE, WGS84, sphere
from inslab.errormodel import linear as L
from inslab.errormodel.closed_forms import closed_form, psi_solution
from inslab.errormodel.comparison import QUANTITIES, compare
from inslab.errors import FACTOR_OFFSET, N_ERROR_PARAMS, ErrorFactors
from inslab.scenario import ComputerModel, EarthSettings, Leg, Motion, RunSettings, Scenario, StartPoint
from inslab.simulation import output_columns, pack_earth, run_direct

AM = math.radians(1.0 / 60.0)       # 1 arcmin [rad]
DH = math.radians(1.0) / 3600.0     # 1 deg/h [rad/s]
G0 = 9.80665
U = EARTH_RATE

#: each of the 13 factors at a typical magnitude (two-component ones: x = value, y = -0.6 value)
TYPICAL = {
    "1 tilt": ErrorFactors(tilt=(AM, -0.6 * AM)),
    "2 azimuth": ErrorFactors(azimuth=5 * AM),
    "2 track_input": ErrorFactors(track_input=5 * AM),
    "3 velocity": ErrorFactors(velocity=(0.1, -0.06)),
    "4 position": ErrorFactors(position=(AM, -0.6 * AM)),
    "5 gyro_drift_xy": ErrorFactors(gyro_drift=(0.01 * DH, -0.006 * DH, 0.0)),
    "6 gyro_drift_z": ErrorFactors(gyro_drift=(0.0, 0.0, 0.05 * DH)),
    "7 accel_bias": ErrorFactors(accel_bias=(1e-4 * G0, -0.6e-4 * G0)),
    "8 integrator1_offset": ErrorFactors(integrator1_offset=(1e-4 * G0, -0.6e-4 * G0)),
    "9 integrator2_offset": ErrorFactors(integrator2_offset=(0.01 * DH, -0.006 * DH)),
    "10 accel_scale": ErrorFactors(accel_scale=(1e-4, -0.6e-4)),
    "11 integrator1_gain": ErrorFactors(integrator1_gain=(1e-4, -0.6e-4)),
    "12 integrator2_gain": ErrorFactors(integrator2_gain=(1e-4, -0.6e-4)),
    "13 correction_gain": ErrorFactors(correction_gain=(1e-4, -0.6e-4, 0.8e-4)),
}
#: gains and scale factors scale reference signals that are zero at rest (a_xi, a_eta, V-dot,
#: omega'): parked, their effect is exactly zero, so they are checked in cruise only
ZERO_AT_REST = ("10 accel_scale", "11 integrator1_gain", "12 integrator2_gain")

#: absolute floors of the comparisons (far below any meaningful error: they only keep
#: columns that are zero to first order, e.g. alpha_z for an accelerometer bias, from
#: dividing round-off by round-off)
FLOOR = {"m": 0.01, "mps": 1e-5, "arcmin": 1e-3}

CRUISE = Motion(kind="legs", initial_speed=250.0,
                legs=(Leg(1800.0), Leg(600.0, turn=math.radians(90)), Leg(1800.0),
                      Leg(600, turn=-math.radians(90)), Leg(2400.0)))
SPHERE = EarthSettings("sphere", 6371e3, 9.80665)


def _floor(q):
    return FLOOR[q.rsplit("_", 1)[1]]


def rel_errors(approx, direct, quantities=QUANTITIES):
    """{q: (max|approx - direct|, max|direct|)}."""
    return {q: (float(np.max(np.abs(np.asarray(approx[q]) - direct[q]))), float(np.max(np.abs(direct[q]))))
            for q in quantities}


def assert_close(approx, direct, tol, label, quantities=QUANTITIES):
    bad = []
    for q, (err, peak) in rel_errors(approx, direct, quantities).items():
        if err > tol * peak + _floor(q):
            bad.append(f"{q}: {100 * err / peak:.3f} % of peak {peak:.4g}")
    assert not bad, f"{label}: " + "; ".join(bad)


def parked_scenario(duration=86400.0, **kw):
    kw.setdefault("run", RunSettings(duration=duration, step=1.0, output_interval=60.0, integrator="rk4"))
    return Scenario(**kw)


def cruise_scenario(**kw):
    kw.setdefault("run", RunSettings(duration=7200.0, step=1.0, output_interval=10.0, integrator="rk4"))
    return Scenario(motion=CRUISE, **kw)


def direct_members(sc, cases):
    """One direct run with a member per case (they share the truth and the ideal solution)."""
    st = run_direct(sc, np.array([c.packed() for c in cases.values()]))
    return {name: output_columns(sc, st, m) for m, name in enumerate(cases)}


def random_reference(rng, E_true, E_comp, moving=True):
    lat, lon, chi = rng.uniform(-1.3, 1.3), rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)
    u = frames.mat_tg(lat, lon, chi)
    h = rng.uniform(0.0, 1e4)
    re = WGS84.prime_vertical_radius(lat) + h
    V = U * re * np.array([u[1, 0], -u[0, 0]]) + (rng.normal(0.0, 250.0, 2) if moving else 0.0)
    a = rng.normal(0.0, 2.0, 3) * (1.0 if moving else 0.0) + np.array([0.0, 0.0, 9.8])
    return L.Reference(t=np.array(0.0), u=u, V=V, h=np.array(h),
                       hdot=np.array(rng.normal(0.0, 10.0) if moving else 0.0), a=a,
                       E_true=E_true, E_comp=E_comp)


# -- (a) symbolic == hand-written ----------------------------------------------------------
def test_symbolic_equals_hand_written():
    from inslab.errormodel import symbolic as S

    fns = {k: S.lambdified(k) for k in ("F", "B", "f", "H", "y0", "G", "d0")}
    rng = np.random.default_rng(20240601)
    E_t = pack_earth(WGS84, eps=WGS84.ep2)
    models = [
        E_t,
        pack_earth(sphere(6371e3), eps=0.0),
        pack_earth(WGS84, eps=WGS84.e2),
        pack_earth(WGS84, eps=WGS84.ep2, coriolis=False),
        pack_earth(WGS84, eps=WGS84.ep2, gravity_projection=False),
        pack_earth(sphere(6371e3), eps=0.0, coriolis=False, gravity_projection=False),
        pack_earth(WGS84, eps=WGS84.ep2, coriolis="transport_only"),
    ]
    for trial in range(14):
        E_c = models[trial % len(models)]
        ref = random_reference(rng, E_t, E_c)
        args = (list(ref.u.ravel()) + [ref.V[0], ref.V[1], float(ref.h), float(ref.hdot), *ref.a,
                                       E_t[10], E_t[0], E_t[1], E_t[2], E_c[0], E_c[1], E_c[2],
                                       float(E_c[11] != 0.0), float(E_c[11] == 2.0), E_c[12]])
        lat, lon, chi = frames.angles_from_mat(ref.u)
        gargs = [lat, lon, chi, float(ref.h), E_t[10], E_t[0], E_t[1], E_c[0], E_c[1]]
        pairs = {
            "F": (fns["F"](*args), L.F(ref)), "B": (fns["B"](*args), L.B(ref)),
            "H": (fns["H"](*args), L.H(ref)), "f": (fns["f"](*args), L.forcing(ref)),
            "y0": (fns["y0"](*args), L.output_offset(ref)),
            "G": (fns["G"](*gargs), L.initial_matrix(ref)), "d0": (fns["d0"](*gargs), L.initial_offset(ref)),
        }
        for name, (sym, hand) in pairs.items():
            sym = np.asarray(sym, dtype=float).reshape(hand.shape)
            scale = max(np.max(np.abs(hand)), np.max(np.abs(sym)), 1e-300)
            # entry-wise relative agreement; the absolute floor only absorbs round-off of
            # entries that are zero (f: 1e-19 rad/s against 0; y0, d0 are differences of
            # speeds of hundreds of m/s: 1e-14 m/s against 0)
            floor = 1e-10 if name in ("y0", "d0") else 1e-14
            np.testing.assert_allclose(sym, hand, rtol=1e-9, atol=1e-11 * scale + floor,
                                       err_msg=f"{name}, trial {trial}")


def test_derive_returns_matrices_and_markdown():
    from inslab.errormodel.symbolic import derive, derive_markdown

    d = derive()
    assert d["F"].shape == (8, 8) and d["B"].shape == (8, N_ERROR_PARAMS) and d["H"].shape == (7, 8)
    md = derive_markdown()
    assert md.startswith("# ") and "$$" in md and r"\beta" in md


# -- (b) invariants ---------------------------------------------------------------------------
def _rates(E, u1, V, h):
    """The computer's absolute rate from the geodesy kernels (independent of linear.py)."""
    re, ix, iy, ixy = _g.trihedron_inverse_radii(E[0], E[1], E[2], u1[0], u1[1], u1[2], h)
    wx, wy = _g.relative_rates(ix, iy, ixy, V[0], V[1])
    return np.array([wx, wy, E[10] * u1[2]])


@pytest.mark.parametrize("moving", [False, True])
def test_invariants_on_F_and_B(moving):
    rng = np.random.default_rng(7 + moving)
    E = pack_earth(WGS84, eps=WGS84.ep2)
    for _ in range(6):
        ref = random_reference(rng, E, E, moving=moving)
        Fm, Bm = L.F(ref), L.B(ref)
        om = ref.omega
        W = L.cross_matrix(om)
        # psi = alpha - beta: psi' = drift - omega x psi, whatever dV, alpha, beta are
        Fpsi = Fm[L.IA] - Fm[L.IB]
        np.testing.assert_allclose(Fpsi[:, L.IV], 0.0, atol=1e-15)
        np.testing.assert_allclose(Fpsi[:, L.IA], -W, atol=1e-15)
        np.testing.assert_allclose(Fpsi[:, L.IB], W, atol=1e-15)
        Bpsi = Bm[L.IA] - Bm[L.IB]
        o = FACTOR_OFFSET
        np.testing.assert_array_equal(Bpsi[:, o["gyro_drift"]:o["gyro_drift"] + 3], np.eye(3))
        for key in ("accel_bias", "integrator1_offset", "accel_scale", "integrator1_gain"):
            np.testing.assert_array_equal(Bpsi[:, o[key]:o[key] + 2], 0.0)
        # beta' = d omega - omega x beta, d omega by differencing the computer's rate formula
        u1, V, h = ref.u[:, 0], ref.V, float(ref.h)
        for _k in range(3):
            dx = rng.normal(size=8) * np.array([1e-3, 1e-3, 0, 0, 0, 1e-8, 1e-8, 1e-8])
            beta, dV = dx[L.IB], dx[L.IV]
            u1t = u1 - np.cross(beta, u1)        # (I - [beta x]) u1
            d_om = _rates(E, u1t, V + dV, h) - _rates(E, u1, V, h)
            expect = d_om - np.cross(om, beta)
            np.testing.assert_allclose(Fm[L.IB] @ dx, expect, rtol=1e-5, atol=1e-6 * np.max(np.abs(expect)))


def _beta_psi_direct(st, member=0):
    """beta from the direct run's real and ideal cosines ([beta x] = I - u~ u^T) and psi = alpha - beta."""
    ideal, real = st.shared[:, 10:18], st.members[member]
    u = np.stack([ideal[:, 0:3], ideal[:, 3:6], np.cross(ideal[:, 0:3], ideal[:, 3:6])], -1)
    ut = np.stack([real[:, 0:3], real[:, 3:6], np.cross(real[:, 0:3], real[:, 3:6])], -1)
    M = np.eye(3) - ut @ np.swapaxes(u, -1, -2)
    beta = 0.5 * np.stack([M[:, 2, 1] - M[:, 1, 2], M[:, 0, 2] - M[:, 2, 0], M[:, 1, 0] - M[:, 0, 1]], -1)
    return beta, real[:, 8:11] - beta


def _psi_along(omega, t, psi0, drift):
    """psi' = drift - omega(t) x psi by RK4 on the samples (omega at half steps averaged)."""
    psi = np.empty((len(t), 3))
    y = psi0.copy()
    psi[0] = y
    f = lambda o, y: drift - np.cross(o, y)  # noqa: E731
    for k in range(len(t) - 1):
        dt = t[k + 1] - t[k]
        o0, o1 = omega[k], omega[k + 1]
        oh = 0.5 * (o0 + o1)
        k1 = f(o0, y)
        k2 = f(oh, y + 0.5 * dt * k1)
        k3 = f(oh, y + 0.5 * dt * k2)
        k4 = f(o1, y + dt * k3)
        y = y + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        psi[k + 1] = y
    return psi


MANY = ErrorFactors(tilt=(AM, -0.6 * AM), azimuth=5 * AM, track_input=2 * AM, velocity=(0.1, -0.06),
                    position=(AM, -0.6 * AM), gyro_drift=(0.01 * DH, -0.006 * DH, 0.01 * DH),
                    accel_bias=(1e-4 * G0, -0.6e-4 * G0), accel_scale=(1e-4, -1e-4),
                    integrator1_gain=(1e-4, 1e-4), integrator1_offset=(2e-5 * G0, 0.0))


@pytest.mark.parametrize("case", ["parked", "cruise"])
def test_psi_invariant_on_direct_simulation(case):
    """psi = alpha - beta from the direct run obeys psi' = drift - omega x psi: velocity,
    position, accelerometer and first-integrator errors all drop out of it."""
    if case == "parked":
        sc = parked_scenario(86400.0, errors=MANY)
    else:
        sc = cruise_scenario(errors=MANY, run=RunSettings(duration=7200.0, step=1.0, output_interval=1.0,
                                                          integrator="rk4"))
    st = run_direct(sc)
    beta, psi = _beta_psi_direct(st)
    ref = L._reference_from_shared(sc, st.plan, st.shared)
    x0 = L.initial_state(sc)
    assert np.allclose(psi[0], x0[L.IA] - x0[L.IB], atol=1e-7)
    drift = np.array(MANY.gyro_drift)
    if case == "parked":
        pred = psi_solution(ref.t, x0[L.IA] - x0[L.IB], drift, ref.u[0, :, 0], U)
    else:
        pred = _psi_along(ref.omega, ref.t, x0[L.IA] - x0[L.IB], drift)
    peak = np.max(np.abs(psi))
    # to first order exactly; the remainder is second order in the angles (~|psi| ~ 4e-3 rad)
    assert np.max(np.abs(pred - psi)) < 2e-3 * peak
    # not a trivial agreement: beta (which the velocity and position errors drive) is a
    # sizeable part of alpha, yet alpha - beta follows the psi equation alone
    assert np.max(np.abs(beta)) > 0.1 * peak


# -- (c) linear vs direct, per factor -------------------------------------------------------
@pytest.fixture(scope="module")
def parked_runs():
    sc = parked_scenario(86400.0)
    cases = dict(TYPICAL)
    cases["6 gyro_drift_z small"] = ErrorFactors(gyro_drift=(0.0, 0.0, 0.005 * DH))
    return sc, cases, direct_members(sc, cases)


@pytest.fixture(scope="module")
def cruise_runs():
    sc = cruise_scenario()
    ref = L.reference_trajectory(sc)
    return sc, ref, direct_members(sc, TYPICAL)


@pytest.mark.parametrize("name", list(TYPICAL))
def test_linear_vs_direct_parked_24h(parked_runs, name):
    sc, cases, direct = parked_runs
    lin = L.solve_linear(sc.replace(errors=cases[name]))
    d = direct[name]
    assert np.allclose(lin.t_s, d["t_s"])
    if name in ZERO_AT_REST:
        # the reference signal the factor scales is zero at rest: no error at all, both ways
        for q in QUANTITIES:
            assert np.max(np.abs(d[q])) < _floor(q) and np.max(np.abs(lin[q])) < _floor(q)
        return
    if name == "6 gyro_drift_z":
        # 0.05 deg/h for 24 h turns psi_z to 1.2 deg = 0.021 rad: the neglected second-order
        # terms are ~1.5 % of the peak, proportional to the drift (the 10x smaller drift
        # below meets 1 %): a limit of linearisation, not a modelling error
        assert_close(lin, d, 0.025, name)
        lin_s = L.solve_linear(sc.replace(errors=cases["6 gyro_drift_z small"]))
        assert_close(lin_s, direct["6 gyro_drift_z small"], 0.01, name + " (0.005 deg/h)")
        return
    assert_close(lin, d, 0.01, name)


@pytest.mark.parametrize("name", list(TYPICAL))
def test_linear_vs_direct_cruise_2h(cruise_runs, name):
    sc, ref, direct = cruise_runs
    lin = L.solve_linear(sc.replace(errors=TYPICAL[name]), reference=ref)
    assert lin.method == "rk4"
    assert np.allclose(lin.t_s, direct[name]["t_s"])
    assert_close(lin, direct[name], 0.01, name)


def test_gain_factors_act_only_with_motion(cruise_runs):
    sc, ref, direct = cruise_runs
    for name in ZERO_AT_REST:
        assert np.max(np.abs(direct[name]["err_north_m"])) > 1.0  # metres: a real effect in cruise


def test_bias_and_first_integrator_offset_are_equivalent(cruise_runs):
    """Factor 7 and factor 8 enter the velocity equation the same way (to first order)."""
    sc, ref, direct = cruise_runs
    a, b = direct["7 accel_bias"], direct["8 integrator1_offset"]
    for q in QUANTITIES:
        assert np.max(np.abs(a[q] - b[q])) <= 1e-3 * np.max(np.abs(a[q])) + _floor(q)
    o = FACTOR_OFFSET
    Bm = L.B(ref.at(100))
    np.testing.assert_array_equal(Bm[:, o["accel_bias"]:o["accel_bias"] + 2],
                                  Bm[:, o["integrator1_offset"]:o["integrator1_offset"] + 2])


@pytest.mark.parametrize("model", [ComputerModel(earth="sphere"), ComputerModel(inverse_radii="first_order"),
                                   ComputerModel(coriolis=False), ComputerModel(gravity_projection=False)],
                         ids=["sphere", "first_order", "no_coriolis", "no_gprojection"])
def test_model_switch_forcing(model):
    """A computer model that differs from the truth enters as a forcing along the reference."""
    ef = ErrorFactors(tilt=(AM, 0.0))
    for sc in (parked_scenario(86400.0, model=model, errors=ef), cruise_scenario(model=model, errors=ef)):
        d = direct_members(sc, {"m": ef})["m"]
        lin = L.solve_linear(sc)
        # W or g' left out: tens of km of error, the second-order terms grow with them
        tol = 0.01 if model.coriolis and model.gravity_projection else 0.015
        for a, b in (("err_north_m", "err_east_m"), ("err_vn_mps", "err_ve_mps")):
            err = np.max(np.hypot(lin[a] - d[a], lin[b] - d[b]))
            assert err <= tol * np.max(np.hypot(d[a], d[b])), (model, a)


def test_parked_linear_solution_uses_one_matrix_exponential():
    """Parked, F is constant: the 24 h solution is one expm and repeated products (its speed
    is measured in bench/run.py, not here)."""
    sc = parked_scenario(86400.0, errors=TYPICAL["1 tilt"],
                         run=RunSettings(duration=86400.0, step=1.0, output_interval=10.0))
    res = L.solve_linear(sc)
    assert res.method == "expm" and len(res.t_s) == 8641


def test_scheme_method_reproduces_rectangle_run():
    sc = Scenario(run=RunSettings(duration=86400.0, step=1.0, output_interval=60.0, integrator="rectangle"),
                  errors=ErrorFactors(tilt=(AM, -0.6 * AM), velocity=(0.1, 0.0)))
    d = direct_members(sc, {"m": sc.errors})["m"]
    exact = L.solve_linear(sc)
    matched = L.solve_linear(sc, method="scheme")
    err_exact = max(e / p for e, p in rel_errors(exact, d, ("err_north_m", "alpha_x_arcmin")).values())
    assert err_exact > 0.02       # the rectangle scheme's growth exp(n nu^2 tau^2/2) - 1 ~ 7 %
    assert_close(matched, d, 0.003, "scheme-matched")


# -- (d) closed forms vs direct ------------------------------------------------------------
def test_schuler_closed_forms_at_the_equator_1h():
    """Single-channel Schuler forms. At the equator the Foucault term U sin(phi) vanishes, so
    the neglected terms are the Earth-rate coupling of psi, of relative size (U t)^2 / 2 =
    3.4 % at 1 h in the horizontal channels (exactly zero for a bias and an initial velocity
    error). The azimuth channel (alpha_z, the track error) is outside the single-channel
    forms: what it gets from a tilt or a drift is itself an Earth-rate effect (first order
    in U t), so it is not compared."""
    sc = Scenario(run=RunSettings(duration=3600.0, step=1.0, output_interval=10.0, integrator="rk4"),
                  earth=SPHERE, start=StartPoint(latitude=0.0, track=0.0))
    names = ["1 tilt", "3 velocity", "5 gyro_drift_xy", "7 accel_bias", "8 integrator1_offset"]
    cases = {n: TYPICAL[n] for n in names}
    cases["13 correction_gain xy"] = ErrorFactors(correction_gain=(1e-4, -0.6e-4, 0.0))
    direct = direct_members(sc, cases)
    tol = (U * 3600.0) ** 2 / 2 + 0.005
    horizontal = ("err_north_m", "err_east_m", "err_vn_mps", "err_ve_mps", "alpha_x_arcmin", "alpha_y_arcmin")
    for n, ef in cases.items():
        cf = closed_form(sc.replace(errors=ef), "schuler")
        assert cf is not None and cf.kind == "schuler"
        assert_close(cf, direct[n], tol, n, horizontal)
    assert closed_form(sc.replace(errors=TYPICAL["2 azimuth"]), "schuler") is None


def test_schuler_textbook_formulas():
    """The spec's single-channel forms (chi = 0: xi north, eta west; U neglected)."""
    sc = Scenario(run=RunSettings(duration=3600.0, step=1.0, output_interval=10.0),
                  earth=SPHERE, start=StartPoint(latitude=0.0, track=0.0))
    R = 6371e3
    nu = math.sqrt(9.80665 / R)
    da, eps, dv, alpha = 1e-3, 0.01 * DH, 0.1, AM
    t = closed_form(sc.replace(errors=ErrorFactors(accel_bias=(da, 0.0))), "schuler")
    tt = t.t_s
    np.testing.assert_allclose(t["err_vn_mps"], da / nu * np.sin(nu * tt), atol=1e-9)
    np.testing.assert_allclose(t["err_north_m"], da / nu**2 * (1 - np.cos(nu * tt)), rtol=1e-6, atol=1e-6)
    c = closed_form(sc.replace(errors=ErrorFactors(gyro_drift=(eps, 0.0, 0.0))), "schuler")
    # x-gyro drift tilts the platform about xi (north): the east channel, sign by axis
    np.testing.assert_allclose(c["err_east_m"], -R * eps * (tt - np.sin(nu * tt) / nu), rtol=1e-6, atol=1e-6)
    v = closed_form(sc.replace(errors=ErrorFactors(velocity=(dv, 0.0))), "schuler")
    np.testing.assert_allclose(v["err_north_m"], dv / nu * np.sin(nu * tt), rtol=1e-6, atol=1e-6)
    a = closed_form(sc.replace(errors=ErrorFactors(tilt=(0.0, alpha))), "schuler")
    np.testing.assert_allclose(a["err_north_m"], -R * alpha * (1 - np.cos(nu * tt)), rtol=1e-6, atol=1e-6)


@pytest.fixture(scope="module")
def sphere_parked_runs():
    sc = Scenario(run=RunSettings(duration=86400.0, step=1.0, output_interval=60.0, integrator="rk4"),
                  earth=SPHERE)
    cases = {n: e for n, e in TYPICAL.items() if n not in ZERO_AT_REST}
    cases["6 gyro_drift_z 0.02"] = ErrorFactors(gyro_drift=(0.0, 0.0, 0.02 * DH))
    return sc, cases, direct_members(sc, cases)


def _until(cols, t_end):
    m = np.asarray(cols["t_s"]) <= t_end + 1e-9
    return {k: np.asarray(v)[m] for k, v in cols.items()}


def test_foucault_closed_form_12h(sphere_parked_runs):
    """The Foucault-coupled solution is the exact solution of the linear equations at rest on
    a sphere (so it equals the expm solution to round-off); against the direct run only the
    second-order terms remain (< 1 %; 0.05 deg/h of azimuth drift is 1.3 %, see the linear
    test, so 0.02 deg/h is used for factor 6)."""
    sc, cases, direct = sphere_parked_runs
    sc12 = sc.replace(run=RunSettings(duration=43200.0, step=1.0, output_interval=60.0, integrator="rk4"))
    for n, ef in cases.items():
        if n == "6 gyro_drift_z":
            continue
        s = sc12.replace(errors=ef)
        cf = closed_form(s, "foucault")
        assert cf is not None
        lin = L.solve_linear(s)
        for q in QUANTITIES:
            assert np.max(np.abs(cf[q] - lin[q])) <= 1e-8 * np.max(np.abs(lin[q])) + 1e-12
        assert_close(cf, _until(direct[n], 43200.0), 0.01, n)


def test_earth_rate_closed_form_24h(sphere_parked_runs):
    """The 24-hour solution drops the free Schuler-Foucault oscillation: for drift-like
    forcing its size relative to the 24-hour response is U/nu = 0.059, so the position and
    track errors agree to 1.25 U/nu + 1 %; alpha_zeta (no Schuler part) to 1 %."""
    sc, cases, direct = sphere_parked_runs
    nu = math.sqrt(9.80665 / 6371e3)
    tol = 1.25 * U / nu + 0.01
    names = ["2 azimuth", "2 track_input", "4 position", "5 gyro_drift_xy", "6 gyro_drift_z 0.02",
             "9 integrator2_offset", "13 correction_gain"]
    for n in names:
        cf = closed_form(sc.replace(errors=cases[n]), "earth_rate")
        assert cf is not None
        assert_close(cf, direct[n], tol, n, ("err_north_m", "err_east_m", "err_track_arcmin"))
        assert_close(cf, direct[n], 0.01, n, ("alpha_z_arcmin",))
    assert closed_form(sc.replace(errors=TYPICAL["7 accel_bias"]), "earth_rate") is None


def test_closed_form_none_when_moving_or_not_applicable():
    assert closed_form(cruise_scenario(errors=TYPICAL["1 tilt"])) is None
    assert closed_form(parked_scenario(3600.0, errors=TYPICAL["1 tilt"], model=ComputerModel(coriolis=False))) is None
    cf = closed_form(parked_scenario(3600.0, errors=TYPICAL["1 tilt"]))
    assert cf is not None and cf.kind == "foucault"


# -- compare ---------------------------------------------------------------------------------
def test_compare_writes_csv_json_and_plots(tmp_path):
    sc = Scenario(run=RunSettings(duration=7200.0, step=1.0, output_interval=30.0, integrator="rk4"),
                  earth=SPHERE, errors=ErrorFactors(tilt=(AM, 0.0), gyro_drift=(0.0, 0.01 * DH, 0.0)))
    cmp = compare(sc)
    assert cmp.closed_kind == "foucault"
    for q in QUANTITIES:
        for m in ("direct", "linear", "closed"):
            assert cmp.columns[f"{q}.{m}"].shape == cmp.columns["t_s"].shape
    met = cmp.metrics()
    assert set(met) == set(QUANTITIES)
    assert met["err_north_m"]["linear"] < 0.01 and met["err_north_m"]["closed"] < 0.01
    paths = cmp.write(tmp_path)
    assert (tmp_path / "compare.csv").exists() and (tmp_path / "compare.json").exists()
    for q in QUANTITIES:
        assert (tmp_path / "plots" / f"compare_{q}.png").stat().st_size > 1000
    header = (tmp_path / "compare.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "t_s" and "err_north_m.closed" in header
    js = json.loads((tmp_path / "compare.json").read_text())
    assert js["closed_kind"] == "foucault" and "err_vn_mps" in js["metrics"]
    assert not [p for p in tmp_path.rglob(".tmp_*")]
    assert len(paths) == 2 + len(QUANTITIES)
    # cruise: no closed form, NaN columns
    cm2 = compare(cruise_scenario(errors=ErrorFactors(tilt=(AM, 0.0)),
                                  run=RunSettings(duration=1800.0, step=1.0, output_interval=10.0, integrator="rk4")))
    assert cm2.closed_kind is None and np.all(np.isnan(cm2.columns["err_north_m.closed"]))
    assert math.isnan(cm2.metrics()["err_north_m"]["closed"])
