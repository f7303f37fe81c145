"""Closed-loop aiding inside the nonlinear direct run (``[aiding] feedback = "closed_loop"``,
docs/aiding.md, "Feedback").

The direct run (:func:`inslab.simulation.run_direct`, either system, either platform model)
stops at every output time where the filter updates (its stop hook, :class:`ClosedLoop`);
there the filter runs on the fly:

1. the truth the aids measure is the run's own error columns at that time (the real system as
   it runs, feedback included), err_north_m, err_east_m / err_vn_mps, err_ve_mps [SI];
2. each active stream, in :data:`inslab.aiding.measurements.KINDS` order, is measured with the
   member's own noise (:func:`inslab.aiding.measurements.member_noise`, the same numbers as the
   open loop) -- the Doppler with what is left of its scale error after the compensation,
   (1 + k) / prod(1 + k^) - 1 -- and updates z^ with the precomputed gain: the filter restarts
   from z^ = 0 after every feedback, and the zero estimate predicts zero, so z^ = sum K nu
   with nu = z - H z^ (sequential updates);
3. z^ is fed back (:mod:`inslab.aiding.resets`): the computer's position and velocity reset,
   the platform torqued, the factors and the noise states compensated, the Doppler scale
   divided out; the output row of that time is rewritten with the state after the feedback
   (so the run's error columns at an update are the aided errors after it, as the filter's
   P after the update describes);
4. the filter's state is zero again and the run continues.

The gains come from the covariance pass (:func:`inslab.aiding.filter.covariance_pass`): the
model is linear, so they do not depend on the measurements. Memory grows with the outputs
(per output time: the innovations and the fed-back estimate), not with the steps. With no
update (no aids, every sigma infinite) the hook asks for no stop and the run is the free run
bit for bit.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from inslab.aiding import filter as KF
from inslab.aiding import measurements as MS
from inslab.aiding import resets as RS
from inslab.aiding.system import aided_system, build_track


class ClosedLoop:
    """The stop hook of :func:`inslab.simulation.run_direct` that closes the loop (module
    docstring). ``aiding`` the :class:`~inslab.aiding.settings.AidingSettings`; ``seed`` the
    measurement seed (default: the aiding's, else the scenario's noise seed, else 0);
    ``members`` the members' indices of the measurement noise (default 0 .. m - 1);
    ``alignment`` the ``[alignment]`` settings the run was aligned with (the filter's prior is
    then the alignment's hand-off, as :func:`inslab.aiding.run.aided_solution`).

    After the run: ``system``, ``track``, ``streams``, ``cov`` the filter; ``fed`` (m, n_t,
    nz - n) the estimate of the states beyond dx fed back at each time (zero where there was no
    update); ``innovations`` {stream index: (m, n_t, 2)} (NaN where it did not update); both only
    with ``keep`` (else None: a many-member run keeps its error columns only); ``k_true`` (m,) the
    Doppler scale errors; ``scale_comp`` (m,) prod(1 + k^) at the end.
    """

    def __init__(self, aiding, *, seed: int | None = None, members=None, alignment=None, keep: bool = True):
        self.aiding = aiding
        self.keep = keep
        self.seed = seed
        self.member_ids = None if members is None else np.atleast_1d(np.asarray(members, dtype=np.int64))
        self.alignment = alignment

    # -- the hook's protocol ---------------------------------------------------------------
    def start(self, state) -> list[int]:
        """Set up the filter on the run's output grid; update at t = 0 if a stream does; the
        steps of the other updates."""
        sc, g = state.scenario, state.grid
        ai = self.aiding
        self.reset_dx = RS.dx_reset(sc)
        dt = sc.run.output_interval
        base = sc.replace(alignment=self.alignment) if self.alignment is not None else sc
        self.system = system = aided_system(base, ai)
        self.track = build_track(sc.replace(run=replace(sc.run, duration=(g.n_out - 1) * dt)), system, dt)
        if self.track.t.size != g.n_out:
            raise ValueError("aiding: the filter's grid does not match the run's output times")
        self.streams = MS.streams(system, self.track, ai)
        self.cov = KF.covariance_pass(system, self.track, self.streams)
        m, n_t = state.real.shape[0], g.n_out
        ids = np.arange(m) if self.member_ids is None else self.member_ids
        if ids.size != m:
            raise ValueError(f"aiding: {ids.size} measurement members for {m} run members")
        seed = self.seed
        if seed is None:
            seed = ai.seed if ai.seed is not None else (sc.noise.seed or 0)
        noise = [MS.member_noise(seed, int(i), n_t) for i in ids]
        scale_sigma = ai.doppler.scale_sigma if ai.doppler is not None else 0.0
        self.k_true = np.array([nz[0] for nz in noise]) * scale_sigma
        self.scale_comp = np.ones(m)
        self.eps = {s.kind.name: np.stack([nz[1][s.kind.name] for nz in noise]) for s in self.streams}
        self.fed = np.zeros((m, n_t, system.nz - system.n)) if self.keep else None
        self.innovations = {j: np.full((m, n_t, 2), np.nan) for j in range(len(self.streams))} if self.keep else None
        self.factor_states, self.factor_idx = RS.compensated_factors(system)
        self.shaping_states, self.noise_rows = RS.shaping_rows(system)
        if self.shaping_states.size and state.noise_state.shape[0] != m:
            raise ValueError("aiding: the filter has noise shaping states but the run carries no noise state")
        self.decim = g.decim
        updates = [j for j in range(n_t) if self.cov.gains[j]]
        if updates and updates[0] == 0:
            self._update(0, state)
        return [j * g.decim for j in updates if j > 0]

    def __call__(self, k: int, state) -> None:
        self._update(k // self.decim, state)

    # -- one update and its feedback --------------------------------------------------------
    def _measured(self, j: int, state) -> dict:
        """The run's error columns [SI] of every member at output row j, (m,) each."""
        from inslab.mechanization.common import DirectStates
        from inslab.mechanization.systems import get_system

        g = state.grid
        row = DirectStates(state.shared[j:j + 1], state.members[:, j:j + 1], g.plan, state.scenario.system.kind)
        cols = get_system(row.system).output_columns(state.scenario, row, None)
        return {c: np.asarray(cols[c], dtype=float).reshape(-1) for s in self.streams for c in s.kind.columns}

    def _update(self, j: int, state) -> None:
        y = self._measured(j, state)
        m = state.real.shape[0]
        zh = np.zeros((m, self.system.nz))
        k_left = (1.0 + self.k_true) / self.scale_comp - 1.0
        for s_idx, K, H, _ in self.cov.gains[j]:
            s = self.streams[s_idx]
            yt = np.stack([y[c] for c in s.kind.columns], -1)
            if s.kind.scale:
                yt = yt - k_left[:, None] * self.track.ground[j]
            z = yt + s.sigma * self.eps[s.kind.name][:, j]
            nu = z - zh @ H.T
            if self.keep:
                self.innovations[s_idx][:, j] = nu
            zh = zh + nu @ K.T
        if self.keep:
            self.fed[:, j] = zh[:, self.system.n:]
        self.feed_back(zh, state)
        state.members[:, j] = state.real

    def feed_back(self, zh: np.ndarray, state) -> None:
        """Apply the estimate zh (m, nz) to the running system (:mod:`inslab.aiding.resets`)."""
        sy = self.system
        self.reset_dx(state.real, zh[:, :sy.n])
        if self.factor_idx.size:
            state.errs[:, self.factor_idx] -= zh[:, self.factor_states]
        if self.shaping_states.size:
            state.noise_state[:, self.noise_rows] -= zh[:, self.shaping_states]
        if sy.scale_index is not None:
            self.scale_comp *= 1.0 + zh[:, sy.scale_index]

    # -- after the run ----------------------------------------------------------------------
    def total_estimate(self) -> np.ndarray:
        """(m, n_t, nz - n): the whole estimate of the states beyond dx, what the open loop's
        estimate of them is: the fed-back parts, each propagated by the filter's transition
        since it was fed back (the factors and the Doppler scale add up, the shaping states
        decay)."""
        if self.fed is None:
            raise ValueError("ClosedLoop.total_estimate: the run did not keep its estimates (keep=False)")
        n = self.system.n
        tot = np.empty_like(self.fed)
        x = self.fed[:, 0].copy()
        tot[:, 0] = x
        for k in range(1, tot.shape[1]):
            x = x @ self.track.Phi[k - 1][n:, n:].T + self.fed[:, k]
            tot[:, k] = x
        return tot


@dataclass
class ClosedLoopRun:
    """A closed-loop run: ``columns`` the run's output columns (one member: the system's columns;
    several: the error columns (members, n_t)); ``states`` the raw states; ``loop`` the
    :class:`ClosedLoop` hook (filter, fed-back estimates, innovations); ``result`` the
    :class:`inslab.Result` of a one-member run (else None)."""

    columns: dict
    states: object = field(repr=False)
    loop: ClosedLoop = field(repr=False)
    result: object = field(default=None, repr=False)


def simulate_closed_loop(scenario, aiding=None, *, seed: int | None = None, progress=None) -> ClosedLoopRun:
    """The scenario's direct run with the aiding's closed loop inside (module docstring); with
    ``[alignment]`` the platform is aligned first, as :func:`inslab.simulate`."""
    from inslab.simulation import simulate

    loop = ClosedLoop(aiding if aiding is not None else scenario.aiding, seed=seed,
                      alignment=getattr(scenario, "alignment", None))
    res = simulate(scenario, progress=progress, hook=loop)
    return ClosedLoopRun(res.columns, res.states, loop, res)


def closed_loop_members(scenario, member_errors, aiding=None, *, seed: int | None = None, members=None,
                        progress=None, keep: bool = False) -> ClosedLoopRun:
    """Many members of the scenario (no ``[alignment]``) with their factors ``member_errors``
    (members, n_err) [SI] on one truth, each with the closed loop inside, measured with the
    noise streams ``members`` (default 0 .. m - 1) of ``seed``; ``columns`` their error
    columns (members, n_t); ``keep`` keeps the estimates and innovations (:class:`ClosedLoop`).
    ``member_errors`` is not changed (the compensation acts on a copy)."""
    from inslab.simulation import output_columns, run_direct

    if getattr(scenario, "alignment", None) is not None:
        raise ValueError("closed_loop_members: a scenario with [alignment] runs one member (simulate_closed_loop)")
    loop = ClosedLoop(aiding if aiding is not None else scenario.aiding, seed=seed, members=members, keep=keep)
    errs = np.array(np.atleast_2d(member_errors), dtype=float, order="C")
    states = run_direct(scenario, errs, progress=progress, hook=loop)
    return ClosedLoopRun(output_columns(scenario, states, None), states, loop)


def rerun_closed_loop(result, aiding=None) -> ClosedLoopRun:
    """The navigation run of a free :class:`inslab.Result` made again with the closed loop
    inside, from the same start: ``result.scenario`` (the navigation's) and, after an
    ``[alignment]``, the alignment's settings for the filter's prior and its noise states
    carried into navigation (as :func:`inslab.alignment.handoff.align_for_navigation`)."""
    from inslab.simulation import Result, check_columns, output_columns, run_direct, validity_warnings

    sc = result.scenario
    al = getattr(result, "alignment", None)
    noise_states = None
    if al is not None:
        from inslab.alignment.handoff import noise_states_after

        noise_states = noise_states_after(sc, al.run)
    loop = ClosedLoop(aiding if aiding is not None else sc.aiding, alignment=al.settings if al is not None else None)
    states = run_direct(sc, noise_states=noise_states, hook=loop)
    cols = output_columns(sc, states)
    check_columns(cols, cols["t_s"], sc, states.plan)
    res = Result(sc, cols, states, validity_warnings(sc, cols), al)
    return ClosedLoopRun(cols, states, loop, res)
