"""Streaming statistics (inslab.stats): block moments against NumPy, chunk independence of
the bits, the exact 95.45 % quantile against numpy's inverted-CDF quantile, the sketch's
error bound."""
import math

import numpy as np
import pytest

from inslab import stats as st


def _data(m=1000, f=7, seed=1):
    rng = np.random.default_rng(seed)
    # offsets far larger than the spread: the case where a naive sum-of-squares fails
    return 1e3 + rng.standard_normal((m, f)) * np.logspace(-3, 2, f)


def test_block_moments_kernel_equals_numpy_twin():
    x = _data(1000)
    for got, want in zip(st.block_moments(x, 256), st.block_moments_numpy(x, 256)):
        np.testing.assert_array_equal(got, want)


def test_moments_match_numpy_mean_and_std():
    """Mean to 3e-14 relative (a sequential sum of 256 rows errs by at most ~256 ulp of the
    1e3 offset in the worst case; block merges add a few ulp) and sigma (ddof = 1) to 1e-9
    relative (deviations of 1e-3 around 1e3 lose ~6 of 16 digits)."""
    x = _data(3000)
    mean, std = st.moments(x)
    np.testing.assert_allclose(mean, x.mean(axis=0), rtol=3e-14, atol=0)
    np.testing.assert_allclose(std, x.std(axis=0, ddof=1), rtol=1e-9)
    m1, s1 = st.moments(x[:1])
    np.testing.assert_array_equal(m1, x[0])
    np.testing.assert_array_equal(s1, 0.0)


@pytest.mark.parametrize("chunk", [256, 512, 768, 2048])
def test_online_moments_are_bit_identical_for_any_block_aligned_chunking(chunk):
    x = _data(1900)
    ref_mean, ref_std = st.moments(x)
    acc = st.OnlineMoments(x.shape[1])
    for i0 in range(0, x.shape[0], chunk):
        acc.add_blocks(*st.block_moments(x[i0:i0 + chunk]))
    np.testing.assert_array_equal(acc.mean, ref_mean)
    np.testing.assert_array_equal(acc.std(), ref_std)


def test_merge_moments_equals_the_moments_of_the_union():
    x = _data(500)
    a, b = x[:123], x[123:]
    n, mean, m2 = st.merge_moments(len(a), a.mean(0), ((a - a.mean(0)) ** 2).sum(0),
                                   len(b), b.mean(0), ((b - b.mean(0)) ** 2).sum(0))
    assert n == 500
    np.testing.assert_allclose(mean, x.mean(0), rtol=1e-15)
    np.testing.assert_allclose(m2, ((x - x.mean(0)) ** 2).sum(0), rtol=1e-9)


@pytest.mark.parametrize("n", [1, 2, 3, 19, 20, 21, 100, 1000, 99999, 100000, 10 ** 6 + 1])
def test_quantile_rank_is_the_inverted_cdf_rank(n):
    r = st.quantile_rank(n)
    # the smallest r with r / n >= 0.9545, in exact rational arithmetic
    assert r * st.Q_DEN >= st.Q_NUM * n > (r - 1) * st.Q_DEN
    assert st.top_count(n) == n - r + 1


@pytest.mark.parametrize("n", [1, 2, 7, 20, 257, 3001])
def test_topk_quantile_equals_numpy_inverted_cdf_merged_in_any_order(n):
    rng = np.random.default_rng(n)
    v = np.abs(rng.standard_normal((n, 5)) * [1e-6, 1.0, 3.0, 1e4, 0.0]).astype(np.float32)
    want = np.quantile(v.astype(np.float64), st.QUANTILE, axis=0, method="inverted_cdf")
    for order in (np.arange(n), rng.permutation(n)):
        acc = st.TopK(n, 5)
        cuts = np.sort(rng.integers(0, n, 4))
        for part in np.split(v[order], cuts):
            acc.add(st.largest(st.abs_values(part), acc.k))  # reduced where computed, then merged
        np.testing.assert_array_equal(acc.quantile(), want)
    np.testing.assert_array_equal(st.exact_quantile(v), want)


def test_topk_refuses_a_quantile_over_missing_members():
    acc = st.TopK(100, 2)
    acc.add(np.ones((2, 3), dtype=np.float32))
    with pytest.raises(ValueError, match="100 members"):
        acc.quantile()


def test_sketch_is_within_its_stated_relative_error():
    """Log-normal |x| spanning 8 decades (inside [SKETCH_MIN, SKETCH_MAX]): the sketch's
    quantile is within SKETCH_REL_ERROR (plus 1e-12 for rounding at bin edges) of the exact
    inverted-CDF quantile, for every feature."""
    rng = np.random.default_rng(5)
    n = 20000
    x = np.exp(rng.standard_normal((n, 40)) * 2.0) * np.logspace(-5, 3, 40)
    x *= np.where(rng.random((n, 40)) < 0.5, -1.0, 1.0)
    h = st.LogHistogram(n, 40)
    for part in np.array_split(x, 7):
        h.add_values(part)
    want = np.quantile(np.abs(x), st.QUANTILE, axis=0, method="inverted_cdf")
    got = h.quantile()
    assert np.max(np.abs(got / want - 1)) <= st.SKETCH_REL_ERROR + 1e-12
    # the bound is not loose by orders of magnitude: the worst case is near it
    assert np.max(np.abs(got / want - 1)) > 0.2 * st.SKETCH_REL_ERROR


def test_sketch_merges_exactly_and_handles_the_ends():
    rng = np.random.default_rng(2)
    x = rng.standard_normal((1000, 3)) * [1.0, 1e-12, 1e12]
    a, b = st.LogHistogram(1000, 3), st.LogHistogram(1000, 3)
    a.add_values(x)
    b.add_sparse(*_sparse_of(x[:400]))
    b.add_sparse(*_sparse_of(x[400:]))
    np.testing.assert_array_equal(a.counts, b.counts)
    q = a.quantile()
    assert q[1] == 0.0  # below SKETCH_MIN: reported as 0 (absolute error <= 1e-9)
    assert q[2] == math.inf  # above SKETCH_MAX: inf
    assert st.sketch_value(st.sketch_bins(np.array([1.0])))[0] == pytest.approx(1.0, rel=st.SKETCH_REL_ERROR)


def _sparse_of(x):
    h = st.LogHistogram(x.shape[0], x.shape[1])
    h.add_values(x)
    return h.sparse()


def test_quantile_mode():
    assert st.quantile_mode(st.EXACT_LIMIT) == "exact"
    assert st.quantile_mode(st.EXACT_LIMIT + 1) == "sketch"
    with pytest.raises(ValueError, match="quantile mode"):
        st.quantile_mode(10, "median")
