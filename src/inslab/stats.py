"""Streaming statistics over many members: mean, sigma and the 95.45 % quantile of |error|.

Every statistic is per *feature*: one error column at one output time (a batch of ``m``
members gives an ``(m, F)`` array, ``F = columns x output times``). The accumulators take
members in chunks and give the same bits whatever the chunking and wherever the chunks were
computed:

- **mean and sigma** (:class:`OnlineMoments`). Members are grouped into fixed *blocks* of
  :data:`STAT_BLOCK` consecutive member indices (block ``b`` = members ``[b B, (b + 1) B)``).
  A block's count, mean and sum of squared deviations M2 are computed by
  :func:`block_moments` with a fixed sequential order, and the blocks are merged strictly in
  block order with Chan's pairwise update (:func:`merge_moments`). Any chunking whose
  boundaries are multiples of :data:`STAT_BLOCK` therefore performs exactly the same
  floating-point operations. The two-level scheme keeps the rounding error of a block sum
  small and avoids the cancellation of the textbook ``sum x^2 - n mean^2``.
- **the empirical 95.45 % quantile of |x|** (the two-sigma coverage of a normal law):
  ``q = x_(r)``, the r-th smallest of the n values with ``r = ceil(0.9545 n)`` (the
  "inverted CDF" definition, no interpolation). Up to :data:`EXACT_LIMIT` members it is
  exact (:class:`TopK`): ``x_(r)`` is the smallest of the ``k = n - r + 1`` largest values,
  and the k largest of a union are the k largest of the parts' k largest, so chunks are
  reduced where they are computed and merged in any order. Values are kept as float32, so
  the result is the float32 rounding of the exact quantile (relative error <= 2^-24, rounding
  is monotonic). Beyond, a fixed-grid logarithmic histogram (:class:`LogHistogram`) whose
  integer counts merge exactly; its answer is within :data:`SKETCH_REL_ERROR` (0.5 %)
  relative of the exact quantile for values in [:data:`SKETCH_MIN`, :data:`SKETCH_MAX`];
  below that range it answers 0 (absolute error <= SKETCH_MIN), above it inf.

Memory: :class:`OnlineMoments` 3 F float64; :class:`TopK` k F float32 (k <= 4551 at the
exact limit); :class:`LogHistogram` F x :data:`SKETCH_BINS` uint32 (60 MB for F = 3610).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

#: members per statistics block; chunk boundaries must be multiples of it for bit identity
STAT_BLOCK = 256
#: the quantile level: 95.45 % (P(|N(0,1)| <= 2) = 0.9545), as an exact fraction
Q_NUM, Q_DEN = 9545, 10000
QUANTILE = Q_NUM / Q_DEN
#: the quantile is exact (float32 values) up to this many members
EXACT_LIMIT = 100_000
#: the sketch: relative error bound, value range and number of bins (with under/overflow)
SKETCH_REL_ERROR = 0.005
SKETCH_MIN = 1e-9
SKETCH_MAX = 1e9
_LN_GAMMA = 2.0 * math.log1p(SKETCH_REL_ERROR)  # bin ratio gamma = (1 + rel)^2
SKETCH_BINS = int(math.ceil(math.log(SKETCH_MAX / SKETCH_MIN) / _LN_GAMMA)) + 2


def quantile_rank(n: int) -> int:
    """The 1-based rank r = ceil(0.9545 n) of the 95.45 % empirical quantile (integer arithmetic)."""
    return (Q_NUM * n + Q_DEN - 1) // Q_DEN


def top_count(n: int) -> int:
    """k = n - r + 1: the quantile is the smallest of the k largest values."""
    return n - quantile_rank(n) + 1


# -- mean and sigma ------------------------------------------------------------------------
@njit(cache=True)
def _block_moments(x, block, counts, means, m2s):
    m, nf = x.shape
    nb = counts.shape[0]
    for b in range(nb):
        j0 = b * block
        j1 = min(j0 + block, m)
        n = j1 - j0
        counts[b] = n
        for f in range(nf):
            s = 0.0
            for j in range(j0, j1):
                s += x[j, f]
            mu = s / n
            q = 0.0
            for j in range(j0, j1):
                d = x[j, f] - mu
                q += d * d
            means[b, f] = mu
            m2s[b, f] = q


def block_moments(x, block: int = STAT_BLOCK):
    """Count, mean and M2 = sum (x - mean)^2 of consecutive blocks of ``block`` rows.

    ``x`` (m, F) float64 -> counts (nb,) int64, means (nb, F), m2s (nb, F); the last block
    may be short. Sums run in row order (numba kernel; NumPy twin :func:`block_moments_numpy`).
    """
    x = np.ascontiguousarray(x, dtype=np.float64)
    nb = (x.shape[0] + block - 1) // block
    counts = np.empty(nb, dtype=np.int64)
    means = np.empty((nb, x.shape[1]))
    m2s = np.empty((nb, x.shape[1]))
    _block_moments(x, block, counts, means, m2s)
    return counts, means, m2s


def block_moments_numpy(x, block: int = STAT_BLOCK):
    """NumPy twin of :func:`block_moments` (test oracle): the same sums row by row."""
    x = np.asarray(x, dtype=np.float64)
    out_c, out_m, out_q = [], [], []
    for j0 in range(0, x.shape[0], block):
        xb = x[j0:j0 + block]
        s = np.zeros(x.shape[1])
        for row in xb:
            s = s + row
        mu = s / xb.shape[0]
        q = np.zeros(x.shape[1])
        for row in xb:
            q = q + (row - mu) ** 2
        out_c.append(xb.shape[0])
        out_m.append(mu)
        out_q.append(q)
    return np.array(out_c, dtype=np.int64), np.array(out_m), np.array(out_q)


def merge_moments(n_a: int, mean_a, m2_a, n_b: int, mean_b, m2_b):
    """Chan et al.'s pairwise update of (count, mean, M2): the moments of A followed by B."""
    n = n_a + n_b
    delta = mean_b - mean_a
    mean = mean_a + delta * (n_b / n)
    m2 = m2_a + m2_b + delta * delta * (n_a * n_b / n)
    return n, mean, m2


class OnlineMoments:
    """Mean and sigma per feature from blocks added in member order (see the module doc)."""

    def __init__(self, n_features: int):
        self.n = 0
        self.mean = np.zeros(n_features)
        self.m2 = np.zeros(n_features)

    def add_blocks(self, counts, means, m2s):
        """Merge blocks (from :func:`block_moments`) that follow the members added so far."""
        for c, mu, q in zip(counts, means, m2s):
            c = int(c)
            if self.n == 0:
                self.n, self.mean, self.m2 = c, mu.copy(), q.copy()
            else:
                self.n, self.mean, self.m2 = merge_moments(self.n, self.mean, self.m2, c, mu, q)

    def std(self) -> np.ndarray:
        """Sample standard deviation (ddof = 1; 0 for a single member)."""
        if self.n <= 1:
            return np.zeros_like(self.mean)
        return np.sqrt(self.m2 / (self.n - 1))


def moments(x, block: int = STAT_BLOCK):
    """(mean, std) over the rows of an in-memory (m, F) array, bit-identical to streaming it
    through :class:`OnlineMoments` in block-aligned chunks."""
    acc = OnlineMoments(np.shape(x)[1])
    acc.add_blocks(*block_moments(x, block))
    return acc.mean, acc.std()


# -- the exact quantile --------------------------------------------------------------------
def largest(values, k: int):
    """The k largest values of each row of ``values`` (F, m) (all of them when m <= k)."""
    m = values.shape[1]
    if m <= k:
        return values
    return np.partition(values, m - k, axis=1)[:, m - k:]


class TopK:
    """The k largest float32 values per feature, merged from parts in any order.

    Values are laid out feature-major, (F, m), so that the selection runs along contiguous
    memory (:func:`abs_values` makes that layout from a member-major (m, F) array).

    Parameters
    ----------
    n_total : int
        Number of members the quantile is over (fixes k = :func:`top_count`).
    n_features : int
    """

    #: features merged at a time (bounds the temporary copies)
    SLAB = 512

    def __init__(self, n_total: int, n_features: int):
        self.k = top_count(n_total)
        self.n_total = n_total
        self.n_features = n_features
        self.top = np.empty((n_features, 0), dtype=np.float32)
        self._pending = []
        self._pending_rows = 0

    def add(self, values):
        """Add values (F, m) of further members (float32; raw or already reduced)."""
        v = np.asarray(values, dtype=np.float32)
        self._pending.append(v)
        self._pending_rows += v.shape[1]
        if self._pending_rows >= self.k:
            self._merge()

    def _merge(self):
        if not self._pending:
            return
        parts = [self.top] + self._pending
        rows = sum(p.shape[1] for p in parts)
        keep = min(self.k, rows)
        new = np.empty((self.n_features, keep), dtype=np.float32)
        for f0 in range(0, self.n_features, self.SLAB):
            sl = slice(f0, f0 + self.SLAB)
            new[sl] = largest(np.concatenate([p[sl] for p in parts], axis=1), keep)
        self.top = new
        self._pending = []
        self._pending_rows = 0

    def reduced(self) -> np.ndarray:
        """The (F, <= k) largest values seen so far (what a task sends back)."""
        self._merge()
        return self.top

    def quantile(self) -> np.ndarray:
        """x_(r) per feature (float64 of the float32 values)."""
        self._merge()
        if self.top.shape[1] != self.k:
            raise ValueError(f"quantile over {self.n_total} members needs their {self.k} largest values, "
                             f"got {self.top.shape[1]}")
        return self.top.min(axis=1).astype(np.float64)


def abs_values(x) -> np.ndarray:
    """|x| of a member-major (m, F) array as feature-major (F, m) float32 (for :class:`TopK`)."""
    out = np.empty((x.shape[1], x.shape[0]), dtype=np.float32)
    out[...] = x.T
    return np.abs(out, out=out)


# -- the sketch ----------------------------------------------------------------------------
def sketch_bins(values) -> np.ndarray:
    """Bin index (uint16) of |values| on the fixed log grid: 0 for <= SKETCH_MIN (and 0),
    b in 1..SKETCH_BINS-2 for (SKETCH_MIN gamma^(b-1), SKETCH_MIN gamma^b], the last for
    larger values (and NaN)."""
    a = np.abs(np.asarray(values, dtype=np.float64))
    with np.errstate(divide="ignore", invalid="ignore"):
        b = np.floor(np.log(a / SKETCH_MIN) / _LN_GAMMA) + 1.0
    b = np.where(a <= SKETCH_MIN, 0.0, b)
    b = np.where(np.isnan(b) | (b > SKETCH_BINS - 1), SKETCH_BINS - 1, b)
    return b.astype(np.uint16)


def sketch_value(b) -> np.ndarray:
    """The value reported for bin ``b``: the bin's geometric centre (0 / inf at the ends)."""
    b = np.asarray(b)
    v = SKETCH_MIN * np.exp((b - 0.5) * _LN_GAMMA)
    v = np.where(b == 0, 0.0, v)
    return np.where(b >= SKETCH_BINS - 1, np.inf, v)


class LogHistogram:
    """Counts per feature on the fixed log grid of :func:`sketch_bins` (exact integer merges)."""

    def __init__(self, n_total: int, n_features: int):
        self.n_total = n_total
        self.n_features = n_features
        self.counts = np.zeros((n_features, SKETCH_BINS), dtype=np.uint32)

    def add_values(self, values, slab: int = 512):
        """Bin the values (m, F) of further members."""
        flat = self.counts.reshape(-1)
        for f0 in range(0, self.n_features, slab):
            f1 = min(f0 + slab, self.n_features)
            b = sketch_bins(values[:, f0:f1]).astype(np.int64)
            idx = (np.arange(f0, f1, dtype=np.int64) * SKETCH_BINS)[None, :] + b
            cnt = np.bincount(idx.ravel() - f0 * SKETCH_BINS, minlength=(f1 - f0) * SKETCH_BINS)
            flat[f0 * SKETCH_BINS:f1 * SKETCH_BINS] += cnt.astype(np.uint32)

    def sparse(self):
        """(flat index uint32, count uint32) of the non-zero bins, for shipping."""
        idx = np.flatnonzero(self.counts)
        return idx.astype(np.uint32), self.counts.reshape(-1)[idx]

    def add_sparse(self, idx, cnt):
        """Add the counts of :meth:`sparse` from another histogram."""
        flat = self.counts.reshape(-1)
        flat[np.asarray(idx, dtype=np.int64)] += np.asarray(cnt, dtype=np.uint32)

    def quantile(self, slab: int = 512) -> np.ndarray:
        """Sketch of x_(r) per feature (relative error <= SKETCH_REL_ERROR inside the range)."""
        r = quantile_rank(self.n_total)
        out = np.empty(self.n_features)
        for f0 in range(0, self.n_features, slab):
            cum = np.cumsum(self.counts[f0:f0 + slab], axis=1, dtype=np.int64)
            if np.any(cum[:, -1] != self.n_total):
                raise ValueError(f"histogram holds {int(cum[:, -1].min())} members, expected {self.n_total}")
            out[f0:f0 + slab] = sketch_value(np.argmax(cum >= r, axis=1))
        return out


def quantile_mode(n_total: int, mode: str = "auto") -> str:
    """``"exact"`` or ``"sketch"``: ``auto`` is exact up to :data:`EXACT_LIMIT` members."""
    modes = {"auto": "exact" if n_total <= EXACT_LIMIT else "sketch", "exact": "exact", "sketch": "sketch"}
    try:
        return modes[mode]
    except KeyError:
        raise ValueError(f"quantile mode: expected one of {', '.join(modes)}, got {mode!r}") from None


def exact_quantile(abs_values) -> np.ndarray:
    """x_(r) per column of an in-memory (n, F) array of |x| (float32, as :class:`TopK`)."""
    v = np.asarray(abs_values, dtype=np.float32)
    r = quantile_rank(v.shape[0])
    return np.partition(v, r - 1, axis=0)[r - 1].astype(np.float64)
