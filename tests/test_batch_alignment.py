"""Batches of a scenario with an [alignment] table align every member first, as `inslab run` does
for one run: Monte Carlo and sweeps navigate from each member's own alignment end state."""
import numpy as np
import pytest

from inslab.alignment.closed_forms import gyrocompass_azimuth
from inslab.batch import monte_carlo, monte_carlo_members, run_members, sweep
from inslab.config import load_scenario
from inslab.errors import ErrorFactors, flat_index
from inslab.simulation import simulate

from conftest import ARCMIN, DEG_H, run_cli, write_file
from test_alignment_cli import CFG  # 10 min of navigation after normal_10 (20 min gyrocompassing)

DRIFT_Y = flat_index("gyro_drift", 1)

COLS = ("err_north_m", "err_east_m", "alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin")


@pytest.fixture(scope="module")
def sc(tmp_path_factory):
    return load_scenario(write_file(tmp_path_factory.mktemp("al"), CFG))


def test_sweep_member_equals_inslab_run_of_that_member(sc):
    """Member k of a sweep over the east-ish drift is the single aligned run with that drift:
    the same alignment and navigation code, so agreement to round-off (1e-9 arcmin, 1e-6 m)."""
    values = np.array([0.0, 0.02, -0.03]) * DEG_H
    b = sweep(sc, "gyro_drift", 1, values)
    for k, v in enumerate(values):
        e = sc.errors.packed()
        e[DRIFT_Y] = v
        one = simulate(sc.replace(errors=ErrorFactors.from_packed(e)))
        for c in COLS:
            tol = 1e-9 if c.endswith("arcmin") else 1e-6
            np.testing.assert_allclose(b.columns[c][k], one[c], rtol=0, atol=tol, err_msg=f"{c}, member {k}")


def test_members_start_from_the_gyrocompass_azimuth_of_their_own_drift(sc):
    """Each member's navigation starts at alpha_z = d_E / (U cos phi) + tg phi da_E / g of its own
    drawn drift (the closed form of gyrocompassing, independent of the simulation): within 0.3'
    (the loop's settling after 30 min; the drift's effect is 0.02 deg/h / (U cos 50) ~ 1.8')."""
    sigmas = ErrorFactors(gyro_drift=(0.02 * DEG_H, 0.02 * DEG_H, 0.0))
    b = monte_carlo(sc, sigmas, 16, seed=5)
    lat, track = sc.start.latitude, sc.start.track
    for k in range(16):
        e = ErrorFactors.from_packed(b.member_errors[k])
        want = gyrocompass_azimuth(lat, track, e.gyro_drift, e.accel_bias, 9.81)
        assert b.columns["alpha_z_arcmin"][k][0] == pytest.approx(want / ARCMIN, abs=0.3), k
    spread = np.ptp(b.columns["alpha_z_arcmin"][:, 0])
    assert spread > 1.0  # the members did align with their own drifts (a shared value would give 0)


def test_without_alignment_members_start_from_the_errors_table(sc):
    """The same Monte Carlo without [alignment] starts at the [errors] azimuth (0 here)."""
    plain = sc.replace(alignment=None)
    b = monte_carlo(plain, ErrorFactors(gyro_drift=(0.02 * DEG_H, 0.0, 0.0)), 4, seed=5)
    np.testing.assert_array_equal(b.columns["alpha_z_arcmin"][:, 0], 0.0)


def test_streamed_monte_carlo_equals_in_memory_with_alignment(sc):
    """The streamed run (inslab montecarlo's path) aligns too: its kept trajectories equal the
    in-memory batch's bit for bit."""
    sigmas = ErrorFactors(gyro_drift=(0.02 * DEG_H, 0.02 * DEG_H, 0.0))
    b = monte_carlo(sc, sigmas, 6, seed=9)
    r = run_members(sc, monte_carlo_members(sc, sigmas, 6, 9), keep=6, chunk=3)
    for c in ("err_north_m", "alpha_z_arcmin"):
        np.testing.assert_array_equal(r.columns[c], b.columns[c])


def test_montecarlo_cli_with_alignment(tmp_path, capsys):
    cfg = write_file(tmp_path, CFG)
    sig = write_file(tmp_path, '[errors]\ngyro_drift = ["0.02 deg/h", "0.02 deg/h", "0 deg/h"]\n', "s.toml")
    code, _, err = run_cli(["montecarlo", str(cfg), "--members", "8", "--sigma-file", str(sig), "--seed", "3",
                            "--out", str(tmp_path / "mc")], capsys)
    assert code == 0, err
    assert (tmp_path / "mc" / "stats.csv").exists()


class _SplittingInProcess:
    """An executor that splits like a cluster's (tasks of batch_columns) but runs them here."""

    numba_threads = None
    slots = 3
    description = "split, in-process"
    splits = True

    def map_unordered(self, fn, tasks):
        for args in reversed(list(tasks)):  # any order: the results are put back in member order
            yield fn(*args)


def test_split_batch_aligns_in_each_task(sc):
    """A batch split into tasks (the Dask path of run_batch: batch_columns on the workers)
    aligns each task's members: the same bits as the batch run whole."""
    sigmas = ErrorFactors(gyro_drift=(0.02 * DEG_H, 0.02 * DEG_H, 0.0), accel_bias=(1e-4, 1e-4))
    whole = monte_carlo(sc, sigmas, 7, seed=4)
    split = monte_carlo(sc, sigmas, 7, seed=4, executor=_SplittingInProcess())
    for c in COLS:
        np.testing.assert_array_equal(split.columns[c], whole.columns[c])
    assert np.ptp(whole.columns["alpha_z_arcmin"][:, 0]) > 0.5
