"""The geographic system's linear error equations derived mechanically with SymPy.

The equations of ideal and real operation of the geographic computer and platform
(``docs/theory/i21.md``) are written here as SymPy expressions, the real state set to
ideal + error (phi + dphi, lambda + dlambda, v_E + dv_E, v_N + dv_N, platform angles alpha),
and the Jacobians of d(dx)/dt = f_real - f_ideal with respect to dx and to the packed factor
vector e are taken at dx = 0, e = 0. Nothing is copied from :mod:`.geographic_linear`: the
tests evaluate both at random reference states and require them to agree to round-off.

:func:`lambdified` returns NumPy functions of ``F``, ``B``, ``f`` with the arguments
phi, v_E, v_N, h, hdot, f_E, f_N, f_U, U, a_t, e2_t, a_c, e2_c, c_W (1: the computer has
the Coriolis + transport term; the truth always has it).
"""
from __future__ import annotations

from functools import lru_cache

import sympy as sp

from inslab.errors import FACTORS

_AXES = {2: ("x", "y"), 3: ("x", "y", "z"), 1: ("",)}


def _factors():
    names, keys = [], []
    for key, info in FACTORS.items():
        for i, ax in enumerate(_AXES[info.size]):
            names.append(f"{key}_{ax}" if ax else key)
            keys.append((key, i))
    syms = sp.symbols(" ".join(names), real=True)
    return list(syms), dict(zip(keys, syms))


def _computer(phi, vE, vN, h, hd, U, a, e2, cW):
    """Absolute rate omega (E, N, U), Coriolis + transport term C (E, N) and the coordinate
    rates (phi', lambda') of a geographic computer at phi, v_E, v_N."""
    s, c = sp.sin(phi), sp.cos(phi)
    w2 = 1 - e2 * s ** 2
    N = a / sp.sqrt(w2) + h
    M = a * (1 - e2) / w2 ** sp.Rational(3, 2) + h
    rho = sp.Matrix([-vN / M, vE / N, vE * sp.tan(phi) / N])
    om = sp.Matrix([0, U * c, U * s]) + rho
    w = sp.Matrix([0, 2 * U * c, 2 * U * s]) + rho
    v = sp.Matrix([vE, vN, hd])
    C = cW * w.cross(v)           # (2 U + rho) x v, horizontal components
    return om, sp.Matrix([C[0], C[1]]), sp.Matrix([vN / M, vE / (N * c)])


@lru_cache(maxsize=1)
def _derivation():
    r = dict(real=True)
    phi, vE, vN, h, hd = sp.symbols("phi v_E v_N h hdot", **r)
    fE, fN, fU = sp.symbols("f_E f_N f_U", **r)
    U = sp.Symbol("U", positive=True)
    a_t, e2_t, a_c, e2_c, cW = sp.symbols("a_t e2_t a_c e2_c c_W", **r)
    x = list(sp.symbols("dphi dlambda dv_E dv_N alpha_x alpha_y alpha_z", **r))
    e, f = _factors()
    dphi, _dlam, dvE, dvN = x[0:4]
    alpha = sp.Matrix(x[4:7])
    # ideal computer (the true Earth, Coriolis always)
    om, C, nav = _computer(phi, vE, vN, h, hd, U, a_t, e2_t, 1)
    ideal = sp.Matrix([nav[0], nav[1], fE - C[0], fN - C[1]])
    # real computer at the erroneous state, real platform and sensors
    omr, Cr, navr = _computer(phi + dphi, vE + dvE, vN + dvN, h, hd, U, a_c, e2_c, cW)
    ax, ay, az = alpha
    mE = (1 + f[("accel_scale", 0)]) * (fE + az * fN - ay * fU) + f[("accel_bias", 0)]
    mN = (1 + f[("accel_scale", 1)]) * (-az * fE + fN + ax * fU) + f[("accel_bias", 1)]
    real = sp.Matrix([
        (1 + f[("integrator2_gain", 1)]) * navr[0] + f[("integrator2_offset", 1)],
        (1 + f[("integrator2_gain", 0)]) * navr[1] + f[("integrator2_offset", 0)],
        (1 + f[("integrator1_gain", 0)]) * (mE - Cr[0] + f[("integrator1_offset", 0)]),
        (1 + f[("integrator1_gain", 1)]) * (mN - Cr[1] + f[("integrator1_offset", 1)]),
    ])
    Omega = sp.Matrix([(1 + f[("correction_gain", i)]) * omr[i] for i in range(3)])
    drift = sp.Matrix([f[("gyro_drift", i)] for i in range(3)])
    alpha_dot = Omega - om + drift - om.cross(alpha)
    rhs = sp.Matrix.vstack(real - ideal, alpha_dot)
    zero = {s_: 0 for s_ in x + e}
    Fm = rhs.jacobian(x).subs(zero)
    Bm = rhs.jacobian(e).subs(zero)
    fm = rhs.subs(zero)
    args = [phi, vE, vN, h, hd, fE, fN, fU, U, a_t, e2_t, a_c, e2_c, cW]
    return {"F": Fm, "B": Bm, "f": fm, "rhs": rhs, "state": x, "factors": e, "args": args}


def derive() -> dict:
    """The symbolic equations: ``F`` (7x7), ``B`` (7x26), ``f`` (7), ``rhs`` (the nonlinear
    difference equations), ``state``, ``factors``, ``args`` (the reference symbols)."""
    return dict(_derivation())


@lru_cache(maxsize=None)
def lambdified(name: str):
    """A NumPy function of ``"F"``, ``"B"`` or ``"f"`` of the arguments listed in the module
    docstring."""
    d = _derivation()
    return sp.lambdify(d["args"], d[name], modules="numpy")
