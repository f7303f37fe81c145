"""The exact model's attitude rates and renormalisation as both alignment kernels compute them
(issue 26: inslab.alignment._rhs.half_quaternion_rates, the half rates; rk4_step's reciprocal
square root): against the quaternion product written out with NumPy, the halving exact, and the
quaternion of a step of unit norm."""
import math

import numpy as np

from inslab.alignment import _kernel as K
from inslab.alignment import _rhs as R
from inslab.errors import N_ERROR_PARAMS


def _qmul(a, b):
    """Hamilton product of quaternions (w, x, y, z), written out independently of the kernels."""
    w1, v1 = a[0], np.asarray(a[1:])
    w2, v2 = b[0], np.asarray(b[1:])
    return np.concatenate([[w1 * w2 - v1 @ v2], w1 * v2 + w2 * v1 + np.cross(v1, v2)])


def _unit_quaternions(rng, n):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1)[:, None]


def test_half_quaternion_rates_are_the_quaternion_product_of_the_half_rates():
    """(-q_v . d, q_w d + q_v x s) with d, s = h_p -/+ h_o equals q (0, h_p) - (0, h_o) q."""
    rng = np.random.default_rng(26)
    for q in _unit_quaternions(rng, 100):
        hp = rng.normal(0.0, 1e-4, 3)
        ho = rng.normal(0.0, 1e-4, 3)
        got = np.array(R.half_quaternion_rates(*q, *hp, *ho))
        want = _qmul(q, np.r_[0.0, hp]) - _qmul(np.r_[0.0, ho], q)
        # rates ~ 1e-4 rad/s, a few roundings: 1e-15 relative
        assert np.max(np.abs(got - want)) < 1e-19, (got, want)
        # a large rate too (the formula is not a small-rate approximation)
        got = np.array(R.half_quaternion_rates(*q, *(1e4 * hp), *(1e4 * ho)))
        want = _qmul(q, np.r_[0.0, 1e4 * hp]) - _qmul(np.r_[0.0, 1e4 * ho], q)
        assert np.max(np.abs(got - want)) < 1e-15


def test_the_rates_of_halved_inputs_are_the_rates_halved_bit_for_bit():
    """The kernels halve the gains, the drift and omega instead of the rates: a halving is exact,
    so half_quaternion_rates(q, p/2, o/2) is half_quaternion_rates(q, p, o) / 2 to the bit, and
    the halved platform command is the command halved to the bit."""
    rng = np.random.default_rng(27)
    for q in _unit_quaternions(rng, 50):
        p = rng.normal(0.0, 1e-4, 3)
        o = rng.normal(0.0, 1e-4, 3)
        a = 0.5 * np.array(R.half_quaternion_rates(*q, *p, *o))
        b = np.array(R.half_quaternion_rates(*q, *(p / 2), *(o / 2)))
        assert a.tobytes() == b.tobytes()
        kc = 1.0 + rng.normal(0.0, 1e-4, 3)
        wc = rng.normal(0.0, 7e-5, 3)
        c = rng.normal(0.0, 1e-5, 3)
        d = rng.normal(0.0, 1e-8, 3)
        e = [R.command_offset(kc[i], wc[i], d[i]) for i in range(3)]
        eh = [R.command_offset(0.5 * kc[i], wc[i], 0.5 * d[i]) for i in range(3)]
        full = np.array(R.platform_command(*kc, *e, -c[0], c[1], c[2]))
        half = np.array(R.platform_command(*(0.5 * kc), *eh, -c[0], c[1], c[2]))
        assert (0.5 * full).tobytes() == half.tobytes()
        # (1 + k_c) o (omega~ + c) + drift, ~ 1e-4 rad/s to a few roundings
        assert np.max(np.abs(full - (kc * (wc + c) + d))) < 1e-19


def test_an_exact_step_ends_on_a_unit_quaternion_and_follows_the_rate():
    """One RK4 step of the member kernel from a tilted quaternion with the loops open (all gains
    zero): the quaternion comes out of unit norm (to rounding) and turned by the commanded rate
    over tau (closed form q exp(tau (0, p) / 2) for omega = 0)."""
    x = np.zeros(K.N_X)
    half = 0.5 * math.radians(2.0)
    x[:4] = [math.cos(half), math.sin(half), 0.0, 0.0]
    P = np.zeros(K.N_P)
    P[K.P_G] = 9.8
    P[K.P_WC:K.P_WC + 3] = [0.0, 0.0, 1e-3]   # the computer commands 1e-3 rad/s about z
    err = np.zeros(N_ERROR_PARAMS)
    k1, k2, k3, k4, tmp = (np.empty(K.N_X) for _ in range(5))
    q0 = x[:4].copy()
    tau = 0.1
    # all gains K zero: no correction whatever the velocities do, so omega_p = (0, 0, 1e-3)
    # exactly and the RK4 step's error is ~ (tau |p|)^5 / 120 ~ 1e-22
    K.rk4_step(True, x, 0.0, tau, P, err, k1, k2, k3, k4, tmp)
    assert abs(np.linalg.norm(x[:4]) - 1.0) < 4e-16
    a = 0.5 * tau * 1e-3
    want = _qmul(q0, np.array([math.cos(a), 0.0, 0.0, math.sin(a)]))
    assert np.max(np.abs(x[:4] - want)) < 1e-15
