"""Consistency of the aided filter (docs/aiding.md, "Consistency evidence").

1. Members of the linear model's own discrete dynamics (:func:`inslab.aiding.filter.simulate_linear`):
   at checked times, the members' summed NEES of the estimation error ~ chi^2(M dof) and the
   summed NIS of the innovations ~ chi^2(2 M); parked with zero-velocity updates and sensor
   noise (shaping states), and a flight with turns with Doppler and position fixes.
   Band: each check at 1 - 1e-5 two-sided (12 checks per case: < 1e-4 false failure together
   by Bonferroni); the 95 % band is also reported.
2. The direct (nonlinear) model's errors as the truth: position fixes on the default scenario,
   the filter's 2 sigma covers the direct model's error in ~95 % of samples.
"""
from __future__ import annotations

import numpy as np
from scipy.linalg import cho_factor, cho_solve
from scipy.stats import chi2

from inslab.aiding import build_aiding
from inslab.aiding.filter import covariance_pass, nees, simulate_linear
from inslab.aiding.measurements import streams
from inslab.aiding.system import aided_system, build_track

M = 500
ALPHA = 1e-5          # per check (12 checks per case -> < 1.2e-4 in all)
PRIOR = {"tilt": "1 arcmin", "azimuth": "30 arcmin", "gyro_drift": "0.01 deg/h", "accel_bias": "50 ug"}
NOISE = {"gyro_arw": "0.005 deg/h**0.5", "gyro_bias_instability": "0.005 deg/h", "gyro_correlation_time": "1 h",
         "accel_vrw": "20 ug/Hz**0.5"}
FLIGHT = {"run": {"duration": "40 min", "step": "0.5 s", "output_interval": "10 s", "integrator": "rk4"},
          "motion": {"kind": "legs", "initial_speed": "200 m/s", "legs": [
              {"duration": "8 min"}, {"duration": "3 min", "turn": "90 deg", "speed": "250 m/s"},
              {"duration": "12 min"}, {"duration": "4 min", "turn": "-120 deg"}, {"duration": "13 min"}]},
          "noise": NOISE}


def _load(d):
    from inslab.config import load_scenario

    return load_scenario(d)


def _nis(run, cov, j):
    """Summed NIS over members of stream j at every update time: (times, sums)."""
    ks, sums = [], []
    for k, gk in enumerate(cov.gains):
        for jj, _, _, S in gk:
            if jj == j:
                nu = run.est.innovations[j][:, k]
                sums.append(float(np.sum(nu * cho_solve(cho_factor(S), nu.T).T)))
                ks.append(k)
    return np.array(ks), np.array(sums)


def _check(run, cov, n_streams):
    e, dof = nees(run.error, cov.P_post)
    tot = e.sum(axis=0)
    n_t = tot.size
    checks = np.unique(np.linspace(1, n_t - 1, 8).astype(int))
    lo, hi = chi2.ppf(ALPHA / 2, M * dof[checks]), chi2.ppf(1 - ALPHA / 2, M * dof[checks])
    assert np.all((tot[checks] >= lo) & (tot[checks] <= hi)), (tot[checks] / (M * dof[checks]))
    in95 = np.mean((tot >= chi2.ppf(0.025, M * dof)) & (tot <= chi2.ppf(0.975, M * dof)))
    nis_stats = []
    for j in range(n_streams):
        ks, s = _nis(run, cov, j)
        pick = np.unique(np.linspace(0, ks.size - 1, 4).astype(int))
        assert np.all((s[pick] >= chi2.ppf(ALPHA / 2, 2 * M)) & (s[pick] <= chi2.ppf(1 - ALPHA / 2, 2 * M))), s[pick] / (2 * M)
        nis_stats.append((float(np.mean(s) / (2 * M)),
                          float(np.mean((s >= chi2.ppf(0.025, 2 * M)) & (s <= chi2.ppf(0.975, 2 * M))))))
    return float(np.mean(tot / (M * dof))), float(in95), nis_stats


def test_nees_nis_parked_zupt_with_noise():
    sc = _load({"run": {"duration": "2 h", "output_interval": "10 s"}, "noise": NOISE})
    ai = build_aiding({"prior": PRIOR, "zupt": {"interval": "10 s", "sigma": "0.005 m/s"}})
    system = aided_system(sc, ai)
    assert "gyro_bias_instability_x" in system.names
    track = build_track(sc, system, 10.0)
    sl = streams(system, track, ai)
    cov = covariance_pass(system, track, sl, keep=True)
    run = simulate_linear(system, track, cov, sl, M, seed=11)
    mean, in95, nis = _check(run, cov, 1)
    print(f"parked ZUPT: mean NEES/dof {mean:.3f}, inside 95 % band {in95:.2f}; NIS/2 {nis}")


def test_nees_nis_flight_with_turns_doppler_and_fixes():
    sc = _load(FLIGHT)
    ai = build_aiding({"prior": {**PRIOR, "velocity": "0.5 m/s"},
                       "doppler": {"interval": "10 s", "sigma": "0.1 m/s", "scale_sigma": "1000 ppm"},
                       "position_fix": {"interval": "5 min", "sigma": "50 m", "outages": [["20 min", "30 min"]]}})
    system = aided_system(sc, ai)
    track = build_track(sc, system, 10.0)
    assert not track.parked
    sl = streams(system, track, ai)
    assert not sl[0].active[int(1500 / 10)] and sl[0].active[int(600 / 10)]   # the outage
    cov = covariance_pass(system, track, sl, keep=True)
    run = simulate_linear(system, track, cov, sl, M, seed=12)
    mean, in95, nis = _check(run, cov, 2)
    print(f"flight: mean NEES/dof {mean:.3f}, inside 95 % band {in95:.2f}; NIS/2 {nis}")


def test_direct_model_errors_inside_filter_two_sigma():
    """Position fixes on the default scenario (parked, 1 h): 200 members of the direct model
    with constants drawn from the filter's prior; the filter's 2 sigma of north, east, v_N, v_E
    and the tilts covers the direct model's aided error in ~95.4 % of samples. The samples of
    one member are correlated in time, so the fraction is judged as if each member gave one
    sample (the worst case of that correlation: 200 Bernoulli trials): within 95.45 % -/- 4.5
    sigma (1.6 percentage points; 6 columns, < 1e-4 false failure)."""
    from inslab.aiding.run import aided_members
    from inslab.batch import monte_carlo
    from inslab.config import load_default

    sc = load_default()
    sc = sc.replace(errors=type(sc.errors)(), run=type(sc.run)(duration=3600.0, step=0.1, output_interval=30.0,
                                                                integrator="rk4"))
    ai = build_aiding({"prior": PRIOR, "position_fix": {"interval": "2 min", "sigma": "30 m"}})
    mc = monte_carlo(sc, ai.prior, 200, seed=5)
    res = aided_members(sc, mc, ai, seed=5)
    inside = []
    for c in ("err_north_m", "err_east_m", "err_vn_mps", "err_ve_mps", "alpha_x_arcmin", "alpha_y_arcmin"):
        frac = res.coverage(c, skip=4)
        inside.append(frac)
        sd = np.sqrt(0.9545 * 0.0455 / 200)
        assert abs(frac - 0.9545) < 4.5 * sd, (c, frac)
    print("direct-model coverage of the filter's 2 sigma:", [f"{x:.3f}" for x in inside])
