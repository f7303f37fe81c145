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

The package's modules, by job (everything is importable from ``inslab.noise`` itself):
:mod:`.layout` (channels, packed coefficients, state rows: constants), :mod:`.generator`
(the counter-based generator and its normals, the members' keys), :mod:`.discretisation`
(the exact discretisation, the innovations form, the stationary start and the hand-over, one
member's step terms), :mod:`.blocked` (the batch kernels' blocked generator),
:mod:`.sequence` (a member's whole noise sequence), :mod:`.allan` (Allan deviation).
"""
from __future__ import annotations

from inslab._kernels.geodesy import (  # noqa: F401
    fma_intrinsic,
)
from inslab.scenario import (  # noqa: F401
    NoiseSettings,
)
from inslab.noise.layout import (  # noqa: F401
    CH_GYRO,
    CH_ACCEL,
    CH_RRW,
    CH_GYRO0,
    CH_ACCEL0,
    N_CHANNELS,
    PAIRS_PER_STEP,
    ALIGNMENT_STEP0,
    P_GPHI,
    P_GS,
    P_GG,
    P_GV,
    P_RRW,
    P_APHI,
    P_AS,
    P_AG,
    P_AV,
    N_PACKED,
    S_GYRO,
    S_RRW,
    S_ACCEL,
    N_STATE,
    KINDS,
    NOISE_SPAWN_TAG,
)
from inslab.noise.generator import (  # noqa: F401
    _M1,
    _M2,
    _S30,
    _S27,
    _S31,
    _S32,
    _LOW32,
    _mix64,
    _G1,
    _G2,
    _S33,
    _ONE64,
    _ALT,
    _P1,
    _P2,
    _P4,
    _P8,
    _S56,
    gamma,
    hash64,
    _bitcast,
    _fma32,
    _fma64,
    _f32_bits,
    _bits_f32,
    _F32,
    _LOGP,
    _SP1,
    _SP2,
    _SP3,
    _CP1,
    _CP2,
    _CP3,
    _ANG30,
    _QUARTER_PI32,
    _ONE32,
    _MHALF32,
    _LOW30_32,
    _Q1_32,
    _Q2_32,
    _ZERO32,
    _ONE_32,
    _OCTANT32,
    _U32_SCALE,
    _U32_HALF,
    _SQRTH_BITS32,
    _LOG_OFFSET32,
    _MANTISSA32,
    _ALL32,
    _S23_32,
    _BIAS32,
    _LOGP32,
    _LR0,
    _LR1,
    _LR2,
    _LR3,
    _LR4,
    _LR5,
    _LR6,
    _M2LN2_32,
    _MTWO32,
    _radius2_32,
    _radius32,
    _cos_sin32,
    _box_muller32,
    _box_muller,
    normal_pair,
    normal,
    normals_at,
    normals_kernel,
    normals_numpy,
    member_keys,
)
from inslab.noise.discretisation import (  # noqa: F401
    run_noise,
    innovations,
    prediction_variance,
    _innovations,
    continue_states,
    pack,
    init_state_at,
    init_state,
    init_states_at,
    init_states,
    CHANNEL_COEF,
    N_STEP_CHANNELS,
    W_PAIRS,
    _pair_on,
    step_terms,
)
from inslab.noise.blocked import (  # noqa: F401
    BLOCK_STEPS,
    pair_range,
    block_setup,
    block_work,
    block_fill,
    groups_on,
    STATE_ROWS,
    _w,
    _innovation,
    block_terms,
)
from inslab.noise.sequence import (  # noqa: F401
    _gm_filter,
    sequence,
    _sequence_kernel,
    sequence_kernel,
)
from inslab.noise.allan import (  # noqa: F401
    AllanDeviation,
    octave_factors,
    allan_deviation,
    allan_variance_theory,
    allan_edf,
)
