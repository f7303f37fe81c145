"""The counter-based generator: SplitMix64 streams keyed per member, Box-Muller normals in
float32 by branch-free polynomials (vectorising over members), their float64 NumPy twin, the
members' keys."""
from __future__ import annotations

import math

import numpy as np
from numba import njit
from numba import types as nbt

from inslab._kernels.geodesy import fma_intrinsic
from inslab.noise.layout import NOISE_SPAWN_TAG, PAIRS_PER_STEP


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
    # ~hi converted as a signed int32 (one instruction; the unsigned conversion is five on
    # AVX2): where v is used (e == 0, u >= 1/sqrt 2, so hi > 2^31) ~hi < 2^31 is non-negative
    # and both conversions round the same integer, so the value is the same
    v = _fma32(_F32(np.int32(hi ^ _ALL32)), _U32_SCALE, _U32_HALF)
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
def _radius32(hi):
    """The Box-Muller radius r = sqrt(-2 ln u1) of the high half hi (uint32) of a hash, in
    float32 (:func:`_radius2_32`, then the float32 square root)."""
    return math.sqrt(_radius2_32(hi))


@njit(cache=True, inline="always")
def _box_muller32(hi, lo):
    """The two normals of the 32-bit halves hi, lo (uint32) of a hash in float32: r =
    sqrt(-2 ln u1), (r cos, r sin)."""
    r = _radius32(hi)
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
