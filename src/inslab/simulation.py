"""Direct modelling ("ideal vs real"): sequence any registered system and turn its states into
outputs.

:func:`simulate` is the pure-function core of the package: a :class:`~inslab.scenario.Scenario`
in, a :class:`Result` out. :func:`run_direct` is the lower level that returns raw states,
and runs many error members at once on the same truth (sweeps, Monte Carlo). The system is
``scenario.system.kind``, a key of :data:`inslab.mechanization.systems.SYSTEMS`; this module
only sequences it (initial states, chunks of steps with progress, output columns,
validity warnings) through the contract of :mod:`inslab.mechanization.contract`. Nothing
below this module imports it (docs/architecture.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Callable

import numba
import numpy as np

from inslab._exceptions import BudgetError, NumericalError
from inslab.mechanization.common import (  # noqa: F401  (re-exported: the public names of a run)
    CHUNK_STEPS,
    CORIOLIS_CODES,
    RAD2ARCMIN,
    RAD2DEG,
    DirectStates,
    RunGrid,
    computer_earth,
    earth_vectors,
    initial_velocity,
    pack_earth,
    prepare_run,
    true_earth,
)
from inslab.mechanization.contract import (  # noqa: F401
    ALPHA_COLUMNS,
    COLUMNS,
    ERROR_COLUMNS,
    METHOD_COLUMNS,
    NAV_COLUMNS,
)
from inslab.mechanization.orthodromic import initial_states, navigation_outputs  # noqa: F401
from inslab.mechanization.systems import SYSTEMS, get_system, system_of  # noqa: F401
from inslab.earth import Ellipsoid
from inslab.gimbals import ATTITUDE_COLUMNS, OUTPUT_ERROR_COLUMNS, attitude_columns, gimbal_lock_warning  # noqa: F401
from inslab.mechanization.schemes import get_method
from inslab.motion import MotionPlan, plan_motion
from inslab.scenario import Scenario, SystemSettings
from inslab.run_budget import (  # noqa: F401  (re-exported)
    _physical_memory,
    DEFAULT_MAX_MEMORY,
    DEFAULT_MAX_STEPS,
    ROW_SHARED_FLOATS,
    ROW_MEMBER_FLOATS,
    SHARED_STAGE_RATE,
    MEMBER_STAGE_RATE,
    OUTPUT_ROW_RATE,
    Limits,
    _LIMITS,
    current_limits,
    limits,
    format_bytes,
    format_seconds,
    RunBudget,
    run_budget,
    check_budget,
    check_member_steps,
    _suggest_bytes,
)


#: above this platform angle the small-angle platform model's neglected second-order terms
#: exceed 1 % of its first-order ones (their ratio is about alpha / 2 [rad]): Result.warnings
SMALL_ANGLE_LIMIT_RAD = math.radians(1.0)


def write_first_row(shared: np.ndarray, truth: np.ndarray, plan, ideal: np.ndarray) -> None:
    """Row 0 (t = 0) of the shared output buffer, in the layout of the kernels'
    ``write_shared_row``: t, truth u (6), h, v'_xi, v'_eta, the ideal state (any length).
    Written here in NumPy, so that a run compiles no kernel but its step loop's."""
    vx, vy = initial_velocity(plan)
    shared[0, 0] = 0.0
    shared[0, 1:7] = truth
    shared[0, 7] = plan.legs[0, 5]
    shared[0, 8] = vx
    shared[0, 9] = vy
    shared[0, 10:10 + ideal.shape[0]] = ideal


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
    j = int(np.argmax(bad[row]))
    # names of the system's layout (state_names); a row of another width gets numbers
    return row, names[j] if block.shape[1] == len(names) else f"state column {j}"


def state_names(scenario: Scenario) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Names of the shared output row (t, truth, ideal state) and of a member's real state
    for the system and platform model of ``scenario`` (the system's ``ideal_state`` and
    ``real_state``, prefixed ``ideal.`` / ``real.``); for the orthodromic small-angle model
    they are :data:`SHARED_NAMES` and :data:`MEMBER_NAMES`."""
    system = get_system(scenario.system.kind)
    shared = SHARED_NAMES[:10] + tuple(f"ideal.{n}" for n in system.ideal_state)
    return shared, tuple(f"real.{n}" for n in system.real_state(scenario))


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
    shared_names, member_names = state_names(scenario)
    hit = _first_nonfinite(block_sh, shared_names)
    if hit is not None:
        hits.append((hit[0], hit[1]))
    for m in range(block_m.shape[0]):
        hit = _first_nonfinite(block_m[m], member_names)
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
    """Raise :class:`NumericalError` if an error or method column holds a non-finite value
    (navigation columns may be undefined by design, e.g. the course when parked)."""
    for name in ERROR_COLUMNS + METHOD_COLUMNS:
        if name not in columns:
            continue
        arr = np.asarray(columns[name])
        if arr.size and not np.isfinite(arr).all():
            bad = ~np.isfinite(arr)
            idx = np.argwhere(bad)[0]
            row = int(idx[-1])
            t = float(t_s[row])
            cause = likely_cause(scenario, plan)
            raise NumericalError(f"output column {name} is not finite at t = {t:.6g} s (output sample "
                                 f"{row}). Likely cause: {cause}. Nothing was written.",
                                 t_s=t, quantity=name, cause=cause)


# -- the run -------------------------------------------------------------------------------
@dataclass
class RunState:
    """What a run carries between chunks, for a stop hook of :func:`run_direct`: the scenario
    and grid as run, the carried states ``truth`` (6), ``ideal``, ``real`` (members, n_real),
    ``errs`` (members, n_err) the factors the kernels read at every chunk's start [SI],
    ``noise_state`` (members, N_STATE) or (0, N_STATE), and the output buffers ``shared``,
    ``members``. A hook may change ``real``, ``errs``, ``noise_state`` and the output rows
    already written, in place (never rebind them)."""

    scenario: Scenario
    grid: RunGrid
    truth: np.ndarray
    ideal: np.ndarray
    real: np.ndarray
    errs: np.ndarray
    noise_state: np.ndarray
    shared: np.ndarray
    members: np.ndarray


def run_direct(scenario: Scenario, member_errors=None, *, progress: Callable[[int, int], None] | None = None,
               parallel: bool | None = None, noise_keys=None, noise_states=None, hook=None) -> DirectStates:
    """Integrate truth, the ideal computer and one real computer per member, for the system
    ``scenario.system.kind``.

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
    noise_keys : array_like, optional
        (members, 2) uint64 keys of the members' noise streams when ``scenario.noise`` is on
        (:func:`inslab.noise.member_keys`); default: members 0.. of ``scenario.noise.seed``.
    noise_states : array_like, optional
        (members, N_STATE) the members' noise states at step 0 (what an alignment hands over,
        :class:`inslab.alignment.handoff.NavigationStart`); default: the stationary start.
    hook : object, optional
        A stop hook (the closed-loop feedback, :mod:`inslab.aiding.closed_loop`):
        ``hook.start(state)`` is called once with the :class:`RunState` after the first output
        row is written and returns the steps (whole multiples of the output decimation, in
        1 .. n_steps) after which the run stops (it may act at step 0 itself); after each of
        them ``hook(k, state)`` may change the carried states in place. The chunks also end at those steps; without a hook, or
        with no stops, the run is the same bit for bit.

    Returns
    -------
    DirectStates
    """
    system = system_of(scenario)
    g = prepare_run(scenario, member_errors)
    # budget before work: nothing large is allocated until the figures pass the limits
    check_budget(scenario, g.errs.shape[0], plan=g.plan, stages=g.tab.stages)
    truth, ideal, real = system.initial_states(scenario, g)
    shared = np.empty((g.n_out, 10 + ideal.shape[0]))
    members = np.empty((g.errs.shape[0], g.n_out, real.shape[1]))
    write_first_row(shared, truth, g.plan, ideal)
    members[:, 0, :] = real
    parts = (("truth", truth), ("ideal", ideal), ("real", real))
    check_chunk(scenario, g.plan, shared, members, slice(0, 1), parts, 0.0)
    if parallel is None:
        parallel = g.errs.shape[0] > 1
    from inslab.noise import run_noise

    noise = run_noise(scenario, g.tau, g.errs.shape[0], noise_keys, noise_states)
    advance = system.stepper(scenario, g, truth, ideal, real, shared, members, parallel=parallel, noise=noise)
    chunk = min(CHUNK_STEPS, max(g.n_steps, 1))
    stops, state = [], None
    if hook is not None:   # the steps where the hook acts (the chunks end there too)
        state = RunState(scenario, g, truth, ideal, real, g.errs, noise[2], shared, members)
        stops = sorted({int(s) for s in hook.start(state) if 0 < int(s) <= g.n_steps}, reverse=True)
    threads = numba.get_num_threads()
    numba.set_num_threads(threads if parallel else 1)
    try:
        k0 = 0
        while k0 < g.n_steps:
            k1 = min(k0 + chunk, g.n_steps, stops[-1] if stops else g.n_steps)
            advance(k0, k1)
            # numeric health: the rows this chunk wrote and the states it carries on
            check_chunk(scenario, g.plan, shared, members, slice(k0 // g.decim + 1, k1 // g.decim + 1),
                        parts, k1 * g.tau)
            if stops and k1 == stops[-1]:
                stops.pop()
                hook(k1, state)
            k0 = k1
            if progress is not None:
                progress(k0, g.n_steps)
    finally:
        numba.set_num_threads(threads)
    return DirectStates(shared, members, g.plan, system.name)


def output_columns(scenario: Scenario, states: DirectStates, member: int | None = 0) -> dict[str, np.ndarray]:
    """The output columns of one member: the system's ``columns``, then the attitude output
    :data:`ATTITUDE_COLUMNS` (true attitude, gimbal angles, output errors), engineering units
    as named.

    With ``member=None`` the system's error columns of all members at once, shape (members,
    n_out); the navigation and method columns (shared by all members) stay (n_out,). The
    members' output errors are :func:`inslab.gimbals.output_errors` of those columns.
    """
    cols = get_system(states.system).output_columns(scenario, states, member)
    if member is not None:
        # the attitude output, post-processing of this member's own alpha and err_track and the
        # truth (docs/model.md, "Gimbals and attitude output"); the kernels know no gimbals
        cols.update(attitude_columns(scenario, states, cols))
    return cols


def validity_warnings(scenario: Scenario, columns: dict) -> list[str]:
    """Warnings about a run whose results the chosen models do not describe well: the
    small-angle platform model beyond :data:`SMALL_ANGLE_LIMIT_RAD`; a pitch within
    :data:`inslab.gimbals.GIMBAL_LOCK_MARGIN` of 90 deg (gimbal lock; with the attitude columns)."""
    out = []
    if scenario.model.platform == "small_angle":
        peak = max(float(np.nanmax(np.abs(columns[c]))) for c in ALPHA_COLUMNS) / RAD2ARCMIN
        if peak > SMALL_ANGLE_LIMIT_RAD:
            out.append(f"platform angles reach {math.degrees(peak):.3g} deg: the small-angle platform model "
                       f"(linearised cosines, error ~ alpha/2 = {50 * peak:.2g} % of the angle terms) is "
                       f"outside its range above {math.degrees(SMALL_ANGLE_LIMIT_RAD):g} deg; "
                       f'use [model] platform = "exact"')
    lock = gimbal_lock_warning(columns)
    if lock is not None:
        out.append(lock)
    return out


@dataclass
class Result:
    """The result of one direct simulation.

    Attributes
    ----------
    scenario : Scenario
        The scenario as run (SI).
    columns : dict of str to numpy.ndarray
        Time series at the output samples: the system's columns (:data:`COLUMNS` and the
        system's own), then :data:`ATTITUDE_COLUMNS` (units in the names: ``_deg``,
        ``_arcmin``, ``_m``, ``_mps``, ``_s``).
    states : DirectStates
        Raw states (truth, ideal, real) for analysis.
    warnings : list of str
        Where the chosen models are outside their range (:func:`validity_warnings`).
    """

    scenario: Scenario
    columns: dict
    states: DirectStates
    warnings: list = field(default_factory=list)
    #: the alignment run before navigation (``[alignment]``), else None
    alignment: object = None

    @property
    def t_s(self) -> np.ndarray:
        """Output times [s]."""
        return self.columns["t_s"]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def summary(self) -> dict:
        """``{"final": {col: v}, "max_abs": {col: v}, "system": name, "warnings": [...]}`` over
        the error and method columns and the attitude output errors."""
        names = ERROR_COLUMNS + METHOD_COLUMNS + tuple(n for n in OUTPUT_ERROR_COLUMNS if n in self.columns)
        return {
            "final": {n: float(self.columns[n][-1]) for n in names},
            "max_abs": {n: float(np.max(np.abs(self.columns[n]))) for n in names},
            "system": self.scenario.system.kind,
            "warnings": list(self.warnings),
        }

    def to_pandas(self):
        """The time series as a :class:`pandas.DataFrame` (pandas must be installed)."""
        try:
            import pandas as pd
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise ImportError("Result.to_pandas() needs pandas: python3 -m pip install pandas (or the extra: 'inslab[pandas]')") from exc
        return pd.DataFrame({k: np.asarray(v) for k, v in self.columns.items()})

    def plot(self, outdir=None):
        """Plot position, velocity and platform-angle errors; save PNGs into ``outdir``.

        Returns the list of matplotlib figures (and writes ``outdir/*.png`` when given).
        """
        from inslab import plot

        return plot.plot_errors(self, outdir)


def simulate(scenario, *, progress: Callable[[int, int], None] | None = None, hook=None) -> Result:
    """Run the direct simulation of a scenario.

    Parameters
    ----------
    scenario : Scenario, dict, str or Path
        A scenario, or anything :func:`inslab.load_scenario` accepts.
    progress : callable, optional
        ``progress(steps_done, steps_total)`` after every chunk of steps.
    hook : object, optional
        A stop hook of the navigation run (:func:`run_direct`).

    Returns
    -------
    Result
        With an ``[alignment]`` in the scenario, the platform is aligned first
        (:mod:`inslab.alignment`) and ``Result.alignment`` holds that run; navigation starts
        from what it hands over (:mod:`inslab.alignment.handoff`: the final platform angles,
        the second position's compensated drifts, the noise states).
    """
    if not isinstance(scenario, Scenario):
        from inslab.config import load_scenario

        scenario = load_scenario(scenario)
    alignment = None
    if scenario.alignment is not None:  # align first; navigation starts from its end state
        from inslab.alignment.handoff import align_for_navigation

        scenario, alignment, noise_states = align_for_navigation(scenario)
    else:
        noise_states = None
    states = run_direct(scenario, progress=progress, noise_states=noise_states, hook=hook)
    if scenario.run.duration is None:
        scenario = scenario.replace(run=_with_duration(scenario, states.plan.duration))
    cols = output_columns(scenario, states)
    check_columns(cols, cols["t_s"], scenario, states.plan)
    return Result(scenario, cols, states, validity_warnings(scenario, cols), alignment)


def on_system(scenario: Scenario, kind: str) -> Scenario:
    """The scenario with ``[system] kind`` replaced (the same motion, errors and models)."""
    return scenario.replace(system=SystemSettings(kind))


def simulate_geographic(scenario, *, progress: Callable[[int, int], None] | None = None) -> Result:
    """:func:`simulate` of the I-21-type system (``[system] kind = "geographic"``) on a scenario."""
    if not isinstance(scenario, Scenario):
        from inslab.config import load_scenario

        scenario = load_scenario(scenario)
    return simulate(on_system(scenario, "geographic"), progress=progress)


def run_geographic(scenario: Scenario, member_errors=None, *,
                   progress: Callable[[int, int], None] | None = None, noise_keys=None) -> DirectStates:
    """:func:`run_direct` of the I-21-type system."""
    return run_direct(on_system(scenario, "geographic"), member_errors, progress=progress, noise_keys=noise_keys)


def _with_duration(scenario, duration):
    from dataclasses import replace

    return replace(scenario.run, duration=duration)
