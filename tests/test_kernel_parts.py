"""The pieces of the fast kernels, each against an independent reference.

- truth_macro + truth_interp (the truth on its coarse grid, signals interpolated) against the
  truth integrated by SciPy's DOP853 and evaluated directly at every interpolated time;
- macro_end (truth steps never span a leg boundary) against the leg of each step's midpoint;
- earth_radius_newton against the square root and division it replaces;
- trihedron_rates against relative_rates of plane_inverse_radii;
- compile_notice (the CLI's one line before compiling).
"""
import math
import types

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from inslab import _kernels
from inslab._kernels import geodesy as g
from inslab._kernels import twin as k
from inslab.motion import plan_motion
from inslab.scenario import Leg, Motion, RunSettings, Scenario, StartPoint
from inslab.simulation import earth_vectors

from test_truth import _truth_rhs_numpy


def _turning(speed=200.0, rate=0.05):
    legs = (Leg(30.0), Leg(100.0, turn=rate * 100.0, climb_rate=5.0), Leg(50.0, speed=120.0))
    return Scenario(run=RunSettings(180.0, 0.01, 1.0), motion=Motion("legs", legs=legs, initial_speed=speed),
                    start=StartPoint(math.radians(50.0), 0.3, math.radians(10.0), 100.0))


def test_interpolated_truth_signals_match_the_direct_evaluation_in_a_hard_turn():
    """A 10 m/s^2 turn (200 m/s, 0.05 rad/s): the interpolated signals are within 1e-10 m/s^2
    of the signals evaluated from a DOP853 truth at the same times (the bound of
    docs/performance.md: 0.03 A (theta_dot h)^5 = 3e-11 m/s^2 at 0.01 rad per node), and the
    interpolated cosines within 1e-13 (0.6 um)."""
    sc = _turning()
    plan = plan_motion(sc)
    legs = plan.legs
    E, _ = earth_vectors(sc)
    tau = sc.run.step
    kA = 4000  # t = 40 s, inside the turn (leg 1)
    ileg = k.leg_index(legs, kA * tau + 0.5 * tau, 0)
    assert ileg == 1 and legs[1, 4] != 0.0
    kB, rest = k.macro_end(legs, ileg, kA, 10 ** 6, tau)
    assert not rest
    hT = (kB - kA) * tau / k.P_TRUTH
    assert abs(legs[1, 4]) * hT <= k.TURN_NODE_MAX * (1 + 1e-12) and hT <= k.H_NODE_MAX
    # the true cosines at kA from DOP853 (tight), then one truth step of the kernel
    from inslab import frames

    u = frames.mat_tg(sc.start.latitude, sc.start.longitude, plan.track)
    u0 = np.concatenate([u[:, 0], u[:, 1]])
    rhs = _truth_rhs_numpy(legs, E)
    tA = kA * tau
    ts = tA + np.linspace(0.0, k.P_TRUTH, 41) * hT
    sol = solve_ivp(rhs, (0.0, ts[-1]), u0, method="DOP853", rtol=1e-13, atol=1e-15,
                    t_eval=np.concatenate([[tA], ts[1:]]), max_step=5.0)
    uA = sol.y[:, 0].copy()
    tab = np.empty((k.P_TRUTH + 1, k.N_SIG + 6))
    node = np.empty(k.N_SIG)
    work = [np.empty(6) for _ in range(5)]
    truth_u = uA.copy()
    k.truth_macro(kA, kB, tau, legs, ileg, rest, E, truth_u, tab, node, *work)
    sig = np.empty(k.N_SIG)
    ref = np.empty(k.N_SIG)
    uu = np.empty(6)
    worst_a = 0.0
    for n, t in enumerate(ts):
        x = (t - tA) / hT
        k.truth_interp(tab, x, 0, k.N_SIG, sig)
        k.truth_interp(tab, x, k.N_SIG, 6, uu)
        u_ref = sol.y[:, n] if n else uA
        k.truth_signals(np.ascontiguousarray(u_ref), legs, ileg, t, E, ref)
        worst_a = max(worst_a, np.max(np.abs(sig[:3] - ref[:3])))
        np.testing.assert_allclose(sig[3:5], ref[3:5], rtol=0, atol=1e-9)  # hdot, h [m/s, m]
        np.testing.assert_allclose(uu, u_ref, rtol=0, atol=1e-13)
    assert worst_a < 1e-10, worst_a
    assert np.max(np.abs(ref[:2])) > 5.0  # the turn is a hard one (not vacuous)
    np.testing.assert_allclose(truth_u, sol.y[:, -1], rtol=0, atol=1e-13)


def test_truth_interp_is_exact_for_quartics_and_at_the_nodes():
    """Newton's forward form through 5 equispaced nodes reproduces any polynomial of degree
    <= 4 (to round-off) and the node values exactly."""
    rng = np.random.default_rng(5)
    c = rng.normal(size=(5, 3))
    xs = np.arange(5.0)
    vals = np.array([[np.polyval(c[:, j], x) for j in range(3)] for x in xs])
    tab = vals.copy()
    for lvl in range(1, 5):
        for j in range(4, lvl - 1, -1):
            tab[j] -= tab[j - 1]
    out = np.empty(3)
    for x in xs:
        k.truth_interp(tab, x, 0, 3, out)
        np.testing.assert_allclose(out, vals[int(x)], rtol=0, atol=1e-13)
    for x in np.linspace(0, 4, 17):
        k.truth_interp(tab, x, 0, 3, out)
        np.testing.assert_allclose(out, [np.polyval(c[:, j], x) for j in range(3)], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("tau", [0.01, 0.03, 0.7])
def test_truth_steps_end_where_the_midpoint_leg_changes(tau):
    legs = plan_motion(_turning()).legs
    kA, ileg, k1 = 0, 0, int(180.0 / tau)
    while kA < k1:
        ileg = k.leg_index(legs, kA * tau + 0.5 * tau, ileg)
        kB, _ = k.macro_end(legs, ileg, kA, k1, tau)
        assert kA < kB <= k1
        for kk in range(kA, kB):  # every step of the truth step is on its leg
            assert k.leg_index(legs, kk * tau + 0.5 * tau, 0) == ileg
        kA = kB


def test_newton_radius_matches_sqrt_and_division():
    """From the exact values of the previous step (u31 changed by 1e-6, h by 1 m: 300 m/s and
    10 m/s of climb at tau = 0.1 s) the Newton steps give R_E and 1/R_E to 1e-15 relative
    (a few ulp); from a start 1e-4 off, to 3 * (1e-4)^2."""
    a, e2 = 6378137.0, 6.69437999014e-3
    for u31 in (0.0, 0.3, 0.8, 0.999):
        for h in (0.0, 1.0e4):
            r0, q0 = g.earth_radius_newton_start(a, e2, u31 - 1e-6, h - 1.0)
            re, r, q = k.earth_radius_newton(a, e2, u31, h, r0, q0)
            re_x = a / math.sqrt(1.0 - e2 * u31 * u31) + h
            assert abs(re / re_x - 1.0) < 1e-15 and abs(q * re_x - 1.0) < 1e-15
            re, r, q = k.earth_radius_newton(a, e2, u31, h, r0 * (1 + 1e-4), q0 * (1 - 1e-4))
            assert abs(re / re_x - 1.0) < 3e-8 and abs(q * re_x - 1.0) < 3e-8
            assert abs(re / re_x - 1.0) > 1e-12  # a real test of the bound


def test_factored_rates_equal_the_inverse_radii_form():
    rng = np.random.default_rng(2)
    for _ in range(100):
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        vx, vy = rng.normal(scale=300.0, size=2)
        re = 6.4e6 * (1 + 0.01 * rng.random())
        eps = 6.7e-3
        w_ref = g.relative_rates(*g.plane_inverse_radii(eps, u[0], u[1], 1.0 / re), vx, vy)
        w = k.trihedron_rates(eps, u[0], u[1], 1.0 / re, vx, vy)
        np.testing.assert_allclose(w, w_ref, rtol=1e-14, atol=1e-22)


def test_compile_notice_names_the_kernels_to_compile(tmp_path):
    msgs = []
    _kernels.set_compile_notice(msgs.append)
    try:
        def fake(path, name):
            return types.SimpleNamespace(__name__=name, signatures=[],
                                         _cache=types.SimpleNamespace(_cache_file=types.SimpleNamespace(_index_path=str(path))))
        cached = tmp_path / "x.nbi"
        cached.write_text("")
        _kernels.compile_notice([fake(cached, "twin_chunk")])
        assert msgs == []
        _kernels.compile_notice([fake(tmp_path / "missing.nbi", "twin_chunk_rect")])
        assert len(msgs) == 1 and "twin_chunk_rect" in msgs[0] and " s" in msgs[0]
    finally:
        _kernels.set_compile_notice(None)
