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
from dataclasses import dataclass, field
from typing import Callable

import numba
import numpy as np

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
from inslab.scenario import Scenario, SystemSettings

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


def run_direct(scenario: Scenario, member_errors=None, *, progress: Callable[[int, int], None] | None = None,
               parallel: bool | None = None) -> DirectStates:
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

    Returns
    -------
    DirectStates
    """
    system = system_of(scenario)
    g = prepare_run(scenario, member_errors)
    truth, ideal, real = system.initial_states(scenario, g)
    shared = np.empty((g.n_out, 10 + ideal.shape[0]))
    members = np.empty((g.errs.shape[0], g.n_out, real.shape[1]))
    write_first_row(shared, truth, g.plan, ideal)
    members[:, 0, :] = real
    if parallel is None:
        parallel = g.errs.shape[0] > 1
    advance = system.stepper(scenario, g, truth, ideal, real, shared, members, parallel=parallel)
    chunk = min(CHUNK_STEPS, max(g.n_steps, 1))
    threads = numba.get_num_threads()
    numba.set_num_threads(threads if parallel else 1)
    try:
        k0 = 0
        while k0 < g.n_steps:
            k1 = min(k0 + chunk, g.n_steps)
            advance(k0, k1)
            k0 = k1
            if progress is not None:
                progress(k0, g.n_steps)
    finally:
        numba.set_num_threads(threads)
    return DirectStates(shared, members, g.plan, system.name)


def output_columns(scenario: Scenario, states: DirectStates, member: int | None = 0) -> dict[str, np.ndarray]:
    """The output columns of one member (the system's ``columns``), engineering units as named.

    With ``member=None`` the error columns of all members at once, shape (members, n_out);
    the navigation and method columns (shared by all members) stay (n_out,).
    """
    return get_system(states.system).output_columns(scenario, states, member)


def validity_warnings(scenario: Scenario, columns: dict) -> list[str]:
    """Warnings about a run whose results the chosen models do not describe well: the
    small-angle platform model beyond :data:`SMALL_ANGLE_LIMIT_RAD`."""
    out = []
    if scenario.model.platform == "small_angle":
        peak = max(float(np.nanmax(np.abs(columns[c]))) for c in ALPHA_COLUMNS) / RAD2ARCMIN
        if peak > SMALL_ANGLE_LIMIT_RAD:
            out.append(f"platform angles reach {math.degrees(peak):.3g} deg: the small-angle platform model "
                       f"(linearised cosines, error ~ alpha/2 = {50 * peak:.2g} % of the angle terms) is "
                       f"outside its range above {math.degrees(SMALL_ANGLE_LIMIT_RAD):g} deg; "
                       f'use [model] platform = "exact"')
    return out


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
        the error and method columns."""
        names = ERROR_COLUMNS + METHOD_COLUMNS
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
        With an ``[alignment]`` in the scenario, the platform is aligned first
        (:mod:`inslab.alignment`) and ``Result.alignment`` holds that run; the navigation's
        initial tilt and azimuth are the alignment's final platform angles.
    """
    if not isinstance(scenario, Scenario):
        from inslab.config import load_scenario

        scenario = load_scenario(scenario)
    alignment = None
    if scenario.alignment is not None:  # align first; navigation starts from its end state
        from inslab.alignment.handoff import align_for_navigation

        scenario, alignment = align_for_navigation(scenario)
    states = run_direct(scenario, progress=progress)
    if scenario.run.duration is None:
        scenario = scenario.replace(run=_with_duration(scenario, states.plan.duration))
    cols = output_columns(scenario, states)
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
                   progress: Callable[[int, int], None] | None = None) -> DirectStates:
    """:func:`run_direct` of the I-21-type system."""
    return run_direct(on_system(scenario, "geographic"), member_errors, progress=progress)


def _with_duration(scenario, duration):
    from dataclasses import replace

    return replace(scenario.run, duration=duration)
