"""Mechanical derivation of the error equations with SymPy (``inslab derive``).

The continuous-time equations of real operation of ``docs/model.md`` are built symbolically
for the real computer (its own Earth model and ``[model]`` switches, every one of the 13
factors) and for the ideal one (the true Earth); the real quantities are written as
ideal + variation,

    V~ = V + dV,   u~ = (I - [beta x]) u,   platform angles alpha,

and the Jacobians of d(dx)/dt = f_real - f_ideal with respect to the error state
dx = (dV_xi, dV_eta, alpha, beta) and the factor vector e are taken at dx = 0, e = 0.
beta' is read off the matrix Poisson equations d(u~)/dt = -[rho~ x] u~, du/dt = -[omega' x] u:

    [beta' x] = -(d(u~)/dt - (I - [beta x]) du/dt) u^T
              = [rho~ x] (I - [beta x]) - (I - [beta x]) [omega' x]      (u u^T = I).

Nothing here is copied from :mod:`.linear`: the tests evaluate both at random reference
states and require them to agree to round-off.

The radii are kept as abstract functions R_E(u31), M(phi), N(phi) for display and replaced by
the ellipsoid's formulas for evaluation (:func:`lambdified`).
"""
from __future__ import annotations

from functools import lru_cache

import sympy as sp

from inslab.errors import FACTORS

_AXES = {2: ("x", "y"), 3: ("x", "y", "z"), 1: ("",)}


def _factor_symbols():
    names = []
    for key, info in FACTORS.items():
        for ax in _AXES[info.size]:
            n = f"{key}_{ax}" if ax else key
            names.append(n)
    syms = sp.symbols(" ".join(names), real=True)
    return list(syms)


def _skew(v):
    return sp.Matrix([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def _vee_skew(M):
    """vee of the skew part of M."""
    return sp.Matrix([(M[2, 1] - M[1, 2]) / 2, (M[0, 2] - M[2, 0]) / 2, (M[1, 0] - M[0, 1]) / 2])


class _Sym:
    """All the symbols of the derivation."""

    def __init__(self):
        r = dict(real=True)
        self.u = sp.Matrix(3, 3, lambda i, j: sp.Symbol(f"u{i + 1}{j + 1}", **r))
        self.Vx, self.Vy, self.h, self.hd = sp.symbols("V_xi V_eta h hdot", **r)
        self.ax, self.ay, self.az = sp.symbols("a_xi a_eta a_zeta", **r)
        self.U = sp.Symbol("U", positive=True)
        self.a_t, self.e2_t, self.eps_t = sp.symbols("a_t e2_t eps_t", **r)
        self.a_c, self.e2_c, self.eps_c = sp.symbols("a_c e2_c eps_c", **r)
        self.cW, self.cT, self.cg = sp.symbols("c_W c_T c_g", **r)
        self.R_t = sp.Function("R_t")
        self.R_c = sp.Function("R_c")
        self.M_t, self.N_t = sp.Function("M_t"), sp.Function("N_t")
        self.M_c, self.N_c = sp.Function("M_c"), sp.Function("N_c")
        self.x = list(sp.symbols("dV_xi dV_eta alpha_x alpha_y alpha_z beta_x beta_y beta_z", **r))
        self.e = _factor_symbols()
        self.ef = dict(zip(self._factor_names(), self.e))
        self.phi, self.lam, self.chi = sp.symbols("phi lambda chi", **r)

    @staticmethod
    def _factor_names():
        out = []
        for key, info in FACTORS.items():
            out += [(key, i) for i in range(info.size)]
        return out

    def fac(self, key, i=0):
        return self.ef[(key, i)]

    # the reference arguments of the lambdified functions, in order
    def ref_args(self):
        return (list(self.u) + [self.Vx, self.Vy, self.h, self.hd, self.ax, self.ay, self.az, self.U,
                                self.a_t, self.e2_t, self.eps_t, self.a_c, self.e2_c, self.eps_c,
                                self.cW, self.cT, self.cg])


def _rates(S, u1, V, R, eps):
    """Absolute rate omega of a computer from its position cosines u1 and velocity V."""
    Re = R(u1[2])
    ix = (1 + eps * u1[0] ** 2) / Re
    iy = (1 + eps * u1[1] ** 2) / Re
    ixy = eps * u1[0] * u1[1] / Re
    return sp.Matrix([-V[1] * iy - V[0] * ixy, V[0] * ix + V[1] * ixy, S.U * u1[2]]), Re


@lru_cache(maxsize=1)
def _derivation():
    S = _Sym()
    U = S.U
    dV = sp.Matrix(S.x[0:2])
    alpha = sp.Matrix(S.x[2:5])
    beta = sp.Matrix(S.x[5:8])
    I3 = sp.eye(3)
    Ib = I3 - _skew(beta)
    u = S.u
    u1 = u[:, 0]
    V = sp.Matrix([S.Vx, S.Vy])
    f = S.fac

    # ---- the ideal computer (true Earth, W and g' included) --------------------------------
    om, Re = _rates(S, u1, V, S.R_t, S.eps_t)
    rel = om - U * u1
    W = sp.Matrix([om[1] * S.hd - om[2] * V[1], om[2] * V[0] - om[0] * S.hd])
    g = U ** 2 * Re * sp.Matrix([u1[0] * u1[2], u1[1] * u1[2]])
    Vdot = sp.Matrix([S.ax, S.ay]) - W + g

    # ---- the real computer and platform --------------------------------------------------
    ut = Ib * u
    ut1 = ut[:, 0]
    Vt = V + dV
    omc, Rec = _rates(S, ut1, Vt, S.R_c, S.eps_c)
    rho = sp.Matrix([
        (1 + f("integrator2_gain", 0)) * (omc[0] - U * ut1[0]) + f("integrator2_offset", 0),
        (1 + f("integrator2_gain", 1)) * (omc[1] - U * ut1[1]) + f("integrator2_offset", 1),
        omc[2] - U * ut1[2],
    ])
    Omega = sp.Matrix([(1 + f("correction_gain", i)) * omc[i] for i in range(3)])
    amx = (1 + f("accel_scale", 0)) * (S.ax + alpha[2] * S.ay - alpha[1] * S.az) + f("accel_bias", 0)
    amy = (1 + f("accel_scale", 1)) * (-alpha[2] * S.ax + S.ay + alpha[0] * S.az) + f("accel_bias", 1)
    # W of the computer; c_T = 1 removes its Coriolis part 2U x v' (coriolis = "transport_only"),
    # v' = V~ - U R~_E (u~21, -u~11), v'_zeta = hdot
    vp = Vt - U * Rec * sp.Matrix([ut1[1], -ut1[0]])
    Wc = (S.cW * sp.Matrix([omc[1] * S.hd - omc[2] * Vt[1], omc[2] * Vt[0] - omc[0] * S.hd])
          - S.cT * 2 * U * sp.Matrix([ut1[1] * S.hd - ut1[2] * vp[1], ut1[2] * vp[0] - ut1[0] * S.hd]))
    gc = S.cg * U ** 2 * Rec * sp.Matrix([ut1[0] * ut1[2], ut1[1] * ut1[2]])
    Vdot_r = sp.Matrix([
        (1 + f("integrator1_gain", 0)) * (amx - Wc[0] + gc[0] + f("integrator1_offset", 0)),
        (1 + f("integrator1_gain", 1)) * (amy - Wc[1] + gc[1] + f("integrator1_offset", 1)),
    ])
    drift = sp.Matrix([f("gyro_drift", i) for i in range(3)])
    alpha_dot = Omega - om + drift - om.cross(alpha)
    Mb = _skew(rho) * Ib - Ib * _skew(rel)
    beta_dot = _vee_skew(Mb)
    rhs = sp.Matrix.vstack(Vdot_r - Vdot, alpha_dot, beta_dot)

    # ---- outputs ---------------------------------------------------------------------------
    def nav(uu, Vv, R, eps, Mf, Nf):
        c1 = uu[:, 0]
        phi = sp.atan2(c1[2], sp.sqrt(c1[0] ** 2 + c1[1] ** 2))
        lam = -sp.atan2(uu[2, 1], uu[2, 2])
        chi = sp.atan2(c1[1], c1[0])
        o, _ = _rates(S, c1, Vv, R, eps)
        r = o - U * c1
        wN = r[0] * sp.cos(chi) + r[1] * sp.sin(chi)
        wE = r[0] * sp.sin(chi) - r[1] * sp.cos(chi)
        return phi, lam, chi, -wE * (Mf(phi) + S.h), wN * (Nf(phi) + S.h)

    p_i, l_i, c_i, vn_i, ve_i = nav(u, V, S.R_t, S.eps_t, S.M_t, S.N_t)
    p_r, l_r, c_r, vn_r, ve_r = nav(ut, Vt, S.R_c, S.eps_c, S.M_c, S.N_c)
    y = sp.Matrix([p_r - p_i, l_r - l_i, c_r - c_i, vn_r - vn_i, ve_r - ve_i,
                   (p_r - p_i) * (S.M_t(p_i) + S.h),
                   (l_r - l_i) * (S.N_t(p_i) + S.h) * sp.cos(p_i)])

    zero = {s: 0 for s in S.x + S.e}
    Fm = rhs.jacobian(S.x).subs(zero).doit()
    Bm = rhs.jacobian(S.e).subs(zero).doit()
    fm = rhs.subs(zero).doit()
    Hm = y.jacobian(S.x).subs(zero).doit()
    y0 = y.subs(zero).doit()

    # ---- initial conditions: u~(0) from phi + dphi, lambda + dlambda, chi + dchi ------------
    def mat_tg(p, l, c):
        sp_, cp = sp.sin(p), sp.cos(p)
        sl, cl = sp.sin(l), sp.cos(l)
        sc, cc = sp.sin(c), sp.cos(c)
        return sp.Matrix([[cp * cc, -cl * sc + sl * cc * sp_, -sl * sc - cl * cc * sp_],
                          [cp * sc, cl * cc + sl * sc * sp_, sl * cc - cl * sc * sp_],
                          [sp_, -cp * sl, cp * cl]])

    dphi, dlam, dchi = f("position", 0), f("position", 1), f("track_input")
    u0 = mat_tg(S.phi, S.lam, S.chi)
    u0t = mat_tg(S.phi + dphi, S.lam + dlam, S.chi + dchi)
    beta0 = _vee_skew(-(u0t - u0) * u0.T)
    # V~(0) = v' + U R~_E(u~) (u~21, -u~11) + dV_input;  V(0) = v' + U R_E(u) (u21, -u11)
    dV0 = (sp.Matrix([f("velocity", 0), f("velocity", 1)])
           + U * sp.Matrix([S.R_c(u0t[2, 0]) * u0t[1, 0] - S.R_t(u0[2, 0]) * u0[1, 0],
                            -S.R_c(u0t[2, 0]) * u0t[0, 0] + S.R_t(u0[2, 0]) * u0[0, 0]]))
    x0 = sp.Matrix.vstack(dV0, sp.Matrix([f("tilt", 0), f("tilt", 1), f("azimuth")]), beta0)
    Gm = x0.jacobian(S.e).subs(zero).doit()
    d0 = x0.subs(zero).doit()
    return S, {"F": Fm, "B": Bm, "f": fm, "H": Hm, "y0": y0, "G": Gm, "d0": d0,
               "rhs": rhs, "y": y}


def derive() -> dict:
    """The symbolic error equations.

    Returns
    -------
    dict
        ``F`` (8x8), ``B`` (8x26, packed factor order of :mod:`inslab.errors`), ``f`` (8, the
        model-difference forcing), ``H`` (7x8, outputs dphi, dlambda, dchi, dv_N, dv_E, north,
        east), ``y0`` (7), ``G`` (8x26, initial state per factor; in terms of phi, lambda,
        chi), ``d0`` (8), and ``rhs``, ``y`` (the full nonlinear difference equations), as
        SymPy matrices with the radii as abstract functions R_t, R_c (of u31) and M, N (of phi),
        plus ``symbols`` (the symbol container) and ``state``/``factors`` (lists of symbols).
    """
    S, d = _derivation()
    out = dict(d)
    out["symbols"] = S
    out["state"] = list(S.x)
    out["factors"] = list(S.e)
    return out


def _concrete(expr, S):
    """Replace the abstract radii by the ellipsoid formulas of docs/model.md."""
    x = sp.Dummy("x")
    rep = {
        S.R_t: sp.Lambda(x, S.a_t / sp.sqrt(1 - S.e2_t * x ** 2) + S.h),
        S.R_c: sp.Lambda(x, S.a_c / sp.sqrt(1 - S.e2_c * x ** 2) + S.h),
        S.M_t: sp.Lambda(x, S.a_t * (1 - S.e2_t) / (1 - S.e2_t * sp.sin(x) ** 2) ** sp.Rational(3, 2)),
        S.N_t: sp.Lambda(x, S.a_t / sp.sqrt(1 - S.e2_t * sp.sin(x) ** 2)),
        S.M_c: sp.Lambda(x, S.a_c * (1 - S.e2_c) / (1 - S.e2_c * sp.sin(x) ** 2) ** sp.Rational(3, 2)),
        S.N_c: sp.Lambda(x, S.a_c / sp.sqrt(1 - S.e2_c * sp.sin(x) ** 2)),
    }
    return expr.subs(rep).doit()


@lru_cache(maxsize=None)
def lambdified(name: str):
    """A NumPy function of the matrix ``name`` ("F", "B", "f", "H", "y0"): called as
    ``fn(*ref_args)`` with the 9 cosines u11..u33 (row-major), V_xi, V_eta, h, hdot, a_xi, a_eta,
    a_zeta, U, a_t, e2_t, eps_t, a_c, e2_c, eps_c, c_W, c_T, c_g; ``"G"``, ``"d0"`` take phi,
    lambda, chi, h, U, a_t, e2_t, a_c, e2_c."""
    S, d = _derivation()
    expr = _concrete(d[name], S)
    if name in ("G", "d0"):
        args = [S.phi, S.lam, S.chi, S.h, S.U, S.a_t, S.e2_t, S.a_c, S.e2_c]
    else:
        args = S.ref_args()
    return sp.lambdify(args, expr, modules="numpy")


# -- display --------------------------------------------------------------------------------
_LATEX_NAMES = {
    "V_xi": r"V_\xi", "V_eta": r"V_\eta", "hdot": r"\dot h", "a_xi": r"a_\xi", "a_eta": r"a_\eta",
    "a_zeta": r"a_\zeta", "eps_c": r"\varepsilon", "eps_t": r"\varepsilon", "c_W": "c_W", "c_T": "c_T",
    "c_g": "c_g", "dV_xi": r"\delta V_\xi", "dV_eta": r"\delta V_\eta", "alpha_x": r"\alpha_x",
    "alpha_y": r"\alpha_y", "alpha_z": r"\alpha_z", "beta_x": r"\beta_x", "beta_y": r"\beta_y",
    "beta_z": r"\beta_z", "phi": r"\varphi", "lambda": r"\lambda", "chi": r"\chi",
}


def _display(expr, S, same_model=True):
    """Abstract radii as symbols R_E, R_E' (= dR_E/du31), M, N; the computer's model set equal
    to the true one when ``same_model``."""
    RE, RPE, M, N, Mp, Np = sp.symbols("R_E R_E' M N M' N'", real=True)
    e = expr
    if same_model:
        e = e.subs({S.eps_t: S.eps_c, S.a_t: S.a_c, S.e2_t: S.e2_c})
        e = e.subs({S.R_t: S.R_c, S.M_t: S.M_c, S.N_t: S.N_c})
    u31 = S.u[2, 0]
    e = e.subs({sp.Derivative(S.R_c(u31), u31): RPE})
    e = e.subs({S.R_c(u31): RE, S.R_t(u31): sp.Symbol("R_{E,t}")})
    return e, (RE, RPE, M, N)


def _latex(e):
    names = {sp.Symbol(k, real=True): v for k, v in _LATEX_NAMES.items()}
    names[sp.Symbol("U", positive=True)] = "U"
    names[sp.Symbol("R_E'", real=True)] = r"R_E'"
    return sp.latex(e, symbol_names=names)


def derive_markdown() -> str:
    """The derivation's result as Markdown with LaTeX (``$$ ... $$``): the nonzero entries of
    F, of B per factor, and of H, for the computer's model equal to the truth (the default),
    and the model-difference forcing f in the general case."""
    S, d = _derivation()
    state_tex = [r"\delta V_\xi", r"\delta V_\eta", r"\alpha_x", r"\alpha_y", r"\alpha_z",
                 r"\beta_x", r"\beta_y", r"\beta_z"]
    lines = [
        "# Linear error equations (derived by `inslab derive`)",
        "",
        "Variation of the equations of real operation about the ideal ones (docs/model.md), "
        "computed with SymPy: real = ideal + variation, "
        r"$\tilde V = V + \delta V$, $\tilde u = (I - [\beta\times])\,u$, platform angles "
        r"$\alpha$; Jacobians at zero error. "
        r"$R_E$ is the radius $a/\sqrt{1-e^2u_{31}^2}+h$ at the reference, "
        r"$R_E' = dR_E/du_{31}$, $\varepsilon = e'^2$ (or $e^2$, first-order form), "
        r"$c_W$, $c_g$ the Coriolis and $g'$ switches (1 = included), $c_T$ = 1 when only the "
        r"Coriolis part $2U\times v'$ of $W$ is omitted. "
        r"$u_{ij}$, $V$, $a$, $h$, $\dot h$ are the reference (ideal) values.",
        "",
        r"$$\dot{\delta x} = F\,\delta x + B\,e + f,\qquad \delta x = (\delta V_\xi, \delta V_\eta, "
        r"\alpha_x, \alpha_y, \alpha_z, \beta_x, \beta_y, \beta_z)$$",
        "",
        "## F (nonzero entries)",
        "",
    ]
    Fd, _ = _display(d["F"], S)
    for i in range(8):
        for j in range(8):
            e = sp.simplify(Fd[i, j])
            if e != 0:
                lines += [f"$$F_{{{state_tex[i]},\\,{state_tex[j]}}} = {_latex(e)}$$", ""]
    lines += ["## B (nonzero entries, by factor)", ""]
    Bd, _ = _display(d["B"], S)
    for j, sym in enumerate(S.e):
        ent = [(i, sp.simplify(Bd[i, j])) for i in range(8)]
        ent = [(i, e) for i, e in ent if e != 0]
        if not ent:
            lines += [f"- `{sym}`: no rate term (an initial condition, see G)"]
            continue
        body = ",\\quad ".join(f"\\dot{{{state_tex[i]}}} \\mathrel{{+}}= {_latex(e)}\\,e" for i, e in ent)
        lines += [f"- `{sym}`: $${body}$$"]
    lines += ["", "## f: forcing by a computer model that differs from the truth", ""]
    fd, _ = _display(d["f"], S, same_model=False)
    for i in range(8):
        e = fd[i]
        if e != 0:
            lines += [f"$$f_{{{state_tex[i]}}} = {_latex(e)}$$", ""]
    lines += ["(with the same model every entry is zero.)", "", "## H (outputs)", ""]
    out_tex = [r"\delta\varphi", r"\delta\lambda", r"\delta\chi", r"\delta v_N", r"\delta v_E",
               r"\Delta_N", r"\Delta_E"]
    Hd, _ = _display(d["H"], S)
    for i in range(3):
        terms = []
        for j in range(8):
            e = sp.simplify(Hd[i, j])
            if e != 0:
                terms.append(f"\\left({_latex(e)}\\right){state_tex[j]}")
        lines += [f"$${out_tex[i]} = " + " + ".join(terms) + "$$", ""]
    lines += [
        r"and $\delta v_N$, $\delta v_E$ from the variation of $v_N = -\omega'_E(M+h)$, "
        r"$v_E = \omega'_N(N+h)$; $\Delta_N = \delta\varphi\,(M+h)$, "
        r"$\Delta_E = \delta\lambda\,(N+h)\cos\varphi$.",
        "",
    ]
    return "\n".join(lines)


# -- LaTeX of the error equations for the report ---------------------------------------------
#: LaTeX of the factor symbols of the derivation (``<key>_<axis>``); the initial-condition factors
#: (tilt, azimuth, track_input, velocity, position) enter through G, not the rates
FACTOR_TEX = {
    "gyro_drift": r"\omega_{\mathrm{dr}\,%s}", "accel_bias": r"\Delta a_{%s}", "integrator1_offset": r"\Delta_{1%s}",
    "integrator2_offset": r"\Delta_{2%s}", "accel_scale": r"\delta_{a%s}", "integrator1_gain": r"\delta_{1%s}",
    "integrator2_gain": r"\delta_{2%s}", "correction_gain": r"\delta_{c%s}",
}
#: LaTeX of the left-hand sides, in the state order dV_xi, dV_eta, alpha_x..z, beta_x..z
STATE_DOT_TEX = (r"\delta\dot V_\xi", r"\delta\dot V_\eta", r"\dot\alpha_x", r"\dot\alpha_y", r"\dot\alpha_z",
                 r"\dot\beta_x", r"\dot\beta_y", r"\dot\beta_z")


def _factor_tex_names(S) -> dict:
    names = {}
    for (key, i), sym in zip(S._factor_names(), S.e):
        tmpl = FACTOR_TEX.get(key)
        if tmpl is not None:
            names[sym] = tmpl % ("xyz"[i] if FACTORS[key].size > 1 else "")
    return names


def error_equations_latex() -> list[tuple[str, str]]:
    """The linear error equations ``d(dx)/dt = F dx + B e`` as LaTeX, one ``(lhs, rhs)`` per state.

    The form the report prints: the computer's Earth model equal to the true one and spherical
    (e'^2 = 0, so dR_E/du31 = 0), at height h = 0 with hdot = 0, every correction applied
    (c_W = c_g = 1, c_T = 0). The right-hand sides are :func:`derive`'s F and B rows so
    specialised, expanded and collected by state (``sympy.latex``); the factor symbols are those
    of :data:`FACTOR_TEX`, the states dV_xi [m/s], alpha, beta [rad]. Takes ~20 s (cache it).
    """
    S, d = _derivation()
    RPE = sp.Symbol("R_E'", real=True)
    sub = {S.eps_c: 0, S.eps_t: 0, S.h: 0, S.hd: 0, S.cW: 1, S.cg: 1, S.cT: 0, RPE: 0}
    Fd, _ = _display(d["F"], S)
    Bd, _ = _display(d["B"], S)
    Fd, Bd = Fd.subs(sub), Bd.subs(sub)
    names = {sp.Symbol(k, real=True): v for k, v in _LATEX_NAMES.items()}
    names[sp.Symbol("U", positive=True)] = "U"
    names[sp.Symbol("R_E", real=True)] = "R_E"
    names.update(_factor_tex_names(S))
    out = []
    for i in range(8):
        row = sp.expand(sum(Fd[i, j] * S.x[j] for j in range(8)) + sum(Bd[i, j] * S.e[j] for j in range(len(S.e))))
        row = sp.collect(row, list(S.x) + list(S.e))
        out.append((STATE_DOT_TEX[i], sp.latex(row, symbol_names=names)))
    return out
