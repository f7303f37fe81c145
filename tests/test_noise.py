"""Random sensor errors: the counter-based generator, the exact discretisation, the noise in
the direct kernels (against the NumPy twin), reproducibility, and the Allan deviation of long
simulated gyro outputs against the specified ARW, bias instability and RRW.

Statistical tests are seeded; their bounds are two-sided Bonferroni intervals of total level
ALPHA = 1e-5 (a correct implementation fails less than once in 10^5 runs).
"""
import math

import numpy as np
import pytest
from scipy import stats

from inslab import noise as nz
from inslab import simulation
from inslab.errors import ErrorFactors
from inslab.mechanization.numpy_twin import run_twin
from inslab.motion import plan_motion
from inslab.scenario import NoiseSettings, RunSettings, Scenario, StartPoint
from inslab.simulation import run_direct

from conftest import ARCMIN, DEG_H, UG

ALPHA = 1e-5

NOISE = NoiseSettings(
    gyro_arw=(0.01 * ARCMIN, 0.02 * ARCMIN, 0.005 * ARCMIN), gyro_bias_instability=(0.01 * DEG_H,) * 3,
    gyro_correlation_time=(30.0, 60.0, 90.0), gyro_rrw=(1e-9, 2e-9, 1e-9), accel_vrw=(1e-3, 2e-3),
    accel_bias_instability=(1e-3, 5e-4), accel_correlation_time=(100.0, 200.0), seed=5,
)


def _z(m):
    """Two-sided normal quantile of level ALPHA / m."""
    return stats.norm.isf(ALPHA / (2 * m))


# -- the generator ----------------------------------------------------------------------------
def test_log_polynomial_against_numpy_log1p():
    """The kernels' ln(1 + x) = x - x^2/2 + x^3 P(x) with the float32 coefficients of
    noise._LOGP, evaluated in float64 on a fine grid of [1/sqrt 2 - 1, sqrt 2 - 1]: within
    6e-8 of numpy.log1p (the fit's error; float32 rounding of the argument is ~6e-8 too), and
    the bound is tight enough to fail with a coefficient perturbed in its 4th digit."""
    x = np.linspace(math.sqrt(0.5) - 1.0, math.sqrt(2.0) - 1.0, 200001)

    def err(coefs):
        return np.max(np.abs(x - x * x / 2 + x ** 3 * np.polyval(np.float32(coefs).astype(float), x) - np.log1p(x)))

    assert err(nz._LOGP) < 6e-8
    bad = list(nz._LOGP)
    bad[-3] *= 1.001
    assert err(bad) > 6e-8


def test_radius_conversion_is_the_unsigned_one_and_within_the_definitions_error():
    """The kernels' float32 radius^2 -2 ln u, u = (hi + 0.5) 2^-32 (noise._radius2_32), takes
    1 - u from ~hi converted as a signed int32 (one AVX2 instruction) where it is used (u >=
    1/sqrt 2, so ~hi < 2^31): the same bits as the unsigned conversion of the version before,
    written out here with np.float32 of the unsigned value, on every hi of the 2^21 around
    the switch to that branch, the 2^20 smallest and largest, and 2^22 random ones; and within
    4e-7 relative of the float64 definition (np.log) on all of them. A signed conversion of hi
    itself (wrong above 2^31) fails both."""
    from numba import njit
    from inslab.noise import generator as g

    @njit(cache=False)
    def unsigned_version(hi, out):
        for n in range(hi.shape[0]):   # noise._radius2_32 of the version before, verbatim
            h = hi[n]
            f = g._fma32(np.float32(h), g._U32_SCALE, g._U32_HALF)
            b = np.uint32(g._f32_bits(f) + g._LOG_OFFSET32)
            e = np.int32(np.int32(b >> g._S23_32) - g._BIAS32)
            x = g._bits_f32(np.uint32((b & g._MANTISSA32) + g._SQRTH_BITS32)) - g._ONE32
            v = g._fma32(np.float32(np.uint32(h ^ g._ALL32)), g._U32_SCALE, g._U32_HALF)
            x = -v if e == 0 else x
            z = x * x
            p = g._fma32(g._fma32(g._fma32(g._fma32(g._fma32(g._fma32(g._LR0, x, g._LR1), x, g._LR2), x, g._LR3),
                                           x, g._LR4), x, g._LR5), x, g._LR6)
            out[n] = g._fma32(np.float32(e), g._M2LN2_32, g._fma32(x * z, p, g._fma32(g._MTWO32, x, z)))

    @njit(cache=False)
    def kernel(hi, out):
        for n in range(hi.shape[0]):
            out[n] = g._radius2_32(hi[n])

    switch = int(2.0 ** 32 / math.sqrt(2.0))
    hi = np.concatenate([np.arange(switch - 2 ** 20, switch + 2 ** 20), np.arange(2 ** 20),
                         np.arange(2 ** 32 - 2 ** 20, 2 ** 32),
                         np.random.default_rng(8).integers(0, 2 ** 32, 2 ** 22)]).astype(np.uint32)
    got, old = np.empty(hi.size, np.float32), np.empty(hi.size, np.float32)
    kernel(hi, got)
    unsigned_version(hi, old)
    np.testing.assert_array_equal(got.view(np.uint32), old.view(np.uint32))
    # radius^2 within 4e-7 relative (measured 3.6e-7: float32 roundings of the polynomial's
    # steps; the radius then within 2e-7 plus its square root's 6e-8, inside the 3e-7 of
    # test_kernel_generator_equals_numpy_implementation's bound)
    ref = -2.0 * np.log((hi.astype(np.float64) + 0.5) * 2.0 ** -32)
    assert np.max(np.abs(got / ref - 1.0)) < 4e-7


def test_kernel_generator_equals_numpy_implementation():
    keys = nz.member_keys(7, 2)
    steps = np.arange(100_000, dtype=np.int64) * 7919 % 1000003
    ch = np.arange(100_000) % nz.N_CHANNELS
    out = np.empty(100_000)
    nz.normals_at(keys[1, 0], keys[1, 1], steps, ch, out)
    ref = nz.normals_numpy(int(keys[1, 0]), int(keys[1, 1]), steps, ch)
    # the kernels' float32 polynomials for ln, cos, sin (noise._radius2_32, _cos_sin32)
    # against NumPy's float64 library functions on the same 64 hash bits: the radius
    # r <= 6.8 has a relative error < 3e-7 (ln: Cephes' single-precision polynomial, the
    # square root and products rounded to float32), cos and sin an absolute error < 2e-7,
    # so |delta| < 6.8 * 5e-7 = 3.4e-6 (measured: 6.5e-7)
    np.testing.assert_allclose(out, ref, rtol=0, atol=3.4e-6)
    # a wrong transform (e.g. the pair's normals swapped) is far outside that bound
    assert np.max(np.abs(out[::2] - ref[1::2])) > 1.0


def test_normals_are_standard_normal_and_uncorrelated():
    key = nz.member_keys(11, 1)[0]
    n = 200_000
    steps = np.repeat(np.arange(n // 4), 4)
    ch = np.tile([0, 1, 2, 9], n // 4)   # both members of a pair (0, 1) and other pairs
    w = nz.normals_numpy(int(key[0]), int(key[1]), steps, ch).reshape(-1, 4)
    m = 4 + 4 + 6 + 3   # comparisons: means, variances, cross-correlations, lag-1 correlations
    z = _z(m)
    N = w.shape[0]
    assert np.all(np.abs(w.mean(0)) < z / math.sqrt(N))
    assert np.all(np.abs(w.var(0) - 1.0) < z * math.sqrt(2.0 / N))
    c = np.corrcoef(w.T)
    assert np.all(np.abs(c[np.triu_indices(4, 1)]) < z / math.sqrt(N))
    for i in range(3):
        assert abs(np.corrcoef(w[:-1, i], w[1:, i])[0, 1]) < z / math.sqrt(N)
    # the distribution is normal (Kolmogorov-Smirnov on one channel), and members differ
    assert stats.kstest(w[:, 0], "norm").pvalue > ALPHA
    other = nz.member_keys(11, 2)[1]
    w2 = nz.normals_numpy(int(other[0]), int(other[1]), steps[::4], np.zeros(N, dtype=int))
    assert abs(np.corrcoef(w[:, 0], w2)[0, 1]) < z / math.sqrt(N)


def test_kernel_normals_are_standard_normal_and_independent():
    """The kernels' normals (float32 Box-Muller, what the simulations use), 2^21 draws of one
    member over steps x channels plus a second member: Kolmogorov-Smirnov; the first four
    moments against their sampling laws; the frequency beyond 4 sigma (binomial); no
    correlation between adjacent steps, adjacent channels (the two of a pair and across
    pairs) and members. Two-sided bounds of total level ALPHA (Bonferroni)."""
    keys = nz.member_keys(2024, 2)
    nc = nz.N_STEP_CHANNELS
    n_steps = 2 ** 21 // nc
    ch = np.arange(nc)   # every per-step channel once: 2^21 distinct draws
    steps = np.repeat(np.arange(n_steps), nc)
    chs = np.tile(ch, n_steps)
    w = nz.normals_kernel(int(keys[0, 0]), int(keys[0, 1]), steps, chs)
    N = w.size
    tests = 1 + 4 + 1 + 3
    z = _z(tests)
    assert stats.kstest(w, "norm").pvalue > ALPHA / tests
    # moments: E w = 0 (sd 1), E w^2 = 1 (sd sqrt 2), E w^3 = 0 (sd sqrt 15), E w^4 = 3 (sd sqrt 96)
    for k, mean, sd in ((1, 0.0, 1.0), (2, 1.0, math.sqrt(2.0)), (3, 0.0, math.sqrt(15.0)), (4, 3.0, math.sqrt(96.0))):
        assert abs(np.mean(w ** k) - mean) < z * sd / math.sqrt(N), k
    # tails: P(|w| > 4) = 6.334e-5 (the radius reaches 6.76, so the tail is drawn)
    p4 = 2.0 * stats.norm.sf(4.0)
    count = int(np.sum(np.abs(w) > 4.0))
    assert stats.binomtest(count, N, p4).pvalue > ALPHA / tests, count
    assert np.max(np.abs(w)) > 4.5
    m = w.reshape(n_steps, nc)
    r_steps = np.corrcoef(m[:-1].ravel(), m[1:].ravel())[0, 1]        # step k vs k + 1
    r_chan = np.corrcoef(m[:, :-1].ravel(), m[:, 1:].ravel())[0, 1]   # channel c vs c + 1
    w2 = nz.normals_kernel(int(keys[1, 0]), int(keys[1, 1]), steps, chs)
    r_mem = np.corrcoef(w, w2)[0, 1]                                  # member 0 vs 1
    for r in (r_steps, r_chan, r_mem):
        assert abs(r) < z / math.sqrt((nc - 1) * n_steps), (r_steps, r_chan, r_mem)   # the smallest sample


#: noise sets that switch the blocked kernel's groups (noise.groups_on) on and off: gyro
#: ARW + bias instability without the rate random walk, the rate random walk alone, the
#: accelerometers alone (a pair range that does not start at pair 0)
GROUP_SETS = {
    "arw_bias_instability": NoiseSettings(gyro_arw=NOISE.gyro_arw, gyro_bias_instability=NOISE.gyro_bias_instability,
                                          gyro_correlation_time=NOISE.gyro_correlation_time, seed=NOISE.seed),
    "rrw": NoiseSettings(gyro_rrw=NOISE.gyro_rrw, seed=NOISE.seed),
    "accel": NoiseSettings(accel_vrw=NOISE.accel_vrw, accel_bias_instability=NOISE.accel_bias_instability,
                           accel_correlation_time=NOISE.accel_correlation_time, seed=NOISE.seed),
}


def test_block_draws_equal_the_scalar_normals_from_any_first_step():
    """noise.block_setup/block_fill (the blocked kernel's draws of BLOCK_STEPS steps for 8
    members at once) give the normals of noise.normal for every member, step and channel, bit
    for bit, whatever step a chunk starts at (its states are formed from the step), at the
    place block_terms reads; the pairs outside the drawn range stay zero."""
    B = 8
    keys = nz.member_keys(77, B)
    kk = np.concatenate([keys[:, 0], keys[:, 1]])
    L = nz.BLOCK_STEPS * B
    for noise, drawn in ((NOISE, range(4)), (GROUP_SETS["accel"], range(1, 3))):
        p = nz.pack(noise, 0.1)
        p0, npr = nz.pair_range(p)
        assert (p0, npr) == (drawn[0], len(drawn))
        for k_start in (0, 5, 123456):
            Z, D, hi, lo, WA, WB = nz.block_work(npr, B)
            assert Z.size == nz.BLOCK_STEPS * npr * B and WA.size == nz.W_PAIRS * L
            nz.block_setup(kk, B, p0, npr, k_start, Z, D)
            for fill in range(2 if k_start else 3):   # consecutive fills continue the stream
                nz.block_fill(Z, D, hi, lo, WA, WB, p0, B)
                k = k_start + fill * nz.BLOCK_STEPS
                for c in range(nz.N_STEP_CHANNELS):
                    got = (WB if c % 2 else WA)[c // 2 * L:c // 2 * L + L].reshape(nz.BLOCK_STEPS, B)
                    if c // 2 not in drawn:
                        assert not got.any()
                        continue
                    for j in range(B):
                        ref = nz.normals_kernel(int(keys[j, 0]), int(keys[j, 1]), k + np.arange(nz.BLOCK_STEPS),
                                                np.full(nz.BLOCK_STEPS, c))
                        np.testing.assert_array_equal(got[:, j].astype(float), ref)


@pytest.mark.parametrize("k_start", [0, 29, nz.ALIGNMENT_STEP0 + 7])
def test_block_fill_of_every_pair_range_equals_the_scalar_normals(k_start):
    """Every contiguous range of channel pairs that block_setup/block_fill can be asked to draw
    (first pair 0-3, 1-4 pairs: the 802M set draws pairs 0-1, every sensor's white noise and
    bias instability 0-2, every channel 0-3, the accelerometers alone 1-2, the rate random
    walk alone 2-3), from a step on and off the 16-step grid and in the alignment's range of
    the stream: each drawn channel of two consecutive fills equals noise.normal (the scalar
    definition's kernel evaluation, what step_terms and the member kernels use) bit for bit,
    for every member of the block, and the pairs outside the range stay exactly zero."""
    B = 8
    keys = nz.member_keys(2026, B)
    kk = np.concatenate([keys[:, 0], keys[:, 1]])
    L = nz.BLOCK_STEPS * B
    steps = np.arange(2 * nz.BLOCK_STEPS)
    ref = {(j, c): nz.normals_kernel(int(keys[j, 0]), int(keys[j, 1]), k_start + steps, np.full(steps.size, c))
           for j in range(B) for c in range(nz.N_STEP_CHANNELS)}
    for p0 in range(nz.W_PAIRS):
        for npr in range(1, nz.W_PAIRS - p0 + 1):
            Z, D, hi, lo, WA, WB = nz.block_work(npr, B)
            nz.block_setup(kk, B, p0, npr, k_start, Z, D)
            for fill in range(2):
                nz.block_fill(Z, D, hi, lo, WA, WB, p0, B)
                s = slice(fill * nz.BLOCK_STEPS, (fill + 1) * nz.BLOCK_STEPS)
                for c in range(nz.N_STEP_CHANNELS):
                    got = (WB if c % 2 else WA)[c // 2 * L:c // 2 * L + L].reshape(nz.BLOCK_STEPS, B)
                    if not p0 <= c // 2 < p0 + npr:
                        assert not got.any(), (p0, npr, c)
                        continue
                    for j in range(B):
                        np.testing.assert_array_equal(got[:, j].astype(float), ref[j, c][s], err_msg=f"{p0, npr, c, j}")


@pytest.mark.parametrize("group", [None] + list(GROUP_SETS))
def test_block_terms_equal_the_member_step_terms(group):
    """noise.block_terms (a fill's noise terms and states for a block of 8 members, written as
    constant + term where the blocked kernel reads its drift and bias) equals the constant
    plus noise.step_terms member by member and step by step, bit for bit, over consecutive
    fills and a last fill of fewer steps (the end of a chunk), and returns the state after
    the fill's last step."""
    noise = NOISE if group is None else GROUP_SETS[group]
    B, NB = 8, nz.BLOCK_STEPS
    p = nz.pack(noise, 0.1)
    p0, npr = nz.pair_range(p)
    gyro, rrw, accel = nz.groups_on(p)
    keys = nz.member_keys(5, B)
    kk = np.concatenate([keys[:, 0], keys[:, 1]])
    states = np.empty((B, nz.N_STATE))
    nz.init_states(p, keys, states)
    Z, D, hi, lo, WA, WB = nz.block_work(npr, B)
    # rows of the buffer: the states, the constants, the gyro drifts, the accelerometer biases
    r_s = 3
    r_c = r_s + nz.N_STATE * nz.STATE_ROWS
    r_d = r_c + 5 * NB + 2
    r_b = r_d + 3 * NB + 1
    xb = np.zeros((r_b + 2 * NB + 2) * B)
    for k in range(nz.N_STATE):
        xb[(r_s + k * nz.STATE_ROWS) * B:(r_s + k * nz.STATE_ROWS) * B + B] = states[:, k]
    const = np.random.default_rng(3).normal(0.0, 1e-7, (5, B))
    rep = np.repeat(const[:, None, :], NB, axis=1)
    xb[r_c * B:(r_c + 5 * NB) * B] = rep.ravel()
    # as in the kernel, the drift and bias rows start at the constants (a group that is off
    # leaves them so)
    xb[r_d * B:(r_d + 3 * NB) * B] = rep[:3].ravel()
    xb[r_b * B:(r_b + 2 * NB) * B] = rep[3:].ravel()
    untouched = np.ones(xb.size, dtype=bool)
    untouched[r_s * B:(r_c + 5 * NB) * B] = False
    untouched[r_d * B:(r_d + 3 * NB) * B] = False
    untouched[r_b * B:(r_b + 2 * NB) * B] = False
    k0 = 40
    nz.block_setup(kk, B, p0, npr, k0, Z, D)
    ref_states = states.copy()
    out, w = np.empty(5), np.zeros(nz.N_STEP_CHANNELS)
    k = k0
    for ns in (NB, NB, 5):
        nz.block_fill(Z, D, hi, lo, WA, WB, p0, B)
        nz.block_terms(p, WA, WB, xb, B, ns, r_s, r_c, r_d, r_b, gyro, rrw, accel)
        got = np.concatenate([xb[r_d * B:(r_d + 3 * NB) * B], xb[r_b * B:(r_b + 2 * NB) * B]]).reshape(5, NB, B)
        for s in range(ns):
            for j in range(B):
                nz.step_terms(p, keys[j, 0], keys[j, 1], k + s, ref_states[j], out, w)
                np.testing.assert_array_equal(got[:, s, j], const[:, j] + out)
        k += ns
        st = xb[r_s * B:(r_s + nz.N_STATE * nz.STATE_ROWS) * B].reshape(nz.N_STATE, nz.STATE_ROWS, B)[:, 0]
        np.testing.assert_array_equal(st, ref_states.T)
    assert not xb[untouched].any()   # nothing outside its rows
    assert np.abs(got[:, :5] - const[:, None, :]).max() > 0


def test_member_keys_follow_the_per_member_seed_sequence():
    keys = nz.member_keys(42, 5)
    again = nz.member_keys(42, 3, first=2)
    np.testing.assert_array_equal(keys[2:], again)
    ss = np.random.SeedSequence(42, spawn_key=(3, nz.NOISE_SPAWN_TAG))
    np.testing.assert_array_equal(keys[3], ss.generate_state(2, np.uint64))
    assert len({tuple(k) for k in keys}) == 5


# -- the discretisation ---------------------------------------------------------------------
def test_sequence_numpy_equals_kernel_step_function():
    key = nz.member_keys(3, 1)[0]
    a = nz.sequence(NOISE, 0.1, key, 20_000, normals=nz.normals_kernel)
    b = nz.sequence_kernel(NOISE, 0.1, key, 20_000)
    scale = np.abs(a).max(axis=0)
    assert np.all(scale > 0)
    assert np.all(np.max(np.abs(a - b), axis=0) <= 1e-12 * scale)  # two evaluation orders
    # on the float64 normals of the definition: each normal differs by < 3.4e-6
    # (test_kernel_generator_equals_numpy_implementation), i.e. < 1e-6 of the largest of
    # ~1e5 normals; the Gauss-Markov and random-walk sums add such differences of random sign
    # like their normals, so relative to the term's scale they stay ~1e-6 (measured 1.3e-7);
    # bound 1e-5 of the scale, far below a wrong discretisation (a coefficient off by 1e-3)
    c = nz.sequence(NOISE, 0.1, key, 20_000)
    assert np.all(np.max(np.abs(c - b), axis=0) <= 1e-5 * scale)


def test_discrete_statistics_are_exact_at_the_step():
    """Across many members at one step: GM variance sigma^2 (stationary from the start),
    lag correlation exp(-tau/T); RRW variance K^2 k tau; ARW per-step variance N^2 / tau."""
    tau, T, s = 0.5, 20.0, 2.0e-7
    K, N = 3e-9, 1e-6
    ns = NoiseSettings(gyro_arw=(N, 0, 0), gyro_bias_instability=(0, s, 0), gyro_correlation_time=(1, T, 1),
                       gyro_rrw=(0, 0, K))
    members, n = 20_000, 200
    keys = nz.member_keys(5, members)
    seqs = np.stack([nz.sequence_kernel(ns, tau, k, n) for k in keys])  # (members, n, 5)
    k1, k2 = 50, 90
    checks = [
        (seqs[:, k1, 0].var(), N * N / tau),
        (seqs[:, 0, 1].var(), s * s),
        (seqs[:, k2, 1].var(), s * s),
        (seqs[:, k2, 2].var(), K * K * k2 * tau),
    ]
    z = _z(len(checks) + 1)
    for v, expect in checks:
        assert abs(v / expect - 1.0) < z * math.sqrt(2.0 / members)
    r = np.corrcoef(seqs[:, k1, 1], seqs[:, k2, 1])[0, 1]
    rho = math.exp(-(k2 - k1) * tau / T)
    assert abs(np.arctanh(r) - np.arctanh(rho)) < z / math.sqrt(members - 3)  # Fisher z


ARW_802M = math.radians(0.002) / 60.0   # 0.002 deg/h^0.5 [rad/s^0.5]
BI_802M = math.radians(0.005) / 3600.0  # 0.005 deg/h [rad/s]


@pytest.mark.parametrize("white,sigma", [(ARW_802M, BI_802M), (BI_802M * math.sqrt(0.1), BI_802M), (1e-12, BI_802M),
                                         (0.0, BI_802M), (ARW_802M, 0.0), (0.0, 0.0), (20 * UG, 20 * UG)])
@pytest.mark.parametrize("T,tau", [(1800.0, 0.1), (1800.0, 0.01), (1e-3, 0.1), (1e12, 0.1), (1e300, 0.1),
                                   (math.inf, 0.1)])
def test_innovations_form_has_exactly_the_autocovariance_of_white_plus_gauss_markov(white, sigma, T, tau):
    """noise.innovations: the recursion d_k = x_k + s e_k, x_(k+1) = phi x_k + g e_k, x_0 ~
    N(0, v^2) has, computed exactly (Var x_k = phi^(2k) v^2 + g^2 (1 - phi^(2k)) / (1 - phi^2),
    Cov(d_k, d_(k+m)) = phi^m Var x_k + phi^(m-1) g s), the autocovariance of white noise of
    variance a^2 = N^2 / tau plus a stationary Gauss-Markov sequence, a^2 delta_m + sigma^2
    phi^m, at every step k (so, being Gaussian, the same law), to 1e-12 relative: for white
    noise far above, equal to, far below and without the Gauss-Markov part, neither, and
    correlation times of 1800 s, far below the step and far above it (to 1e300 s, where
    1 - phi^2 is 2e-301, and infinite: a constant bias)."""
    phi, sd, g, v = nz.innovations(white, sigma, T, tau)
    assert phi == math.exp(-tau / T)
    a2 = white * white / tau
    r = -math.expm1(-2.0 * tau / T)          # 1 - phi^2
    for k in (0, 3, 1000):
        fk = -math.expm1(-2.0 * k * tau / T)  # 1 - phi^(2k)
        var_x = (1.0 - fk) * v * v + (g * g * (fk / r) if r > 0.0 else 0.0)
        for m in (0, 1, 7):
            cov = var_x + sd * sd if m == 0 else phi ** m * var_x + phi ** (m - 1) * g * sd
            theory = (a2 if m == 0 else 0.0) + sigma * sigma * phi ** m
            assert cov == pytest.approx(theory, rel=1e-12, abs=0.0), (k, m)


def test_innovations_form_solves_the_riccati_equation_and_its_limits():
    """P = s^2 - a^2 is the positive root of the prediction Riccati equation P = phi^2 P a^2 /
    (P + a^2) + q^2 (residual at round-off); without white noise the recursion is the AR(1)
    itself (s = q, g = phi q, v = phi sigma); without the Gauss-Markov part white noise alone
    (g = v = 0, s = a); with neither all zero."""
    tau, T = 0.1, 1800.0
    phi = math.exp(-tau / T)
    for white, sigma in ((ARW_802M, BI_802M), (BI_802M * math.sqrt(tau), BI_802M), (1e-12, BI_802M)):
        f, sd, g, v = nz.innovations(white, sigma, T, tau)
        a2, q2 = white ** 2 / tau, sigma ** 2 * (1 - phi ** 2)
        P = sd * sd - a2   # loses log10(a^2 / P) digits (up to ~5 here): bounds of 1e-9
        assert P > 0
        assert abs(phi ** 2 * P * a2 / (P + a2) + q2 - P) < 1e-9 * P
        assert g == pytest.approx(phi * P / sd, rel=1e-9, abs=0.0)
        assert v * v == pytest.approx(sigma ** 2 - P, rel=1e-9, abs=0.0)
    q = BI_802M * math.sqrt(-math.expm1(-2 * tau / T))
    assert nz.innovations(0.0, BI_802M, T, tau)[1:] == pytest.approx((q, phi * q, phi * BI_802M), rel=1e-12, abs=0.0)
    assert nz.innovations(ARW_802M, 0.0, T, tau)[1:] == (ARW_802M / math.sqrt(tau), 0.0, 0.0)
    assert nz.innovations(0.0, 0.0, T, tau)[1:] == (0.0, 0.0, 0.0)


def test_innovations_form_has_the_law_of_white_plus_gauss_markov_plus_random_walk():
    """The kernels draw white noise + Gauss-Markov of one axis as one innovations sequence
    (noise.innovations): across 20000 members its covariances are those of the sum of the
    separate exact processes, Var d_k = N^2 / tau + sigma^2 (+ K^2 k tau with a rate random
    walk), Cov(d_k, d_m) = sigma^2 exp(-|k - m| tau / T) (+ K^2 min(k, m) tau), from the first
    step on (the predictor starts in its stationary law), at lags 1 and 40; the white and the
    Gauss-Markov parts of comparable size, so that a wrong gain or start shows. Gyro axis 0
    without, axis 1 with the random walk, axis 2 with a correlation time of two steps (where
    the predictor's gain decides the lag-1 covariance), accelerometer axis 0."""
    tau, T, s = 0.5, 20.0, 2.0e-7
    N, K = s * math.sqrt(tau), 3e-8   # the random walk's variance at step 60 about 30 % of the rest
    sa, Ta, Na = 30 * UG, 10.0, 30 * UG * math.sqrt(tau) * 0.7
    ns = NoiseSettings(gyro_arw=(N, N, N), gyro_bias_instability=(s, s, s), gyro_correlation_time=(T, T, 2 * tau),
                       gyro_rrw=(0, K, 0), accel_vrw=(Na, 0), accel_bias_instability=(sa, 0),
                       accel_correlation_time=(Ta, 1))
    members, n = 20_000, 100
    keys = nz.member_keys(8, members)
    seqs = np.stack([nz.sequence_kernel(ns, tau, k, n) for k in keys])  # (members, n, 5)

    def cov_theory(col, k, m):
        if col == 3:
            return (Na * Na / tau if k == m else 0.0) + sa * sa * math.exp(-abs(k - m) * tau / Ta)
        c = (N * N / tau if k == m else 0.0) + s * s * math.exp(-abs(k - m) * tau / (T if col < 2 else 2 * tau))
        return c + (K * K * min(k, m) * tau if col == 1 else 0.0)

    pairs = [(k, m) for k in (0, 60) for m in (k, k + 1, k + 39)]
    z = _z(4 * len(pairs))
    for col in (0, 1, 2, 3):
        for k, m in pairs:
            x, y = seqs[:, k, col], seqs[:, m, col]
            c = np.mean(x * y)   # zero-mean processes
            vx, vy, c0 = cov_theory(col, k, k), cov_theory(col, m, m), cov_theory(col, k, m)
            sd = math.sqrt((vx * vy + c0 * c0) / members)   # the sampling sd of a product moment
            assert abs(c - c0) < z * sd, (col, k, m, c / c0)


# -- the direct kernels -----------------------------------------------------------------------
def _scenario(integrator, noise=NOISE, errors=ErrorFactors(gyro_drift=(0.01 * DEG_H, 0, 0.02 * DEG_H),
                                                           accel_bias=(50 * UG, -30 * UG))):
    from test_kernel_vs_numpy import LEGS

    return Scenario(run=RunSettings(200.0, 0.1, 5.0, integrator),
                    start=StartPoint(math.radians(60.0), math.radians(30.0), math.radians(20.0), 500.0),
                    motion=LEGS, errors=errors, noise=noise)


@pytest.mark.parametrize("integrator,group", [("rectangle", None), ("heun", None), ("rk4", None)]
                         + [("rectangle", g) for g in GROUP_SETS])
def test_kernel_with_noise_matches_numpy_twin(integrator, group):
    """The kernels and the NumPy twin given the same noise sequence agree to round-off
    (tolerances as in tests/test_kernel_vs_numpy.py); the noise moves the state. Every
    channel on, and (blocked rectangle kernel) each group of channels alone."""
    noise = NOISE if group is None else GROUP_SETS[group]
    sc = _scenario(integrator, noise=noise)
    k = run_direct(sc)
    key = nz.member_keys(noise.seed, 1)[0]
    seq = nz.sequence(noise, 0.1, key, 2000, normals=nz.normals_kernel)
    n = run_twin(sc, plan_motion(sc).as_dict(), noise_terms=seq)
    r = k.members[0]
    np.testing.assert_allclose(r[:, :6], n.real[:, :6], atol=1e-11, rtol=0)
    np.testing.assert_allclose(r[:, 6:8], n.real[:, 6:8], atol=1e-8, rtol=0)
    np.testing.assert_allclose(r[:, 8:11], n.real[:, 8:11], atol=1e-12, rtol=0)
    quiet = run_direct(sc.replace(noise=NoiseSettings())).members[0]
    moved = r - quiet
    if group in (None, "arw_bias_instability", "rrw"):   # the gyros move the platform angles
        assert np.max(np.abs(moved[:, 8:11])) > (1e-6 if group != "rrw" else 1e-9)
    else:   # the accelerometers move the velocity
        assert np.max(np.abs(moved[:, 6:8])) > 1e-5


def _assert_same_up_to_truth_chunking(x, y):
    """States equal up to the round-off of where the truth's coarse steps end: a truth step
    never spans a kernel chunk (inslab._kernels.twin), so another time chunking moves the
    truth's interpolation by round-off, with or without noise (measured: 1e-16 in the
    cosines, 2e-12 m/s, 4e-17 rad). The bounds are 100x that, and far below what a noise
    term drawn at a wrong step index or a lost noise state would cause (the noise moves the
    platform angles by > 1e-6 rad: test_kernel_with_noise_matches_numpy_twin)."""
    np.testing.assert_allclose(x[..., :6], y[..., :6], atol=1e-14, rtol=0)
    np.testing.assert_allclose(x[..., 6:8], y[..., 6:8], atol=2e-10, rtol=0)
    np.testing.assert_allclose(x[..., 8:11], y[..., 8:11], atol=4e-15, rtol=0)


def test_member_noise_independent_of_chunks_threads_and_order(monkeypatch):
    sc = _scenario("rectangle")
    errs = np.repeat(sc.errors.packed()[None, :], 11, axis=0)
    keys = nz.member_keys(9, 11)
    a = run_direct(sc, errs, noise_keys=keys).members
    # the members' order, the threads and the batch's other members: the same bits
    order = np.arange(11)[::-1]
    b = run_direct(sc, errs[order], noise_keys=keys[order], parallel=False).members[::-1]
    np.testing.assert_array_equal(a, b)
    c = run_direct(sc, errs[3:4], noise_keys=keys[3:4]).members[0]
    np.testing.assert_array_equal(a[3], c)
    assert np.max(np.abs(a[0, -1] - a[1, -1])) > 0  # members differ
    # the time chunking (the noise state and step counter carried across kernel calls)
    monkeypatch.setattr(simulation, "CHUNK_STEPS", 37)
    _assert_same_up_to_truth_chunking(run_direct(sc, errs[order], noise_keys=keys[order],
                                                 parallel=False).members[::-1], a)
    # heun (the generic member kernel) with small chunks equals one chunk
    sh = _scenario("heun")
    d = run_direct(sh, errs[:3], noise_keys=keys[:3]).members
    monkeypatch.setattr(simulation, "CHUNK_STEPS", 16384)
    e = run_direct(sh, errs[:3], noise_keys=keys[:3]).members
    _assert_same_up_to_truth_chunking(d, e)


@pytest.mark.parametrize("noise", [NOISE, GROUP_SETS["arw_bias_instability"]], ids=["all", "arw_bias_instability"])
def test_member_alone_equals_the_member_at_any_position_of_a_block(noise):
    """The blocked rectangle kernel (blocks of 8 members, noise drawn per block in flat
    vectorised loops): member m run alone gives the same bits as member m at every position
    of a full block, of a partly filled block and of the second block of a batch."""
    sc = _scenario("rectangle", noise=noise)
    errs = np.repeat(sc.errors.packed()[None, :], 12, axis=0)
    errs[:, 8] += np.linspace(0.0, 1e-8, 12)   # members differ in their constant drift too
    keys = nz.member_keys(31, 12)
    m = 4
    alone = run_direct(sc, errs[m:m + 1], noise_keys=keys[m:m + 1]).members[0]
    for pos, size in ((0, 8), (3, 8), (7, 8), (2, 5), (9, 12)):
        order = [i for i in range(12) if i != m][:size - 1]
        order.insert(pos, m)
        batch = run_direct(sc, errs[order], noise_keys=keys[order]).members
        np.testing.assert_array_equal(batch[pos], alone)
    assert np.max(np.abs(batch[0] - alone)) > 0   # another member differs


@pytest.mark.parametrize("group", [None] + list(GROUP_SETS))
def test_blocked_kernel_equals_the_member_kernel_bit_for_bit(group):
    """The blocked rectangle kernel (members_chunk_rect: blocks of 8, a fill's noise formed
    every 16 steps into per-step copies of the factors) against the generic member kernel
    (members_chunk with the one-stage tableau: step_terms member by member), bit for bit:
    11 members (a partly filled second block), chunks of 37 steps (fills cut at a chunk's
    end, chunks starting off the 16-step grid); the outputs, the final states and the noise
    states carried to the next chunk."""
    from inslab.batch import compute_truth, initial_states
    from inslab._kernels import twin as K

    sc = _scenario("rectangle", noise=NOISE if group is None else GROUP_SETS[group])
    tr = compute_truth(sc)
    g = tr.grid
    assert g.tab.stages == 1
    M = 11
    errs = np.repeat(sc.errors.packed()[None, :], M, axis=0)
    errs[:, 8] += np.linspace(0.0, 1e-8, M)
    keys = nz.member_keys(4, M)
    bounds = list(range(0, g.n_steps, 37)) + [g.n_steps]
    res = []
    for blocked in (True, False):
        _, _, real = initial_states(sc, g.plan, errs, g.E_true, g.E_comp)
        p, kk, st = nz.run_noise(sc, g.tau, M, keys)
        out = np.zeros((M, g.n_out, K.N_REAL))
        for k0, k1 in zip(bounds[:-1], bounds[1:]):
            b = np.ascontiguousarray(tr.stage_buf[k0:k1])
            if blocked:
                K.members_chunk_rect(k0, k1, g.tau, b, g.E_comp, errs, real, out, g.decim, p, kk, st)
            else:
                K.members_chunk(k0, k1, g.tau, np.ascontiguousarray(g.tab.a), np.ascontiguousarray(g.tab.b), b,
                                g.E_comp, errs, real, out, g.decim, p, kk, st)
        res.append((out, real, st))
    for a, b in zip(*res):
        np.testing.assert_array_equal(a, b)
    assert np.abs(res[0][2]).max() > 0   # the noise states moved


def test_noise_off_is_the_noise_free_path():
    assert nz.pack(NoiseSettings(), 0.1).size == 0
    sc = _scenario("rectangle", noise=NoiseSettings())
    a = run_direct(sc).members
    b = run_direct(sc.replace(noise=NoiseSettings(seed=3))).members
    np.testing.assert_array_equal(a, b)


# -- Allan deviation ---------------------------------------------------------------------------
def _ci_ok(ad, theory_avar, kind_edf, m_count):
    """Every simulated Allan variance within its chi-square interval (edf from the smaller of
    the white-FM and random-walk-FM formulas: conservative for mixtures)."""
    edf = np.minimum(nz.allan_edf(ad.n, ad.m, "white"), nz.allan_edf(ad.n, ad.m, "rw")) if kind_edf == "mix" \
        else nz.allan_edf(ad.n, ad.m, kind_edf)
    a = ALPHA / (2 * m_count)
    lo = stats.chi2.ppf(a, edf) / edf
    hi = stats.chi2.isf(a, edf) / edf
    ratio = ad.adev ** 2 / theory_avar
    return (lo <= ratio) & (ratio <= hi), lo, hi, ratio


@pytest.mark.parametrize("tau", [3.0, 100.0, 189.0, 2000.0])
def test_gauss_markov_allan_variance_formula_against_its_spectrum(tau):
    """The closed form against 2 int S(f) sin^4(pi f tau) / (pi f tau)^2 df with the one-sided
    PSD S(f) = 4 sigma^2 T / (1 + (2 pi f T)^2) of the Gauss-Markov process (numerical)."""
    from scipy.integrate import quad

    s, T = 1.0, 100.0
    f = lambda f: 8 * s * s * T / (1 + (2 * np.pi * f * T) ** 2) * np.sin(np.pi * f * tau) ** 4 / (np.pi * f * tau) ** 2
    v = quad(f, 0, np.inf, limit=500)[0]
    # 1e-6: the accuracy of quad on the oscillating infinite-range integrand
    assert nz.allan_variance_theory(tau, bias_instability=s, correlation_time=T) == pytest.approx(v, rel=1e-6)


def _recovered(avar, others, own, lo, hi):
    """The parameter read from the measured Allan variance (its own term = avar - the other
    terms' theory) is within the confidence interval of the measured variance: with
    p_hat^2 / p^2 = (avar - others) / own, lo <= avar / (own + others) <= hi."""
    p2 = (avar - others) / own
    return lo * (1 + others / own) - others / own <= p2 <= hi * (1 + others / own) - others / own


def test_allan_deviation_of_white_noise_recovers_arw_and_slope():
    N, tau0 = 2.0e-6, 0.1
    ns = NoiseSettings(gyro_arw=(N, 0, 0))
    y = nz.sequence_kernel(ns, tau0, nz.member_keys(21, 1)[0], 2 ** 20)[:, 0]
    ad = nz.allan_deviation(y, tau0)
    ok, lo, hi, ratio = _ci_ok(ad, N * N / ad.tau, "white", ad.m.size + 1)
    assert np.all(ok), (ratio, lo, hi)
    # ARW read at tau = 1 s of the -1/2 line: N = sigma(tau) sqrt(tau)
    j = int(np.argmin(np.abs(ad.tau - 1.0)))
    assert lo[j] <= (ad.adev[j] * math.sqrt(ad.tau[j]) / N) ** 2 <= hi[j]
    slope = np.polyfit(np.log(ad.tau[:8]), np.log(ad.adev[:8]), 1)[0]
    assert abs(slope + 0.5) < 0.02  # 8 octaves, each within ~0.3 % (edf > 1e5)


def test_allan_deviation_recovers_arw_bias_instability_and_rrw():
    """ARW, a Gauss-Markov bias instability and a rate random walk together, with regimes
    apart: the simulated deviation follows the sum of the three theoretical curves within
    its confidence interval at every octave; the -1/2 slope at short times gives N, the flat
    region around the Gauss-Markov maximum its sigma, the +1/2 slope at long times K."""
    tau0 = 1.0
    N, s, T, K = 1.0e-6, 1.0e-6, 100.0, 1.0e-9
    ns = NoiseSettings(gyro_arw=(N, 0, 0), gyro_bias_instability=(s, 0, 0), gyro_correlation_time=(T, 1, 1),
                       gyro_rrw=(K, 0, 0))
    y = nz.sequence_kernel(ns, tau0, nz.member_keys(22, 1)[0], 2 ** 22)[:, 0]
    ad = nz.allan_deviation(y, tau0)
    theory = nz.allan_variance_theory(ad.tau, arw=N, bias_instability=s, correlation_time=T, rrw=K)
    m_count = ad.m.size + 3
    ok, lo, hi, ratio = _ci_ok(ad, theory, "mix", m_count)
    assert np.all(ok), list(zip(ad.tau, ratio, lo, hi))
    # ARW from the first octave: N = sigma(tau) sqrt(tau) (the other terms < 1 % there)
    arw_first = N * N / ad.tau[0]
    assert arw_first > 0.99 * theory[0]
    assert _recovered(ad.adev[0] ** 2, theory[0] - arw_first, arw_first, lo[0], hi[0])
    assert np.polyfit(np.log(ad.tau[:3]), np.log(ad.adev[:3]), 1)[0] == pytest.approx(-0.5, abs=0.05)
    # the flat region: the Gauss-Markov maximum 0.6174 sigma at tau = 1.89 T
    x = np.linspace(0.5, 5.0, 4001)
    gm = np.sqrt(nz.allan_variance_theory(x * T, bias_instability=s, correlation_time=T))
    assert gm.max() / s == pytest.approx(0.6174, abs=1e-4)
    assert x[np.argmax(gm)] == pytest.approx(1.8925, abs=2e-3)
    j = int(np.argmin(np.abs(np.log(ad.tau / (1.89 * T)))))
    local = np.polyfit(np.log(ad.tau[j - 1:j + 2]), np.log(ad.adev[j - 1:j + 2]), 1)[0]
    assert abs(local) < 0.15   # flat (ARW -1/2 and RRW +1/2 regions are far away)
    gm_j = nz.allan_variance_theory(ad.tau[j], bias_instability=s, correlation_time=T)
    assert gm_j > 0.9 * theory[j]
    assert _recovered(ad.adev[j] ** 2, theory[j] - gm_j, gm_j, lo[j], hi[j])   # sigma
    # RRW from the last octave: K = sigma(tau) sqrt(3 / tau) (the other terms < 2 % there)
    rrw_last = K * K * ad.tau[-1] / 3.0
    assert rrw_last > 0.98 * theory[-1]
    assert _recovered(ad.adev[-1] ** 2, theory[-1] - rrw_last, rrw_last, lo[-1], hi[-1])   # K
    assert np.polyfit(np.log(ad.tau[-4:]), np.log(ad.adev[-4:]), 1)[0] > 0.2


# -- the geographic (I-21-type) system ---------------------------------------------------------
@pytest.mark.parametrize("integrator", ["rectangle", "rk4"])
def test_geographic_kernel_with_noise_matches_its_numpy_twin(integrator):
    """The same noise sequence (sensor axes x = east, y = north, z = up) in the geographic
    kernel and its NumPy twin: agreement to round-off (tolerances of tests/test_geographic.py)."""
    from inslab.simulation import run_geographic
    from inslab.mechanization.geographic_numpy import run_geographic_twin

    sc = _scenario(integrator)
    k = run_geographic(sc)
    seq = nz.sequence(NOISE, 0.1, nz.member_keys(NOISE.seed, 1)[0], 2000, normals=nz.normals_kernel)
    n = run_geographic_twin(sc, plan_motion(sc).as_dict(), noise_terms=seq)
    r = k.members[0]
    np.testing.assert_allclose(r[:, :2], n.real[:, :2], atol=1e-12, rtol=0)
    np.testing.assert_allclose(r[:, 2:4], n.real[:, 2:4], atol=1e-9, rtol=0)
    np.testing.assert_allclose(r[:, 4:7], n.real[:, 4:7], atol=1e-12, rtol=0)
    quiet = run_geographic(sc.replace(noise=NoiseSettings())).members[0]
    assert np.max(np.abs(r[:, 4:7] - quiet[:, 4:7])) > 1e-6
