"""Random sensor errors: models, their exact discretisation, a counter-based generator, Allan
deviation.

The ``[noise]`` table (:class:`inslab.scenario.NoiseSettings`, SI) describes per sensor axis:

=========================  ===========  =========================================================
process                    parameter    continuous model
=========================  ===========  =========================================================
gyro angle random walk     N [rad/s^.5] white rate noise n(t), E n(t) n(s) = N^2 delta(t - s)
gyro bias instability      sigma, T     first-order Gauss-Markov b' = -b/T + sqrt(2 sigma^2/T) w
gyro rate random walk      K [rad/s^1.5] r' = K w (w unit white noise)
accel velocity random walk N_v [m/s^1.5] white acceleration noise of PSD N_v^2
accel bias instability     sigma, T     Gauss-Markov, as for the gyros [m/s^2]
=========================  ===========  =========================================================

The gyro processes add to the constant drift omega_dr of the platform equation, the
accelerometer processes to the accelerometer zero offset (``docs/model.md`` steps 4 and 7).

Exact discretisation at the step tau (``docs/stochastic.md``): within step k the term is held
constant at

    d_k = N / sqrt(tau) w_k^ARW + b_k + r_k,

(the white part has the variance N^2 / tau, so its integral over the step has exactly the
variance N^2 tau of the continuous angle random walk), with

    b_(k+1) = exp(-tau/T) b_k + sigma sqrt(1 - exp(-2 tau/T)) w_k^GM,   b_0 = sigma w^0,
    r_(k+1) = r_k + K sqrt(tau) w_k^RRW,                                r_0 = 0,

the exact transition of the Gauss-Markov and the random-walk states over tau (the Gauss-Markov
state starts in its stationary distribution).

The unit normals w come from a counter-based generator: :func:`normal_pair` hashes (member
key, step, channel pair) with two rounds of the splitmix64 finaliser and turns the 64 bits
into two normals by Box-Muller. A member's sequence is a pure function of its key, so it is
the same whatever the chunking, the number of threads or the order of the members. Member
keys come from :class:`numpy.random.SeedSequence`: :func:`member_keys`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from inslab.scenario import NoiseSettings

# -- channels of the generator ----------------------------------------------------------------
#: channel numbers: a normal is (key, step, channel); channels 2p and 2p+1 share one hash
CH_ARW = 0          # 3: gyro ARW x, y, z
CH_GGM = 3          # 3: gyro Gauss-Markov drive
CH_RRW = 6          # 3: gyro rate random walk drive
CH_VRW = 9          # 2: accel VRW x, y
CH_AGM = 11         # 2: accel Gauss-Markov drive
CH_GGM0 = 13        # 3: gyro Gauss-Markov initial state (step 0)
CH_AGM0 = 16        # 2: accel Gauss-Markov initial state (step 0)
N_CHANNELS = 18
#: channel pairs per step (the counter is step * PAIRS_PER_STEP + pair)
PAIRS_PER_STEP = 16

# -- packed coefficients (kernel layout) ------------------------------------------------------
P_ARW = 0       # 3: N / sqrt(tau)
P_GPHI = 3      # 3: exp(-tau / T)
P_GQ = 6        # 3: sigma sqrt(1 - exp(-2 tau / T))
P_GSIG = 9      # 3: sigma (stationary, initial state)
P_RRW = 12      # 3: K sqrt(tau)
P_VRW = 15      # 2: N_v / sqrt(tau)
P_APHI = 17     # 2
P_AQ = 19       # 2
P_ASIG = 21     # 2
N_PACKED = 23

# -- per-member noise state -------------------------------------------------------------------
S_GGM = 0       # 3: gyro Gauss-Markov state [rad/s]
S_RRW = 3       # 3: gyro rate random walk state [rad/s]
S_AGM = 6       # 2: accel Gauss-Markov state [m/s^2]
N_STATE = 8

#: the noise kinds (sources of the error budget): name -> (settings key, axes)
KINDS = {
    "gyro_arw": ("gyro_arw", 3),
    "gyro_bias_instability": ("gyro_bias_instability", 3),
    "gyro_rrw": ("gyro_rrw", 3),
    "accel_vrw": ("accel_vrw", 2),
    "accel_bias_instability": ("accel_bias_instability", 2),
}

#: the spawn-key tag of the noise streams: member i uses SeedSequence(seed, spawn_key=(i, TAG))
NOISE_SPAWN_TAG = 0x6E6F6973  # "nois"

_TWO32 = 2.0 ** -32
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S32 = np.uint64(32)
_LOW32 = np.uint64(0xFFFFFFFF)


# -- the generator ----------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _mix64(z):
    """The splitmix64 finaliser (a bijection of uint64)."""
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@njit(cache=True, inline="always")
def hash64(k0, k1, counter):
    """64 random bits of (key k0, k1; counter): two keyed rounds of the splitmix64 finaliser."""
    z = _mix64(k0 + counter * _GOLDEN)
    return _mix64(z ^ k1)


_LN2 = math.log(2.0)
_SQRT2 = math.sqrt(2.0)
_HALF_SQRT2 = 0.5 * math.sqrt(2.0)
_QUARTER_PI = 0.25 * math.pi
_TWO30 = 2.0 ** -30
_LOW30 = np.uint64(0x3FFFFFFF)
_S30U = np.uint64(30)


@njit(cache=True, inline="always")
def _log_u32(hi):
    """ln((hi + 0.5) 2^-32) for an integer 0 <= hi < 2^32, branch-free (vectorisable): the
    binary exponent by compare-and-scale, then 2 atanh(s) on [1/sqrt 2, sqrt 2) (11 terms;
    relative error < 1e-16 of the series, round-off ~1e-16)."""
    m = float(np.int64(hi)) + 0.5
    e = 0.0
    b = m >= 65536.0
    m = m * (1.52587890625e-05 if b else 1.0)
    e += 16.0 if b else 0.0
    b = m >= 256.0
    m = m * (0.00390625 if b else 1.0)
    e += 8.0 if b else 0.0
    b = m >= 16.0
    m = m * (0.0625 if b else 1.0)
    e += 4.0 if b else 0.0
    b = m >= 4.0
    m = m * (0.25 if b else 1.0)
    e += 2.0 if b else 0.0
    b = m >= 2.0
    m = m * (0.5 if b else 1.0)
    e += 1.0 if b else 0.0
    # m in [0.5, 2): bring it to [1/sqrt 2, sqrt 2)
    b = m < _HALF_SQRT2
    m = m * (2.0 if b else 1.0)
    e -= 1.0 if b else 0.0
    b = m >= _SQRT2
    m = m * (0.5 if b else 1.0)
    e += 1.0 if b else 0.0
    t = (m - 1.0) / (m + 1.0)
    t2 = t * t
    p = ((((((((((1.0 / 21.0) * t2 + 1.0 / 19.0) * t2 + 1.0 / 17.0) * t2 + 1.0 / 15.0) * t2 + 1.0 / 13.0) * t2
              + 1.0 / 11.0) * t2 + 1.0 / 9.0) * t2 + 1.0 / 7.0) * t2 + 1.0 / 5.0) * t2 + 1.0 / 3.0) * t2 + 1.0
    return (e - 32.0) * _LN2 + 2.0 * t * p


@njit(cache=True, inline="always")
def _cos_sin_u32(lo):
    """cos and sin of 2 pi lo 2^-32 for an integer 0 <= lo < 2^32, branch-free: the quadrant
    from the top 2 bits, Taylor series (degree 16/17) about pi/4 within it."""
    q = lo >> _S30U
    x = (float(np.int64(lo & _LOW30)) * _TWO30 - 0.5) * (0.5 * math.pi)   # [-pi/4, pi/4)
    x2 = x * x
    c = ((((((((1.0 / 20922789888000.0) * x2 - 1.0 / 87178291200.0) * x2 + 1.0 / 479001600.0) * x2
             - 1.0 / 3628800.0) * x2 + 1.0 / 40320.0) * x2 - 1.0 / 720.0) * x2 + 1.0 / 24.0) * x2 - 0.5) * x2 + 1.0
    s = ((((((((1.0 / 355687428096000.0) * x2 - 1.0 / 1307674368000.0) * x2 + 1.0 / 6227020800.0) * x2
             - 1.0 / 39916800.0) * x2 + 1.0 / 362880.0) * x2 - 1.0 / 5040.0) * x2 + 1.0 / 120.0) * x2
         - 1.0 / 6.0) * x2 + 1.0
    s = s * x
    # angle pi/4 + x within the quadrant, then the quadrant's rotation
    c0 = _HALF_SQRT2 * (c - s)
    s0 = _HALF_SQRT2 * (c + s)
    odd = (q & np.uint64(1)) != np.uint64(0)
    c1 = -s0 if odd else c0
    s1 = c0 if odd else s0
    neg = (q & np.uint64(2)) != np.uint64(0)
    return (-c1 if neg else c1), (-s1 if neg else s1)


@njit(cache=True, inline="always")
def normal_pair(k0, k1, step, pair):
    """Two independent unit normals of (key, step, channel pair) by Box-Muller.

    The high 32 bits of the hash give u1 = (hi + 0.5) 2^-32 in (0, 1) (so the radius is at
    most sqrt(64 ln 2) = 6.66), the low 32 bits the angle 2 pi lo 2^-32; ln, cos and sin are
    evaluated by branch-free series (:func:`_log_u32`, :func:`_cos_sin_u32`, within ~1e-15 of
    the library functions that :func:`normals_numpy` uses) so that loops over members
    vectorise.
    """
    h = hash64(k0, k1, np.uint64(step) * np.uint64(PAIRS_PER_STEP) + np.uint64(pair))
    r = math.sqrt(-2.0 * _log_u32(h >> _S32))
    c, s = _cos_sin_u32(h & _LOW32)
    return r * c, r * s


@njit(cache=True, inline="always")
def normal(k0, k1, step, channel):
    """The unit normal of (key, step, channel): one of the pair of ``channel // 2``."""
    a, b = normal_pair(k0, k1, step, channel // 2)
    return a if channel % 2 == 0 else b


@njit(cache=True)
def normals_at(k0, k1, steps, channels, out):
    """out[n] = normal(k0, k1, steps[n], channels[n]) (for tests and the NumPy side)."""
    for n in range(steps.shape[0]):
        out[n] = normal(k0, k1, steps[n], channels[n])


def normals_numpy(k0: int, k1: int, steps, channels) -> np.ndarray:
    """The same normals as :func:`normal`, computed with NumPy's uint64 arithmetic (an
    independent implementation of the generator's definition, for the tests and the twin)."""
    steps = np.asarray(steps, dtype=np.uint64)
    channels = np.asarray(channels, dtype=np.int64)
    with np.errstate(over="ignore"):
        ctr = steps * np.uint64(PAIRS_PER_STEP) + (channels // 2).astype(np.uint64)

        def mix(z):
            z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
            z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
            return z ^ (z >> np.uint64(31))

        h = mix(mix(np.uint64(k0) + ctr * np.uint64(0x9E3779B97F4A7C15)) ^ np.uint64(k1))
    u1 = ((h >> np.uint64(32)).astype(np.float64) + 0.5) * 2.0 ** -32
    u2 = (h & np.uint64(0xFFFFFFFF)).astype(np.float64) * 2.0 ** -32
    r = np.sqrt(-2.0 * np.log(u1))
    th = 2.0 * np.pi * u2
    return np.where(channels % 2 == 0, r * np.cos(th), r * np.sin(th))


def member_keys(seed, members: int, first: int = 0) -> np.ndarray:
    """Keys (members, 2) uint64 of the noise streams of members first .. first + members - 1.

    Member i's key is ``SeedSequence(seed, spawn_key=(i, NOISE_SPAWN_TAG)).generate_state(2,
    uint64)``: a child of the per-member seed ``SeedSequence(seed, spawn_key=(i,))`` of the
    batch layer, so a member has the same noise wherever and with whatever others it runs.
    ``seed`` None draws fresh entropy (then the realisation is not reproducible).
    """
    if seed is None:
        seed = np.random.SeedSequence().entropy
    out = np.empty((members, 2), dtype=np.uint64)
    for j in range(members):
        ss = np.random.SeedSequence(seed, spawn_key=(first + j, NOISE_SPAWN_TAG))
        out[j] = ss.generate_state(2, np.uint64)
    return out


def run_noise(scenario, tau: float, members: int, keys=None):
    """The noise arguments of the direct kernels for a run: (packed coefficients, keys
    (members, 2) uint64, states (members, N_STATE) at step 0); empty arrays when the noise
    is off (the kernels' noise-free path). ``keys`` default: members 0.. of
    ``scenario.noise.seed``."""
    p = pack(scenario.noise, tau)
    if not p.size:
        return p, np.zeros((0, 2), dtype=np.uint64), np.zeros((0, N_STATE))
    if keys is None:
        keys = member_keys(scenario.noise.seed, members)
    keys = np.ascontiguousarray(keys, dtype=np.uint64)
    if keys.shape != (members, 2):
        raise ValueError(f"noise_keys: expected shape ({members}, 2), got {keys.shape}")
    states = np.empty((members, N_STATE))
    init_states(p, keys, states)
    return p, keys, states


# -- coefficients ----------------------------------------------------------------------------
def pack(noise: NoiseSettings, tau: float) -> np.ndarray:
    """The kernel coefficients (:data:`N_PACKED`) of the exact discretisation at step tau [s];
    an empty array when the noise is off (the kernels then take their noise-free path)."""
    if not noise.enabled:
        return np.zeros(0)
    p = np.zeros(N_PACKED)
    sq = math.sqrt(tau)
    for i in range(3):
        p[P_ARW + i] = noise.gyro_arw[i] / sq
        phi = math.exp(-tau / noise.gyro_correlation_time[i])
        s = noise.gyro_bias_instability[i]
        p[P_GPHI + i] = phi
        p[P_GQ + i] = s * math.sqrt(-math.expm1(-2.0 * tau / noise.gyro_correlation_time[i]))
        p[P_GSIG + i] = s
        p[P_RRW + i] = noise.gyro_rrw[i] * sq
    for i in range(2):
        p[P_VRW + i] = noise.accel_vrw[i] / sq
        phi = math.exp(-tau / noise.accel_correlation_time[i])
        s = noise.accel_bias_instability[i]
        p[P_APHI + i] = phi
        p[P_AQ + i] = s * math.sqrt(-math.expm1(-2.0 * tau / noise.accel_correlation_time[i]))
        p[P_ASIG + i] = s
    return p


@njit(cache=True, inline="always")
def init_state(p, k0, k1, state):
    """The noise state at step 0: Gauss-Markov states drawn from their stationary law, random
    walks zero."""
    for i in range(3):
        state[S_GGM + i] = p[P_GSIG + i] * normal(k0, k1, 0, CH_GGM0 + i) if p[P_GSIG + i] != 0.0 else 0.0
        state[S_RRW + i] = 0.0
    for i in range(2):
        state[S_AGM + i] = p[P_ASIG + i] * normal(k0, k1, 0, CH_AGM0 + i) if p[P_ASIG + i] != 0.0 else 0.0


@njit(cache=True)
def init_states(p, keys, states):
    """:func:`init_state` of every member: keys (members, 2), states (members, N_STATE)."""
    for m in range(keys.shape[0]):
        init_state(p, keys[m, 0], keys[m, 1], states[m])


#: the packed coefficient of each per-step channel 0..12 (zero: the channel is off)
CHANNEL_COEF = np.array([P_ARW, P_ARW + 1, P_ARW + 2, P_GQ, P_GQ + 1, P_GQ + 2, P_RRW, P_RRW + 1,
                         P_RRW + 2, P_VRW, P_VRW + 1, P_AQ, P_AQ + 1], dtype=np.int64)
N_STEP_CHANNELS = 13


@njit(cache=True, inline="always")
def step_terms(p, k0, k1, k, state, out, w):
    """The noise terms held during step k into out[0:3] (gyro drift [rad/s]) and out[3:5]
    (accelerometer bias [m/s^2]); then advance ``state`` to step k + 1 (exact transition).

    One hash gives both normals of a channel pair, so a pair is drawn when either of its
    channels is on. ``w`` is a work array of at least :data:`N_STEP_CHANNELS` + 1 zeros (the
    channels that are off stay zero).
    """
    for pr in range((N_STEP_CHANNELS + 1) // 2):
        c0 = 2 * pr
        on = p[CHANNEL_COEF[c0]] != 0.0
        if c0 + 1 < N_STEP_CHANNELS:
            on = on or p[CHANNEL_COEF[c0 + 1]] != 0.0
        if on:
            a, b = normal_pair(k0, k1, k, pr)
            w[c0] = a
            w[c0 + 1] = b
    for i in range(3):
        out[i] = state[S_GGM + i] + state[S_RRW + i] + p[P_ARW + i] * w[CH_ARW + i]
        state[S_GGM + i] = p[P_GPHI + i] * state[S_GGM + i] + p[P_GQ + i] * w[CH_GGM + i]
        state[S_RRW + i] += p[P_RRW + i] * w[CH_RRW + i]
    for i in range(2):
        out[3 + i] = state[S_AGM + i] + p[P_VRW + i] * w[CH_VRW + i]
        state[S_AGM + i] = p[P_APHI + i] * state[S_AGM + i] + p[P_AQ + i] * w[CH_AGM + i]


@njit(cache=True, inline="always")
def block_step_terms(p, kk, k, nst, w, out, B):
    """:func:`step_terms` for a block of B members in structure-of-arrays layout (component n
    of member j at n * B + j), written as loops over the block so that they vectorise: keys
    kk (2 B; k0 then k1), state nst (N_STATE B), work w ((N_STEP_CHANNELS + 1) B, zeros),
    out (5 B). The same numbers as :func:`step_terms` member by member."""
    ctr0 = np.uint64(k) * np.uint64(PAIRS_PER_STEP)
    for pr in range((N_STEP_CHANNELS + 1) // 2):
        c0 = 2 * pr
        on = p[CHANNEL_COEF[c0]] != 0.0
        if c0 + 1 < N_STEP_CHANNELS:
            on = on or p[CHANNEL_COEF[c0 + 1]] != 0.0
        if on:
            ctr = ctr0 + np.uint64(pr)
            for j in range(B):
                h = hash64(kk[j], kk[B + j], ctr)
                r = math.sqrt(-2.0 * _log_u32(h >> _S32))
                c, s = _cos_sin_u32(h & _LOW32)
                w[c0 * B + j] = r * c
                w[(c0 + 1) * B + j] = r * s
    for i in range(3):
        a = p[P_ARW + i]
        phi = p[P_GPHI + i]
        q = p[P_GQ + i]
        rq = p[P_RRW + i]
        for j in range(B):
            g = nst[(S_GGM + i) * B + j]
            rr = nst[(S_RRW + i) * B + j]
            out[i * B + j] = g + rr + a * w[(CH_ARW + i) * B + j]
            nst[(S_GGM + i) * B + j] = phi * g + q * w[(CH_GGM + i) * B + j]
            nst[(S_RRW + i) * B + j] = rr + rq * w[(CH_RRW + i) * B + j]
    for i in range(2):
        a = p[P_VRW + i]
        phi = p[P_APHI + i]
        q = p[P_AQ + i]
        for j in range(B):
            g = nst[(S_AGM + i) * B + j]
            out[(3 + i) * B + j] = g + a * w[(CH_VRW + i) * B + j]
            nst[(S_AGM + i) * B + j] = phi * g + q * w[(CH_AGM + i) * B + j]


# -- sequences in NumPy (the twin's input, the Allan tests) -------------------------------------
def _gm_filter(phi: float, q: float, x0: float, w: np.ndarray) -> np.ndarray:
    """x_k, k = 0..n-1 of x_(k+1) = phi x_k + q w_k from x_0 (scipy's lfilter, exact)."""
    from scipy.signal import lfilter

    n = w.size
    drive = np.empty(n)
    drive[0] = x0
    drive[1:] = q * w[:-1]
    return lfilter([1.0], [1.0, -phi], drive)


def sequence(noise: NoiseSettings, tau: float, key, n_steps: int) -> np.ndarray:
    """The noise terms of one member over steps 0..n_steps-1, computed with NumPy:
    (n_steps, 5): gyro drift x, y, z [rad/s], accelerometer bias x, y [m/s^2].

    The same numbers as the kernels' :func:`step_terms` (an independent implementation of the
    discretisation with :func:`normals_numpy`).
    """
    k0, k1 = int(key[0]), int(key[1])
    out = np.zeros((n_steps, 5))
    if not noise.enabled:
        return out
    steps = np.arange(n_steps, dtype=np.uint64)

    def w(ch):
        return normals_numpy(k0, k1, steps, np.full(n_steps, ch))

    def w0(ch):
        return float(normals_numpy(k0, k1, [0], [ch])[0])

    for i in range(3):
        if noise.gyro_arw[i]:
            out[:, i] += noise.gyro_arw[i] / math.sqrt(tau) * w(CH_ARW + i)
        s, T = noise.gyro_bias_instability[i], noise.gyro_correlation_time[i]
        if s:
            out[:, i] += _gm_filter(math.exp(-tau / T), s * math.sqrt(-math.expm1(-2 * tau / T)),
                                    s * w0(CH_GGM0 + i), w(CH_GGM + i))
        if noise.gyro_rrw[i]:
            inc = noise.gyro_rrw[i] * math.sqrt(tau) * w(CH_RRW + i)
            out[1:, i] += np.cumsum(inc[:-1])
    for i in range(2):
        if noise.accel_vrw[i]:
            out[:, 3 + i] += noise.accel_vrw[i] / math.sqrt(tau) * w(CH_VRW + i)
        s, T = noise.accel_bias_instability[i], noise.accel_correlation_time[i]
        if s:
            out[:, 3 + i] += _gm_filter(math.exp(-tau / T), s * math.sqrt(-math.expm1(-2 * tau / T)),
                                        s * w0(CH_AGM0 + i), w(CH_AGM + i))
    return out


@njit(cache=True)
def _sequence_kernel(p, k0, k1, n_steps, out):
    state = np.empty(N_STATE)
    init_state(p, k0, k1, state)
    buf = np.empty(5)
    w = np.zeros(N_STEP_CHANNELS + 1)
    for k in range(n_steps):
        step_terms(p, k0, k1, k, state, buf, w)
        for n in range(5):
            out[k, n] = buf[n]


def sequence_kernel(noise: NoiseSettings, tau: float, key, n_steps: int) -> np.ndarray:
    """:func:`sequence` by the kernels' own step function (fast; for long Allan runs)."""
    out = np.zeros((n_steps, 5))
    p = pack(noise, tau)
    if p.size:
        _sequence_kernel(p, np.uint64(key[0]), np.uint64(key[1]), n_steps, out)
    return out


# -- Allan deviation --------------------------------------------------------------------------
@dataclass
class AllanDeviation:
    """An overlapping Allan deviation.

    Attributes
    ----------
    tau : numpy.ndarray
        Averaging times [s].
    m : numpy.ndarray
        Averaging factors (samples per cluster).
    adev : numpy.ndarray
        Allan deviation at ``tau`` [the unit of the data].
    n : int
        Number of samples of the data.
    """

    tau: np.ndarray
    m: np.ndarray
    adev: np.ndarray
    n: int


def octave_factors(n: int, min_clusters: int = 8) -> np.ndarray:
    """Averaging factors 1, 2, 4, ... with at least ``min_clusters`` clusters in n samples."""
    m = [1]
    while 2 * m[-1] * min_clusters <= n:
        m.append(2 * m[-1])
    return np.asarray(m, dtype=np.int64)


def allan_deviation(rate, tau0: float, m=None) -> AllanDeviation:
    """Overlapping Allan deviation of a rate sequence sampled every ``tau0`` [s].

    sigma^2(m tau0) = 1 / (2 (n - 2m + 1)) sum_k (ybar_(k+m) - ybar_k)^2, ybar_k the mean of
    samples k .. k+m-1 (IEEE Std 952, overlapping estimator), from cumulative sums.
    """
    y = np.asarray(rate, dtype=float)
    n = y.size
    if m is None:
        m = octave_factors(n)
    m = np.asarray(m, dtype=np.int64)
    c = np.concatenate([[0.0], np.cumsum(y - y.mean())])
    out = np.empty(m.size)
    for j, mm in enumerate(m):
        if 2 * mm > n:
            raise ValueError(f"allan_deviation: m = {mm} needs at least {2 * mm} samples, got {n}")
        # ybar_(k+m) - ybar_k = (c[k+2m] - 2 c[k+m] + c[k]) / m
        d = (c[2 * mm:] - 2.0 * c[mm:n - mm + 1] + c[:n - 2 * mm + 1]) / mm
        out[j] = math.sqrt(0.5 * np.mean(d * d))
    return AllanDeviation(m * tau0, m, out, n)


def allan_variance_theory(tau, *, arw=0.0, bias_instability=0.0, correlation_time=1.0, rrw=0.0):
    """Allan variance of the continuous models at averaging time tau [s] (independent terms
    add): N^2 / tau, Gauss-Markov 2 sigma^2 T^2 / tau^2 (tau/T - 3/2 + 2 e^(-tau/T) -
    e^(-2 tau/T) / 2), rate random walk K^2 tau / 3."""
    tau = np.asarray(tau, dtype=float)
    x = tau / correlation_time
    gm = 2.0 * bias_instability ** 2 / x ** 2 * (x - 1.5 + 2.0 * np.exp(-x) - 0.5 * np.exp(-2.0 * x))
    return arw ** 2 / tau + gm + rrw ** 2 * tau / 3.0


def allan_edf(n: int, m, kind: str) -> np.ndarray:
    """Equivalent degrees of freedom of the overlapping Allan variance of n samples at
    averaging factors m, for white FM ("white") or random-walk FM ("rw") noise (Howe, Allan
    and Barnes 1981, the approximations of IEEE Std 1139 / NIST SP 1065 table 5)."""
    m = np.asarray(m, dtype=float)
    N = float(n)
    if kind == "white":
        return (3.0 * (N - 1.0) / (2.0 * m) - 2.0 * (N - 2.0) / N) * 4.0 * m * m / (4.0 * m * m + 5.0)
    if kind == "rw":
        return (N - 2.0) / m * ((N - 1.0) ** 2 - 3.0 * m * (N - 1.0) + 4.0 * m * m) / (N - 3.0) ** 2
    raise ValueError(f"allan_edf: kind must be 'white' or 'rw', got {kind!r}")
