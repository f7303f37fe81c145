"""Loop design: the gains of the levelling and gyrocompassing loops from a time constant and a
damping ratio (docs/alignment.md, "Loop design").

One horizontal channel of the platform in alignment mode (tilt ``a`` about the channel's
torquing axis, velocity integrator ``v``, second integrator ``w``)::

    da/dt = K2 v + K3 w (+ drift),   dv/dt = -g a - K1 v (+ bias),   dw/dt = v

has the characteristic polynomial s^3 + K1 s^2 + g K2 s + g K3 (K3 = 0: the second-order loop
s^2 + K1 s + g K2). The gyrocompass adds the azimuth loop driven by the east channel's torquing
signal s_E: dalpha_z/dt = -K4 s_E - K5 i, di/dt = s_E. With the levelling about east and the
azimuth loop coupled through the Earth rate U cos(phi), the five poles of that chain are placed
exactly (:func:`gyrocompass_gains`).

Design values
-------------
- ``time_constant`` T [s]: every mode of the loop decays as exp(-t/T), i.e. the real part of
  every pole is -1/T.
- ``damping`` zeta [-]: of the complex pair, omega_n = 1/(zeta T).
- third order: the real pole at -1/T as well: (s + 1/T)(s^2 + 2 zeta omega_n s + omega_n^2).

All gains are SI: K1 [1/s], K2 [1/m] (rad/s per m/s), K3 [1/(m s)], K4 [-], K5 [1/s].
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np


class Gains(NamedTuple):
    """Loop gains (SI): K1 [1/s], K2 [rad/s per m/s], K3 [rad/s per m], K4 [-], K5 [1/s]."""

    k1: float
    k2: float
    k3: float
    k4: float = 0.0
    k5: float = 0.0

    def as_array(self) -> np.ndarray:
        return np.array([self.k1, self.k2, self.k3, self.k4, self.k5])


def _check(time_constant: float, damping: float, what: str):
    if not (math.isfinite(time_constant) and time_constant > 0):
        raise ValueError(f"{what} time constant must be positive, got {time_constant!r} s")
    if not (math.isfinite(damping) and 0 < damping < 1):
        raise ValueError(f"{what} damping must be in (0, 1), got {damping!r}")


def pair_poly(time_constant: float, damping: float) -> np.ndarray:
    """s^2 + 2 zeta omega_n s + omega_n^2 with omega_n = 1/(zeta T) (coefficients, highest first)."""
    wn = 1.0 / (damping * time_constant)
    return np.array([1.0, 2.0 * damping * wn, wn * wn])


def level_poly(order: int, time_constant: float, damping: float) -> np.ndarray:
    """The designed characteristic polynomial of a levelling channel (highest power first)."""
    p = pair_poly(time_constant, damping)
    if order == 2:
        return p
    if order == 3:
        return np.polymul(p, [1.0, 1.0 / time_constant])
    raise ValueError(f"levelling loop order must be 2 or 3, got {order!r}")


def design_poles(order: int, time_constant: float, damping: float) -> np.ndarray:
    """Designed poles [1/s] of a levelling channel (order 2 or 3)."""
    return np.roots(level_poly(order, time_constant, damping))


def level_gains(order: int, time_constant: float, damping: float, g: float) -> Gains:
    """Gains of a levelling channel of ``order`` 2 or 3 for the design (T, zeta) at gravity g [m/s^2]."""
    _check(time_constant, damping, "levelling")
    c = level_poly(order, time_constant, damping)
    if order == 2:
        return Gains(c[1], c[2] / g, 0.0)
    return Gains(c[1], c[2] / g, c[3] / g)


def gyrocompass_poly(level_T: float, level_zeta: float, az_T: float, az_zeta: float) -> np.ndarray:
    """The designed fifth-order polynomial of the gyrocompass chain: third-order levelling
    (level_T, level_zeta) times the azimuth pair (az_T, az_zeta)."""
    return np.polymul(level_poly(3, level_T, level_zeta), pair_poly(az_T, az_zeta))


def gyrocompass_gains(level_T: float, level_zeta: float, az_T: float, az_zeta: float, g: float,
                      u_cos_lat: float) -> Gains:
    """Gains K1..K5 placing the five poles of the gyrocompass chain exactly.

    The chain (levelling about east with third-order loop, azimuth loop with proportional and
    integral paths) has the closed-loop polynomial
    s^5 + K1 s^4 + g K2 s^3 + (g K3 + W g K2 K4) s^2 + W g (K2 K5 + K3 K4) s + W g K3 K5
    with W = U cos(phi) the horizontal Earth rate [rad/s] of the computer's latitude. Matching it
    to :func:`gyrocompass_poly` gives K1, K2 directly and, with q = g K3, the cubic
    q^3 - c2 q^2 + c1 c3 q - c3^2 c0 = 0, of which the root nearest the levelling-only value is
    taken (it tends to it as the azimuth loop becomes slow).
    """
    _check(level_T, level_zeta, "levelling")
    _check(az_T, az_zeta, "azimuth")
    if not (u_cos_lat > 0 and math.isfinite(u_cos_lat)):
        raise ValueError(f"gyrocompassing needs a positive horizontal Earth rate, got {u_cos_lat!r} rad/s "
                         "(latitude too close to a pole)")
    c = gyrocompass_poly(level_T, level_zeta, az_T, az_zeta)
    c4, c3, c2, c1, c0 = c[1], c[2], c[3], c[4], c[5]
    roots = np.roots([1.0, -c2, c1 * c3, -c3 * c3 * c0])
    q_sep = level_poly(3, level_T, level_zeta)[3]
    best = None
    for r in roots:
        if abs(r.imag) > 1e-9 * max(1.0, abs(r.real)):
            continue
        q = r.real
        k4 = (c2 - q) / (u_cos_lat * c3)
        k3 = q / g
        if q <= 0 or k4 <= 0:
            continue
        k5 = c0 / (u_cos_lat * g * k3)
        if best is None or abs(q - q_sep) < abs(best[0] - q_sep):
            best = (q, k3, k4, k5)
    if best is None:
        raise ValueError(f"no stable gyrocompass gains for levelling T = {level_T:g} s and azimuth T = {az_T:g} s: "
                         "make the azimuth loop slower than the levelling")
    _, k3, k4, k5 = best
    return Gains(c4, c3 / g, k3, k4, k5)


def level_gains_members(order: int, time_constant: float, damping: float, g) -> np.ndarray:
    """:func:`level_gains` of many members at once: (members, 5) rows K1..K5 for the gravities g
    (members,) [m/s^2], the same numbers as the scalar function member by member (the design
    polynomial once, then the same divisions)."""
    g = np.asarray(g, dtype=float)
    out = np.zeros((g.shape[0], 5))
    if not g.shape[0]:
        return out
    _check(time_constant, damping, "levelling")
    c = level_poly(order, time_constant, damping)
    out[:, 0] = c[1]
    out[:, 1] = c[2] / g
    if order == 3:
        out[:, 2] = c[3] / g
    return out


def gyrocompass_gains_members(level_T: float, level_zeta: float, az_T: float, az_zeta: float, g,
                              u_cos_lat) -> np.ndarray:
    """:func:`gyrocompass_gains` of many members at once: (members, 5) rows K1..K5 for the
    gravities g and horizontal Earth rates u_cos_lat (members,), the same numbers as the scalar
    function member by member.

    The design polynomial and the cubic's roots do not depend on the member: they are computed
    once, and every member's gains follow from the same operations as in the scalar function,
    element by element; a member takes the candidate root that the scalar loop takes. The errors
    are the scalar function's, for the first member that has one (no member: no check).
    """
    g = np.asarray(g, dtype=float)
    w = np.asarray(u_cos_lat, dtype=float)
    n = g.shape[0]
    out = np.zeros((n, 5))
    if not n:
        return out
    _check(level_T, level_zeta, "levelling")
    _check(az_T, az_zeta, "azimuth")
    bad_w = ~((w > 0) & np.isfinite(w))
    c = gyrocompass_poly(level_T, level_zeta, az_T, az_zeta)
    c4, c3, c2, c1, c0 = c[1], c[2], c[3], c[4], c[5]
    roots = np.roots([1.0, -c2, c1 * c3, -c3 * c3 * c0])
    q_sep = level_poly(3, level_T, level_zeta)[3]
    found = np.zeros(n, dtype=bool)
    best_q = np.zeros(n)
    for r in roots:
        if abs(r.imag) > 1e-9 * max(1.0, abs(r.real)):
            continue
        q = r.real
        with np.errstate(all="ignore"):   # the members that fail raise below
            k4 = (c2 - q) / (w * c3)
            k3 = q / g
            k5 = c0 / (w * g * k3)
            # the scalar function's test (a NaN passes it, as there), then its choice of root
            take = ~((q <= 0) | (k4 <= 0)) & (~found | (abs(q - q_sep) < np.abs(best_q - q_sep)))
        best_q = np.where(take, q, best_q)
        out[:, 2] = np.where(take, k3, out[:, 2])
        out[:, 3] = np.where(take, k4, out[:, 3])
        out[:, 4] = np.where(take, k5, out[:, 4])
        found |= take
    fail = bad_w | ~found
    if fail.any():
        m = int(np.argmax(fail))
        if bad_w[m]:
            raise ValueError(f"gyrocompassing needs a positive horizontal Earth rate, got {float(w[m])!r} rad/s "
                             "(latitude too close to a pole)")
        raise ValueError(f"no stable gyrocompass gains for levelling T = {level_T:g} s and azimuth T = {az_T:g} s: "
                         "make the azimuth loop slower than the levelling")
    out[:, 0] = c4
    out[:, 1] = c3 / g
    return out


def measured_poles(t, y, order: int) -> np.ndarray:
    """Poles [1/s] of a free response sampled uniformly: least-squares linear prediction
    (Prony) of ``order``; the roots of the predictor are exp(p dt).

    Used by the tests to measure time constants and damping from the simulation, with no
    guess of the answer.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    dt = t[1] - t[0]
    n = y.size
    rows = n - order
    H = np.column_stack([y[i:i + rows] for i in range(order)])
    rhs = y[order:order + rows]
    a, *_ = np.linalg.lstsq(H, rhs, rcond=None)
    z = np.roots(np.concatenate([[1.0], -a[::-1]]))
    return np.log(z.astype(complex)) / dt


def time_constant_damping(poles) -> tuple[float, float]:
    """(T [s], zeta) of the complex pair with the largest imaginary part: T = -1/Re p,
    zeta = -Re p / |p|."""
    poles = np.asarray(poles, dtype=complex)
    p = poles[np.argmax(poles.imag)]
    return -1.0 / p.real, -p.real / abs(p)
