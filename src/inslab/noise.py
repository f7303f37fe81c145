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

    d_k = N / sqrt(tau) w_k + b_k + r_k,

(the white part has the variance N^2 / tau, so its integral over the step has exactly the
variance N^2 tau of the continuous angle random walk), with

    b_(k+1) = exp(-tau/T) b_k + sigma sqrt(1 - exp(-2 tau/T)) w'_k,   b_0 ~ N(0, sigma^2),
    r_(k+1) = r_k + K sqrt(tau) w''_k,                               r_0 = 0,

the exact transition of the Gauss-Markov and the random-walk states over tau (the Gauss-Markov
state starts in its stationary distribution). The kernels draw the sum of the white and the
Gauss-Markov parts, a stationary ARMA(1, 1) sequence, through its steady-state innovations
form (:func:`innovations`): x_k + s e_k with x_(k+1) = phi x_k + g e_k, started in its
stationary law, which has exactly the same joint distribution with one normal per axis and
step instead of two.

The unit normals w come from a counter-based generator: :func:`normal_pair` takes output
number 16 step + pair of the member's SplitMix64 stream (seed and increment from its key:
:func:`hash64`) and turns the 64 bits into two normals by Box-Muller, evaluated in float32
by branch-free polynomials so that loops over members vectorise (within 3.4e-6 of the
float64 definition, :func:`normals_numpy`). A member's sequence is a pure function of its
key, so it is the same whatever the chunking, the number of threads or the order of the
members; the batch kernel draws 16 steps for a block of 8 members at once
(:func:`block_setup`, :func:`block_fill`, :func:`block_terms`), the same bits as
:func:`step_terms`. Member keys come from :class:`numpy.random.SeedSequence`:
:func:`member_keys`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numba import types as nbt

from inslab._kernels.geodesy import fma_intrinsic
from inslab.scenario import NoiseSettings

# -- channels of the generator ----------------------------------------------------------------
#: channel numbers: a normal is (key, step, channel); channels 2p and 2p+1 share one hash
CH_GYRO = 0         # 3: gyro innovation x, y, z (white noise + Gauss-Markov, innovations form)
CH_ACCEL = 3        # 2: accel innovation x, y (white noise + Gauss-Markov, innovations form)
CH_RRW = 5          # 3: gyro rate random walk drive (last: the sets without it draw fewer pairs)
CH_GYRO0 = 8        # 3: gyro predictor initial state (step 0)
CH_ACCEL0 = 11      # 2: accel predictor initial state (step 0)
N_CHANNELS = 13
#: channel pairs per step (the counter is step * PAIRS_PER_STEP + pair)
PAIRS_PER_STEP = 16
#: the generator's step of alignment step 0: a member's alignment draws come from the same
#: stream (key) as its navigation draws, at steps ALIGNMENT_STEP0 + k (k = 0, 1, ... the
#: alignment's steps), which no navigation reaches (2^40 steps)
ALIGNMENT_STEP0 = 1 << 40

# -- packed coefficients (kernel layout): per axis, of innovations() --------------------------
P_GPHI = 0      # 3: exp(-tau / T)
P_GS = 3        # 3: innovation standard deviation sqrt(P + N^2 / tau)
P_GG = 6        # 3: predictor gain phi P / sqrt(P + N^2 / tau)
P_GV = 9        # 3: predictor standard deviation sqrt(sigma^2 - P) (initial state)
P_RRW = 12      # 3: K sqrt(tau)
P_APHI = 15     # 2: as P_GPHI .. P_GV for the accelerometers
P_AS = 17       # 2
P_AG = 19       # 2
P_AV = 21       # 2
N_PACKED = 23

# -- per-member noise state -------------------------------------------------------------------
S_GYRO = 0      # 3: gyro predictor [rad/s]
S_RRW = 3       # 3: gyro rate random walk state [rad/s]
S_ACCEL = 6     # 2: accel predictor [m/s^2]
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

_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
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


_G1 = np.uint64(0xFF51AFD7ED558CCD)
_G2 = np.uint64(0xC4CEB9FE1A85EC53)
_S33 = np.uint64(33)
_ONE64 = np.uint64(1)
_ALT = np.uint64(0xAAAAAAAAAAAAAAAA)
_P1 = np.uint64(0x5555555555555555)
_P2 = np.uint64(0x3333333333333333)
_P4 = np.uint64(0x0F0F0F0F0F0F0F0F)
_P8 = np.uint64(0x0101010101010101)
_S56 = np.uint64(56)


@njit(cache=True, inline="always")
def gamma(k1):
    """The odd increment of a member's stream from its key k1: ``mixGamma`` of Java's
    SplittableRandom (Steele, Lea and Flood 2014): the MurmurHash3 finaliser, made odd, and
    with its bits flipped alternately if it has fewer than 24 bit transitions (branch-free)."""
    z = (k1 ^ (k1 >> _S33)) * _G1
    z = (z ^ (z >> _S33)) * _G2
    z = (z ^ (z >> _S33)) | _ONE64
    t = z ^ (z >> _ONE64)   # popcount (SWAR) of the bit transitions
    t = t - ((t >> _ONE64) & _P1)
    t = (t & _P2) + ((t >> np.uint64(2)) & _P2)
    t = (((t + (t >> np.uint64(4))) & _P4) * _P8) >> _S56
    return z ^ (_ALT if t < np.uint64(24) else np.uint64(0))


@njit(cache=True, inline="always")
def hash64(k0, k1, counter):
    """64 random bits of (key k0, k1; counter): output ``counter`` of the SplitMix64 generator
    (Steele, Lea and Flood 2014; Java's SplittableRandom) with seed k0 and increment
    gamma(k1): the splitmix64 finaliser of k0 + counter * gamma(k1) (mod 2^64)."""
    return _mix64(k0 + counter * gamma(k1))


# -- the uniform -> normal transform of the kernels (Box-Muller, branch-free, vectorisable) ---
def _bitcast(src, dst, width, is_float):
    """An intrinsic reinterpreting the bits of a scalar of type src as type dst (same width)."""
    from llvmlite import ir
    from numba.extending import intrinsic

    target = (ir.DoubleType() if width == 64 else ir.FloatType()) if is_float else ir.IntType(width)

    @intrinsic
    def bitcast(typingctx, x):
        def codegen(context, builder, signature, args):
            return builder.bitcast(args[0], target)

        return dst(src), codegen

    return bitcast


# a * b + c rounded once in float32 (llvm.fma): the same result in scalar and vectorised code
_fma32 = fma_intrinsic(nbt.float32)
_fma64 = fma_intrinsic()   # float64
_f32_bits = _bitcast(nbt.float32, nbt.uint32, 32, False)
_bits_f32 = _bitcast(nbt.uint32, nbt.float32, 32, True)

_F32 = np.float32
#: ln(1 + x) = x - x^2 / 2 + x^3 P(x) on [1/sqrt 2 - 1, sqrt 2 - 1]: the coefficients of P
#: (degree 6, highest first), a least-squares fit of (ln(1 + x) - x + x^2/2) / x^3 at 20001
#: Chebyshev nodes of the interval (numpy.polynomial.Chebyshev.fit, rounded to float32):
#: |error| < 6e-8 in ln(1 + x), tested against numpy.log1p (test_noise.py). (Cephes' logf
#: uses degree 8 for 1e-7 relative; two terms fewer here, at the accuracy float32 gives.)
_LOGP = (9.2722080648e-02, -1.4118456841e-01, 1.4676409960e-01, -1.6592854261e-01, 1.9985127449e-01,
         -2.5000920892e-01, 3.3333408833e-01)
# sin, cos on [-pi/4, pi/4]: Cephes' sinf and cosf polynomials (absolute error < 1e-7)
_SP1, _SP2, _SP3 = _F32(-1.6666654611e-1), _F32(8.3321608736e-3), _F32(-1.9515295891e-4)
_CP1, _CP2, _CP3 = _F32(4.166664568298827e-2), _F32(-1.388731625493765e-3), _F32(2.443315711809948e-5)
_ANG30 = _F32(0.5 * math.pi * 2.0 ** -30)   # radians per unit of the angle's low 30 bits
_QUARTER_PI32 = _F32(0.25 * math.pi)
_ONE32 = _F32(1.0)
_MHALF32 = _F32(-0.5)
_LOW30_32 = np.uint32(0x3FFFFFFF)
_Q1_32 = np.uint32(0x40000000)
_Q2_32 = np.uint32(0x80000000)
_ZERO32 = np.uint32(0)
_ONE_32 = np.uint32(1)
_OCTANT32 = np.uint32(1 << 29)                         # pi/4 in units of 2 pi 2^-32


_U32_SCALE = _F32(2.0 ** -32)
_U32_HALF = _F32(2.0 ** -33)
_SQRTH_BITS32 = np.uint32(0x3F3504F3)                 # the bits of 1/sqrt 2 in float32
_LOG_OFFSET32 = np.uint32(0x3F800000 - 0x3F3504F3)
_MANTISSA32 = np.uint32(0x007FFFFF)
_ALL32 = np.uint32(0xFFFFFFFF)
_S23_32 = np.uint32(23)
_BIAS32 = np.int32(127)
_LOGP32 = tuple(_F32(c) for c in _LOGP)
_LR0, _LR1, _LR2, _LR3, _LR4, _LR5, _LR6 = (_F32(-2.0) * c for c in _LOGP32)
_M2LN2_32 = _F32(-2.0 * math.log(2.0))
_MTWO32 = _F32(-2.0)


@njit(cache=True, inline="always")
def _radius2_32(hi):
    """-2 ln u, u = (hi + 0.5) 2^-32, for a uint32 hi, in float32 (8 lanes of AVX2): u's
    exponent and mantissa by bit operations on its float32 value, ln of the mantissa by the
    polynomial above; where u >= 1/sqrt 2 (exponent 0 after centring) x = u - 1 is taken as
    -(1 - u) = -(~hi + 0.5) 2^-32 so that it keeps its relative precision as u -> 1 (the
    small radii). Relative error < 3e-7."""
    f = _fma32(_F32(hi), _U32_SCALE, _U32_HALF)
    b = np.uint32(_f32_bits(f) + _LOG_OFFSET32)
    e = np.int32(np.int32(b >> _S23_32) - _BIAS32)
    x = _bits_f32(np.uint32((b & _MANTISSA32) + _SQRTH_BITS32)) - _ONE32
    v = _fma32(_F32(np.uint32(hi ^ _ALL32)), _U32_SCALE, _U32_HALF)
    x = -v if e == 0 else x
    z = x * x
    # -2 ln(1 + x) = -2 x + x^2 - 2 x^3 P(x): the factor -2 in the coefficients (exact)
    p = _fma32(_fma32(_fma32(_fma32(_fma32(_fma32(_LR0, x, _LR1), x, _LR2), x, _LR3), x, _LR4), x, _LR5), x, _LR6)
    return _fma32(_F32(e), _M2LN2_32, _fma32(x * z, p, _fma32(_MTWO32, x, z)))


@njit(cache=True, inline="always")
def _cos_sin32(lo):
    """cos and sin of theta = 2 pi lo 2^-32 for a uint32 lo [float32]: with t = lo + 2^29 (mod
    2^32), theta = q pi/2 + x for the quadrant q = t >> 30 and x = (t mod 2^30) pi/2 2^-30 -
    pi/4 in [-pi/4, pi/4); cos x and sin x by the polynomials above (absolute error < 3e-7),
    then the quadrant's rotation: swapped for q odd, signs flipped by bit operations (the sign
    of cos for q = 1, 2: bit 30 xor bit 31 of t; of sin for q = 2, 3: bit 31)."""
    # (numba widens uint32 operations to 64 bits: the np.uint32 casts keep the lanes 32-bit)
    t = np.uint32(lo + _OCTANT32)
    x = _fma32(_F32(np.uint32(t & _LOW30_32)), _ANG30, -_QUARTER_PI32)   # [-pi/4, pi/4)
    x2 = x * x
    s = _fma32(x * x2, _fma32(_fma32(_SP3, x2, _SP2), x2, _SP1), x)
    c = _fma32(x2 * x2, _fma32(_fma32(_CP3, x2, _CP2), x2, _CP1), _fma32(_MHALF32, x2, _ONE32))
    odd = np.uint32(t & _Q1_32) != _ZERO32
    c1 = s if odd else c
    s1 = c if odd else s
    sign_c = np.uint32(np.uint32(t ^ np.uint32(t << _ONE_32)) & _Q2_32)
    sign_s = np.uint32(t & _Q2_32)
    return _bits_f32(np.uint32(_f32_bits(c1) ^ sign_c)), _bits_f32(np.uint32(_f32_bits(s1) ^ sign_s))


@njit(cache=True, inline="always")
def _box_muller32(hi, lo):
    """The two normals of the 32-bit halves hi, lo (uint32) of a hash in float32: r =
    sqrt(-2 ln u1), (r cos, r sin)."""
    r = math.sqrt(_radius2_32(hi))
    c, s = _cos_sin32(lo)
    return r * c, r * s


@njit(cache=True, inline="always")
def _box_muller(hi, lo):
    """:func:`_box_muller32` as float64 values (exact conversions)."""
    a, b = _box_muller32(hi, lo)
    return float(a), float(b)


@njit(cache=True, inline="always")
def normal_pair(k0, k1, step, pair):
    """Two independent unit normals of (key, step, channel pair) by Box-Muller.

    The high 32 bits of the hash give u1 = (hi + 0.5) 2^-32 in (0, 1) (so the radius is at
    most sqrt(66 ln 2) = 6.76), the low 32 bits the angle 2 pi lo 2^-32. The kernels evaluate
    ln, cos and sin by branch-free polynomials, the angle part in float32 (:func:`_radius2_32`,
    :func:`_cos_sin32`): within 3.4e-6 of the float64 library values that :func:`normals_numpy`
    uses, and loops over members vectorise (:func:`block_fill`).
    """
    h = hash64(k0, k1, np.uint64(step) * np.uint64(PAIRS_PER_STEP) + np.uint64(pair))
    return _box_muller(np.uint32(h >> _S32), np.uint32(h & _LOW32))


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


def normals_kernel(k0: int, k1: int, steps, channels) -> np.ndarray:
    """The kernels' normals of (key, steps[n], channels[n]) (:func:`normal`), as an array."""
    steps = np.ascontiguousarray(steps, dtype=np.int64)
    channels = np.ascontiguousarray(channels, dtype=np.int64)
    out = np.empty(steps.shape[0])
    normals_at(np.uint64(k0), np.uint64(k1), steps, channels, out)
    return out


def normals_numpy(k0: int, k1: int, steps, channels) -> np.ndarray:
    """The normals of the generator's definition, computed with NumPy's uint64 arithmetic and
    float64 library functions (an independent implementation, for the tests and the twin):
    the kernels' values (:func:`normal`, float32 polynomials) are within 3.4e-6 of these
    (tests/test_noise.py states the bound)."""
    steps = np.asarray(steps, dtype=np.uint64)
    channels = np.asarray(channels, dtype=np.int64)
    with np.errstate(over="ignore"):
        ctr = steps * np.uint64(PAIRS_PER_STEP) + (channels // 2).astype(np.uint64)

        def mix(z):
            z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
            z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
            return z ^ (z >> np.uint64(31))

        # the increment: Java SplittableRandom's mixGamma of k1
        z = np.uint64(k1)
        z = (z ^ (z >> np.uint64(33))) * np.uint64(0xFF51AFD7ED558CCD)
        z = (z ^ (z >> np.uint64(33))) * np.uint64(0xC4CEB9FE1A85EC53)
        z = (z ^ (z >> np.uint64(33))) | np.uint64(1)
        if int(np.bitwise_count(z ^ (z >> np.uint64(1)))) < 24:
            z ^= np.uint64(0xAAAAAAAAAAAAAAAA)
        h = mix(np.uint64(k0) + ctr * z)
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


def run_noise(scenario, tau: float, members: int, keys=None, states=None):
    """The noise arguments of the direct kernels for a run: (packed coefficients, keys
    (members, 2) uint64, states (members, N_STATE) at step 0); empty arrays when the noise
    is off (the kernels' noise-free path). ``keys`` default: members 0.. of
    ``scenario.noise.seed``; ``states`` default: drawn from the stationary law
    (:func:`init_states`), else these (e.g. what an alignment hands over,
    :func:`continue_states`; copied)."""
    p = pack(scenario.noise, tau)
    if not p.size:
        return p, np.zeros((0, 2), dtype=np.uint64), np.zeros((0, N_STATE))
    if keys is None:
        keys = member_keys(scenario.noise.seed, members)
    keys = np.ascontiguousarray(keys, dtype=np.uint64)
    if keys.shape != (members, 2):
        raise ValueError(f"noise_keys: expected shape ({members}, 2), got {keys.shape}")
    if states is None:
        states = np.empty((members, N_STATE))
        init_states(p, keys, states)
    else:
        states = np.array(states, dtype=float, order="C")
        if states.shape != (members, N_STATE):
            raise ValueError(f"noise_states: expected shape ({members}, {N_STATE}), got {states.shape}")
    return p, keys, states


# -- coefficients ----------------------------------------------------------------------------
def innovations(white: float, sigma: float, corr_time: float, tau: float):
    """The steady-state innovations form of one axis's held white noise plus Gauss-Markov term
    at step tau [s] (``docs/stochastic.md``, "The innovations form"): (phi, s, g, v).

    d_k = N / sqrt(tau) w_k + b_k (white density N [unit s^0.5], Gauss-Markov b of standard
    deviation sigma and correlation time T [s], stationary) is an ARMA(1, 1) sequence; it has
    the same joint law as d_k = x_k + s e_k, x_(k+1) = phi x_k + g e_k with e_k independent
    unit normals and x_0 ~ N(0, v^2), where P is the stationary prediction-error variance of
    b (the positive root of the Riccati equation P = phi^2 P a^2 / (P + a^2) + q^2, a^2 =
    N^2 / tau, q^2 = sigma^2 (1 - phi^2)), s^2 = P + a^2, g = phi P / s, v^2 = sigma^2 - P.
    One normal per step instead of two. Axis off (N = sigma = 0): all zero.
    """
    return _innovations(white, sigma, corr_time, tau)[:4]


def prediction_variance(white: float, sigma: float, corr_time: float, tau: float) -> float:
    """P [unit^2]: the variance of b_k - x_k, the Gauss-Markov state's error about the
    innovations form's predictor x_k at step tau (:func:`innovations`); 0 when the predictor
    is the state itself (no white noise, a constant bias, or the axis off)."""
    return _innovations(white, sigma, corr_time, tau)[4]


def _innovations(white, sigma, corr_time, tau):
    """(phi, s, g, v, P) of :func:`innovations` and :func:`prediction_variance`."""
    a2 = white * white / tau
    one_m_phi2 = -math.expm1(-2.0 * tau / corr_time)
    phi = math.exp(-tau / corr_time)
    total = a2 + sigma * sigma
    if total == 0.0:   # the axis is off
        return phi, 0.0, 0.0, 0.0, 0.0
    if one_m_phi2 <= 0.0:   # a bias that does not move within the step: a constant
        return phi, math.sqrt(a2), 0.0, sigma, 0.0
    # in units of the total variance (so that nothing underflows for long correlation times):
    # P^2 + b P - (q a)^2 = 0 with b = (1 - phi^2)(a^2 - sigma^2), q^2 = sigma^2 (1 - phi^2); the
    # positive root by the form without cancellation
    an, sn = a2 / total, sigma * sigma / total
    b = one_m_phi2 * (an - sn)
    qa = math.sqrt(sn * an * one_m_phi2)
    root = math.hypot(b, 2.0 * qa)
    pn = qa * (2.0 * qa / (b + root)) if b > 0.0 else 0.5 * (root - b)
    unit = math.sqrt(total)
    sdn = math.sqrt(pn + an)
    gn = phi * pn / sdn
    # s = sqrt(P + a^2), g = phi P / s; the stationary predictor's Var x = g^2 / (1 - phi^2)
    # (= sigma^2 - P, without its cancellation)
    return phi, sdn * unit, gn * unit, gn / math.sqrt(one_m_phi2) * unit, pn * total


def continue_states(noise: NoiseSettings, tau_from: float, tau_to: float, keys, states,
                    normals=None) -> np.ndarray:
    """The noise states (members, N_STATE) that continue, at step ``tau_to`` [s], the
    processes whose states at step ``tau_from`` are ``states`` (the hand-off from alignment to
    navigation: one bias instability and one rate random walk per axis through both).

    The rate random walk is the state itself (copied). The innovations form's predictor x
    depends on the step: b ~ N(x, P1) given the past (P the prediction variance,
    :func:`prediction_variance`); the stationary form at the new step assumes b ~ N(x', P2)
    given the past and x'.

    - P2 <= P1 (the new step is the finer one): x' = x + sqrt(P1 - P2) z, with one fresh unit
      normal z per axis (the keys' navigation step 0, channels CH_GYRO0 + i, CH_ACCEL0 + i,
      which a navigation started from its stationary law would have used). This is exactly
      the joint law of the continuous process across the hand-off.
    - P2 > P1 (the new step is the coarser one, e.g. alignment at 0.1 s, navigation at 0.5 s):
      no stationary predictor at the new step carries the past's information (it would need
      Var(x' - x) = P1 - P2 < 0), so x' = x: the conditional mean, hence every covariance with
      the past, is kept, and the bias's variance about it is overstated by P2 - P1 at the
      hand-off, decaying as exp(-2 t / T). Where the white noise hides the bias instability
      within a step, P hardly depends on the step: (P2 - P1) / sigma^2 = 1.2e-5 from 0.1 s to
      0.5 s for ARW 0.0059 deg/sqrt(h) with 0.003 deg/h, T = 1 h; 1.2e-3 for a tactical
      0.15 deg/sqrt(h) with 1 deg/h, T = 100 s (docs/stochastic.md, "Alignment to navigation").

    ``normals`` (k0, k1, steps, channels) -> unit normals: default the kernels' own
    (:func:`normals_kernel`).
    """
    if normals is None:
        normals = normals_kernel
    keys = np.asarray(keys, dtype=np.uint64)
    out = np.array(states, dtype=float)
    n = out.shape[0]

    def z(ch):
        return np.array([float(normals(int(k[0]), int(k[1]), np.zeros(1, dtype=np.int64), np.array([ch]))[0])
                         for k in keys])

    def axis(col, white, sigma, corr_time, ch):
        p1 = _innovations(white, sigma, corr_time, tau_from)
        p2 = _innovations(white, sigma, corr_time, tau_to)
        P1, P2 = p1[4], p2[4]
        if P2 < P1:
            out[:, col] += math.sqrt(P1 - P2) * z(ch)

    if n and noise.enabled:
        for i in range(3):
            axis(S_GYRO + i, noise.gyro_arw[i], noise.gyro_bias_instability[i], noise.gyro_correlation_time[i],
                 CH_GYRO0 + i)
        for i in range(2):
            axis(S_ACCEL + i, noise.accel_vrw[i], noise.accel_bias_instability[i], noise.accel_correlation_time[i],
                 CH_ACCEL0 + i)
    return out


def pack(noise: NoiseSettings, tau: float) -> np.ndarray:
    """The kernel coefficients (:data:`N_PACKED`) of the exact discretisation at step tau [s];
    an empty array when the noise is off (the kernels then take their noise-free path)."""
    if not noise.enabled:
        return np.zeros(0)
    p = np.zeros(N_PACKED)
    for i in range(3):
        (p[P_GPHI + i], p[P_GS + i], p[P_GG + i],
         p[P_GV + i]) = innovations(noise.gyro_arw[i], noise.gyro_bias_instability[i],
                                    noise.gyro_correlation_time[i], tau)
        p[P_RRW + i] = noise.gyro_rrw[i] * math.sqrt(tau)
    for i in range(2):
        (p[P_APHI + i], p[P_AS + i], p[P_AG + i],
         p[P_AV + i]) = innovations(noise.accel_vrw[i], noise.accel_bias_instability[i],
                                    noise.accel_correlation_time[i], tau)
    return p


@njit(cache=True, inline="always")
def init_state_at(p, k0, k1, step, state):
    """The noise state at generator step ``step``: the predictors drawn from their stationary
    law (channels CH_GYRO0, CH_ACCEL0 of that step), the random walks zero."""
    for i in range(3):
        state[S_GYRO + i] = p[P_GV + i] * normal(k0, k1, step, CH_GYRO0 + i) if p[P_GV + i] != 0.0 else 0.0
        state[S_RRW + i] = 0.0
    for i in range(2):
        state[S_ACCEL + i] = p[P_AV + i] * normal(k0, k1, step, CH_ACCEL0 + i) if p[P_AV + i] != 0.0 else 0.0


@njit(cache=True, inline="always")
def init_state(p, k0, k1, state):
    """The noise state at step 0 (:func:`init_state_at`)."""
    init_state_at(p, k0, k1, 0, state)


@njit(cache=True)
def init_states_at(p, keys, step, states):
    """:func:`init_state_at` of every member: keys (members, 2), states (members, N_STATE)."""
    for m in range(keys.shape[0]):
        init_state_at(p, keys[m, 0], keys[m, 1], step, states[m])


def init_states(p, keys, states):
    """:func:`init_state` of every member: keys (members, 2), states (members, N_STATE)."""
    init_states_at(p, keys, 0, states)


#: the packed coefficient of each per-step channel 0..7 (zero: the channel is off)
CHANNEL_COEF = np.array([P_GS, P_GS + 1, P_GS + 2, P_AS, P_AS + 1, P_RRW, P_RRW + 1, P_RRW + 2],
                        dtype=np.int64)
N_STEP_CHANNELS = 8
#: channel pairs of a step (pair p holds channels 2p and 2p + 1)
W_PAIRS = N_STEP_CHANNELS // 2


@njit(cache=True, inline="always")
def _pair_on(p, pr):
    """Whether either channel of pair pr is on (its packed coefficient non-zero): one hash
    gives both normals of a pair, so a pair is drawn when either of its channels is on."""
    return p[CHANNEL_COEF[2 * pr]] != 0.0 or p[CHANNEL_COEF[2 * pr + 1]] != 0.0


@njit(cache=True, inline="always")
def step_terms(p, k0, k1, k, state, out, w):
    """The noise terms held during step k into out[0:3] (gyro drift [rad/s]) and out[3:5]
    (accelerometer bias [m/s^2]); then advance ``state`` to step k + 1 (exact transition).

    Per axis: the predictor x plus the innovation s e (white noise plus Gauss-Markov, in the
    innovations form of :func:`innovations`), plus the rate random walk r; then x <- phi x +
    g e, r <- r + K sqrt(tau) w. The pairs that are on (:func:`_pair_on`) are drawn; ``w`` is
    a work array of at least :data:`N_STEP_CHANNELS` zeros (the channels that are off stay
    zero).
    """
    for pr in range(W_PAIRS):
        if _pair_on(p, pr):
            a, b = normal_pair(k0, k1, k, pr)
            w[2 * pr] = a
            w[2 * pr + 1] = b
    for i in range(3):
        out[i] = _fma64(p[P_GS + i], w[CH_GYRO + i], state[S_GYRO + i] + state[S_RRW + i])
        state[S_GYRO + i] = _fma64(p[P_GPHI + i], state[S_GYRO + i], p[P_GG + i] * w[CH_GYRO + i])
        state[S_RRW + i] = _fma64(p[P_RRW + i], w[CH_RRW + i], state[S_RRW + i])
    for i in range(2):
        out[3 + i] = _fma64(p[P_AS + i], w[CH_ACCEL + i], state[S_ACCEL + i])
        state[S_ACCEL + i] = _fma64(p[P_APHI + i], state[S_ACCEL + i], p[P_AG + i] * w[CH_ACCEL + i])


#: steps of normals that the block kernels draw at once (:func:`block_fill`)
BLOCK_STEPS = 16


@njit(cache=True)
def pair_range(p):
    """(first, count): the contiguous range of channel pairs that holds every channel that is
    on (count 0: none). The block kernels draw every pair in it (a pair inside whose channels
    are both off gets normals that its zero coefficients cancel)."""
    first = -1
    last = -1
    for pr in range(W_PAIRS):
        if _pair_on(p, pr):
            if first < 0:
                first = pr
            last = pr
    return (first, last - first + 1) if first >= 0 else (0, 0)


@njit(cache=True, inline="always")
def block_setup(kk, B, p0, npr, k, Z, D):
    """The flat work arrays of :func:`block_fill` for a block of B members with keys kk (2 B;
    k0 then k1), the pair range (p0, npr) and the first step k: element n = (i BLOCK_STEPS +
    s) B + j (pair p0 + i, step ahead s < :data:`BLOCK_STEPS`, member j) holds the SplitMix64
    state k0_j + (16 (k + s) + p0 + i) gamma_j of :func:`hash64` in Z[n] and the advance of
    one fill, 16 BLOCK_STEPS gamma_j, in D[n] (uint64, BLOCK_STEPS npr B each). The product is
    formed mod 2^64 from k, so Z is the same whatever step a chunk starts at."""
    n = 0
    for i in range(npr):
        for s in range(BLOCK_STEPS):
            c = np.uint64(k + s) * np.uint64(PAIRS_PER_STEP) + np.uint64(p0 + i)
            for j in range(B):
                g = gamma(kk[B + j])
                Z[n] = kk[j] + c * g
                D[n] = np.uint64(BLOCK_STEPS * PAIRS_PER_STEP) * g
                n += 1


@njit(cache=True, inline="always")
def block_work(npr, B):
    """The work arrays of :func:`block_setup` and :func:`block_fill` for npr drawn pairs and
    blocks of B members: (Z, D, HI, LO, WA, WB), Z and D uint64 and HI and LO uint32 of
    BLOCK_STEPS npr B elements, WA and WB float32 zeros of BLOCK_STEPS B normals for each of
    the W_PAIRS channel pairs (the pairs outside the drawn range stay zero); all empty when
    npr is 0 (no noise)."""
    nn = BLOCK_STEPS * npr * B
    nw = W_PAIRS * BLOCK_STEPS * B if npr > 0 else 0
    return (np.empty(nn, dtype=np.uint64), np.empty(nn, dtype=np.uint64), np.empty(nn, dtype=np.uint32),
            np.empty(nn, dtype=np.uint32), np.zeros(nw, dtype=np.float32), np.zeros(nw, dtype=np.float32))


@njit(cache=True, inline="always")
def block_fill(Z, D, HI, LO, WA, WB, p0, B):
    """The normals of the next BLOCK_STEPS steps of a block (states Z, advanced by D: see
    :func:`block_setup`; call once per BLOCK_STEPS steps) into WA and WB (float32, of
    :func:`block_work`): the first and the second normal of channel pair q at step ahead s
    for member j at (q BLOCK_STEPS + s) B + j, so that a channel's normals over the steps are
    contiguous (:func:`block_terms`). HI, LO (Z.size) uint32 work: the hashes' halves.

    Two flat loops over the Z.size elements without branches, with a trip count known only
    at run time (so LLVM vectorises them rather than unrolling them into scalar code; and
    long, so that the transform's long dependency chains overlap): the 64-bit hashing (8
    lanes of AVX-512), then the transform in float32 (16 lanes)."""
    for n in range(Z.shape[0]):
        z = Z[n]
        h = _mix64(z)
        Z[n] = z + D[n]
        HI[n] = np.uint32(h >> _S32)
        LO[n] = np.uint32(h & _LOW32)
    o = p0 * BLOCK_STEPS * B
    wa = WA[o:o + Z.shape[0]]   # views: loop-counter indices, no wraparound
    wb = WB[o:o + Z.shape[0]]
    for n in range(Z.shape[0]):
        a, b = _box_muller32(HI[n], LO[n])
        wa[n] = a
        wb[n] = b


@njit(cache=True)
def groups_on(p):
    """(gyro, rate random walk, accelerometer): whether any gyro channel, any gyro rate random
    walk, any accelerometer channel (or initial state) is on, from the packed coefficients
    (:func:`block_terms` skips the groups that are off)."""
    gyro = False
    rrw = False
    for i in range(3):
        gyro = gyro or p[P_GS + i] != 0.0 or p[P_GV + i] != 0.0
        rrw = rrw or p[P_RRW + i] != 0.0
    accel = False
    for i in range(2):
        accel = accel or p[P_AS + i] != 0.0 or p[P_AV + i] != 0.0
    return gyro or rrw, rrw, accel


#: rows of one noise state in a block's buffer: its value at the steps ahead 0 .. BLOCK_STEPS
STATE_ROWS = BLOCK_STEPS + 1


@njit(cache=True, inline="always")
def _w(WA, WB, c, L, n):
    """The normal of channel c at element n (step ahead s, member j: n = s B + j) of
    :func:`block_fill`'s arrays: WA holds the even, WB the odd channels, a pair's BLOCK_STEPS B
    normals (L) after the other (c is a constant in the kernels: the choice is made at compile
    time)."""
    return WA[c // 2 * L + n] if c % 2 == 0 else WB[c // 2 * L + n]


@njit(cache=True, inline="always")
def _innovation(xb, B, i_out, i_c, i_x, n, sd, e, f, g):
    """One axis of :func:`block_terms` without a random walk at element n: the constant
    (xb[i_c + n]) plus the predictor x (xb[i_x + n]) plus the innovation sd e into
    xb[i_out + n], then x <- f x + g e at the next step, B elements on (the order of
    :func:`step_terms`' operations; e float32)."""
    x = xb[i_x + n]
    e = float(e)
    xb[i_out + n] = xb[i_c + n] + _fma64(sd, e, x)
    xb[i_x + n + B] = _fma64(f, x, g * e)


@njit(cache=True, inline="always")
def block_terms(p, WA, WB, xb, B, ns, r_s, r_c, r_d, r_b, gyro, rrw, accel):
    """:func:`step_terms` for the next ns <= BLOCK_STEPS steps of a block of B members, from the
    normals WA, WB of :func:`block_fill`, in the block's flat structure-of-arrays buffer xb
    (row r holds member j at r B + j): noise state k at step ahead s in row r_s + k
    STATE_ROWS + s (row s = 0 holds the state at the first step on entry, and the state
    after the ns steps on return). The constant plus the noise term of step ahead s go to
    row r_d + i BLOCK_STEPS + s for the gyro drift of axis i [rad/s], r_b + i BLOCK_STEPS + s
    for the accelerometer bias [m/s^2]; the constants are read from rows r_c + t
    BLOCK_STEPS + s (t: gyro 0-2, accelerometer 3-4; the same value at every s).

    The noise does not depend on the motion, so a whole fill's terms are formed at once:
    with n = s B + j every access is at a fixed offset from xb or from WA, WB plus n, and
    each state's recursion reads at n what the element B earlier wrote at n + B, so each
    group (``gyro``, ``rrw``, ``accel`` of :func:`groups_on`; the groups that are off are
    skipped, their terms and states stay zero) is one loop that vectorises with vectors of
    up to B members. The same numbers as :func:`step_terms` member by member (a channel that
    is off has a zero coefficient or reads a zero normal; a rate random walk that is off
    adds an exact 0.0)."""
    m = ns * B
    L = BLOCK_STEPS * B
    S = STATE_ROWS * B
    x0 = r_s * B + S_GYRO * S
    r0 = r_s * B + S_RRW * S
    e0 = r_s * B + S_ACCEL * S
    d0 = r_d * B
    b0 = r_b * B
    c0 = r_c * B
    if gyro:
        f0, f1, f2 = p[P_GPHI], p[P_GPHI + 1], p[P_GPHI + 2]
        s0, s1, s2 = p[P_GS], p[P_GS + 1], p[P_GS + 2]
        g0, g1, g2 = p[P_GG], p[P_GG + 1], p[P_GG + 2]
        if rrw:
            k0, k1, k2 = p[P_RRW], p[P_RRW + 1], p[P_RRW + 2]
            for n in range(m):
                # gyro axes: the innovations form of the white noise + Gauss-Markov, rate random walk
                x = xb[x0 + n]
                rr = xb[r0 + n]
                e = float(_w(WA, WB, CH_GYRO, L, n))
                xb[d0 + n] = xb[c0 + n] + _fma64(s0, e, x + rr)
                xb[x0 + n + B] = _fma64(f0, x, g0 * e)
                xb[r0 + n + B] = _fma64(k0, float(_w(WA, WB, CH_RRW, L, n)), rr)
                x = xb[x0 + S + n]
                rr = xb[r0 + S + n]
                e = float(_w(WA, WB, CH_GYRO + 1, L, n))
                xb[d0 + L + n] = xb[c0 + L + n] + _fma64(s1, e, x + rr)
                xb[x0 + S + n + B] = _fma64(f1, x, g1 * e)
                xb[r0 + S + n + B] = _fma64(k1, float(_w(WA, WB, CH_RRW + 1, L, n)), rr)
                x = xb[x0 + 2 * S + n]
                rr = xb[r0 + 2 * S + n]
                e = float(_w(WA, WB, CH_GYRO + 2, L, n))
                xb[d0 + 2 * L + n] = xb[c0 + 2 * L + n] + _fma64(s2, e, x + rr)
                xb[x0 + 2 * S + n + B] = _fma64(f2, x, g2 * e)
                xb[r0 + 2 * S + n + B] = _fma64(k2, float(_w(WA, WB, CH_RRW + 2, L, n)), rr)
        else:
            for n in range(m):
                # gyro axes (the rate random walk states stay zero)
                _innovation(xb, B, d0, c0, x0, n, s0, _w(WA, WB, CH_GYRO, L, n), f0, g0)
                _innovation(xb, B, d0 + L, c0 + L, x0 + S, n, s1, _w(WA, WB, CH_GYRO + 1, L, n), f1, g1)
                _innovation(xb, B, d0 + 2 * L, c0 + 2 * L, x0 + 2 * S, n, s2, _w(WA, WB, CH_GYRO + 2, L, n),
                            f2, g2)
    if accel:
        h0, h1 = p[P_APHI], p[P_APHI + 1]
        v0, v1 = p[P_AS], p[P_AS + 1]
        a0, a1 = p[P_AG], p[P_AG + 1]
        for n in range(m):
            # accelerometer axes
            _innovation(xb, B, b0, c0 + 3 * L, e0, n, v0, _w(WA, WB, CH_ACCEL, L, n), h0, a0)
            _innovation(xb, B, b0 + L, c0 + 4 * L, e0 + S, n, v1, _w(WA, WB, CH_ACCEL + 1, L, n), h1, a1)
    for k in range(N_STATE):   # the states after the ns steps: the next fill's first step
        for j in range(B):
            xb[r_s * B + k * S + j] = xb[r_s * B + k * S + m + j]


# -- sequences in NumPy (the twin's input, the Allan tests) -------------------------------------
def _gm_filter(phi: float, q: float, x0: float, w: np.ndarray) -> np.ndarray:
    """x_k, k = 0..n-1 of x_(k+1) = phi x_k + q w_k from x_0 (scipy's lfilter, exact)."""
    from scipy.signal import lfilter

    n = w.size
    drive = np.empty(n)
    drive[0] = x0
    drive[1:] = q * w[:-1]
    return lfilter([1.0], [1.0, -phi], drive)


def sequence(noise: NoiseSettings, tau: float, key, n_steps: int, normals=None, *, step0: int = 0,
             state0=None, return_state: bool = False):
    """The noise terms of one member over steps step0 .. step0 + n_steps - 1, computed with
    NumPy: (n_steps, 5): gyro drift x, y, z [rad/s], accelerometer bias x, y [m/s^2].

    A second implementation of the kernels' recursions (scipy's lfilter, cumulative sums; the
    coefficients of :func:`innovations`) on the unit normals ``normals(k0, k1, steps,
    channels)``: by default :func:`normals_numpy` (the generator's float64 definition; then
    within ~1e-6 relative of the kernels' terms);
    with :func:`normals_kernel` (the kernels' own normals) the same numbers as the kernels'
    :func:`step_terms` to round-off, which is what the twins of the direct kernels are fed.
    ``state0`` (N_STATE,): the noise state at step0 (default: drawn from the stationary law at
    step0, as :func:`init_state_at`); ``return_state``: also return the state after the last
    step, as (terms, state).
    """
    if normals is None:
        normals = normals_numpy
    k0, k1 = int(key[0]), int(key[1])
    out = np.zeros((n_steps, 5))
    end = np.zeros(N_STATE)
    if not noise.enabled:
        return (out, end) if return_state else out
    steps = np.arange(step0, step0 + n_steps, dtype=np.uint64)

    def w(ch):
        return normals(k0, k1, steps, np.full(n_steps, ch))

    def w0(ch):
        return float(normals(k0, k1, np.full(1, step0, dtype=np.uint64), np.array([ch]))[0])

    def innovation_terms(white, sigma, corr_time, ch, ch0, col):
        """White noise + Gauss-Markov of one axis: x + s e, x from its start; the state after."""
        phi, sd, g, v = innovations(white, sigma, corr_time, tau)
        if not (sd or v):
            return 0.0, 0.0
        e = w(ch)
        x0 = v * w0(ch0) if state0 is None else float(state0[col])
        x = _gm_filter(phi, g, x0, e)
        return x + sd * e, phi * x[-1] + g * e[-1]

    for i in range(3):
        terms, end[S_GYRO + i] = innovation_terms(noise.gyro_arw[i], noise.gyro_bias_instability[i],
                                                  noise.gyro_correlation_time[i], CH_GYRO + i, CH_GYRO0 + i,
                                                  S_GYRO + i)
        out[:, i] += terms
        r0 = 0.0 if state0 is None else float(state0[S_RRW + i])
        end[S_RRW + i] = r0
        if noise.gyro_rrw[i]:
            inc = noise.gyro_rrw[i] * math.sqrt(tau) * w(CH_RRW + i)
            r = r0 + np.concatenate([[0.0], np.cumsum(inc)])
            out[:, i] += r[:-1]
            end[S_RRW + i] = r[-1]
        elif r0:
            out[:, i] += r0
    for i in range(2):
        terms, end[S_ACCEL + i] = innovation_terms(noise.accel_vrw[i], noise.accel_bias_instability[i],
                                                   noise.accel_correlation_time[i], CH_ACCEL + i,
                                                   CH_ACCEL0 + i, S_ACCEL + i)
        out[:, 3 + i] += terms
    return (out, end) if return_state else out


@njit(cache=True)
def _sequence_kernel(p, k0, k1, n_steps, out):
    state = np.empty(N_STATE)
    init_state(p, k0, k1, state)
    buf = np.empty(5)
    w = np.zeros(N_STEP_CHANNELS)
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
