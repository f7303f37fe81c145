"""Issue 29: the alignment study's contribution table (the heading error at the end of each mode
from each input alone at +2 sigma, 70 deg) against the gyrocompass's closed forms written here.

At latitude phi the gyrocompass settles where the platform's east drift is balanced by the
Earth rate U cos(phi) seen through the heading error H, and where the east accelerometer's
bias is balanced by the tilt that the azimuth loop turns into heading (g / tg phi per radian):

* east drift eps_E:  H = eps_E / (U cos phi);   east bias b_E:  H = b_E tg(phi) / g;
* with the trihedron's xi at track chi from north (x along xi, y to its left), the east
  component of an (x, y) vector is sin(chi) x - cos(chi) y;
* a correction-loop gain error k on the torquing command U cos(phi) (cos chi, sin chi) of the
  horizontal axes is a drift k U cos(phi) (cos chi, sin chi): H_x = k_x sin chi cos chi,
  H_y = -k_y sin chi cos chi, whatever the mode (it turns with the platform);
* double gyrocompassing: the constant drifts and biases cancel, a turn error eps leaves eps/2,
  a change Delta of the east drift between the two positions leaves Delta_E / (2 U cos phi);
  the bias instability (sigma, T) changes over the time Delta t between the two estimates by
  2 sigma sqrt(2 (1 - exp(-Delta t / T))) at 2 sigma;
* the emergency mode keeps the stored heading: its initial azimuth error stays (2 x 1 deg);
* RSS: the root sum of squares of the column.
"""
import math

import numpy as np
import pytest

from inslab.alignment import MODES
from inslab.studies import STUDIES

from _printed import ARCMIN, DEG_H, U_EARTH, normal_gravity

pytestmark = pytest.mark.slow
LAT = math.radians(70.0)
CHI = math.radians(45.0)                   # the study's track (its default scenario)


@pytest.fixture(scope="module")
def alignment(tmp_path_factory):
    return STUDIES["alignment"].run(None, tmp_path_factory.mktemp("alignment"), quick=True)


def test_alignment_contributions_against_the_gyrocompass_closed_forms(alignment):
    res = alignment
    t = res.tables["alignment_contributions"]
    row = {n: i for i, n in enumerate(t["input"])}
    s1 = res.data["sigma_1"]                 # the budget's 1-sigma [SI] the table is made of
    assert STUDIES["alignment"].default_scenario(True).start.track == pytest.approx(CHI, abs=1e-12)
    se, ce = math.sin(CHI), math.cos(CHI)
    uc = U_EARTH * math.cos(LAT)
    g = normal_gravity(LAT)
    arc = ARCMIN
    for mode in ("normal_10", "normal_15"):
        col = t[mode + "_arcmin"]
        # the normal modes settle fully (their azimuth loops' time constants are short against the
        # stage): measured <= 0.03 % from the closed forms -> 0.5 %
        for key, e in (("gyro_drift[0]", se), ("gyro_drift[1]", -ce)):
            assert col[row[key]] == pytest.approx(2 * s1[key] * e / uc / arc, rel=0.005), (mode, key)
        for key, e in (("accel_bias[0]", se), ("accel_bias[1]", -ce), ("integrator1_offset[0]", se),
                       ("integrator1_offset[1]", -ce)):
            assert col[row[key]] == pytest.approx(2 * s1[key] * e * math.tan(LAT) / g / arc, rel=0.005), (mode, key)
    # the accelerated mode, not settled as fully (its biases' are 1-5 % off, not checked): the
    # drifts to 1 % (measured 0.07 %)
    for key, e in (("gyro_drift[0]", se), ("gyro_drift[1]", -ce)):
        assert t["accelerated_arcmin"][row[key]] == pytest.approx(2 * s1[key] * e / uc / arc, rel=0.01), key
    # the correction gain, in every gyrocompassing mode (measured <= 0.05 %) -> 1 %
    for mode in ("accelerated", "normal_10", "normal_15", "double_gyrocompassing"):
        col = t[mode + "_arcmin"]
        assert col[row["correction_gain[0]"]] == pytest.approx(2 * s1["correction_gain[0]"] * se * ce / arc,
                                                               rel=0.01), mode
        assert col[row["correction_gain[1]"]] == pytest.approx(-2 * s1["correction_gain[1]"] * se * ce / arc,
                                                               rel=0.01), mode
    # double gyrocompassing
    col = t["double_gyrocompassing_arcmin"]
    for key in ("gyro_drift[0]", "gyro_drift[1]", "accel_bias[0]", "accel_bias[1]", "integrator1_offset[0]",
                "integrator1_offset[1]"):
        # cancelled: what is left is the loops' residual settling, < 1e-3 of a normal mode's
        assert abs(col[row[key]]) < 1e-3 * abs(t["normal_15_arcmin"][row[key]]) + 1e-6, key
    assert col[row["turn_error"]] == pytest.approx(0.5 * 1.0, rel=1e-3)      # 2 sigma 1' -> 0.5'
    stages = MODES["double_gyrocompassing"].stages
    k = next(i for i, s in enumerate(stages) if s.turn_after)
    dt = sum(s.duration for s in stages[k + 1:])
    noise = res.data["noise"]
    sig, tau = noise["gyro_bias_instability_deg_h"] * DEG_H, noise["correlation_time_s"]
    dd = 2 * sig * math.sqrt(2 * (1 - math.exp(-dt / tau)))
    # measured 0.01 % -> 0.5 %
    assert col[row["drift_change[0]"]] == pytest.approx(dd * se / (2 * uc) / arc, rel=0.005)
    assert col[row["drift_change[1]"]] == pytest.approx(-dd * ce / (2 * uc) / arc, rel=0.005)
    # the emergency mode keeps its stored heading: the initial azimuth error 2 deg stays (1e-4)
    assert t["emergency_arcmin"][row["initial_azimuth"]] == pytest.approx(120.0, rel=1e-4)
    # RSS of every column, recomputed here
    for mode in MODES:
        col = np.asarray(t[mode + "_arcmin"])
        assert col[row["RSS"]] == pytest.approx(math.sqrt(float(np.sum(col[:row["RSS"]] ** 2))), rel=1e-12), mode
