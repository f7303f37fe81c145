"""Issue 29, the last printed cells without an independent check.

1. The ``alignment`` study's contributions table, the accelerated mode's bias rows (east and
   north accelerometer bias, integrator-1 offsets; the mode does not settle fully, so they are
   1-5 % off the settled closed form b_E tg(phi)/g): each against a direct alignment run of
   :func:`inslab.alignment.run.align` on a scenario written here in units (mode
   "accelerated", only that input at the study's +2 sigma, HALF the study's step, the NumPy
   twin backend), whose heading H = track_input + alpha_z at the end is the contribution.
   The table is printed at 70 deg; the study's own function is also run at 30 deg (its
   latitude patched) against the same kind of hand run, since the response depends on phi.
2. The ``factors`` study's "heading at 24 h" column H = dchi + alpha_z of the factors whose
   24-h heading is set by a simple mechanism: the initial azimuth error (2) and the initial
   tilts (1), and with them 2b (track input: the heading starts 5' off), 3 (velocity), 4
   (position), 7 and 8 (biases), whose headings the same model gives. Independent value: the textbook linear phi-angle error equations of a parked
   platform INS in local-level ENU axes (Schuler loops through M and N, Coriolis 2U sin(phi),
   the Earth-rate coupling -Omega x phi, the position error's Earth-rate terms), written here
   and solved exactly by a matrix exponential at 55.75 N and 30 N. The platform's x axis is
   the trihedron's xi (track 0: north), y to its left (west): phi_N = alpha_x, phi_E = -alpha_y,
   and the heading error is phi_U. The bare closed form a cos(U t) of the azimuth is 0.09'
   off at 55.75 N (the Schuler terms the tilt of the Earth-rate coupling excites), so the whole
   linear model is needed.
   No closed form at the study's magnitudes: the drifts (5, 6), whose 24-h heading is the small
   difference of the computer's track error and the platform azimuth (for 6 at 55.75 N: -48.81'
   and +48.91', H = 0.109') and so is set by the second-order terms of those large angles: the
   linear model gives 0.223' for 6 (the direct model with the drift scaled down 100 times gives
   0.222'/100, so the model is right to first order) and 0.087' against 0.083' for 5; the
   integrator-2 offsets (9, not in the phi-angle model) and the cruise rows (10-13). Those stay
   checked against hand runs of the direct model (tests/test_studies_printed_more.py).
"""
import math

import numpy as np
import pytest
from scipy.linalg import expm

from inslab.alignment.run import align
from inslab.scenario import StartPoint
from inslab.studies import STUDIES

from _printed import ARCMIN, G_N, U_EARTH, meridian_radius, normal_gravity, normal_radius

pytestmark = pytest.mark.slow
CHI_DEG = 45.0            # the alignment study's track (its default scenario)
BIAS_ROWS = ("accel_bias[0]", "accel_bias[1]", "integrator1_offset[0]", "integrator1_offset[1]")


@pytest.fixture(scope="module")
def alignment(tmp_path_factory):
    return STUDIES["alignment"].run(None, tmp_path_factory.mktemp("alignment"), quick=True)


def _aligned_heading_arcmin(key, value_si, lat_deg, step_s):
    """H = track_input + alpha_z [arcmin] at the end of the accelerated mode, parked at
    ``lat_deg``, longitude 37.62 E, track 45 deg, with only ``key`` = ``value_si`` [m/s^2]."""
    name, comp = key[:-3], int(key[-2])
    vals = ["0 ug", "0 ug"]
    vals[comp] = f"{value_si / (1e-6 * G_N)!r} ug"
    sc = {"run": {"duration": "1 h", "step": "1 s", "output_interval": "10 s"},
          "start": {"latitude": f"{lat_deg} deg", "longitude": "37.62 deg", "track": f"{CHI_DEG} deg"},
          "motion": {"kind": "parked"}, "errors": {name: vals},
          "alignment": {"mode": "accelerated", "model": "exact", "step": f"{step_s} s", "output_interval": "10 s"}}
    return align(sc, backend="numpy").final["heading_arcmin"]


#: the table (RK4 step 0.2 s, numba kernel) against the twin at 0.1 s: RK4's error over the
#: loops' time constants (>= 5 s) is ~(h/T)^4 ~ 1e-6; measured: the twin at 0.2, 0.1, 0.05 s
#: agree to 5e-8 relative, the table and the twin to 1.1e-7 (70 and 30 deg) -> 1e-4
REL_STEP = 1e-4


def test_accelerated_bias_contributions_equal_direct_alignment_runs(alignment):
    t = alignment.tables["alignment_contributions"]
    row = {n: i for i, n in enumerate(t["input"])}
    s1 = alignment.data["sigma_1"]
    col = t["accelerated_arcmin"]
    g = normal_gravity(math.radians(70.0))
    for key in BIAS_ROWS:
        ref = _aligned_heading_arcmin(key, 2.0 * s1[key], 70.0, 0.1)
        assert col[row[key]] == pytest.approx(ref, rel=REL_STEP), key
        # and it is the partly settled gyrocompass: within 10 % of b_E tg(phi)/g (east part of
        # (x, y)); measured -0.7 % (x) and +6.1 % (y) at 70 deg
        e = math.sin(math.radians(CHI_DEG)) if key.endswith("[0]") else -math.cos(math.radians(CHI_DEG))
        settled = 2.0 * s1[key] * e * math.tan(math.radians(70.0)) / g / ARCMIN
        assert col[row[key]] == pytest.approx(settled, rel=0.1), key


def test_accelerated_bias_contributions_at_a_second_latitude(alignment, monkeypatch):
    """The study's own contributions function with its latitude set to 30 deg (the bias rows
    only, at the study's +2 sigma), against hand runs at 30 deg."""
    from inslab.earth import earth_model
    from inslab.errors import N_ERROR_PARAMS, flat_index
    from inslab.studies import alignment_budget as AB
    from inslab.studies._base import StudyResult

    s1 = alignment.data["sigma_1"]
    base = STUDIES["alignment"].default_scenario(True)
    ell = earth_model(base.earth.model, base.earth.radius)
    n = len(BIAS_ROWS)
    errs = np.zeros((n, N_ERROR_PARAMS))
    for m, key in enumerate(BIAS_ROWS):
        errs[m, flat_index(key[:-3], int(key[-2]))] = 2.0 * s1[key]
    monkeypatch.setattr(AB, "LIMIT_LAT", 30.0)
    out = AB._contributions(base, list(BIAS_ROWS), (errs, np.zeros((n, 3)), np.zeros(n), np.zeros((n, 3))), ell,
                            base.start.longitude, base.start.track, StudyResult("alignment"))
    for key in BIAS_ROWS:
        ref = _aligned_heading_arcmin(key, 2.0 * s1[key], 30.0, 0.1)
        assert out["accelerated"][key] == pytest.approx(ref, rel=REL_STEP), key
        # at 30 deg tg(phi) is 4.8 times smaller than at 70 deg: the response is not a constant
        assert abs(out["accelerated"][key]) < 0.5 * abs(alignment.tables["alignment_contributions"][
            "accelerated_arcmin"][alignment.tables["alignment_contributions"]["input"].index(key)]), key


def _phi_model_heading(lat, t, *, phi0=(0.0, 0.0, 0.0), dv0=(0.0, 0.0), dpos0=(0.0, 0.0), acc=(0.0, 0.0)):
    """phi_U(t) [rad] of the linear phi-angle equations of a parked platform INS (ENU axes),
    solved exactly: state (dlat, dlon, dv_E, dv_N, phi_E, phi_N, phi_U, 1).

    dlat' = dv_N / M,  dlon' = dv_E / (N cos(phi));
    dv_E' = -g phi_N + 2 U sin(phi) dv_N + a_E,  dv_N' = g phi_E - 2 U sin(phi) dv_E + a_N;
    phi' = -Omega x phi + (-dv_N / M, dv_E / N + ..., dv_E tg(phi) / N) + (0, -U sin(phi), U cos(phi)) dlat,
    Omega = U (0, cos(phi), sin(phi)); M, N, g of WGS-84 at phi [m, m/s^2]; a [m/s^2]."""
    M, N, g = meridian_radius(lat), normal_radius(lat), normal_gravity(lat)
    s, c = math.sin(lat), math.cos(lat)
    A = np.zeros((8, 8))
    A[0, 3] = 1.0 / M
    A[1, 2] = 1.0 / (N * c)
    A[2, 5], A[2, 3], A[2, 7] = -g, 2.0 * U_EARTH * s, acc[0]
    A[3, 4], A[3, 2], A[3, 7] = g, -2.0 * U_EARTH * s, acc[1]
    w = U_EARTH * np.array([0.0, c, s])
    A[4:7, 4:7] = -np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    A[4, 3] += -1.0 / M
    A[5, 2] += 1.0 / N
    A[6, 2] += math.tan(lat) / N
    A[5, 0] += -U_EARTH * s
    A[6, 0] += U_EARTH * c
    x0 = np.zeros(8)
    x0[0:2], x0[2:4], x0[4:7], x0[7] = dpos0, dv0, phi0, 1.0
    return float((expm(A * t) @ x0)[6])


UG = 1e-6 * G_N
#: the factors of the manual whose 24-h heading the linear phi-angle model gives, in the model's
#: ENU terms with the study's track 0 (x north, y west): alpha_x -> phi_N, alpha_y -> -phi_E,
#: alpha_z -> phi_U; the x, y components of a velocity or bias to N and -E
PHI_MODEL_FACTORS = {
    "1": dict(phi0=(-ARCMIN, ARCMIN, 0.0)),                       # tilt 1', 1'
    "2": dict(phi0=(0.0, 0.0, 5.0 * ARCMIN)),                     # azimuth 5'
    "2b": dict(phi0=(0.0, 0.0, 5.0 * ARCMIN)),                    # track input 5' (the heading starts 5' off)
    "3": dict(dv0=(-0.1, 0.1)),                                   # velocity 0.1 m/s, 0.1 m/s
    "4": dict(dpos0=(ARCMIN, ARCMIN)),                            # position 1', 1'
    "7": dict(acc=(-100.0 * UG, 100.0 * UG)),                     # accelerometer bias 100 ug
    "8": dict(acc=(-100.0 * UG, 100.0 * UG)),                     # integrator-1 offset 100 ug (the same input)
}


@pytest.fixture(scope="module")
def factors(tmp_path_factory):
    cache = {}

    def get(lat_deg):
        if lat_deg not in cache:
            sc = STUDIES["factors"].default_scenario(True)
            st = sc.start
            assert st.track == 0.0
            base = sc.replace(start=StartPoint(math.radians(lat_deg), st.longitude, st.track, st.altitude))
            cache[lat_deg] = STUDIES["factors"].run(base, tmp_path_factory.mktemp("factors"), quick=True)
        return cache[lat_deg]

    return get


@pytest.mark.parametrize("lat_deg", [55.75, 30.0])
def test_factor_heading_24h_against_the_linear_phi_angle_model(factors, lat_deg):
    """heading_24h_arcmin of factors 1, 2, 2b, 3, 4, 7, 8 = phi_U(24 h) of the phi-angle model.
    Tolerance 0.3 % + 1e-4': the model is first order in the angles (5' = 1.5e-3 rad: the
    second-order terms, measured by scaling the input down 100 times, are <= 0.13 % (2b at 30 N),
    the rest <= 0.08 %) and neglects the flattening in the Earth-rate terms."""
    res = factors(lat_deg)
    t = res.tables["factors_errors"]
    row = {n: i for i, n in enumerate(t["number"])}
    lat = math.radians(lat_deg)
    for number, kw in PHI_MODEL_FACTORS.items():
        ref = _phi_model_heading(lat, 24 * 3600.0, **kw) / ARCMIN
        got = t["heading_24h_arcmin"][row[number]]
        assert got == pytest.approx(ref, rel=3e-3, abs=1e-4), (lat_deg, number, got, ref)
