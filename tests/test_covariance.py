"""Covariance analysis: its pieces against independent computations.

- Van Loan's discretisation against the closed form of a scalar Gauss-Markov process;
- the parked propagation (one expm per output interval, powers by doubling) against the
  moving one (RK4 on the reference samples) on the same parked scenario: two different
  discretisations of the same equations agree to 1e-8 relative;
- the numba moving kernel against its plain NumPy twin (round-off);
- the sensitivity S against the existing linear solver (solve_linear) for a set of factors;
- the budget shares add up to one; the CLI writes the files; bad input exits with 2.
The statistical proof against the nonlinear direct model is tests/test_covariance_mc.py.
"""
import math

import numpy as np
import pytest

import inslab
from inslab.cli import main
from inslab.errormodel import covariance as cv
from inslab.errormodel import linear as L
from inslab.errors import ErrorFactors
from inslab.scenario import Motion, NoiseSettings, RunSettings, Scenario

from conftest import ARCMIN, DEG_H, UG, cruise_with_turns

SIG = ErrorFactors(tilt=(1 * ARCMIN, 1 * ARCMIN), azimuth=5 * ARCMIN, track_input=2 * ARCMIN, velocity=(0.1, 0.1),
                   gyro_drift=(0.01 * DEG_H, 0.01 * DEG_H, 0.03 * DEG_H), accel_bias=(50 * UG, 50 * UG),
                   accel_scale=(100e-6, 100e-6), correction_gain=(1e-4, 1e-4, 1e-4))
NOISE = NoiseSettings(gyro_arw=(math.radians(0.002) / 60,) * 3, gyro_bias_instability=(0.005 * DEG_H,) * 3,
                      gyro_correlation_time=(1800.0,) * 3, gyro_rrw=(1e-10,) * 3, accel_vrw=(20 * UG,) * 2,
                      accel_bias_instability=(20 * UG,) * 2, accel_correlation_time=(600.0, 300.0))


def test_van_loan_matches_scalar_gauss_markov():
    T, s, dt = 50.0, 2.0, 7.0
    Phi, Qd = cv.van_loan(np.array([[-1.0 / T]]), np.array([[2 * s * s / T]]), dt)
    assert Phi[0, 0] == pytest.approx(math.exp(-dt / T), rel=1e-14)
    assert Qd[0, 0] == pytest.approx(s * s * (1 - math.exp(-2 * dt / T)), rel=1e-12)


def test_van_loan_integrated_white_noise():
    """x' = [[0, 1], [0, 0]] x + [0, w]: Qd = q [[dt^3/3, dt^2/2], [dt^2/2, dt]]."""
    q, dt = 3.0, 2.0
    Phi, Qd = cv.van_loan(np.array([[0.0, 1.0], [0.0, 0.0]]), np.diag([0.0, q]), dt)
    np.testing.assert_allclose(Qd, q * np.array([[dt ** 3 / 3, dt ** 2 / 2], [dt ** 2 / 2, dt]]), rtol=1e-13)


def test_powers_by_doubling():
    rng = np.random.default_rng(1)
    Phi = np.eye(4) + 0.1 * rng.standard_normal((4, 4))
    H0 = rng.standard_normal((3, 4))
    W = cv._powers_apply(H0, Phi, 37)
    for j in (0, 1, 2, 13, 36):
        np.testing.assert_allclose(W[j], H0 @ np.linalg.matrix_power(Phi, j), rtol=1e-12, atol=1e-12)


@pytest.fixture(scope="module")
def parked_both():
    sc = Scenario(run=RunSettings(3600.0, 0.1, 60.0), noise=NOISE)
    return sc, cv.covariance(sc, SIG, method="expm"), cv.covariance(sc, SIG, method="rk4")


def test_parked_expm_and_moving_rk4_agree(parked_both):
    """Exact (expm, Van Loan) and RK4 (2 s samples; local error ~ (omega dt)^5 ~ 1e-15) on the
    same parked scenario: every source's variance of every column agrees to 1e-7 of the
    column's largest (the columns' own scale)."""
    _, a, b = parked_both
    assert a.method == "expm" and b.method == "rk4"
    assert a.sources == b.sources and len(a.sources) == 8 + 5
    for c in cv.COLUMNS:
        scale = np.max(a.total_variance(c))
        assert scale > 0
        for s in a.sources:
            np.testing.assert_allclose(b.variance[s][c], a.variance[s][c], rtol=0, atol=1e-7 * scale)
    np.testing.assert_allclose(b.sensitivity, a.sensitivity, rtol=0, atol=1e-8 * np.abs(a.sensitivity).max())


def test_budget_shares_add_up_to_one(parked_both):
    _, a, _ = parked_both
    for c in cv.COLUMNS:
        tot = sum(a.share(s, c) for s in a.sources)
        pos = a.total_variance(c) > 0
        np.testing.assert_allclose(tot[pos], 1.0, rtol=1e-12)
    cols = a.columns()
    np.testing.assert_allclose(cols["err_north_m.two_sigma"], 2 * cols["err_north_m.std"])
    assert set(a.budget_columns()) == {"t_s"} | {f"{c}.{s}" for c in cv.COLUMNS for s in a.sources}


def test_sensitivity_equals_linear_solver_response():
    """S e (the covariance's sensitivity) is the linear model's response to the factors e
    (solve_linear, the existing solver: expm parked, RK4 along the reference moving)."""
    rng = np.random.default_rng(3)
    e = rng.standard_normal(26) * SIG.packed()
    e[e == 0] = 0.0
    for sc in (Scenario(run=RunSettings(3600.0, 0.1, 60.0)), cruise_with_turns(duration=3600.0, out=60.0)):
        res = cv.covariance(sc, SIG)
        lin = L.solve_linear(sc.replace(errors=ErrorFactors.from_packed(e)))
        x = res.sensitivity @ e
        scale = np.abs(lin.x).max(axis=0)
        assert np.all(scale > 0)
        # 1e-6 of each state's range: the solvers' sample intervals differ (2 s vs 1 s)
        assert np.all(np.max(np.abs(x - lin.x), axis=0) <= 1e-6 * scale)


@pytest.mark.parametrize("stride", [1, 2])
def test_moving_kernel_matches_numpy_twin(stride):
    sc = cruise_with_turns(duration=600.0, out=20.0).replace(noise=NOISE)
    ref = L.reference_trajectory(sc, 2.0)
    refl = ref.left()
    Fr, Fl, Br, Bl = L.F(ref), L.F(refl), L.B(ref), L.B(refl)
    S0 = L.initial_matrix(ref.at(0))
    groups = cv.noise_groups(NOISE)
    nmax = max(g.nz for g in groups)
    ng = len(groups)
    rows, lams, qs = np.zeros((ng, 3), dtype=np.int64), np.zeros((ng, 3)), np.zeros((ng, 3))
    P0s = np.zeros((ng, nmax, nmax))
    for g, grp in enumerate(groups):
        na = len(grp.rows)
        rows[g, :na], lams[g, :na], qs[g, :na] = grp.rows, grp.lam, grp.q
        P0s[g, :grp.nz, :grp.nz] = grp.initial()
    every = 10 // stride
    n_out = (len(ref) - 1) // 10 + 1
    S_out = np.empty((n_out, 8, 26))
    P_out = np.empty((n_out, ng, 8, 8))
    h = 2.0 * stride
    cv.propagate_moving(Fr, Fl, Br, Bl, h, stride, S0, np.array([g.nz for g in groups]),
                        np.array([int(g.shaping) for g in groups]), np.array([len(g.rows) for g in groups]),
                        rows, lams, qs, P0s, every, S_out, P_out)
    S_np, P_np = cv.propagate_moving_numpy(Fr, Fl, Br, Bl, h, stride, S0, groups, every)
    assert S_np.shape == S_out.shape and P_np.shape == P_out.shape
    np.testing.assert_allclose(S_out, S_np, rtol=1e-10, atol=1e-12 * np.abs(S_np).max())
    for g in range(ng):
        np.testing.assert_allclose(P_out[:, g], P_np[:, g], rtol=1e-10, atol=1e-10 * np.abs(P_np[:, g]).max())


def test_covariance_grid():
    sc = Scenario(run=RunSettings(3600.0, 0.1, 60.0))
    assert cv.covariance_grid(sc) == (pytest.approx(10.0), 2)
    assert cv.covariance_grid(sc, 2.0) == (pytest.approx(2.0), 2)
    sc3 = Scenario(run=RunSettings(3600.0, 0.1, 0.3))
    assert cv.covariance_grid(sc3) == (pytest.approx(0.3), 1)
    gm = sc.replace(noise=NoiseSettings(gyro_bias_instability=(1e-8, 0, 0), gyro_correlation_time=(20.0, 1, 1)))
    assert cv.covariance_grid(gm)[0] == pytest.approx(2.0)  # a tenth of T


def test_variance_grows_as_the_models_say_at_the_start():
    """Short times, parked: a tilt gyro's noise through the Schuler loop alone (the Earth
    rate turns the axes by only U t ~ 4e-3 rad in 60 s): alpha_x = int cos(nu (t - s)) d(s) ds,
    so an ARW gives N^2 (t/2 + sin(2 nu t) / (4 nu)) and a (slow) Gauss-Markov drift
    sigma^2 sin^2(nu t) / nu^2."""
    N = math.radians(0.01) / 60
    s = 0.01 * DEG_H
    sc = Scenario(run=RunSettings(60.0, 0.1, 1.0),
                  noise=NoiseSettings(gyro_arw=(N, 0, 0), gyro_bias_instability=(s, 0, 0),
                                      gyro_correlation_time=(1e5, 1, 1)))
    r = cv.covariance(sc)
    ref0 = L.reference_initial(sc)
    nu = math.sqrt(ref0.a[2] * L._terms(ref0, ref0.E_true).iy)   # sqrt(g / R_eta)
    k = 1.0 / L.RAD2ARCMIN ** 2
    t = r.t_s[1:]
    # 1e-4: the Earth-rate and Gauss-Markov-decay terms (U t, t / T) enter at second order
    np.testing.assert_allclose(r.variance["gyro_arw"]["alpha_x_arcmin"][1:] * k,
                               N * N * (t / 2 + np.sin(2 * nu * t) / (4 * nu)), rtol=1e-4)
    np.testing.assert_allclose(r.variance["gyro_bias_instability"]["alpha_x_arcmin"][1:] * k,
                               s * s * np.sin(nu * t) ** 2 / nu ** 2, rtol=1e-3)


def test_api_and_cli(tmp_path, capsys):
    cfg = tmp_path / "sc.toml"
    cfg.write_text('[run]\nduration = "30 min"\noutput_interval = "60 s"\n'
                   '[noise]\ngyro_arw = "0.002 deg/h**0.5"\naccel_vrw = ["20 ug/Hz**0.5", "10 ug/Hz**0.5"]\n')
    sig = tmp_path / "sig.toml"
    sig.write_text('[errors]\ngyro_drift = ["0.01 deg/h", "0.01 deg/h", "0.03 deg/h"]\n')
    res = inslab.covariance(cfg)
    assert res.sources == ["gyro_arw", "accel_vrw"]
    with pytest.raises(SystemExit) as ex:
        main(["covariance", str(cfg), "--sigma-file", str(sig), "--out", str(tmp_path / "o")])
    assert ex.value.code == 0
    import csv

    with open(tmp_path / "o" / "covariance.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 31 and float(rows[-1]["err_north_m.two_sigma"]) > 0
    assert set(rows[0]) == {"t_s"} | {f"{c}.{k}" for c in cv.COLUMNS for k in ("std", "two_sigma")}
    with open(tmp_path / "o" / "budget.csv") as f:
        head = next(csv.reader(f))
    assert "err_north_m.gyro_drift" in head and "alpha_x_arcmin.gyro_arw" in head
    assert (tmp_path / "o" / "plots" / "envelopes.png").stat().st_size > 1000
    assert (tmp_path / "o" / "plots" / "budget.png").stat().st_size > 1000
    # nothing random: exit 2 with one message
    bare = tmp_path / "bare.toml"
    bare.write_text('[run]\nduration = "10 min"\n')
    with pytest.raises(SystemExit) as ex:
        main(["covariance", str(bare), "--out", str(tmp_path / "o2")])
    assert ex.value.code == 2
    assert "nothing random" in capsys.readouterr().err


def test_bad_noise_config_exits_2(tmp_path, capsys):
    cfg = tmp_path / "sc.toml"
    cfg.write_text('[noise]\ngyro_arw = "0.002 deg/h"\n')
    with pytest.raises(SystemExit) as ex:
        main(["covariance", str(cfg), "--out", str(tmp_path / "o")])
    assert ex.value.code == 2
    err = capsys.readouterr().err
    assert "noise.gyro_arw" in err and "angle random walk" in err
