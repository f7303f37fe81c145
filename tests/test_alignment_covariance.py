"""The alignment covariance (inslab.alignment.covariance) and its hand-off into the
navigation covariance (inslab.errormodel.covariance), each against something independent:

- B_e (central differences of the stage forcing) against its analytic derivative;
- the constants' end-of-alignment sensitivity against the deterministic linear model
  (linear.linear_run) and the direct alignment kernel (run_members, small-angle model), both
  by central differences in every packed factor, for five modes / latitudes / tracks;
- the noise part against a plain NumPy Monte Carlo of the discretised linear alignment model
  (this file's own simulation: exact Gauss-Markov and random-walk transitions, white noise
  held over the step), continued into a parked navigation, chi-square bounds;
- the levelled tilt = -bias/g exactly correlated with the bias: the navigation's radial error
  against the direct simulation (inslab.simulate) of the scenario with [alignment];
- the hand-off: the covariance of a scenario with [alignment] equals a navigation covariance
  started from the alignment's end state passed by hand; the constants' navigation
  sensitivity against solve_linear started from linear_run's end state; initial_covariance=;
- the double-gyrocompassing drift compensation, against the direct simulation too.
"""
import math
from dataclasses import fields, replace

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.stats import chi2

import inslab
from inslab.alignment import covariance as AC
from inslab.alignment import linear as AL
from inslab.alignment.modes import resolve_mode
from inslab.alignment.run import run_members, stage_parameters
from inslab.earth import earth_model
from inslab.errormodel import covariance as cv
from inslab.errormodel import linear as L
from inslab.errormodel import models as M
from inslab.errors import FACTOR_OFFSET, N_ERROR_PARAMS, ErrorFactors
from inslab.scenario import (AlignmentSettings, Motion, NoiseSettings, RunSettings, Scenario, StartPoint,
                             SystemSettings)

from conftest import ALL_FACTORS, ARCMIN, DEG_H, UG, cruise_with_turns

#: total false-failure probability of each statistical test (Bonferroni over its comparisons)
ALPHA = 1e-4
RAD2ARCMIN = 180.0 * 60.0 / math.pi
ARW = math.radians(0.0059) / 60.0      # 0.0059 deg/sqrt(h) [rad/s^0.5]


def _scenario(mode="double_gyrocompassing", lat=45.0, track=30.0, noise=None, duration=3600.0, out=60.0,
              motion=None, **align):
    sc = Scenario(run=RunSettings(duration, 0.1, out, "rk4"),
                  start=StartPoint(math.radians(lat), math.radians(20.0), math.radians(track), 0.0),
                  alignment=AlignmentSettings(mode=mode, **align), noise=noise or NoiseSettings())
    return sc if motion is None else sc.replace(motion=motion)


def _compensating(settings, flag):
    """The settings with ``compensate_drift`` = flag."""
    assert "compensate_drift" in {f.name for f in fields(AlignmentSettings)}
    return replace(settings, compensate_drift=flag)


# -- B_e -------------------------------------------------------------------------------------
@pytest.mark.parametrize("lat,track", [(0.0, 0.0), (45.0, 30.0), (70.0, 200.0)])
def test_forcing_sensitivity_matches_its_analytic_derivative(lat, track):
    """b = (1 + kc) o U u~(phi + dphi, chi + dchi) + d - omega (rows alpha), (1 + k1)(da + b1)
    (rows v): d b / d e analytically, u~ = (cos phi cos chi, cos phi sin chi, sin phi) in the
    (turned or not) reference. Central differences at 1e-5 rad have a truncation of
    delta^2 / 6 ~ 2e-11 and a round-off of ~1e-16 U / delta ~ 1e-15 rad/s: 1e-9 relative of
    U is far above both and far below any modelling term."""
    st = AlignmentSettings(mode="double_gyrocompassing")
    phi, chi0 = math.radians(lat), math.radians(track)
    U = earth_model("WGS84").omega
    o = FACTOR_OFFSET
    for sm, stage in zip(AC.stage_models(st, phi, 0.4, chi0), resolve_mode(st.mode).stages):
        chi = chi0 + (math.pi if stage.turned else 0.0)
        B = np.zeros((9, N_ERROR_PARAMS))
        u = np.array([math.cos(phi) * math.cos(chi), math.cos(phi) * math.sin(chi), math.sin(phi)])
        B[0:3, o["position"]] = U * np.array([-math.sin(phi) * math.cos(chi), -math.sin(phi) * math.sin(chi),
                                              math.cos(phi)])
        B[0:3, o["track_input"]] = U * np.array([-math.cos(phi) * math.sin(chi), math.cos(phi) * math.cos(chi), 0])
        for i in range(3):
            B[i, o["gyro_drift"] + i] = 1.0
            B[i, o["correction_gain"] + i] = U * u[i]
        for i in range(2):
            B[3 + i, o["accel_bias"] + i] = 1.0
            B[3 + i, o["integrator1_offset"] + i] = 1.0
        np.testing.assert_allclose(sm.Be, B, rtol=0, atol=1e-9 * U)


# -- the constants against the deterministic linear model and the kernel -------------------
CASES = [("emergency", 0.0, 30.0), ("accelerated", 10.0, 45.0), ("normal_15", 55.75, 120.0),
         ("double_gyrocompassing", 45.0, 30.0), ("double_gyrocompassing", 70.0, 200.0)]


@pytest.mark.parametrize("mode,lat,track", CASES)
def test_constant_sensitivity_matches_linear_run_and_the_kernel(mode, lat, track):
    """For every packed factor at a typical magnitude e_i (conftest.ALL_FACTORS), the central
    difference (x(+e_i) - x(-e_i)) / 2 of (a) linear.linear_run (the stage-by-stage exact
    solution of the full linear model, whose A and P depend on e) and (b) the direct kernel
    (run_members, small-angle model, RK4 at 0.1 s) equals S e_i of the covariance's
    sensitivity. The central difference removes the second-order terms the covariance drops
    (A(e) z, P(e)); what is left is third order, (e_i * coupling)^2 ~ 1e-7 relative for
    these magnitudes, and RK4's truncation (tau/T)^4 ~ 1e-8 (T >= 4 s): so each angle must
    agree within 1e-6 of the largest response of that angle over the factors plus 1e-9 arcmin
    (the d_E estimate likewise, in deg/h)."""
    st = AlignmentSettings(mode=mode, model="small_angle")
    sc = Scenario(start=StartPoint(math.radians(lat), 0.3, math.radians(track), 0.0), alignment=st)
    acov = AC.alignment_covariance(sc)
    mag = np.abs(ALL_FACTORS.packed())
    ne = N_ERROR_PARAMS
    errs = np.zeros((2 * ne, ne))
    errs[0::2][np.arange(ne), np.arange(ne)] = mag
    errs[1::2][np.arange(ne), np.arange(ne)] = -mag
    run = run_members(st, errs, sc.start.latitude, lon=sc.start.longitude, track=sc.start.track,
                      decimation="stages", initial=np.zeros(3))
    lin = np.array([AL.linear_run(run, errs, np.zeros(3), member=m)[1][-1, :3] for m in range(2 * ne)])
    cov = (acov.sensitivity[:3] * mag).T * RAD2ARCMIN                  # (26, 3) [arcmin]
    for x in (lin, run.alpha[:, -1]):
        d = 0.5 * (x[0::2] - x[1::2]) * RAD2ARCMIN
        tol = 1e-6 * np.abs(cov).max(axis=0) + 1e-9
        assert np.all(np.abs(d - cov) <= tol), np.abs(d - cov).max(axis=0) / tol
    assert np.all(cov[[0, 1, 2]] == 0.0)       # tilt, azimuth: the alignment sets them
    if mode == "double_gyrocompassing":
        d = 0.5 * (run.double["drift_east"][0::2] - run.double["drift_east"][1::2]) / DEG_H
        c = acov.sensitivity[3] * mag / DEG_H
        assert np.all(np.abs(d - c) <= 1e-6 * np.abs(c).max() + 1e-12)
        # a constant east drift and east bias are estimated: d_E = their equivalent east drift
        assert np.abs(c).max() > 0.005
    else:
        assert np.all(acov.sensitivity[3] == 0.0)


# -- the noise against a Monte Carlo of the discretised linear model -------------------------
#: every kind, sized so that each has over 10 % of some compared variance and the shaping
#: states are visibly correlated with the end state (the long-correlated drifts with d_E)
MC_NOISE = NoiseSettings(
    gyro_arw=(0.3 * ARW, 0.2 * ARW, 0.3 * ARW), gyro_bias_instability=(0.02 * DEG_H, 0.015 * DEG_H, 0.02 * DEG_H),
    gyro_correlation_time=(1500.0, 2000.0, 1000.0), gyro_rrw=(0.02 * DEG_H / math.sqrt(1500.0),) * 3,
    accel_vrw=(5 * UG, 4 * UG), accel_bias_instability=(10 * UG, 8 * UG), accel_correlation_time=(600.0, 900.0))
MC_MEMBERS = 4000
MC_TAU = 0.2          # [s] alignment step of the Monte Carlo
#: [s] times into each stage where the Monte Carlo is also compared (the bumpless transients)
CHECKPOINTS = (6.0, 20.0)
NAV_TAU = 1.0         # [s] navigation step of the Monte Carlo


def _zoh(A, tau):
    """Phi = e^(A tau) and Gamma = int_0^tau e^(A s) ds (an input held over the step)."""
    n = A.shape[0]
    E = expm(np.block([[A, np.eye(n)], [np.zeros((n, 2 * n))]]) * tau)
    return E[:n, :n], E[:n, n:]


def monte_carlo_alignment(sc, members, seed, compensate=True):
    """This file's own Monte Carlo of the discretised linear alignment model, then of the
    parked linear navigation from its end (noise only; no code of inslab.alignment.covariance).

    Alignment: z(k+1) = Phi z(k) + Gamma u(k) per stage (A from linear.system at the stage
    parameters of the factor-free member), the bumpless map per member at a stage change, the
    turn (alpha_x, alpha_y change sign; alpha_z1 kept) and the correction alpha_z += D / 2,
    d_E = -U cos(phi) D / 2. u(k): per sensor axis N / sqrt(tau) w + b(k) + r(k) on the alpha
    rows (gyros x, y, z) and the velocity-integrator rows (accelerometers x, y), with the exact
    transitions b(k+1) = e^(-tau/T) b(k) + sigma sqrt(1 - e^(-2 tau/T)) w', b(0) ~ N(0, sigma^2),
    r(k+1) = r(k) + K sqrt(tau) w'', r(0) = 0. Navigation: dx(0) = (0, 0, alpha, 0, 0, 0), the
    same b and r going on, fresh white noise, the compensation -d_E (sin chi, -cos chi, 0) on
    the gyro inputs; the parked F held constant, steps of NAV_TAU.

    The white noise held over a step has the exact variance of its integral; its effect on z
    differs from the continuous one by (lambda tau)^2 ~ 2e-3 relative (the fastest poles,
    1/5 s), and holding b and r over a step by tau / T ~ 1e-3: both far inside the bands.

    Returns (end state (members, 12): alpha (3), d_E, gyro GM (3), gyro RRW (3), accel GM (2);
    the platform angles (3) and the heading at CHECKPOINTS into each stage and at its end (and
    after the correction) (times, members, 4) [rad]; navigation error columns (n_times,
    members, len(ROWS)) at every sc.run.output_interval).
    """
    st = sc.alignment
    rng = np.random.default_rng(seed)
    mode = resolve_mode(st.mode, st.stages)
    ell = earth_model(sc.earth.model, sc.earth.radius)
    lat, lon, track = sc.start.latitude, sc.start.longitude, sc.start.track
    g = float(ell.normal_gravity(lat))
    U = ell.omega
    nz = sc.noise
    Nw = np.array(nz.gyro_arw + nz.accel_vrw)
    sb = np.array(nz.gyro_bias_instability + nz.accel_bias_instability)
    Tb = np.array(nz.gyro_correlation_time + nz.accel_correlation_time)
    K = np.array(nz.gyro_rrw)
    n = members
    b = sb * rng.standard_normal((n, 5))
    r = np.zeros((n, 3))

    def run(Phi, Gam, x, steps, tau, rows, extra):
        nonlocal b, r
        ph = np.exp(-tau / Tb)
        for _ in range(steps):
            u = np.zeros((n, Phi.shape[0]))
            v = Nw / math.sqrt(tau) * rng.standard_normal((n, 5)) + b
            v[:, :3] += r + extra
            u[:, rows] = v
            x = x @ Phi.T + u @ Gam.T
            b = ph * b + sb * np.sqrt(1.0 - ph * ph) * rng.standard_normal((n, 5))
            r = r + K * math.sqrt(tau) * rng.standard_normal((n, 3))
        return x

    z = np.zeros((n, 8))
    prev = None
    ends = []
    az1 = None
    for s in mode.stages:
        P = stage_parameters(s, np.array([lat]), np.array([lon]), np.array([track]), np.zeros((1, N_ERROR_PARAMS)),
                             np.array([g]), np.array([g]), U, (0.0, 1.0, 0.0))[0]
        if prev is not None:
            z = np.array([AL.bumpless_map(x, prev, P) for x in z])
        prev = P
        Phi, Gam = _zoh(AL.system(P, np.zeros(N_ERROR_PARAMS))[0], MC_TAU)
        done = 0
        for t_rec in CHECKPOINTS + (s.duration,):          # the transients after the stage change, the end
            k = int(round(min(t_rec, s.duration) / MC_TAU))
            z = run(Phi, Gam, z, k - done, MC_TAU, [0, 1, 2, 3, 4], 0.0)
            done = k
            ends.append(np.column_stack([z[:, 0:3], z[:, 2]]))
        if s.turn_after:
            az1 = z[:, 2].copy()
            z[:, 0:2] *= -1.0
    d_e = np.zeros(n)
    if mode.double:
        D = az1 - z[:, 2]
        z[:, 2] += 0.5 * D
        d_e = -U * math.cos(lat) * 0.5 * D
        ends.append(np.column_stack([z[:, 0:3], z[:, 2]]))
    end = np.column_stack([z[:, 0:3], d_e, b[:, :3], r, b[:, 3:]])
    # navigation, parked: dx = (dV_xi, dV_eta, alpha, beta)
    nav = sc.replace(alignment=None)
    ref0 = L.reference_initial(nav)
    H = M.ORTHODROMIC.output_rows(ref0)
    Phi, Gam = _zoh(L.F(ref0), NAV_TAU)
    east = np.array([math.sin(track), -math.cos(track), 0.0])
    extra = -d_e[:, None] * east if (mode.double and compensate) else 0.0
    x = np.zeros((n, 8))
    x[:, 2:5] = z[:, 0:3]
    every = int(round(sc.run.output_interval / NAV_TAU))
    cols = [x @ H.T]
    for _ in range(int(round(sc.run.duration / sc.run.output_interval))):
        x = run(Phi, Gam, x, every, NAV_TAU, [2, 3, 4, 0, 1], extra)
        cols.append(x @ H.T)
    return end, np.array(ends), np.array(cols)


def _band(n, m, alpha=ALPHA):
    """The central (1 - alpha/m) interval of s^2 / sigma^2 for n Gaussian members."""
    return chi2.ppf(alpha / (2 * m), n - 1) / (n - 1), chi2.isf(alpha / (2 * m), n - 1) / (n - 1)


def _joint_end(acov):
    """The implementation's joint covariance (12 x 12) of the Monte Carlo's end state."""
    S = np.zeros((12, 12))
    slots = {"gyro_arw": [], "gyro_bias_instability": [4, 5, 6], "gyro_rrw": [7, 8, 9],
             "accel_vrw": [], "accel_bias_instability": [10, 11]}
    for name, P in acov.end_covariance.items():
        idx = [0, 1, 2, 3] + slots[name]
        S[np.ix_(idx, idx)] += P
    return S


@pytest.fixture(scope="module")
def mc_case():
    sc = _scenario(noise=MC_NOISE, duration=3600.0, out=600.0)
    return sc, monte_carlo_alignment(sc, MC_MEMBERS, seed=2121)


def _variance_checks(samples, variances):
    """(ok, worst ratio, m): every sample variance within its chi-square band."""
    m = len(variances)
    lo, hi = _band(samples[0].shape[0], m)
    ratios = [float(np.var(x, ddof=1) / v) for x, v in zip(samples, variances)]
    worst = max(ratios, key=lambda q: max(q / hi, lo / q))
    return all(lo <= q <= hi for q in ratios), worst, m, (lo, hi)


def _mc_comparisons(sc, mc, acov, nav):
    """Every variance the Monte Carlo test compares: (samples, covariance variances)."""
    end, ends, cols = mc
    S = _joint_end(acov)
    sig = np.sqrt(np.diag(S))
    samples, var = [], []
    # each component of the end state, and the sums and differences of the normalised
    # alignment components with the normalised shaping states (their correlations)
    for i in range(12):
        samples.append(end[:, i])
        var.append(S[i, i])
    for i in range(4):
        for j in range(4, 12):
            for sgn in (1.0, -1.0):
                w = np.zeros(12)
                w[i], w[j] = 1.0 / sig[i], sgn / sig[j]
                samples.append(end @ w)
                var.append(w @ S @ w)
    # the platform angles and the heading at the checkpoints and the end of every stage (and
    # after the correction)
    rows = []
    t0 = 0.0
    for s in acov.mode.stages:
        for t_rec in CHECKPOINTS + (s.duration,):
            rows.append(int(np.flatnonzero(np.isclose(acov.t_s, t0 + min(t_rec, s.duration)))[0]))
        t0 += s.duration
    if acov.double:
        rows.append(acov.t_s.size - 1)
    assert len(rows) == len(ends)
    for k, row in enumerate(rows):
        for c in range(4):
            samples.append(ends[k][:, c] * RAD2ARCMIN)
            var.append(acov.total_variance(AC.COLUMNS[c])[row])
    # navigation: every column but the track / coordinate ones at every output time
    for j in range(1, nav.t_s.size):
        for c in ("err_north_m", "err_east_m", "err_vn_mps", "err_ve_mps", "alpha_x_arcmin", "alpha_y_arcmin",
                  "alpha_z_arcmin", "err_heading_arcmin"):
            samples.append(cols[j][:, M.ROWS.index(c)])
            var.append(nav.total_variance(c)[j])
    return samples, var


def test_noise_matches_a_monte_carlo_of_the_discretised_linear_model(mc_case):
    """4000 members, all five noise kinds at once, double gyrocompassing at 45 deg and 1 h
    parked navigation after it. Each compared variance (n - 1) s^2 / sigma^2 ~ chi^2(n - 1); the
    band of each is the central (1 - ALPHA / m) interval (Bonferroni over the m comparisons):
    a correct implementation fails with probability < 1e-4 whatever the correlations between
    them (about +-11 % of the variance at m = 176). The model differences (discretisation of
    the Monte Carlo, above) are ~2e-3. The joint end state is compared component by component
    and through the sums and differences of the normalised angle / estimate components with
    each shaping state (a wrong or dropped correlation moves their variances by 2 rho)."""
    sc, mc = mc_case
    nav = cv.covariance(sc, method="expm")
    samples, var = _mc_comparisons(sc, mc, nav.alignment, nav)
    ok, worst, m, band = _variance_checks(samples, var)
    assert m == 176
    assert ok, f"{worst} outside {band} ({m} comparisons)"
    # a variance 20 % off fails
    for k in (1.2, 1 / 1.2):
        assert not _variance_checks(samples, [k * v for v in var])[0]
    # the kinds matter: each one's share of some compared quantity is over 10 %
    acov = nav.alignment
    d_e = acov.end_variance(3)
    for name in acov.end_covariance:
        shares = [np.max(acov.share(name, c)) for c in AC.COLUMNS] + [d_e[name] / sum(d_e.values())]
        shares += [np.max(nav.share(name, c)) for c in ("err_north_m", "err_east_m")]
        assert max(shares) > 0.1, name


def test_noise_matches_the_direct_alignment_kernel_with_noise():
    """The direct alignment (run_members with [noise]: the kernel's own noise generator, the
    exact platform model, every kind at once) against the covariance: the end platform angles
    and the east-drift estimate of 2000 members, chi-square bands (Bonferroni, total 1e-4;
    about +-15 % of the variance). Independent of the linear model: the noise is drawn by
    the kernel, held per 0.1 s step."""
    from inslab.noise import member_keys

    sc = _scenario(noise=replace(MC_NOISE, seed=77))
    acov = AC.alignment_covariance(sc)
    n = 2000
    run = run_members(sc.alignment, np.zeros((n, N_ERROR_PARAMS)), sc.start.latitude, lon=sc.start.longitude,
                      track=sc.start.track, decimation="stages", noise=sc.noise, noise_keys=member_keys(77, n))
    S = _joint_end(acov)[:4, :4]
    end = np.column_stack([run.alpha[:, -1], run.double["drift_east"]])
    samples = [end[:, i] for i in range(4)] + [end[:, 2] - end[:, 3] * S[2, 2] ** 0.5 / S[3, 3] ** 0.5]
    w = np.array([0.0, 0.0, 1.0, -(S[2, 2] / S[3, 3]) ** 0.5])
    var = [S[i, i] for i in range(4)] + [w @ S @ w]
    ok, worst, m, band = _variance_checks(samples, var)
    assert ok, f"{worst} outside {band}"


@pytest.mark.parametrize("motion", ["parked", "cruise"])
def test_alignment_and_navigation_match_the_direct_monte_carlo(motion):
    """The whole chain against the direct model's own Monte Carlo (inslab.batch.monte_carlo:
    each member aligns by the alignment kernel, exact platform model, with its own factors and
    noise stream, hands its noise states on, navigates on in the second position with its
    east-drift estimate subtracted): 2000 members, every constant (tilt / azimuth excepted:
    the alignment sets them) and every noise kind, double gyrocompassing, then 1 h parked or
    in cruise with turns. At every output time and for every error column the members' sample
    sigma lies in its chi-square band around the covariance sigma (Bonferroni, total 1e-4,
    about +-8 %: tests/test_covariance_mc.band_check); sigma x 1.25 or 0.8 fails."""
    from inslab.batch import monte_carlo
    from test_covariance_mc import SIGMAS, band_check

    mot = Motion() if motion == "parked" else cruise_with_turns(duration=3600.0).motion
    sc = _scenario(noise=MC_NOISE, duration=3600.0, out=120.0, motion=mot)
    sc = sc.replace(run=replace(sc.run, integrator="rectangle"),
                    start=replace(sc.start, altitude=0.0 if motion == "parked" else 1000.0))
    sig = replace(SIGMAS, tilt=(0.0, 0.0), azimuth=0.0)
    cov = cv.covariance(sc, sig)
    mc = monte_carlo(sc, sig, 2000, 4242 + (motion == "cruise"))
    np.testing.assert_allclose(mc.t_s, cov.t_s)
    sigma = {c: cov.std(c) for c in cv.COLUMNS}
    ok, worst, m, band = band_check(mc.columns, sigma, alpha=ALPHA)
    assert m > 300
    assert ok, f"{worst} outside the band {band} ({m} comparisons)"
    for k in (1.25, 0.8):
        assert not band_check(mc.columns, {c: k * v for c, v in sigma.items()}, alpha=ALPHA)[0]


# -- levelling: the tilt is -bias/g, exactly correlated with the bias -------------------------
@pytest.mark.parametrize("mode", ["emergency", "normal_15"])
def test_levelled_tilt_cancels_the_bias_in_navigation(mode):
    """A 100 ug (1 sigma) x accelerometer bias, parked at 45 deg for 1 h after the alignment:
    the levelled tilt -bias/g is the bias's own (correlated), so the Schuler loop starts
    nearly in equilibrium. The 1-sigma radial position error sqrt(var_N + var_E) at 1 h is
    0.149 km (emergency; normal_15 0.125 km), far below the 1.118 km of a tilt of the same sigma
    taken as independent (the issue's ~0.14 km vs ~1.1 km). Against the direct simulation
    (inslab.simulate: the alignment kernel, exact platform model, then the navigation from its
    end state) with the bias at +1 sigma, |radial error| = the 1-sigma (one source, rank one)
    within 2 % wherever it exceeds 1 m (second-order terms ~ bias/g ~ 1e-4; the rk4 scheme
    error is smaller)."""
    sc = _scenario(mode, lat=45.0, track=30.0)
    sig = ErrorFactors(accel_bias=(100 * UG, 0.0))
    res = cv.covariance(sc, sig)
    rad = np.sqrt(res.total_variance("err_north_m") + res.total_variance("err_east_m"))
    g = float(earth_model("WGS84").normal_gravity(sc.start.latitude))
    ind = cv.covariance(sc.replace(alignment=None), replace(sig, tilt=(0.0, 100 * UG / g)))
    rad_ind = np.sqrt(ind.total_variance("err_north_m") + ind.total_variance("err_east_m"))
    assert rad_ind[-1] == pytest.approx(1118.0, rel=0.01)
    assert rad[-1] < 0.15 * rad_ind[-1]
    assert rad[-1] == pytest.approx(148.8 if mode == "emergency" else 125.2, rel=0.01)
    sim = inslab.simulate(sc.replace(errors=ErrorFactors(accel_bias=(100 * UG, 0.0))))
    r_sim = np.hypot(sim["err_north_m"], sim["err_east_m"])
    np.testing.assert_allclose(sim["t_s"], res.t_s)
    big = rad > 1.0
    assert big.sum() > 40
    np.testing.assert_allclose(r_sim[big], rad[big], rtol=0.02)


# -- the hand-off ------------------------------------------------------------------------------
def test_white_noise_handoff_equals_a_navigation_from_the_joint_state_by_hand():
    """White noise leaves only the platform angles correlated at the end (the navigation's
    white noise is new): the covariance with [alignment] equals, to round-off, the navigation
    covariance of the scenario without it, started from initial_covariance = the alignment's
    end covariance in the alpha rows (expm and rk4)."""
    noise = NoiseSettings(gyro_arw=(ARW, 0.5 * ARW, 2 * ARW), accel_vrw=(30 * UG, 20 * UG))
    sc = _scenario("normal_15", lat=60.0, noise=noise)
    for method in ("expm", "rk4"):
        res = cv.covariance(sc, method=method)
        P = np.zeros((8, 8))
        for name, S in res.alignment.end_covariance.items():
            P[2:5, 2:5] += S[:3, :3]
        hand = cv.covariance(sc.replace(alignment=None), method=method, initial_covariance=P)
        for c in cv.ROWS:
            a = res.total_variance(c)
            np.testing.assert_allclose(a, hand.total_variance(c), rtol=1e-10, atol=1e-12 * a.max())


def test_gauss_markov_handoff_keeps_the_cross_covariance_in_both_propagations():
    """The Gauss-Markov and random-walk groups start navigation from the joint state (alpha,
    shaping states, the compensation's constant states): the exact parked propagation and the
    RK4 kernel (and its NumPy twin) on the same parked scenario agree (two discretisations,
    1e-7 of each column's largest variance), the kernel equals its NumPy twin (round-off), and
    a start with the cross-covariances dropped gives more than twice the north variance (the
    levelled tilt no longer cancels the bias)."""
    noise = NoiseSettings(gyro_bias_instability=(0.01 * DEG_H,) * 3, gyro_correlation_time=(600.0,) * 3,
                          gyro_rrw=(1e-9,) * 3, accel_bias_instability=(50 * UG, 50 * UG), gyro_arw=(ARW,) * 3)
    sc = _scenario(noise=noise, duration=7200.0)
    a = cv.covariance(sc, method="expm")
    b = cv.covariance(sc, method="rk4")
    for c in cv.COLUMNS:
        scale = np.max(a.total_variance(c))
        for s in a.sources:
            np.testing.assert_allclose(b.variance[s][c], a.variance[s][c], rtol=0, atol=1e-7 * scale)
    # the kernel against its NumPy twin with these groups (full P0, constant states)
    model = M.ORTHODROMIC
    acov, start = cv.aligned_start(sc, ErrorFactors(), model)
    nav = sc.replace(alignment=None, run=RunSettings(600.0, 0.1, 60.0))
    ref = L.reference_trajectory(nav, 5.0)
    Fr, Br = L.F(ref), L.B(ref)
    S0 = L.initial_matrix(ref.at(0))
    groups = list(start.groups)
    assert all(g.const_rows == (2, 3, 4) for g in groups)
    S_out = np.empty((11, 8, 26))
    P_out = np.empty((11, len(groups), 8, 8))
    cv.propagate_moving_groups(Fr, Fr, Br, Br, 10.0, 2, S0, *cv.kernel_groups(groups, 8), 6, S_out, P_out)
    S_np, P_np = cv.propagate_moving_numpy(Fr, Fr, Br, Br, 10.0, 2, S0, groups, 6)
    np.testing.assert_allclose(P_out, P_np, rtol=1e-10, atol=1e-10 * np.abs(P_np).max())
    # dropping the cross-covariances changes the answer
    blk = [replace(g, P0=_block_diagonal(g.initial(), 8)) for g in groups]
    alt = cv.CovarianceStart(tuple(blk), start.alpha, start.drift, start.rows)
    var_alt, _, _ = cv._parked(sc.replace(alignment=None), ErrorFactors(), a.t_s, model, alt)
    c = "err_north_m"
    tot_alt = sum(v[c] for v in var_alt.values())
    assert np.max(tot_alt[1:] / a.total_variance(c)[1:]) > 2.0


def _block_diagonal(P, n):
    """P with the covariances between dx (first n) and the other states set to zero."""
    Q = P.copy()
    Q[:n, n:] = 0.0
    Q[n:, :n] = 0.0
    return Q


@pytest.mark.parametrize("motion", ["parked", "cruise"])
def test_constants_handoff_matches_solve_linear_from_the_aligned_state(motion):
    """Constants: for every packed factor at a typical magnitude, the navigation sensitivity
    S(t) e of the covariance with [alignment] (double gyrocompassing, drift compensated)
    equals the central difference of solve_linear (the existing linear solver) started from
    linear_run's end state: tilt and azimuth = the aligned angles, the gyro drift less
    d_E (sin chi, -cos chi) with d_E = -U cos(phi) D / 2 from linear_run's two azimuths. The
    central difference leaves third-order terms (~1e-7); the solvers' sample intervals differ
    (2-10 s vs 1 s): 1e-6 of each state's largest response over the factors, as in
    test_covariance.py."""
    mot = None if motion == "parked" else cruise_with_turns(duration=3600.0, out=60.0).motion
    st = AlignmentSettings(mode="double_gyrocompassing", model="small_angle")
    sc = Scenario(run=RunSettings(3600.0, 0.1, 60.0), start=StartPoint(math.radians(55.75), math.radians(37.62),
                                                                       math.radians(45.0), 1000.0 * (mot is not None)),
                  alignment=st)
    if mot is not None:
        sc = sc.replace(motion=mot)
    mag = np.abs(ALL_FACTORS.packed())
    mag[[0, 1, 2]] = 0.0
    res = cv.covariance(sc, ErrorFactors.from_packed(mag))
    U = earth_model("WGS84").omega
    o = FACTOR_OFFSET["gyro_drift"]
    east = np.array([math.sin(sc.start.track), -math.cos(sc.start.track)])
    idx = np.flatnonzero(mag)
    errs = np.zeros((2 * idx.size, N_ERROR_PARAMS))
    errs[0::2][np.arange(idx.size), idx] = mag[idx]
    errs[1::2][np.arange(idx.size), idx] = -mag[idx]
    run = run_members(st, errs, sc.start.latitude, lon=sc.start.longitude, track=sc.start.track,
                      decimation="stages", initial=np.zeros(3))
    nav_sc = sc.replace(alignment=None)
    ref = L.reference_trajectory(nav_sc) if mot is not None else None
    lin, cov = [], []
    for k, i in enumerate(idx):
        xs = []
        for j in (2 * k, 2 * k + 1):
            _, x = AL.linear_run(run, errs, np.zeros(3), member=j)
            d_e = -U * math.cos(sc.start.latitude) * (x[-1, 2] - x[-2, 2])
            nav = errs[j].copy()
            nav[[0, 1, 2]] = x[-1, :3]
            nav[o:o + 2] -= d_e * east
            xs.append(L.solve_linear(nav_sc.replace(errors=ErrorFactors.from_packed(nav)), reference=ref).x)
        lin.append(0.5 * (xs[0] - xs[1]))
        cov.append(res.sensitivity[:, :, i] * mag[i])
    lin, cov = np.array(lin), np.array(cov)           # (factors, n_out, 8)
    scale = np.abs(lin).max(axis=(0, 1))               # each state's largest response
    assert np.all(scale > 0)
    err = np.abs(cov - lin).max(axis=1)                # (factors, 8)
    assert np.all(err <= 1e-6 * scale), (err / scale).max(axis=1)


def test_initial_covariance_equals_the_tilt_and_azimuth_sigmas():
    """A diagonal initial_covariance in the alpha rows is the same as the tilt / azimuth sigmas:
    parked (expm) to round-off; in cruise (rk4) the sensitivity's RK4 and the covariance
    equation's RK4 are two discretisations (they differ at O((omega h)^5)): 1e-7 of the
    column's largest variance, as expm against rk4 in test_covariance.py. A full one is a
    source of its own, through inslab.covariance too."""
    s = (1.0 * ARCMIN, 2.0 * ARCMIN, 5.0 * ARCMIN)
    P = np.diag([0, 0, s[0] ** 2, s[1] ** 2, s[2] ** 2, 0, 0, 0])
    for sc in (Scenario(run=RunSettings(3600.0, 0.1, 60.0)), cruise_with_turns(duration=1800.0, out=60.0)):
        a = cv.covariance(sc, ErrorFactors(tilt=s[:2], azimuth=s[2]))
        b = cv.covariance(sc, initial_covariance=P)
        assert b.sources == ["initial"]
        for c in cv.ROWS:
            ref = a.variance["tilt"][c] + a.variance["azimuth"][c]
            tol = 1e-12 if b.method == "expm" else 1e-7
            np.testing.assert_allclose(b.variance["initial"][c], ref, rtol=1e-9, atol=tol * max(ref.max(), 1e-30))
    # correlated tilts: the variance of alpha_x + alpha_y at t = 0 (err_heading has none)
    Pc = P.copy()
    Pc[2, 3] = Pc[3, 2] = 0.5 * s[0] * s[1]
    r = inslab.covariance(Scenario(run=RunSettings(600.0, 0.1, 60.0)), initial_covariance=Pc)
    assert r.variance["initial"]["alpha_x_arcmin"][0] == pytest.approx((s[0] * RAD2ARCMIN) ** 2, rel=1e-12)
    assert r.noise_covariance == {}
    m = cv.covariance(Scenario(run=RunSettings(600.0, 0.1, 60.0)), initial_covariance=Pc, method="rk4")
    np.testing.assert_allclose(m.noise_covariance["initial"][0], Pc, rtol=0, atol=0)


@pytest.mark.parametrize("bad,message", [
    (np.eye(7), r"initial_covariance: expected an \(8 x 8\) covariance .*dV_xi.*got shape \(7, 7\)"),
    ("x", r"initial_covariance: expected an \(8 x 8\)"),
    (np.diag([1.0, -1.0, 0, 0, 0, 0, 0, 0]), r"initial_covariance: .*positive semi-definite.*dV_eta is negative"),
    (np.triu(np.ones((8, 8))), r"initial_covariance: .*symmetric.*\[0, 1\]"),
    (np.eye(8) + 2.0 * (np.eye(8, k=1) + np.eye(8, k=-1)), r"initial_covariance: .*positive semi-definite.*eigenvalue"),
    (np.full((8, 8), np.nan), r"initial_covariance: .*finite"),
])
def test_initial_covariance_bad_arguments(bad, message):
    with pytest.raises(ValueError, match=message):
        cv.covariance(Scenario(run=RunSettings(600.0, 0.1, 60.0)), initial_covariance=bad)


# -- the drift compensation --------------------------------------------------------------------
@pytest.mark.parametrize("motion", ["parked", "cruise"])
def test_compensation_removes_the_east_drift(motion):
    """A constant east gyro drift (track 90 deg: platform x is east) of 0.01 deg/h: double
    gyrocompassing estimates it (d_E) and cancels its azimuth error; navigating on with it
    uncompensated, the 8 h radial error grows to kilometres; with compensate_drift the
    drift's contribution to the 8 h radial 2-sigma falls by over 90 % (measured: to ~0). The
    uncompensated covariance agrees with the direct simulation (inslab.simulate, which also
    navigates on in the second position) within 2 % over the last 4 h."""
    mot = Motion() if motion == "parked" else cruise_with_turns(duration=8 * 3600.0, out=600.0).motion
    sc = _scenario(lat=45.0, track=90.0, duration=8 * 3600.0, out=600.0, motion=mot)
    sig = ErrorFactors(gyro_drift=(0.01 * DEG_H, 0.0, 0.0))
    out = {}
    for flag in (True, False):
        s = sc.replace(alignment=_compensating(sc.alignment, flag))
        res = cv.covariance(s, sig)
        out[flag] = 2.0 * np.sqrt(res.variance["gyro_drift"]["err_north_m"] + res.variance["gyro_drift"]["err_east_m"])
    assert out[False][-1] > 1000.0
    assert out[True][-1] <= 0.1 * out[False][-1]
    s = sc.replace(alignment=_compensating(sc.alignment, False), errors=sig)
    sim = inslab.simulate(s)
    r_sim = 2.0 * np.hypot(sim["err_north_m"], sim["err_east_m"])
    late = sim["t_s"] >= 4 * 3600.0
    np.testing.assert_allclose(r_sim[late], out[False][late], rtol=0.02)


def test_compensation_of_noise_matches_the_monte_carlo_with_compensation_off(mc_case):
    """The same Monte Carlo members navigating without the compensation (compensate_drift
    false) against the covariance without it: the constant states are what it subtracts."""
    sc, _ = mc_case
    s = sc.replace(alignment=_compensating(sc.alignment, False))
    mc = monte_carlo_alignment(s, 2000, seed=2122, compensate=False)
    nav = cv.covariance(s, method="expm")
    samples, var = _mc_comparisons(s, mc, nav.alignment, nav)
    ok, worst, m, band = _variance_checks(samples, var)
    assert ok, f"{worst} outside {band} ({m} comparisons)"


# -- the geographic system ------------------------------------------------------------------
@pytest.mark.parametrize("track", [90.0, 45.0])
def test_geographic_handoff_in_the_platform_axes(track):
    """The geographic platform holds east, north, up whatever the vehicle's track: the
    alignment levels and gyrocompasses in those axes (System.platform_track: 90 deg) in the
    direct model and in the covariance alike. The levelled bias cancels as for the orthodromic
    system: the covariance's radial error against inslab.simulate with the bias set, 2 %, at
    the start track 90 deg and 45 deg."""
    sc = _scenario("normal_15", lat=45.0, track=track).replace(system=SystemSettings("geographic"))
    sig = ErrorFactors(accel_bias=(0.0, 100 * UG))
    res = cv.covariance(sc, sig)
    rad = np.sqrt(res.total_variance("err_north_m") + res.total_variance("err_east_m"))
    sim = inslab.simulate(sc.replace(errors=sig))
    r_sim = np.hypot(sim["err_north_m"], sim["err_east_m"])
    big = rad > 1.0
    assert big.sum() > 40 and rad[-1] < 200.0
    np.testing.assert_allclose(r_sim[big], rad[big], rtol=0.02)


# -- the alignment series, the CLI -------------------------------------------------------------
def test_alignment_series_and_cli(tmp_path, capsys):
    """The alignment part's series: at t = 0 only the computer's track error is in the heading;
    the end of the series is the end state; the CLI writes alignment_covariance.csv and
    summary.json with the parking heading's 2 sigma and the shares."""
    import csv
    import json

    from conftest import run_cli, write_file

    text = ('[run]\nduration = "1 h"\noutput_interval = "60 s"\n[start]\nlatitude = "45 deg"\n'
            '[alignment]\nmode = "double_gyrocompassing"\n'
            '[noise]\ngyro_arw = "0.0059 deg/h**0.5"\n')
    sig = write_file(tmp_path, '[errors]\ntrack_input = "2 arcmin"\ngyro_drift = ["0.01 deg/h", "0.01 deg/h", '
                               '"0.01 deg/h"]\n', "sig.toml")
    code, out, err = run_cli(["covariance", str(write_file(tmp_path, text)), "--sigma-file", str(sig),
                              "--out", str(tmp_path / "o")], capsys)
    assert code == 0, err
    with open(tmp_path / "o" / "alignment_covariance.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 1502 and float(rows[0]["t_s"]) == 0.0 and float(rows[-1]["t_s"]) == 1500.0
    assert float(rows[0]["heading_arcmin.two_sigma"]) == pytest.approx(4.0, rel=1e-9)   # 2 x track_input
    summ = json.loads((tmp_path / "o" / "summary.json").read_text())
    al = summ["alignment"]
    assert al["heading_two_sigma_arcmin"] == pytest.approx(float(rows[-1]["heading_arcmin.two_sigma"]))
    assert sum(al["heading_shares"].values()) == pytest.approx(1.0)
    assert set(al["heading_shares"]) == {"track_input", "gyro_drift", "gyro_arw"}
    assert "alignment" in out and "heading" in out
    assert (tmp_path / "o" / "plots" / "alignment_envelopes.png").stat().st_size > 1000
    # the geographic system aligns in its platform's axes (east, north) at any start track
    geo = write_file(tmp_path, text + '[system]\nkind = "geographic"\n', "geo.toml")
    code, out, err = run_cli(["covariance", str(geo), "--out", str(tmp_path / "g")], capsys)
    assert code == 0 and (tmp_path / "g" / "summary.json").exists(), err
