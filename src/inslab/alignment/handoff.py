"""From alignment to navigation: what the alignment's end hands over (docs/alignment.md,
"The hand-off to navigation").

- the platform angles at the end become the navigation's initial platform errors
  (``errors.tilt``, ``errors.azimuth``);
- a double-gyrocompassing mode navigates on in its second position: its drifts are the
  first position's plus ``[alignment] drift_change``; with ``compensate_drift`` (default) the
  east-drift estimate d_E (reported by the mode) is subtracted from the gyro drift along the
  computer's east direction, (sin chi~, -cos chi~, 0) in platform axes;
- with ``[noise]``, each member's noise processes go on from their state at the end of the
  alignment (:func:`inslab.noise.continue_states`): one bias instability and one rate random
  walk per axis through alignment and navigation, drawn from the member's one stream.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class NavigationStart:
    """Where navigation starts after an alignment.

    errors : (members, n_err) packed factors [SI] the members navigate with;
    noise_states : (members, N_STATE) the noise states at navigation step 0, or None (noise off);
    run : the alignment (:class:`~inslab.alignment.run.MemberRun`).
    """

    errors: np.ndarray
    noise_states: np.ndarray | None
    run: object


def navigation_start(scenario, errs, noise_keys=None) -> NavigationStart:
    """Align each member by the scenario's ``[alignment]`` with its own factors and noise
    stream, and return what its navigation starts from.

    Parameters
    ----------
    scenario : Scenario
        With an ``alignment`` section; its start point, Earth, ``[noise]`` and the
        ``[alignment]`` table's misalignment before alignment, turn error and drift change (the
        same for every member, as :func:`inslab.alignment.run.align` uses them for one run).
    errs : array_like (members, n_err)
        Packed factors [SI] (:mod:`inslab.errors`).
    noise_keys : (members, 2) uint64, optional
        The members' noise-stream keys (default: members 0.. of ``scenario.noise.seed``).

    Returns
    -------
    NavigationStart
        Member i equals the single ``inslab run`` of the scenario with member i's factors and
        key.
    """
    from inslab.alignment.run import platform_track, run_members
    from inslab.earth import earth_model

    errs = np.array(np.atleast_2d(errs), dtype=float)
    st = scenario.alignment
    start = scenario.start
    noise = scenario.noise if scenario.noise.enabled else None
    if noise is not None and noise_keys is None:
        from inslab.noise import member_keys

        noise_keys = member_keys(noise.seed, errs.shape[0])
    track = platform_track(scenario)
    run = run_members(st, errs, start.latitude, lon=start.longitude, track=track,
                      earth=earth_model(scenario.earth.model, scenario.earth.radius),
                      gravity=scenario.earth.gravity, decimation="stages", noise=noise, noise_keys=noise_keys)
    nav = navigation_errors_after(run, errs, track, st.compensate_drift)
    states = None
    if noise is not None:
        from inslab.noise import continue_states

        states = continue_states(noise, run.noise_step, scenario.run.step, noise_keys, run.noise_state)
    return NavigationStart(nav, states, run)


def navigation_errors_after(run, errs, track, compensate_drift: bool = True) -> np.ndarray:
    """The factors (members, n_err) [SI] the members navigate with after the alignment ``run``
    of factors ``errs``: the end angles as tilt and azimuth; for double gyrocompassing the
    second position's drifts (``run.drift_change`` added) and, with ``compensate_drift``, the
    east-drift estimate ``run.double["drift_east"]`` [rad/s] taken off the drift along the
    computer's east, (sin chi~, -cos chi~) in platform x, y (chi~ = track + track_input)."""
    from inslab.errors import FACTOR_OFFSET

    nav = with_initial_angles(np.array(errs, dtype=float), run.alpha[:, -1, :])
    if run.double is not None:
        o = FACTOR_OFFSET["gyro_drift"]
        nav[:, o:o + 3] += run.drift_change
        if compensate_drift:
            chi_c = np.asarray(track, dtype=float) + nav[:, FACTOR_OFFSET["track_input"]]
            d_e = run.double["drift_east"]
            nav[:, o] -= d_e * np.sin(chi_c)
            nav[:, o + 1] += d_e * np.cos(chi_c)
    return nav


def navigation_scenario(scenario, result):
    """The scenario navigation starts from after the alignment ``result``
    (:class:`~inslab.alignment.run.AlignmentResult` of this scenario): its factors those of
    :func:`navigation_errors_after`, the ``alignment`` section removed (navigation time starts
    at 0 when the alignment ends)."""
    from inslab.alignment.run import platform_track
    from inslab.errors import ErrorFactors

    nav = navigation_errors_after(result.run, scenario.errors.packed()[None, :], platform_track(scenario),
                                  scenario.alignment.compensate_drift)
    return scenario.replace(errors=ErrorFactors.from_packed(nav[0]), alignment=None)


def aligned_errors(scenario, errs):
    """The members' navigation factors when each first aligns by the scenario's ``[alignment]``
    with its own factors (:func:`navigation_start`; ``errs`` itself without an alignment)."""
    if scenario.alignment is None:
        return np.array(np.atleast_2d(errs), dtype=float)
    return navigation_start(scenario, errs).errors


def with_initial_angles(errs, alpha):
    """``errs`` (members, n_err) [SI] with its ``tilt`` and ``azimuth`` columns set to the
    platform angles ``alpha`` (members, 3) [rad] (an alignment's end state), in place; returned."""
    from inslab.errors import flat_index

    errs[:, flat_index("tilt", 0)] = alpha[:, 0]
    errs[:, flat_index("tilt", 1)] = alpha[:, 1]
    errs[:, flat_index("azimuth", None)] = alpha[:, 2]
    return errs


def align_for_navigation(scenario):
    """(navigation scenario, :class:`~inslab.alignment.run.AlignmentResult`, the navigation's
    initial noise states (1, N_STATE) or None)."""
    from inslab.alignment.run import align

    result = align(scenario)
    return navigation_scenario(scenario, result), result, noise_states_after(scenario, result.run)


def noise_states_after(scenario, run):
    """The one member's noise states (1, N_STATE) at the start of navigation after the alignment
    ``run`` (its ``noise_step`` and end ``noise_state``), at the navigation's step, or None
    without ``[noise]`` (the member's one stream, :func:`inslab.noise.continue_states`)."""
    if not scenario.noise.enabled:
        return None
    from inslab.noise import continue_states, member_keys

    return continue_states(scenario.noise, run.noise_step, scenario.run.step, member_keys(scenario.noise.seed, 1),
                           run.noise_state)
