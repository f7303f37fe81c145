"""The requirements study's search: the allowable value of each factor by bisection on Monte
Carlo ratios, the equal-share budget, the seeded verification band."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from inslab.batch import monte_carlo, run_batch
from inslab.errors import FACTORS, N_ERROR_PARAMS, ErrorFactors, flat_index
from inslab.studies import _common as C
from inslab.studies.requirements_spec import (
    CAPS,
    MAX_ITER,
    Spec,
    TARGET,
    TARGET_HI,
    TARGET_LO,
    evaluate,
    figure_columns,
    mc_ratio_series,
)


# -- the search ----------------------------------------------------------------------------
@dataclass(eq=False)
class _Search:
    key: str
    index: int | None
    j: int
    cap: float
    x: float
    lo: float = 0.0
    hi: float = math.inf
    hist: list = field(default_factory=list)
    done: bool = False
    unlimited: bool = False


def _batch_ratios(sc, spec, comps, xs, executor=None):
    """Ratios (figures, len(comps), 2 signs) of single-component members at values xs."""
    errs = np.zeros((2 * len(comps), N_ERROR_PARAMS))
    for k, (c, x) in enumerate(zip(comps, xs)):
        errs[2 * k, c.j] = x
        errs[2 * k + 1, c.j] = -x
    b = run_batch(sc, errs, executor=executor)
    r = evaluate(spec, b.t_s, figure_columns(sc, b.t_s, b.columns))
    return r.reshape(len(spec.figures), len(comps), 2), b


def find_allowable(sc, spec: Spec, keys=None, executor=None):
    """Per component: the allowable value [SI] and the search history (``executor``: where
    the batches run, :func:`inslab.batch.run_batch`)."""
    if keys is None:
        keys = C.component_keys()
    comps = []
    for key, idx in keys:
        j = flat_index(key, idx)
        dim = FACTORS[key].dimension
        comps.append(_Search(key, idx, j, CAPS[dim], C.component_typical(key, idx)))
    active = list(comps)
    for _ in range(MAX_ITER):
        if not active:
            break
        r, _ = _batch_ratios(sc, spec, active, [c.x for c in active], executor)
        worst = r.max(axis=2).max(axis=0)  # per component
        nxt = []
        for c, w in zip(active, worst):
            c.hist.append((c.x, float(w)))
            if TARGET_LO <= w <= TARGET_HI:
                c.done = True
                continue
            if w <= TARGET_HI and c.x >= c.cap * (1 - 1e-12):
                c.done = c.unlimited = True
                continue
            if w < TARGET_LO:
                c.lo = max(c.lo, c.x)
            else:
                c.hi = min(c.hi, c.x)
            if w <= 0.0 or not math.isfinite(w):
                guess = c.x * 10.0 if w <= 0.0 else c.x / 10.0
            else:
                p = 1.0
                if len(c.hist) >= 2:
                    (x0, r0), (x1, r1) = c.hist[-2], c.hist[-1]
                    if x0 != x1 and r0 > 0 and r1 > 0:
                        pp = math.log(r1 / r0) / math.log(x1 / x0)
                        if math.isfinite(pp) and 0.2 < pp < 5.0:
                            p = pp
                guess = c.x * (TARGET / w) ** (1.0 / p)
            if not (c.lo < guess < c.hi):
                guess = math.sqrt(c.lo * c.hi) if (c.lo > 0 and math.isfinite(c.hi)) else (
                    c.x * 4.0 if w < TARGET_LO else c.x / 4.0)
            c.x = min(guess, c.cap)
            nxt.append(c)
        active = nxt
    return comps


def equal_share_sigma(allowable: float, spec: Spec, n: int) -> float:
    """1-sigma of a component in the equal-share budget: spec.sigma * sigma_i = A_i / sqrt(n)."""
    return allowable / (spec.sigma * math.sqrt(n))


def budget(sc, spec: Spec, executor=None) -> tuple[ErrorFactors, list]:
    """The equal-share error budget of ``spec`` on scenario ``sc``: (1-sigma values as
    :class:`ErrorFactors`, the searched components). The members navigate from the budget's
    initial errors: an ``[alignment]`` of ``sc`` is not simulated."""
    sc = sc.replace(alignment=None)
    comps = find_allowable(sc, spec, executor=executor)
    sig = np.zeros(N_ERROR_PARAMS)
    for c in comps:
        sig[c.j] = equal_share_sigma(c.x, spec, len(comps))
    return ErrorFactors.from_packed(sig), comps


#: members of the verification Monte Carlo (quick, full) and its seed
MEMBERS = (2000, 4000)
SEED = 802
#: the verification band: a correct implementation falls outside it with probability < ALPHA
ALPHA = 1e-4


def mc_band(members: int, comparisons: int, alpha: float = ALPHA) -> tuple[float, float]:
    """The band of (Monte Carlo 2σ) / (covariance 2σ) of one zero-mean scalar from ``members``
    members: sqrt of the central 1 - alpha/comparisons of chi-square(n)/n (a 2DRMS of two
    components has at least n degrees of freedom: its band is narrower, this one holds)."""
    from scipy.stats import chi2

    a = alpha / max(comparisons, 1)
    return (math.sqrt(chi2.ppf(a / 2, members) / members), math.sqrt(chi2.isf(a / 2, members) / members))


def verify(bud, members: int, seed: int = SEED, executor=None, progress=None) -> dict:
    """The Monte Carlo of the whole chain at the allocated σ: every member aligned with its own
    constants and noise stream (the allocated intensities), then the flight; its pick-offs drawn
    (e_a, e_d) and added to the output errors of the gimbal model. Per figure: the MC 2σ series,
    the covariance's (from the unit contributions at the allocation), the largest ratio of each
    to the limit, and the ratio MC/covariance at the covariance's critical time with its band."""
    from inslab import gimbals
    from inslab.studies import budget as B

    spec, srcs, sig = bud.spec, bud.sources, bud.allocation.sigma
    sc = B.budget_scenario(bud.scenario, srcs, sig)
    mc = monte_carlo(sc, B.constant_sigmas(srcs, sig), members, seed, executor=executor, progress=progress)
    draws = gimbals.draw_pickoffs(B.pickoff_sigmas(srcs, sig), members, seed + 1)
    cols = figure_columns(sc, mc.t_s, mc.columns, bud.truth, draws)
    t = mc.t_s
    cov2 = bud.contributions.two_sigma(sig)
    lo, hi = mc_band(members, len(spec.figures))
    out = {}
    for f in spec.figures:
        q2, rat = mc_ratio_series(f, t, cols)
        w = f.window(t)
        crat = cov2[f.key] / f.limit_at(t)
        j = int(np.flatnonzero(w)[np.argmax(crat[w])])
        agree = float(q2[j] / cov2[f.key][j]) if cov2[f.key][j] > 0 else float("nan")
        out[f.key] = {"mc_two_sigma": q2, "cov_two_sigma": cov2[f.key], "mc_ratio": float(np.nanmax(rat)),
                      "cov_ratio": float(np.max(crat[w])), "critical_time_s": float(t[j]),
                      "mc_over_cov": agree, "band": (lo, hi), "agrees": bool(lo <= agree <= hi)}
    return {"t_s": t, "figures": out, "members": members, "seed": seed, "band": (lo, hi)}
