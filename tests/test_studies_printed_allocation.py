"""Issue 29: the requirements study's allocation (the printed 1-sigma of every source) re-derived
here by solving the same convex problem with a different method.

The problem (docs of :mod:`inslab.studies.budget`): maximise sum_i log sigma_i subject to
sum_i c_ki sigma_i^2 <= b_k for every figure component k at every time of its window and
sigma_i <= cap_i. In x_i = sigma_i^2 it is a strictly concave objective (sum_i log(x_i) / 2)
on a polytope: its maximiser is unique. The study solves it by SLSQP in log x on an active set of
the constraints; here SLSQP solves it in x (linear constraints), scaled by each source's
alone-allowable, with every constraint row that can bind; the printed allocation must be
feasible, at least as good as the solution here, and equal to it within the solvers' reach. The unit
contributions c_ki come from one covariance run (the linear error model, checked against the
Monte Carlo in tests/test_covariance_mc.py and tests/test_budget.py); the solver, the scaling, the
caps, the table's units and rows are what is checked here.
"""
from dataclasses import replace

import numpy as np
import pytest
from scipy.optimize import minimize

from inslab.errors import ErrorFactors
from inslab.scenario import NoiseSettings
from inslab.studies import STUDIES
from inslab.studies import budget as B
from inslab.studies.requirements_spec import SPEC_802M

pytestmark = pytest.mark.slow


def _solve_here(c, b, caps):
    """maximise sum log sigma_i s.t. c sigma^2 <= b, sigma <= caps: SLSQP in z = sigma^2 / alone^2
    (linear constraints, every row that can bind within the bounds: a row with A hi <= 1 never
    can)."""
    cn = c / b[:, None]
    feeds = np.any(cn > 0, axis=0)
    sigma = np.array(caps, dtype=float)
    idx = np.flatnonzero(feeds)
    alone2 = 1.0 / cn[:, idx].max(axis=0)                   # x_i alone at its largest row
    A = cn[:, idx] * alone2                                  # rows in z = x / alone2
    hi = np.minimum(1.0, np.asarray(caps, dtype=float)[idx] ** 2 / alone2)
    A = A[A @ hi > 1.0]
    z0 = np.minimum(hi, 0.5 / idx.size)
    r = minimize(lambda z: -0.5 * np.sum(np.log(np.maximum(z, 1e-300))), z0, jac=lambda z: -0.5 / z,
                 method="SLSQP", constraints=[{"type": "ineq", "fun": lambda z: 1.0 - A @ z, "jac": lambda z: -A}],
                 bounds=list(zip(np.full(idx.size, 1e-14), hi)), options={"ftol": 1e-15, "maxiter": 2000})
    assert r.success, r.message
    sigma[idx] = np.sqrt(r.x * alone2)
    return sigma, cn


def test_allocation_sigmas_equal_the_convex_problem_solved_here(tmp_path):
    res = STUDIES["requirements"].run(None, tmp_path, quick=True)
    t = res.tables["allocation"]
    # the study's scenario, as it builds it (docs/requirements: errors and noise cleared, the
    # specification's duration, the small-angle alignment)
    sc = STUDIES["requirements"].default_scenario(True)
    sc = sc.replace(errors=ErrorFactors(), noise=NoiseSettings(),
                    run=replace(sc.run, duration=float(SPEC_802M.duration)))
    if sc.alignment is not None:
        sc = sc.replace(alignment=replace(sc.alignment, model="small_angle"))
    srcs = B.sources(sc)
    con = B.contributions(SPEC_802M, B.reference_covariance(sc, srcs), B.truth(sc), srcs)
    c, b, _ = con.constraints()
    sigma, cn = _solve_here(c, b, [s.cap for s in srcs])
    assert t["source"] == [s.name for s in srcs]
    printed = np.array([t["sigma"][i] * s.scale for i, s in enumerate(srcs)])
    # the printed allocation is feasible: every figure within its limit at every time (round-off)
    assert float(np.max(cn @ printed ** 2)) <= 1.0 + 1e-9
    assert np.all(printed <= np.array([s.cap for s in srcs]) * (1 + 1e-12))
    # and optimal: the solver here finds no larger objective (it stops 0.003 short of the
    # study's, out of 33 sources' logs)
    assert float(np.sum(np.log(printed))) >= float(np.sum(np.log(sigma))) - 1e-9
    for i, s in enumerate(srcs):
        # the two solutions agree: measured <= 0.76 % (the objective is flat along some sources'
        # trade-offs; the solver here stops short) -> 2 %
        assert t["sigma"][i] == pytest.approx(sigma[i] / s.scale, rel=0.02), s.name
        assert t["two_sigma"][i] == pytest.approx(SPEC_802M.sigma * t["sigma"][i], rel=1e-12), s.name
