"""Whole noise sequences of one member (the kernels' terms over a run) and their reference filter."""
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
    N_STATE,
    S_ACCEL,
    S_GYRO,
    S_RRW,
)
from inslab.noise.generator import normals_numpy
from inslab.noise.discretisation import N_STEP_CHANNELS, init_state, innovations, pack, step_terms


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
