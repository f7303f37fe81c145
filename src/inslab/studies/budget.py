"""One error budget for every error (issue 22, item 4): the largest 1-sigma values of all the
sources at once that keep every figure of an accuracy specification within its limit.

Sources (:func:`sources`): the factor components (:func:`inslab.studies._common.component_keys`;
with ``[alignment]`` not the tilt and the azimuth: the alignment sets them), the noise kinds
(gyro angle random walk, gyro bias instability with a fixed correlation time of 1 h, the
accelerometer velocity random walk and bias instability, every axis alike) and the pick-offs of
the attitude output (per channel: the analogue pick-off e_a, and the digital converter e_d that
the digital channel adds).

Every figure's variance is linear in each source's variance (the covariance of the linear
error model, :mod:`inslab.errormodel.covariance`): one covariance run with every source at a
reference value gives the unit contributions c_{f,i}(t) (variance of figure f at time t per
unit variance of source i; a constant's from the sensitivity, a noise kind's from its
covariance over its intensity squared, a pick-off's 1 in its channels). The allocation
(:func:`allocate`)

    maximise  sum_i w_i log sigma_i
    subject to  sum_i c_{f,i}(t) sigma_i^2 <= (L_f(t) / 2)^2  for every t in f's window
                (and every component of a max-of-components figure),  sigma_i <= cap_i

is convex in y_i = log sigma_i^2 (log-sum-exp constraints, a linear objective). The default
weights are 1 each: the geometric mean of the allowed values is the largest (no source is
favoured; a source's weight w_i > 1 asks for a looser requirement on it). SciPy's SLSQP solves
it with analytic gradients on an active set of the constraints (each constraint with
sum_i c_{f,i} min(sigma_i^alone, cap_i)^2 <= bound can never bind and is dropped); the KKT
conditions are checked (non-negative multipliers of the active constraints, the gradient
balance w_i / 2 = sum_k lambda_k d g_k / d y_i of every source not at its cap), and the binding
figures and each source's share of them are reported. A source that feeds no figure goes to
its cap. The equal split (every feeding source sigma_i = sigma_i^alone / sqrt(K), the previous
budget) is computed beside it for reference.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from inslab.errormodel import models as M
from inslab.errors import FACTORS, N_ERROR_PARAMS, ErrorFactors, flat_index
from inslab.scenario import NoiseSettings
from inslab.studies import _common as C

ARCMIN = C.ARCMIN
#: the noise kinds of the budget (every axis alike)
NOISE_KINDS = ("gyro_arw", "gyro_bias_instability", "accel_vrw", "accel_bias_instability")
#: the Gauss-Markov correlation time of the bias instabilities [s]
CORRELATION_TIME = 3600.0
#: reference intensities [SI] of the covariance run (any positive value: the variance is linear
#: in the intensity squared)
NOISE_REFERENCE = {"gyro_arw": 1e-6, "gyro_bias_instability": 1e-8, "gyro_rrw": 1e-10, "accel_vrw": 1e-4,
                   "accel_bias_instability": 1e-4}
#: display units of the noise kinds: (unit, SI value of one unit)
NOISE_UNITS = {"gyro_arw": ("deg/h^0.5", math.radians(1.0) / 60.0), "gyro_bias_instability": ("deg/h", C.DEG_H),
               "gyro_rrw": ("deg/h^1.5", C.DEG_H / 60.0), "accel_vrw": ("m/s/h^0.5", 1.0 / 60.0),
               "accel_bias_instability": ("ug", C.UG)}
#: caps of the noise kinds and pick-offs [SI] (the largest value the allocation gives)
NOISE_CAPS = {"gyro_arw": 1.0 * math.radians(1.0) / 60.0, "gyro_bias_instability": 10.0 * C.DEG_H,
              "gyro_rrw": 1.0 * C.DEG_H / 60.0, "accel_vrw": 1.0, "accel_bias_instability": 0.1 * 9.80665}
PICKOFF_CAP = math.radians(1.0)
PICKOFF_REFERENCE = math.radians(0.1)
CHANNELS = ("roll", "pitch", "heading")
#: the largest 1-sigma of a factor component per dimension [SI] (a source at its cap feeds no
#: figure, or too little to bind: a cap keeps its members inside the models' validity, e.g. the
#: alignment's gain loops)
CAPS = {"angle": math.radians(1.0), "angle_or_length": math.radians(1.0 / 60.0) * 10.0, "speed": 10.0,
        "acceleration": 0.01 * 9.80665, "angular_rate": 1.0 * C.DEG_H, "ratio": 0.01}
#: below this true ground speed [m/s] the track is undefined: the ground-speed error is |dv|
REST_SPEED = 1.0


@dataclass(frozen=True)
class Source:
    """One error source of the budget: ``kind`` "constant" (a factor component ``key[index]``),
    "noise" (a noise kind ``key``, every axis alike) or "pickoff" (``key`` "analogue" or
    "digital" converter of channel ``index``: 0 roll, 1 pitch, 2 heading); ``unit`` its display
    unit and ``scale`` the SI value of one unit; ``reference`` the value of the covariance run
    and ``cap`` the largest allowed value [SI]."""

    name: str
    kind: str
    key: str
    index: int | None
    unit: str
    scale: float
    reference: float
    cap: float


def sources(scenario, noise_kinds=NOISE_KINDS, pickoffs: bool = True) -> list[Source]:
    """The budget's sources for ``scenario`` (with ``[alignment]`` the tilt and azimuth are
    left out: the alignment sets them)."""
    from inslab.units import from_si

    out = []
    aligned = scenario.alignment is not None
    for key, idx in C.component_keys():
        if aligned and key in ("tilt", "azimuth"):
            continue
        unit = FACTORS[key].display_unit
        out.append(Source(C.component_name(key, idx), "constant", key, idx, unit, 1.0 / from_si(1.0, unit),
                          C.component_typical(key, idx), CAPS[FACTORS[key].dimension]))
    for kind in noise_kinds:
        unit, scale = NOISE_UNITS[kind]
        out.append(Source(kind, "noise", kind, None, unit, scale, NOISE_REFERENCE[kind], NOISE_CAPS[kind]))
    if pickoffs:
        for conv in ("analogue", "digital"):
            for c, ch in enumerate(CHANNELS):
                out.append(Source(f"{ch}_pickoff_{conv}", "pickoff", conv, c, "arcmin", ARCMIN, PICKOFF_REFERENCE,
                                  PICKOFF_CAP))
    return out


def noise_settings(values: dict) -> NoiseSettings:
    """NoiseSettings with each kind of ``values`` (SI) on every axis, T = 1 h."""
    n = NoiseSettings(gyro_correlation_time=(CORRELATION_TIME,) * 3, accel_correlation_time=(CORRELATION_TIME,) * 2)
    for k, v in values.items():
        n = replace(n, **{k: (float(v),) * len(getattr(n, k))})
    return n


def constant_sigmas(srcs, sigma) -> ErrorFactors:
    """The 1-sigma ErrorFactors of the constant sources at ``sigma`` (per source, SI)."""
    vec = np.zeros(N_ERROR_PARAMS)
    for s, x in zip(srcs, sigma):
        if s.kind == "constant":
            vec[flat_index(s.key, s.index)] = x
    return ErrorFactors.from_packed(vec)


def pickoff_sigmas(srcs, sigma) -> np.ndarray:
    """(2, 3) [rad]: the 1-sigma of e_a (row 0) and e_d (row 1) of (roll, pitch, heading)."""
    out = np.zeros((2, 3))
    for s, x in zip(srcs, sigma):
        if s.kind == "pickoff":
            out[0 if s.key == "analogue" else 1, s.index] = x
    return out


def noise_values(srcs, sigma) -> dict:
    return {s.key: float(x) for s, x in zip(srcs, sigma) if s.kind == "noise"}


def budget_scenario(scenario, srcs, sigma):
    """``scenario`` with the noise of the budget (the constants and pick-offs are drawn by the
    Monte Carlo: :func:`constant_sigmas`, :func:`pickoff_sigmas`)."""
    return scenario.replace(noise=noise_settings(noise_values(srcs, sigma)))


# -- the truth along the run -------------------------------------------------------------------
@dataclass(frozen=True)
class Truth:
    """What the figures need of the true motion at the output times: the ground velocity
    ``v`` (n_out, 2) [m/s] (north, east) and the vehicle attitude (roll, pitch, azimuth) [rad]
    of the gimbal model (:func:`inslab.gimbals.true_attitude`)."""

    t_s: np.ndarray
    v: np.ndarray
    roll: np.ndarray
    pitch: np.ndarray
    azimuth: np.ndarray
    system: str = "orthodromic"
    track: np.ndarray | None = None


def truth(scenario) -> Truth:
    """The :class:`Truth` of ``scenario``'s navigation (a noise-free direct run without errors
    or alignment: the computed velocity is then the true one)."""
    from inslab import gimbals
    from inslab.simulation import simulate

    nav = scenario.replace(errors=ErrorFactors(), noise=NoiseSettings(), alignment=None)
    r = simulate(nav)
    t = np.asarray(r.columns["t_s"], dtype=float)
    system = scenario.system.kind
    track = gimbals.true_track(r.states)
    att = gimbals.true_attitude(r.states.plan, t, track, system, scenario.earth.gravity)
    v = np.stack([np.asarray(r.columns["vn_mps"]), np.asarray(r.columns["ve_mps"])], axis=-1)
    return Truth(t, v, np.asarray(att.roll), np.asarray(att.pitch), np.asarray(att.azimuth), system,
                 np.asarray(track, dtype=float))


# -- the figures on the covariance -------------------------------------------------------------
@dataclass(frozen=True)
class Component:
    """One constrained component of a figure: its variance is that of rows (n_out, r, m) on dx
    [SI], minus start_rows (r, m) on dx(0) when given, summed over r, plus the pick-off
    variances of ``pickoffs`` ((converter row 0/1, channel) pairs)."""

    name: str
    rows: np.ndarray
    start_rows: np.ndarray | None = None
    pickoffs: tuple = ()


def _row(res, name: str) -> np.ndarray:
    k = ARCMIN if name.endswith("_arcmin") else 1.0
    return res.output_rows[:, M.ROWS.index(name)] * k


def figure_components(fig, res, tr: Truth) -> list[Component]:
    """The covariance form of a figure's quantity (the definitions of docs/specification.md §8,
    as :func:`inslab.studies.requirements.components` for the Monte Carlo)."""
    q = fig.quantity
    if q == "position":
        return [Component("radial", np.stack([_row(res, "err_north_m"), _row(res, "err_east_m")], axis=1))]
    if q == "velocity":
        return [Component("velocity", np.stack([_row(res, "err_vn_mps"), _row(res, "err_ve_mps")], axis=1))]
    if q == "speed":
        vn, ve = _row(res, "err_vn_mps"), _row(res, "err_ve_mps")
        spd = np.hypot(tr.v[:, 0], tr.v[:, 1])
        moving = spd >= REST_SPEED
        u = tr.v / np.where(moving, spd, 1.0)[:, None]
        along = u[:, :1] * vn + u[:, 1:] * ve
        r0 = np.where(moving[:, None], along, vn)
        r1 = np.where(moving[:, None], 0.0, ve)
        return [Component("ground_speed", np.stack([r0, r1], axis=1))]
    if q == "tilt":
        return [Component("vertical", np.stack([_row(res, "alpha_x_arcmin"), _row(res, "alpha_y_arcmin")], axis=1))]
    if q in ("heading", "heading_drift"):
        h = _row(res, "err_heading_arcmin")[:, None]
        return [Component("heading", h, h[0] if q == "heading_drift" else None)]
    if q == "attitude":
        from inslab.gimbals import error_jacobian

        J = error_jacobian(tr.roll, tr.pitch, tr.azimuth, tr.system)          # (n_out, 3, 4)
        a = np.stack([_row(res, f"alpha_{c}_arcmin") for c in "xyz"] + [_row(res, "err_track_arcmin")], axis=1)
        out_rows = np.einsum("tci,tim->tcm", J, a)
        comps = []
        for conv, d in (("analogue", 0), ("digital", 1)):
            for c, ch in enumerate(CHANNELS):
                pk = ((0, c),) if d == 0 else ((0, c), (1, c))
                comps.append(Component(f"{ch}_{conv}", out_rows[:, c:c + 1], None, pk))
        return comps
    raise ValueError(f"figure {fig.key}: no covariance form of the quantity {q!r}")


@dataclass
class Contributions:
    """The unit contributions of every source to every figure component at every output time.

    c[(figure key, component)] : (n_out, n_sources) variance [SI^2] per unit variance of the
    source [SI^2]; window[figure key] (n_out,) bool; bound[figure key] (n_out,) = (L(t)/k)^2 with
    k the specification's confidence (2)."""

    t_s: np.ndarray
    sources: list
    c: dict
    window: dict
    bound: dict
    spec: object = None

    def variance(self, sigma) -> dict:
        """(figure, component) -> variance (n_out,) at 1-sigma values ``sigma`` (per source)."""
        s2 = np.asarray(sigma, dtype=float) ** 2
        return {k: v @ s2 for k, v in self.c.items()}

    def two_sigma(self, sigma) -> dict:
        """figure -> its k-sigma series (n_out,) (largest over the components)."""
        var = self.variance(sigma)
        k = self.spec.sigma
        out = {}
        for (f, _), v in var.items():
            out[f] = np.maximum(out.get(f, 0.0), k * np.sqrt(v))
        return out

    def ratios(self, sigma) -> dict:
        """figure -> max over its window of k-sigma / limit."""
        ts = self.two_sigma(sigma)
        out = {}
        for f in self.spec.figures:
            w = self.window[f.key]
            out[f.key] = float(np.max(ts[f.key][w] / f.limit_at(self.t_s[w]))) if np.any(w) else float("nan")
        return out

    def constraints(self):
        """(A (K, n), b (K,), labels [(figure, component, output index)]) over every window."""
        rows, b, lab = [], [], []
        for (f, comp), v in self.c.items():
            w = np.flatnonzero(self.window[f])
            rows.append(v[w])
            b.append(self.bound[f][w])
            lab += [(f, comp, int(j)) for j in w]
        return np.concatenate(rows), np.concatenate(b), lab


def contributions(spec, res, tr: Truth, srcs) -> Contributions:
    """Unit contributions of ``srcs`` to every figure of ``spec`` from a covariance result
    ``res`` (run with every constant source at a non-zero sigma and every noise source's kind
    at its reference intensity)."""
    t = res.t_s
    if tr.t_s.size != t.size or not np.allclose(tr.t_s, t):
        raise ValueError("budget: the truth and the covariance have different output times")
    sig = res.sigmas.packed()
    cmap, window, bound = {}, {}, {}
    for fig in spec.figures:
        window[fig.key] = fig.window(t)
        bound[fig.key] = (fig.limit_at(t) / spec.sigma) ** 2
        for comp in figure_components(fig, res, tr):
            HS = res.row_sensitivity(comp.rows, comp.start_rows)        # (n_out, r, 26)
            nv = res.row_variance(comp.rows, comp.start_rows)
            col = np.zeros((t.size, len(srcs)))
            for i, s in enumerate(srcs):
                if s.kind == "constant":
                    j = flat_index(s.key, s.index)
                    if sig[j] == 0.0:
                        raise ValueError(f"budget: the covariance run has no sigma for {s.name}")
                    col[:, i] = np.sum(HS[:, :, j] ** 2, axis=1)
                elif s.kind == "noise":
                    if s.key not in nv:
                        raise ValueError(f"budget: the covariance run has no noise {s.key}")
                    col[:, i] = np.sum(nv[s.key], axis=1) / s.reference ** 2
                else:
                    d = 0 if s.key == "analogue" else 1
                    col[:, i] = 1.0 if (d, s.index) in comp.pickoffs else 0.0
            cmap[(fig.key, comp.name)] = col
    return Contributions(t, list(srcs), cmap, window, bound, spec)


def reference_covariance(scenario, srcs):
    """The covariance run of ``scenario`` with every constant source at its reference sigma and
    every noise source at its reference intensity (:func:`contributions`' input)."""
    from inslab.errormodel.covariance import covariance

    ref = [s.reference for s in srcs]
    return covariance(budget_scenario(scenario, srcs, ref), constant_sigmas(srcs, ref))


# -- the convex allocation ---------------------------------------------------------------------
@dataclass
class Allocation:
    """The solution of :func:`allocate`.

    sigma (n,) the allocated 1-sigma [SI]; alone (n,) each source's largest 1-sigma alone (inf:
    it feeds no constraint); equal (n,) the equal split; capped (n,) bool: at its cap;
    feeds (n,) bool; active: indices of the constraints at their bound; multipliers (len
    active,) their KKT multipliers (lambda_k >= 0, in the log form g_k = log(sum/bound));
    kkt_residual: max |w_i/2 - sum lambda_k dg_k/dy_i| / max(w/2) over the sources not at their
    cap; load (K,) sum_i c_ki sigma_i^2 / b_k of every constraint; shares (len active, n) each
    source's share of each active constraint's variance."""

    sigma: np.ndarray
    alone: np.ndarray
    equal: np.ndarray
    capped: np.ndarray
    feeds: np.ndarray
    active: np.ndarray
    multipliers: np.ndarray
    kkt_residual: float
    load: np.ndarray
    shares: np.ndarray
    weights: np.ndarray
    success: bool
    message: str = ""
    iterations: int = 0
    labels: list = field(default_factory=list)


def allocate(c, b, caps, weights=None, labels=None, tol: float = 1e-10) -> Allocation:
    """Maximise sum_i w_i log sigma_i subject to sum_i c_ki sigma_i^2 <= b_k (every k) and
    sigma_i <= caps_i; c (K, n) >= 0, b (K,) > 0. Returns an :class:`Allocation`."""
    from scipy.optimize import minimize, nnls

    c = np.asarray(c, dtype=float)
    b = np.asarray(b, dtype=float)
    caps = np.asarray(caps, dtype=float)
    K, n = c.shape
    w = np.ones(n) if weights is None else np.asarray(weights, dtype=float)
    if np.any(w <= 0):
        raise ValueError("allocate: the weights must be positive")
    cn = c / b[:, None]                                     # constraints sum_i cn_ki x_i <= 1, x = sigma^2
    feeds = np.any(cn > 0.0, axis=0)
    with np.errstate(divide="ignore"):
        alone2 = np.where(feeds, 1.0 / np.max(cn, axis=0, initial=0.0), np.inf)
    alone = np.sqrt(alone2)
    kf = int(np.sum(feeds))
    equal = np.where(feeds, alone / math.sqrt(max(kf, 1)), caps)
    idx = np.flatnonzero(feeds)
    # scaled: z_i = x_i / alone_i^2 <= min(1, cap^2/alone^2); A_ki = cn_ki alone_i^2 (max over k is 1)
    A = cn[:, idx] * alone2[idx]
    ub = np.minimum(0.0, 2.0 * np.log(caps[idx] / alone[idx]))
    lb = np.full(idx.size, math.log(1e-16))
    keep = A @ np.exp(ub) > 1.0 + 1e-12                     # rows that can bind
    rows = np.flatnonzero(keep)
    A_k = A[rows]
    wf = w[idx]
    scale = float(np.sum(wf))

    def g_all(y):
        return A_k @ np.exp(y)

    y = np.minimum(np.full(idx.size, math.log(1.0 / max(kf, 1))), ub)
    work = set()
    it = 0
    success, message = True, ""
    if rows.size:
        load = g_all(y)
        work.update(np.argsort(load)[-min(50, rows.size):].tolist())
        work.update(np.argmax(A_k, axis=0).tolist())
        for _ in range(30):
            W = np.array(sorted(work))
            Aw = A_k[W]

            def cons(y, Aw=Aw):
                return -np.log(Aw @ np.exp(y))

            def cons_jac(y, Aw=Aw):
                e = Aw * np.exp(y)[None, :]
                return -e / np.sum(e, axis=1, keepdims=True)

            r = minimize(lambda y: -0.5 * wf @ y / scale, y, jac=lambda y: -0.5 * wf / scale, method="SLSQP",
                         bounds=list(zip(lb, ub)), constraints=[{"type": "ineq", "fun": cons, "jac": cons_jac}],
                         options={"ftol": 1e-14, "maxiter": 1000})
            it += r.nit
            y = np.minimum(np.maximum(r.x, lb), ub)
            success, message = bool(r.success), str(r.message)
            load = g_all(y)
            viol = np.flatnonzero(load > 1.0 + 1e-9)
            new = [k for k in viol[np.argsort(load[viol])[::-1]][:200] if k not in work]
            if not new:
                break
            work.update(new)
        # a final scaling keeps every constraint satisfied exactly (the solver's tolerance)
        y = y - max(0.0, math.log(max(float(np.max(g_all(y))), 1e-300)))
    else:
        y = ub.copy()
    sigma = caps.copy()
    sigma[idx] = alone[idx] * np.exp(0.5 * y)
    capped = np.zeros(n, dtype=bool)
    capped[~feeds] = True
    capped[idx] = y >= ub - 1e-7
    load_all = cn @ sigma ** 2
    active = np.flatnonzero(load_all >= 1.0 - 1e-6)
    # KKT: w_i/2 = sum_k lambda_k dg_k/dy_i for the free sources, lambda >= 0 (NNLS)
    x = sigma ** 2
    D = cn[active] * x[None, :] / np.maximum(load_all[active], 1e-300)[:, None]     # dg_k/dy_i
    free = feeds & ~capped
    if active.size and np.any(free):
        lam, _ = nnls(D[:, free].T, 0.5 * w[free])
        resid = float(np.max(np.abs(D[:, free].T @ lam - 0.5 * w[free])) / np.max(0.5 * w[free]))
    else:
        lam = np.zeros(active.size)
        resid = 0.0 if not np.any(free) else 1.0
    shares = cn[active] * x[None, :] / np.maximum(load_all[active], 1e-300)[:, None]
    lab = [labels[k] for k in active] if labels is not None else []
    return Allocation(sigma, alone, equal, capped, feeds, active, lam, resid, load_all, shares, w, success,
                      message, it, lab)


# -- the whole answer -------------------------------------------------------------------------
@dataclass
class Budget:
    """The budget of a specification on a scenario: its sources, unit contributions, the
    allocation and its covariance figure ratios (and those of the equal split)."""

    spec: object
    scenario: object
    sources: list
    contributions: Contributions
    allocation: Allocation
    truth: Truth

    def sigma(self, name: str) -> float:
        return float(self.allocation.sigma[[s.name for s in self.sources].index(name)])

    def binding(self) -> dict:
        """figure -> {source: share of the variance at the binding constraint with the largest
        multiplier} for every figure with an active constraint of positive multiplier."""
        al = self.allocation
        out, best = {}, {}
        for k, (lab, lam) in enumerate(zip(al.labels, al.multipliers)):
            f = lab[0]
            if lam <= 1e-9 * max(1.0, float(np.max(al.multipliers, initial=0.0))):
                continue
            if lam > best.get(f, -1.0):
                best[f] = lam
                out[f] = {s.name: float(al.shares[k, i]) for i, s in enumerate(self.sources) if al.shares[k, i] > 0}
        return out

    def active_figures(self) -> set:
        """Figures with a constraint at its bound (whatever its multiplier)."""
        return {lab[0] for lab in self.allocation.labels}


def solve(spec, scenario, weights=None, srcs=None, res=None, tr=None) -> Budget:
    """The budget of ``spec`` on ``scenario`` (with its ``[alignment]``, if any): sources,
    reference covariance, unit contributions, allocation. ``weights``: per source name (default
    1 each)."""
    srcs = sources(scenario) if srcs is None else srcs
    res = reference_covariance(scenario, srcs) if res is None else res
    tr = truth(scenario) if tr is None else tr
    con = contributions(spec, res, tr, srcs)
    A, b, lab = con.constraints()
    w = None
    if weights is not None:
        unknown = set(weights) - {s.name for s in srcs}
        if unknown:
            raise ValueError(f"budget weights: unknown sources {sorted(unknown)}")
        w = np.array([float(weights.get(s.name, 1.0)) for s in srcs])
    al = allocate(A, b, [s.cap for s in srcs], w, lab)
    return Budget(spec, scenario, srcs, con, al, tr)
