"""The exact discretisation at the step tau [s]: the innovations form, the packed coefficients,
the stationary start and the hand-over from an alignment, one member's step terms."""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from inslab.scenario import NoiseSettings
from inslab.noise.layout import (
    CH_ACCEL,
    CH_ACCEL0,
    CH_GYRO,
    CH_GYRO0,
    CH_RRW,
    N_PACKED,
    N_STATE,
    P_AG,
    P_APHI,
    P_AS,
    P_AV,
    P_GG,
    P_GPHI,
    P_GS,
    P_GV,
    P_RRW,
    S_ACCEL,
    S_GYRO,
    S_RRW,
)
from inslab.noise.generator import _fma64, member_keys, normal, normal_pair, normals_kernel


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
