"""Direct modelling ("ideal vs real"): sequence the kernels and turn states into outputs.

:func:`simulate` is the pure-function core of the package: a :class:`~inslab.scenario.Scenario`
in, a :class:`Result` out. :func:`run_direct` is the lower level that returns raw states,
and runs many error members at once on the same truth (sweeps, Monte Carlo).
"""
from __future__ import annotations

import contextlib
import contextvars
import math
import os
from dataclasses import dataclass, replace
from typing import Callable

import numba
import numpy as np

from inslab import frames
from inslab._exceptions import BudgetError, NumericalError
from inslab._kernels import geodesy as _g
from inslab._kernels import twin as _k
from inslab.earth import Ellipsoid, earth_model, sphere
from inslab.errors import N_ERROR_PARAMS, flat_index
from inslab.mechanization.schemes import get_method
from inslab.motion import MotionPlan, plan_motion
from inslab.scenario import Scenario

if N_ERROR_PARAMS != _k.N_ERR:  # pragma: no cover - a layout bug, caught at import
    raise ImportError("inslab.errors and inslab._kernels.twin disagree on the error vector layout")

RAD2ARCMIN = 180.0 * 60.0 / math.pi
RAD2DEG = 180.0 / math.pi

#: navigation columns of the ideal solution
NAV_COLUMNS = ("lat_deg", "lon_deg", "track_deg", "alt_m", "vn_mps", "ve_mps")
#: error columns (real - ideal)
ERROR_COLUMNS = (
    "err_lat_arcmin", "err_lon_arcmin", "err_north_m", "err_east_m", "err_track_arcmin",
    "err_vn_mps", "err_ve_mps", "alpha_x_arcmin", "alpha_y_arcmin", "alpha_z_arcmin",
)
#: method error of the ideal solution (ideal - truth)
METHOD_COLUMNS = ("method_north_m", "method_east_m", "method_vn_mps", "method_ve_mps")
COLUMNS = ("t_s",) + NAV_COLUMNS + ERROR_COLUMNS + METHOD_COLUMNS

#: steps per kernel call (bounds the stage buffer and sets the progress granularity)
CHUNK_STEPS = 16384


# -- packing -------------------------------------------------------------------------------
#: ``[model] coriolis`` values -> kernel code
CORIOLIS_CODES = {True: _k.CORIOLIS_FULL, False: _k.CORIOLIS_NONE, "transport_only": _k.CORIOLIS_TRANSPORT_ONLY}


def pack_earth(ell: Ellipsoid, *, eps: float, gravity: float | None = None,
               coriolis: bool | str = True, gravity_projection: bool = True) -> np.ndarray:
    """The packed Earth vector of the kernels (layout in :mod:`inslab._kernels.twin`).

    ``coriolis``: True (the full W), False (no W) or "transport_only" (W without 2 U x v').
    """
    E = np.zeros(_k.E_SIZE)
    E[_k.E_A] = ell.a
    E[_k.E_E2] = ell.e2
    E[_k.E_EPS] = eps
    E[_k.E_F] = ell.f
    E[_k.E_GM] = ell.gm
    E[_k.E_U] = ell.omega
    if gravity is not None:
        E[_k.E_GKIND] = _g.GRAVITY_CONSTANT
        E[_k.E_GCONST] = gravity
    elif ell.is_sphere:
        E[_k.E_GKIND] = _g.GRAVITY_SPHERE
    else:
        E[_k.E_GKIND] = _g.GRAVITY_SOMIGLIANA
        E[_k.E_GAMMA_E] = ell.gamma_e
        E[_k.E_K] = ell.k_somigliana
        E[_k.E_M] = ell.m
    try:
        E[_k.E_CORIOLIS] = CORIOLIS_CODES[coriolis]
    except (KeyError, TypeError):
        raise ValueError(f"model.coriolis: expected true, false or 'transport_only', got {coriolis!r}") from None
    E[_k.E_GPROJ] = 1.0 if gravity_projection else 0.0
    return E


def true_earth(scenario: Scenario) -> Ellipsoid:
    """The Earth the vehicle moves on."""
    return earth_model(scenario.earth.model, scenario.earth.radius)


def computer_earth(scenario: Scenario) -> Ellipsoid:
    """The Earth model of the real computer (``[model] earth``)."""
    ell = true_earth(scenario)
    if scenario.model.earth == "same":
        return ell
    if scenario.model.earth == "sphere":
        r = scenario.model.sphere_radius
        return sphere(ell.mean_radius if r is None else r)
    raise ValueError(f"model.earth: expected 'same' or 'sphere', got {scenario.model.earth!r}")


def _eps(ell: Ellipsoid, form: str) -> float:
    forms = {"exact": ell.ep2, "first_order": ell.e2}
    try:
        return forms[form]
    except KeyError:
        raise ValueError(f"model.inverse_radii: expected one of {', '.join(forms)}, got {form!r}") from None


def earth_vectors(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """Packed Earth vectors of the truth/ideal computer and of the real computer."""
    ell = true_earth(scenario)
    E_true = pack_earth(ell, eps=ell.ep2, gravity=scenario.earth.gravity)
    ce = computer_earth(scenario)
    m = scenario.model
    E_comp = pack_earth(ce, eps=_eps(ce, m.inverse_radii), gravity=scenario.earth.gravity,
                        coriolis=m.coriolis, gravity_projection=m.gravity_projection)
    return E_true, E_comp


# -- initial conditions --------------------------------------------------------------------
def _columns12(lat, lon, track):
    u = frames.mat_tg(lat, lon, track)
    return np.concatenate([u[:, 0], u[:, 1]])


def initial_velocity(plan: MotionPlan) -> tuple[float, float]:
    """Ground velocity v'_xi, v'_eta at t = 0 [m/s]."""
    s0, th0 = plan.legs[0, 1], plan.legs[0, 3]
    return s0 * math.cos(th0), -s0 * math.sin(th0)


def _earth_rotation_velocity(u6, h, E):
    re, _, _, _ = _g.trihedron_inverse_radii(E[_k.E_A], E[_k.E_E2], E[_k.E_EPS], u6[0], u6[1], u6[2], h)
    U = E[_k.E_U]
    return U * re * u6[1], -U * re * u6[0]


def initial_states(scenario: Scenario, plan: MotionPlan, errors: np.ndarray, E_true, E_comp):
    """Truth (6), ideal (8) and real (members, 11) states at t = 0 (docs/model.md).

    ``errors`` is (members, n_err) in the :mod:`inslab.errors` packed layout [SI].
    """
    st = scenario.start
    h0 = st.altitude
    vx, vy = initial_velocity(plan)
    truth = _columns12(st.latitude, st.longitude, plan.track)
    ideal = np.empty(_k.N_IDEAL)
    ideal[:6] = truth
    ex, ey = _earth_rotation_velocity(truth, h0, E_true)
    ideal[6], ideal[7] = vx + ex, vy + ey
    o = {key: flat_index(key, None if key in ("azimuth", "track_input") else 0)
         for key in ("tilt", "azimuth", "track_input", "velocity", "position")}
    real = np.empty((errors.shape[0], _k.N_REAL))
    for m, err in enumerate(errors):
        u6 = _columns12(st.latitude + err[o["position"]], st.longitude + err[o["position"] + 1],
                        plan.track + err[o["track_input"]])
        ex, ey = _earth_rotation_velocity(u6, h0, E_comp)
        real[m, :6] = u6
        real[m, 6] = vx + ex + err[o["velocity"]]
        real[m, 7] = vy + ey + err[o["velocity"] + 1]
        real[m, 8] = err[o["tilt"]]
        real[m, 9] = err[o["tilt"] + 1]
        real[m, 10] = err[o["azimuth"]]
    return truth, ideal, real


# -- budget: what a run will cost, before any work ------------------------------------------
def _physical_memory() -> float | None:
    """Physical memory of the machine [bytes], or None where it cannot be read."""
    try:
        return float(os.sysconf("SC_PAGE_SIZE")) * float(os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, OSError, ValueError):  # pragma: no cover - non-POSIX
        return None


#: default memory limit of a run's outputs [bytes]: 4 GiB, or half the physical memory if
#: that is less (docs/robustness.md); the command line's ``--max-memory`` overrides it
DEFAULT_MAX_MEMORY = min(4.0 * 2**30, 0.5 * (_physical_memory() or 8.0 * 2**30))
#: default limit of member-steps (steps x members) of one run: about an hour of one core at
#: the slowest scheme (docs/performance.md); ``--max-steps`` overrides it
DEFAULT_MAX_STEPS = 1e10
#: memory per output row [bytes] = 8 x (ROW_SHARED_FLOATS + ROW_MEMBER_FLOATS x members):
#: the shared (18) and member (11) state rows plus the output columns and their
#: temporaries, measured with tracemalloc (peak 528 B/row for one member, 26.6 kB/row for
#: 100; the figures here round up)
ROW_SHARED_FLOATS = 32
ROW_MEMBER_FLOATS = 34
#: throughput used for the time estimate [stage-steps/s]: the truth and the ideal computer
#: (once per run) and each member's real computer; conservative figures of this machine
#: class (a busy 2-core box: 2.4 M steps/s for one rectangle run, 66 M member-steps/s for a
#: batch of 100); the estimate only decides whether to announce the run and show a bar
SHARED_STAGE_RATE = 3e6
MEMBER_STAGE_RATE = 3e7
#: output rows per second when turning states into columns (one member)
OUTPUT_ROW_RATE = 1e6


@dataclass(frozen=True)
class Limits:
    """Resource limits checked before a run: ``max_memory`` [bytes] of its outputs and
    ``max_steps``, the number of member-steps (steps x members)."""

    max_memory: float = DEFAULT_MAX_MEMORY
    max_steps: float = DEFAULT_MAX_STEPS


_LIMITS: contextvars.ContextVar[Limits] = contextvars.ContextVar("inslab_limits", default=Limits())


def current_limits() -> Limits:
    """The limits in force (:func:`limits` sets them; defaults otherwise)."""
    return _LIMITS.get()


@contextlib.contextmanager
def limits(max_memory: float | None = None, max_steps: float | None = None):
    """Run the enclosed code with other resource limits (None keeps the current one).

    >>> with limits(max_memory=16 * 2**30):
    ...     pass  # simulate(...) may now use up to 16 GiB for its outputs
    """
    cur = _LIMITS.get()
    new = replace(cur, **{k: float(v) for k, v in (("max_memory", max_memory), ("max_steps", max_steps))
                           if v is not None})
    token = _LIMITS.set(new)
    try:
        yield new
    finally:
        _LIMITS.reset(token)


def format_bytes(n: float) -> str:
    """``47.6 TiB``-style text of a byte count (binary prefixes)."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"):
        if abs(n) < 1024.0 or unit == "EiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.3g} {unit}"
        n /= 1024.0
    return f"{n:.3g} EiB"  # pragma: no cover


def format_seconds(s: float) -> str:
    """``2.5 s``, ``3.1 min``, ``4.2 h``, ``12 days`` text of a duration [s]."""
    if s < 120:
        return f"{s:.2g} s"
    if s < 7200:
        return f"{s / 60:.2g} min"
    if s < 172800:
        return f"{s / 3600:.2g} h"
    return f"{s / 86400:.3g} days"


@dataclass(frozen=True)
class RunBudget:
    """What a direct run will cost, computed from the scenario alone (nothing allocated).

    Attributes
    ----------
    members : int
    n_steps : int
        Integration steps of the truth and of every computer.
    n_out : int
        Output rows (samples) of each member.
    bytes : float
        Estimated peak memory of the states and output columns [bytes].
    seconds : float
        Rough run time on this machine class [s] (announcement and progress bar only).
    step, output_interval, duration : float
        The grid [s].
    """

    members: int
    n_steps: int
    n_out: int
    bytes: float
    seconds: float
    step: float
    output_interval: float
    duration: float

    @property
    def member_steps(self) -> int:
        return self.n_steps * self.members

    def describe(self) -> str:
        """One line: steps, rows, memory and expected time."""
        who = f" x {self.members} members" if self.members > 1 else ""
        return (f"{self.n_steps:.4g} steps{who}, {self.n_out:.4g} output rows, "
                f"about {format_bytes(self.bytes)} of outputs, expected to take about "
                f"{format_seconds(self.seconds)}")

    def as_dict(self) -> dict:
        return {"members": self.members, "n_steps": self.n_steps, "n_out": self.n_out,
                "bytes": self.bytes, "seconds": self.seconds}


def run_budget(scenario: Scenario, members: int = 1, *, plan: MotionPlan | None = None,
               stages: int | None = None) -> RunBudget:
    """Steps, output rows, memory and expected time of a run of ``members`` members.

    Computed from the scenario's grid (duration / step, step x decimation) without
    allocating anything; :func:`check_budget` compares it with the limits.
    """
    run = scenario.run
    if plan is None:
        plan = plan_motion(scenario)
    if stages is None:
        stages = get_method(run.integrator).stages
    members = int(members)
    ratio = plan.duration / run.step
    n_steps = int(round(ratio)) if math.isfinite(ratio) else 2**63
    decim = max(run.decimation, 1)
    n_out = n_steps // decim + 1
    nbytes = 8.0 * n_out * (ROW_SHARED_FLOATS + ROW_MEMBER_FLOATS * members)
    seconds = (n_steps * stages / SHARED_STAGE_RATE + n_steps * members * stages / MEMBER_STAGE_RATE
               + n_out * members / OUTPUT_ROW_RATE)
    return RunBudget(members, n_steps, n_out, nbytes, seconds, run.step, run.output_interval, plan.duration)


def check_budget(scenario: Scenario, members: int = 1, *, plan: MotionPlan | None = None,
                 stages: int | None = None) -> RunBudget:
    """The :func:`run_budget` of a run, or :class:`~inslab._exceptions.BudgetError` when it
    exceeds :func:`current_limits` (the message names the figures and what to change)."""
    b = run_budget(scenario, members, plan=plan, stages=stages)
    lim = current_limits()
    grid = (f"run.duration = {b.duration:.6g} s, run.step = {b.step:.6g} s, "
            f"run.output_interval = {b.output_interval:.6g} s")
    who = f" for {b.members} members" if b.members > 1 else ""
    if b.bytes > lim.max_memory:
        raise BudgetError(
            f"this run needs about {format_bytes(b.bytes)} of memory for its outputs{who} "
            f"({b.n_out:.4g} output rows, {b.n_steps:.4g} steps; {grid}), more than the limit of "
            f"{format_bytes(lim.max_memory)}. Shorten run.duration or lengthen run.output_interval"
            f"{' or use fewer members' if b.members > 1 else ''}, or raise the limit with "
            f"--max-memory (e.g. --max-memory {_suggest_bytes(b.bytes)}).",
            dict(b.as_dict(), limit=lim.max_memory))
    if b.member_steps > lim.max_steps:
        raise BudgetError(
            f"this run needs {b.member_steps:.4g} integration steps{' (steps x members)' if b.members > 1 else ''}"
            f"{who} ({grid}), more than the limit of {lim.max_steps:.4g}; it would take about "
            f"{format_seconds(b.seconds)}. Shorten run.duration or lengthen run.step"
            f"{' or use fewer members' if b.members > 1 else ''}, or raise the limit with "
            f"--max-steps (e.g. --max-steps {10 ** math.ceil(math.log10(max(b.member_steps, 1))):.0e}).",
            dict(b.as_dict(), limit=lim.max_steps))
    return b


def _suggest_bytes(n: float) -> str:
    """A round ``--max-memory`` value above ``n`` bytes, e.g. ``"12GiB"``."""
    for unit, size in (("GiB", 2**30), ("TiB", 2**40), ("PiB", 2**50)):
        if n * 1.1 < 1000 * size or unit == "PiB":
            return f"{math.ceil(n * 1.1 / size)}{unit}"
    return f"{n:.3g}"  # pragma: no cover


# -- numeric health ------------------------------------------------------------------------
#: names of the shared output row (t, truth, ideal) and of a member's real state
SHARED_NAMES = (("t_s",) + tuple(f"truth.u{ij}" for ij in ("11", "21", "31", "12", "22", "32"))
                + ("truth.h_m", "truth.v_xi_mps", "truth.v_eta_mps")
                + tuple(f"ideal.u{ij}" for ij in ("11", "21", "31", "12", "22", "32"))
                + ("ideal.V_xi_mps", "ideal.V_eta_mps"))
MEMBER_NAMES = (tuple(f"real.u{ij}" for ij in ("11", "21", "31", "12", "22", "32"))
                + ("real.V_xi_mps", "real.V_eta_mps", "real.alpha_x_rad", "real.alpha_y_rad", "real.alpha_z_rad"))
#: a trihedron turning by more than this per step [rad] (transport rate x step, Schuler
#: rate x step, leg turn rate x step) is "a step too large for the motion"
MAX_ROTATION_PER_STEP = 0.01


def orbital_velocity(ell: Ellipsoid) -> float:
    """sqrt(GM / a) [m/s]: the circular orbital speed at the surface (7.9 km/s for WGS-84)."""
    return math.sqrt(ell.gm / ell.a)


def likely_cause(scenario: Scenario, plan: MotionPlan) -> str:
    """In words, why a run of this scenario may have stopped being finite."""
    ell = true_earth(scenario)
    legs = plan.legs
    tau = scenario.run.step
    t_end = plan.duration
    seg = np.append(legs[1:, 0], t_end)
    dur = np.clip(seg - legs[:, 0], 0.0, None)
    speeds = np.abs(np.concatenate([legs[:, 1], legs[:, 1] + legs[:, 2] * dur]))
    vmax = float(np.max(speeds)) if speeds.size else 0.0
    v_orb = orbital_velocity(ell)
    causes = []
    if vmax > v_orb:
        causes.append(f"the speed ({vmax:.4g} m/s) is above the orbital velocity sqrt(GM/a) = "
                      f"{v_orb / 1e3:.2f} km/s, where no vehicle follows the Earth's surface")
    schuler = math.sqrt(ell.gm / ell.a**3)
    rot = max(vmax / ell.a, schuler, float(np.max(np.abs(legs[:, 4]))) if legs.size else 0.0) * tau
    if rot > MAX_ROTATION_PER_STEP:
        causes.append(f"the step run.step = {tau:.4g} s is too large for the motion: the trihedron "
                      f"turns by {rot:.3g} rad per step (keep it below {MAX_ROTATION_PER_STEP:g} rad)")
    if not causes:
        causes.append("a step too large for the motion or a scenario outside the model "
                      "(try a smaller run.step)")
    return "; ".join(causes)


def _first_nonfinite(block: np.ndarray, names) -> tuple[int, str] | None:
    """(row, name) of the first non-finite entry of a (rows, len(names)) block, else None."""
    bad = ~np.isfinite(block)
    if not bad.any():
        return None
    row = int(np.argmax(bad.any(axis=1)))
    return row, names[int(np.argmax(bad[row]))]


def check_chunk(scenario: Scenario, plan: MotionPlan, shared: np.ndarray, members: np.ndarray,
                rows: slice, state_parts, t_end: float) -> None:
    """Raise :class:`NumericalError` if the output rows ``rows`` just written, or the
    carried states ``state_parts`` ((name, array) pairs) at ``t_end`` [s], are not finite."""
    states_ok = all(np.isfinite(a).all() for _, a in state_parts)
    block_sh = shared[rows]
    block_m = members[:, rows]
    if states_ok and np.isfinite(block_sh).all() and np.isfinite(block_m).all():
        return
    hits = []
    hit = _first_nonfinite(block_sh, SHARED_NAMES)
    if hit is not None:
        hits.append((hit[0], hit[1]))
    for m in range(block_m.shape[0]):
        hit = _first_nonfinite(block_m[m], MEMBER_NAMES)
        if hit is not None:
            name = hit[1] if block_m.shape[0] == 1 else f"{hit[1]} of member {m}"
            hits.append((hit[0], name))
            break
    if hits:
        row, quantity = min(hits)
        t = float(shared[rows.start + row, 0]) if np.isfinite(shared[rows.start + row, 0]) else t_end
        where = f"at t = {t:.6g} s (output sample {rows.start + row})"
    else:
        quantity = next(name for name, a in state_parts if not np.isfinite(a).all())
        t = t_end
        where = f"between the last output sample and t = {t:.6g} s"
    cause = likely_cause(scenario, plan)
    raise NumericalError(f"the simulation stopped being finite {where}: {quantity} is not a finite "
                         f"number. Likely cause: {cause}. Nothing was written.",
                         t_s=t, quantity=quantity, cause=cause)


def check_columns(columns: dict, t_s: np.ndarray, scenario: Scenario, plan: MotionPlan) -> None:
    """Raise :class:`NumericalError` if an output column holds a non-finite value."""
    for name, col in columns.items():
        arr = np.asarray(col)
        if arr.size and not np.isfinite(arr).all():
            bad = ~np.isfinite(arr)
            idx = np.argwhere(bad)[0]
            row = int(idx[-1])
            t = float(t_s[row])
            cause = likely_cause(scenario, plan)
            raise NumericalError(f"output column {name} is not finite at t = {t:.6g} s (output sample "
                                 f"{row}). Likely cause: {cause}. Nothing was written.",
                                 t_s=t, quantity=name, cause=cause)


# -- validity of the model's linearisations -----------------------------------------------
#: largest platform angle |alpha| [rad] for which the small-angle platform equations hold
#: to 1 %: the platform-to-trihedron matrix is I + [alpha x] + [alpha x]^2 / 2 + ..., and
#: the accelerometer projections a_x = a_xi + alpha_z a_eta - alpha_y a_zeta keep only the
#: first-order term; the dropped second-order term is |alpha| / 2 of the kept one, which
#: reaches 1 % at |alpha| = 0.02 rad (1.15 deg, 68.8 arcmin) (docs/robustness.md)
MAX_PLATFORM_ANGLE = 0.02


def validity_warnings(result) -> list[str]:
    """Where a run's first-order quantities leave the range of the model's linearisations.

    Parameters
    ----------
    result : Result, BatchResult or dict
        Anything with the columns ``alpha_x_arcmin``, ``alpha_y_arcmin``, ``alpha_z_arcmin``
        (a :class:`Result`, a :class:`~inslab.batch.BatchResult` or their ``columns``), and
        ``t_s``.

    Returns
    -------
    list of str
        One sentence per quantity beyond its threshold (empty when the run is inside the
        model's range): the platform angles beyond :data:`MAX_PLATFORM_ANGLE`.
    """
    columns = result if isinstance(result, dict) else result.columns
    t_s = columns.get("t_s") if isinstance(result, dict) else getattr(result, "t_s", None)
    out = []
    for axis in ("x", "y", "z"):
        name = f"alpha_{axis}_arcmin"
        if name not in columns:
            continue
        a = np.abs(np.asarray(columns[name], dtype=float)) / RAD2ARCMIN
        if not a.size or not np.isfinite(a).any():
            continue
        peak = float(np.nanmax(a))
        if peak > MAX_PLATFORM_ANGLE:
            over = np.nonzero(np.atleast_2d(a).max(axis=0) > MAX_PLATFORM_ANGLE)[0]
            when = (f" from t = {float(np.asarray(t_s)[over[0]]):.6g} s"
                    if t_s is not None and over.size else "")
            out.append(f"platform angle alpha_{axis} reaches {peak:.3g} rad ({peak * RAD2DEG:.3g} deg){when}, "
                       f"beyond {MAX_PLATFORM_ANGLE:g} rad ({MAX_PLATFORM_ANGLE * RAD2ARCMIN:.3g} arcmin) "
                       f"where the small-angle platform equations hold to 1 %; the errors are not "
                       f"meaningful there")
    return out


# -- the run -------------------------------------------------------------------------------
@dataclass(frozen=True)
class RunGrid:
    """What every direct run needs before its kernels: the scheme, the motion, the members'
    error vectors, the packed Earths and the step grid (tau [s], decimation, step and output
    counts)."""

    tab: object
    plan: MotionPlan
    errs: np.ndarray
    E_true: np.ndarray
    E_comp: np.ndarray
    tau: float
    decim: int
    n_steps: int
    n_out: int


def prepare_run(scenario: Scenario, member_errors=None) -> RunGrid:
    """Validate the members' error vectors (default: the scenario's own) and lay the grid."""
    run = scenario.run
    tab = get_method(run.integrator)
    plan = plan_motion(scenario)
    if member_errors is None:
        member_errors = scenario.errors.packed()[None, :]
    errs = np.ascontiguousarray(np.atleast_2d(np.asarray(member_errors, dtype=float)))
    if errs.shape[1] != N_ERROR_PARAMS:
        raise ValueError(f"member_errors: expected {N_ERROR_PARAMS} columns, got {errs.shape[1]}")
    decim = run.decimation
    if decim < 1:
        raise ValueError("run.output_interval must be a whole multiple >= 1 of run.step")
    b = check_budget(scenario, errs.shape[0], plan=plan, stages=tab.stages)
    E_true, E_comp = earth_vectors(scenario)
    return RunGrid(tab, plan, errs, E_true, E_comp, run.step, decim, b.n_steps, b.n_out)


@dataclass
class DirectStates:
    """Raw states at the output samples.

    Attributes
    ----------
    shared : numpy.ndarray
        (n_out, 18): t [s], truth u (6), h [m], v'_xi, v'_eta [m/s], ideal state (8).
    members : numpy.ndarray
        (members, n_out, 11): real state (u~ 6, V~ 2 [m/s], alpha 3 [rad]).
    plan : MotionPlan
    """

    shared: np.ndarray
    members: np.ndarray
    plan: MotionPlan

    @property
    def t(self) -> np.ndarray:
        return self.shared[:, 0]


def run_direct(scenario: Scenario, member_errors=None, *, progress: Callable[[int, int], None] | None = None,
               parallel: bool | None = None) -> DirectStates:
    """Integrate truth, the ideal computer and one real computer per member.

    Parameters
    ----------
    scenario : Scenario
    member_errors : array_like, optional
        (members, n_err) packed error vectors [SI]; default: the scenario's own errors.
    progress : callable, optional
        Called as ``progress(steps_done, steps_total)`` after every chunk.
    parallel : bool, optional
        Run members on all cores (numba ``prange``); default: when there are several.
        False runs everything on one thread.

    Returns
    -------
    DirectStates
    """
    g = prepare_run(scenario, member_errors)
    tab, plan, errs, E_true, E_comp = g.tab, g.plan, g.errs, g.E_true, g.E_comp
    truth, ideal, real = initial_states(scenario, plan, errs, E_true, E_comp)
    tau, decim, n_steps, n_out = g.tau, g.decim, g.n_steps, g.n_out
    shared = np.empty((n_out, _k.N_SHARED_OUT))
    members = np.empty((errs.shape[0], n_out, _k.N_REAL))
    _k.write_shared_row(shared, 0, 0.0, truth, plan.legs, 0, ideal)
    members[:, 0, :] = real
    check_chunk(scenario, plan, shared, members, slice(0, 1), (("truth", truth), ("ideal", ideal), ("real", real)), 0.0)
    ta = np.ascontiguousarray(tab.a)
    tb = np.ascontiguousarray(tab.b)
    tsub = tab.stage_substep
    chunk = min(CHUNK_STEPS, max(n_steps, 1))
    # one member: the fused twin kernel; several: truth and ideal once, members in parallel
    fused = errs.shape[0] == 1
    stage_buf = np.empty((0 if fused else chunk, tab.stages, _k.N_STAGE))
    ileg = np.zeros(1, dtype=np.int64)
    if parallel is None:
        parallel = errs.shape[0] > 1
    threads = numba.get_num_threads()
    numba.set_num_threads(threads if parallel else 1)
    try:
        k0 = 0
        while k0 < n_steps:
            k1 = min(k0 + chunk, n_steps)
            if fused:
                _k.twin_chunk(k0, k1, tau, ta, tb, tsub, tab.substeps, plan.legs, E_true, E_comp, errs[0],
                              truth, ileg, ideal, real[0], shared, members[0], decim)
            else:
                _k.shared_chunk(k0, k1, tau, ta, tb, tsub, tab.substeps, plan.legs, E_true, truth, ileg,
                                ideal, stage_buf, shared, decim)
                if tab.stages == 1:
                    _k.members_chunk_rect(k0, k1, tau, stage_buf, E_comp, errs, real, members, decim)
                else:
                    _k.members_chunk(k0, k1, tau, ta, tb, stage_buf, E_comp, errs, real, members, decim)
            # numeric health: the rows this chunk wrote and the states it carries on
            check_chunk(scenario, plan, shared, members, slice(k0 // decim + 1, k1 // decim + 1),
                        (("truth", truth), ("ideal", ideal), ("real", real)), k1 * tau)
            k0 = k1
            if progress is not None:
                progress(k0, n_steps)
    finally:
        numba.set_num_threads(threads)
    return DirectStates(shared, members, plan)


# -- outputs -------------------------------------------------------------------------------
def navigation_outputs(x, h, E):
    """phi, lambda, chi [rad] and v_N, v_E [m/s] of a computer state array (..., >= 8).

    v_N = -omega_E (M + h), v_E = omega_N (N + h) (SYSTEM.md section 3), from the relative
    rates omega' = omega(V) - U u, each computer with its own Earth vector ``E``.
    """
    c1, c2 = x[..., 0:3], x[..., 3:6]
    lat, lon, track = frames.angles_from_columns(c1, c2)
    a, e2, eps, U = E[_k.E_A], E[_k.E_E2], E[_k.E_EPS], E[_k.E_U]
    h = np.broadcast_to(h, x.shape[:-1])
    u11, u21, u31 = (np.ascontiguousarray(x[..., i]) for i in range(3))
    _, irx, iry, irxy = _g.trihedron_inverse_radii(a, e2, eps, u11, u21, u31, np.ascontiguousarray(h))
    wx, wy = _g.relative_rates(irx, iry, irxy, np.ascontiguousarray(x[..., 6]), np.ascontiguousarray(x[..., 7]))
    wpx = wx - U * u11
    wpy = wy - U * u21
    ct, stk = np.cos(track), np.sin(track)
    w_n = wpx * ct + wpy * stk
    w_e = wpx * stk - wpy * ct
    sl = np.sin(lat)
    vn = -w_e * (_g.meridian_radius(a, e2, sl) + h)
    ve = w_n * (_g.prime_vertical_radius(a, e2, sl) + h)
    return lat, lon, track, vn, ve


def output_columns(scenario: Scenario, states: DirectStates, member: int | None = 0) -> dict[str, np.ndarray]:
    """The CSV columns (:data:`COLUMNS`) of one member, engineering units as named.

    With ``member=None`` the error columns of all members at once, shape (members, n_out);
    the navigation and method columns (shared by all members) stay (n_out,).
    """
    E_true, E_comp = earth_vectors(scenario)
    sh = states.shared
    h = sh[:, 7]
    ideal = sh[:, 10:18]
    real = states.members if member is None else states.members[member]
    lat, lon, trk, vn, ve = navigation_outputs(ideal, h, E_true)
    rlat, rlon, rtrk, rvn, rve = navigation_outputs(real, h, E_comp)
    tlat, tlon, ttrk = frames.angles_from_columns(sh[:, 1:4], sh[:, 4:7])
    vx, vy = sh[:, 8], sh[:, 9]
    tvn = vx * np.cos(ttrk) + vy * np.sin(ttrk)
    tve = vx * np.sin(ttrk) - vy * np.cos(ttrk)
    ell = true_earth(scenario)
    sl = np.sin(lat)
    m_r = _g.meridian_radius(ell.a, ell.e2, sl) + h
    n_r = (_g.prime_vertical_radius(ell.a, ell.e2, sl) + h) * np.cos(lat)
    dlat = rlat - lat
    dlon = frames.wrap_pi(rlon - lon)
    cols = {
        "t_s": sh[:, 0],
        "lat_deg": lat * RAD2DEG,
        "lon_deg": lon * RAD2DEG,
        "track_deg": np.mod(trk * RAD2DEG, 360.0),
        "alt_m": h,
        "vn_mps": vn,
        "ve_mps": ve,
        "err_lat_arcmin": dlat * RAD2ARCMIN,
        "err_lon_arcmin": dlon * RAD2ARCMIN,
        "err_north_m": dlat * m_r,
        "err_east_m": dlon * n_r,
        "err_track_arcmin": frames.wrap_pi(rtrk - trk) * RAD2ARCMIN,
        "err_vn_mps": rvn - vn,
        "err_ve_mps": rve - ve,
        "alpha_x_arcmin": real[..., 8] * RAD2ARCMIN,
        "alpha_y_arcmin": real[..., 9] * RAD2ARCMIN,
        "alpha_z_arcmin": real[..., 10] * RAD2ARCMIN,
        "method_north_m": (lat - tlat) * m_r,
        "method_east_m": frames.wrap_pi(lon - tlon) * n_r,
        "method_vn_mps": vn - tvn,
        "method_ve_mps": ve - tve,
    }
    return cols


@dataclass
class Result:
    """The result of one direct simulation.

    Attributes
    ----------
    scenario : Scenario
        The scenario as run (SI).
    columns : dict of str to numpy.ndarray
        Time series at the output samples, keys :data:`COLUMNS` (units in the names:
        ``_deg``, ``_arcmin``, ``_m``, ``_mps``, ``_s``).
    states : DirectStates
        Raw states (truth, ideal, real) for analysis.
    """

    scenario: Scenario
    columns: dict
    states: DirectStates

    @property
    def t_s(self) -> np.ndarray:
        """Output times [s]."""
        return self.columns["t_s"]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def summary(self) -> dict:
        """``{"final": {col: v}, "max_abs": {col: v}}`` over the error and method columns."""
        names = ERROR_COLUMNS + METHOD_COLUMNS
        return {
            "final": {n: float(self.columns[n][-1]) for n in names},
            "max_abs": {n: float(np.max(np.abs(self.columns[n]))) for n in names},
        }

    @property
    def warnings(self) -> list[str]:
        """Where the run leaves the range of the model's linearisations
        (:func:`validity_warnings`); empty when it stays inside."""
        return validity_warnings(self)

    def to_pandas(self):
        """The time series as a :class:`pandas.DataFrame` (pandas must be installed)."""
        try:
            import pandas as pd
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise ImportError("Result.to_pandas() needs pandas: python3 -m pip install pandas") from exc
        return pd.DataFrame({k: np.asarray(v) for k, v in self.columns.items()})

    def plot(self, outdir=None):
        """Plot position, velocity and platform-angle errors; save PNGs into ``outdir``.

        Returns the list of matplotlib figures (and writes ``outdir/*.png`` when given).
        """
        from inslab import plot

        return plot.plot_errors(self, outdir)


def simulate(scenario, *, progress: Callable[[int, int], None] | None = None) -> Result:
    """Run the direct simulation of a scenario.

    Parameters
    ----------
    scenario : Scenario, dict, str or Path
        A scenario, or anything :func:`inslab.load_scenario` accepts.
    progress : callable, optional
        ``progress(steps_done, steps_total)`` after every chunk of steps.

    Returns
    -------
    Result

    Raises
    ------
    BudgetError
        The run would exceed :func:`current_limits` (checked before any work).
    NumericalError
        A state or an output stopped being finite (the time, the quantity and the likely
        cause are in the message and the attributes).
    """
    if not isinstance(scenario, Scenario):
        from inslab.config import load_scenario

        scenario = load_scenario(scenario)
    states = run_direct(scenario, progress=progress)
    if scenario.run.duration is None:
        scenario = scenario.replace(run=_with_duration(scenario, states.plan.duration))
    columns = output_columns(scenario, states)
    check_columns(columns, columns["t_s"], scenario, states.plan)
    return Result(scenario, columns, states)


def _with_duration(scenario, duration):
    from dataclasses import replace

    return replace(scenario.run, duration=duration)
