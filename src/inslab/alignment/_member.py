"""The alignment member kernel: one member at a time, classical RK4 of :func:`rhs` (the reference
of the blocked kernel :mod:`inslab.alignment._block`, which gives the same bits), on one thread or
with the members on all cores."""
import numpy as np
from numba import njit, prange

from inslab import noise as nz
from inslab._kernels.computer import noisy_factors
from inslab.alignment._rhs import N_X, rhs


@njit(cache=True)
def rk4_step(exact, x, t, tau, P, err, k1, k2, k3, k4, tmp):
    """One classical RK4 step of ``tau`` from ``t`` in place (the quaternion renormalised)."""
    rhs(exact, x, t, P, err, k1)
    for n in range(N_X):
        tmp[n] = x[n] + 0.5 * tau * k1[n]
    rhs(exact, tmp, t + 0.5 * tau, P, err, k2)
    for n in range(N_X):
        tmp[n] = x[n] + 0.5 * tau * k2[n]
    rhs(exact, tmp, t + 0.5 * tau, P, err, k3)
    for n in range(N_X):
        tmp[n] = x[n] + tau * k3[n]
    rhs(exact, tmp, t + tau, P, err, k4)
    for n in range(N_X):
        x[n] += tau / 6.0 * (k1[n] + 2.0 * k2[n] + 2.0 * k3[n] + k4[n])
    if exact:
        r = 1.0 / np.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3])
        for n in range(4):
            x[n] *= r


@njit(cache=True)
def advance_member(exact, x, m, P, err, t0, tau, n_steps, decim, out, o0, noise_p, keys, noise_state, step0):
    """Advance member ``m`` of ``x`` by ``n_steps`` steps; every ``decim`` steps its state is
    written to ``out[m, o0 + j]`` (j = 1, 2, ...).

    With noise (``noise_p`` the packed coefficients of :func:`inslab.noise.pack` at ``tau``,
    non-empty): step k holds the terms of generator step ``noise.ALIGNMENT_STEP0 + step0 + k``
    of the member's key ``keys[m]`` (:func:`inslab.noise.step_terms`) on top of the member's
    gyro drifts and accelerometer biases, and ``noise_state[m]`` advances with them.
    """
    xm = x[m].copy()
    k1 = np.empty(N_X)
    k2 = np.empty(N_X)
    k3 = np.empty(N_X)
    k4 = np.empty(N_X)
    tmp = np.empty(N_X)
    Pm = P[m]
    em = err[m]
    noisy = noise_p.size > 0
    if noisy:
        el = em.copy()
        st = noise_state[m].copy()
        kk0 = keys[m, 0]
        kk1 = keys[m, 1]
    else:
        el = em
        st = np.empty(0)
        kk0 = np.uint64(0)
        kk1 = np.uint64(0)
    terms = np.empty(5)
    w = np.zeros(nz.N_STEP_CHANNELS)
    cnt = decim
    j = o0
    for k in range(n_steps):
        if noisy:
            noisy_factors(noise_p, kk0, kk1, nz.ALIGNMENT_STEP0 + step0 + k, st, terms, w, em, el)
        rk4_step(exact, xm, t0 + k * tau, tau, Pm, el, k1, k2, k3, k4, tmp)
        cnt -= 1
        if cnt == 0:
            j += 1
            for n in range(N_X):
                out[m, j, n] = xm[n]
            cnt = decim
    for n in range(N_X):
        x[m, n] = xm[n]
    if noisy:
        for n in range(st.shape[0]):
            noise_state[m, n] = st[n]


@njit(cache=True, parallel=True)
def run_stage_parallel(exact, x, P, err, t0, tau, n_steps, decim, out, o0, noise_p, keys, noise_state, step0):
    """:func:`run_stage` with the members on all cores (numba ``prange``)."""
    for m in prange(x.shape[0]):
        advance_member(exact, x, m, P, err, t0, tau, n_steps, decim, out, o0, noise_p, keys, noise_state, step0)


@njit(cache=True)
def run_stage_serial(exact, x, P, err, t0, tau, n_steps, decim, out, o0, noise_p, keys, noise_state, step0):
    """:func:`run_stage` on one thread (no thread start-up: for a few members)."""
    for m in range(x.shape[0]):
        advance_member(exact, x, m, P, err, t0, tau, n_steps, decim, out, o0, noise_p, keys, noise_state, step0)


#: below this many members a stage runs on one thread
PARALLEL_MIN_MEMBERS = 16

_NO_P = np.zeros(0)
_NO_KEYS = np.zeros((0, 2), dtype=np.uint64)
_NO_STATE = np.zeros((0, nz.N_STATE))


def _noise_arrays(noise):
    return (_NO_P, _NO_KEYS, _NO_STATE) if noise is None or not noise[0].size else noise


def run_stage_members(exact, x, P, err, t0, tau, n_steps, decim, out, o0, noise=None, step0=0):
    """:func:`run_stage` member by member (:func:`advance_member`): the reference of the
    blocked kernel (the same bits, ``tests/test_alignment_block.py``)."""
    noise_p, keys, state = _noise_arrays(noise)
    f = run_stage_parallel if x.shape[0] >= PARALLEL_MIN_MEMBERS else run_stage_serial
    f(exact, x, P, err, t0, tau, n_steps, decim, out, o0, noise_p, keys, state, np.int64(step0))

