"""The fit of the IEEE Allan-variance model: its solver, its simulator, a round trip from inslab.noise."""
import math

import numpy as np
import pytest
from scipy.optimize import least_squares

from inslab.noise import NoiseSettings, member_keys, sequence
from inslab.noise.allan import allan_deviation
from inslab.noise.allan_fit import TERMS, _solve, allan_points, design, fit_allan, log_bias, simulate
from inslab.noise.datasheet import FLICKER_FLOOR


@pytest.mark.parametrize("seed", range(4))
def test_solver_matches_scipy_least_squares(seed):
    # the projected Gauss-Newton/NNLS solver reaches the optimum SciPy's bounded trust-region
    # solver finds on the same objective (to 1e-9 of the objective)
    y = simulate([1e-4, 1e-6, 1e-8, 4e-12, 1e-16], 0.1, 2 ** 15, np.random.default_rng(seed))[0]
    pts = allan_points(y, 0.1)
    mask = np.ones(len(TERMS), bool)
    p = _solve(pts.tau, pts.adev ** 2, pts.edf, mask)
    a, w = design(pts.tau), np.sqrt(pts.edf / 2)
    t = np.log(pts.adev ** 2) - log_bias(pts.edf)
    sc = np.maximum(p, 1e-30) + 1e-3 * np.max(pts.adev[:, None] ** 2 / a, axis=0) * (p == 0)
    sol = least_squares(lambda x: w * (np.log(a @ (x * sc)) - t), np.ones(5), bounds=(0, np.inf),
                        xtol=1e-15, ftol=1e-15, gtol=1e-15)
    ours = float(np.sum((w * (np.log(a @ p) - t)) ** 2))
    assert ours <= 2 * sol.cost + 1e-9


def test_simulated_terms_have_their_closed_forms():
    # the bootstrap's simulator: each term's Allan variance (mean of 24 series) against the
    # IEEE closed form; flicker (two-sided PSD B^2/(2 pi f)) is flat at 0.664 B only for
    # tau >> tau0, so tau >= 8 tau0; the sd of the mean of 24 estimates at the longest tau
    # kept (>= 64 clusters) is < 4 %: 15 % tolerance
    rng = np.random.default_rng(9)
    n, tau0 = 2 ** 14, 0.1
    for i, name in enumerate(TERMS):
        if name == "rate_ramp":
            continue
        p = np.zeros(5)
        p[i] = 1.0
        y = simulate(p, tau0, n, rng, 24)
        a = allan_deviation(y[0], tau0)
        keep = (a.tau >= 8 * tau0) & (a.m * 64 <= n)
        avar = np.mean([allan_deviation(r, tau0).adev ** 2 for r in y], axis=0)[keep]
        theory = design(a.tau[keep])[:, i]
        np.testing.assert_allclose(avar, theory, rtol=0.15, err_msg=name)
    assert design([1.0])[0, 2] == pytest.approx(FLICKER_FLOOR ** 2)
    # a ramp R t has the Allan variance R^2 tau^2 / 2 exactly
    y = simulate([0, 0, 0, 0, 4.0], tau0, 1024, rng)[0]
    a = allan_deviation(y, tau0)
    np.testing.assert_allclose(a.adev ** 2, 4.0 * a.tau ** 2 / 2, rtol=1e-9)


#: the round trip: white rate and rate random walk drawn by inslab.noise (the kernels'
#: generator), fitted with all five terms as ``inslab allan`` does
N_TRUE, K_TRUE, TAU, STEPS, SEEDS = 1e-3, 2e-6, 0.1, 2 ** 14, 40


@pytest.fixture(scope="module")
def round_trip():
    noise = NoiseSettings(gyro_arw=(N_TRUE,) * 3, gyro_rrw=(K_TRUE,) * 3)
    fits = {}
    for level in (0.95, 0.9999):
        fits[level] = []
    for j, key in enumerate(member_keys(2024, SEEDS)):
        y = sequence(noise, TAU, key, STEPS)[:, 0]
        for level in fits:
            fits[level].append(fit_allan(y, TAU, bootstrap=50, seed=j, level=level)[1])
    return fits


def test_round_trip_arw_inside_interval(round_trip):
    # N inside its 99.99 % interval for >= 38 of 40 seeds (95 %): with that coverage the
    # chance of 3 or more misses is < 1e-7; a nominal 95 % interval misses <= 10 of 40
    # (P(Bin(40, 0.05) >= 11) = 2.6e-5)
    inside = [f.lo["random_walk"] <= N_TRUE <= f.hi["random_walk"] for f in round_trip[0.9999]]
    assert sum(inside) >= 38, sum(inside)
    misses95 = sum(not (f.lo["random_walk"] <= N_TRUE <= f.hi["random_walk"]) for f in round_trip[0.95])
    assert misses95 <= 10, misses95


def test_round_trip_values(round_trip):
    # the mean of 40 fitted N within 1 % (sd of one fit ~1.5 %, of the mean 0.25 %: 4 sd); the
    # rate random walk (ADEV 1.6e-5 at the longest tau against the white 7e-5) is below what
    # 27 min of data resolve: only its 99.99 % interval is checked, to hold the truth
    fits = round_trip[0.95]
    assert np.mean([f.values["random_walk"] for f in fits]) == pytest.approx(N_TRUE, rel=0.01)
    inside = [f.lo["rate_random_walk"] <= K_TRUE <= f.hi["rate_random_walk"] for f in round_trip[0.9999]]
    assert sum(inside) >= 38, sum(inside)
