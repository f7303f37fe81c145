"""From alignment to navigation: the alignment's end state becomes the navigation's initial
platform errors (``inslab run`` of a scenario with an ``[alignment]`` table)."""
from __future__ import annotations

from dataclasses import replace


def navigation_scenario(scenario, result):
    """The scenario navigation starts from: ``errors.tilt`` and ``errors.azimuth`` are the
    alignment's final platform angles, the ``alignment`` section is removed (navigation time
    starts at 0 when the alignment ends)."""
    ax, ay, az = result.alpha_rad
    errors = replace(scenario.errors, tilt=(ax, ay), azimuth=az)
    return replace(scenario, errors=errors, alignment=None)


def aligned_errors(scenario, errs):
    """The members' navigation factors when each first aligns by the scenario's ``[alignment]``
    with its own factors (``inslab montecarlo`` / ``sweep`` / the batch functions).

    Parameters
    ----------
    scenario : Scenario
        With an ``alignment`` section; its start point, Earth and the ``[alignment]`` table's
        misalignment before alignment, turn error and drift change (the same for every member,
        as :func:`inslab.alignment.run.align` uses them for one run).
    errs : array_like (members, n_err)
        Packed factors [SI] (:mod:`inslab.errors`).

    Returns
    -------
    numpy.ndarray (members, n_err)
        A copy of ``errs`` whose ``tilt`` and ``azimuth`` [rad] are each member's platform
        angles at the end of its alignment; member i equals the single ``inslab run`` of the
        scenario with member i's factors (:func:`navigation_scenario`).
    """
    import numpy as np

    from inslab.alignment.run import run_members
    from inslab.earth import earth_model

    errs = np.array(np.atleast_2d(errs), dtype=float)
    st = scenario.alignment
    if st is None:
        return errs
    start = scenario.start
    run = run_members(st, errs, start.latitude, lon=start.longitude, track=start.track,
                      earth=earth_model(scenario.earth.model, scenario.earth.radius),
                      gravity=scenario.earth.gravity, decimation="stages")
    return with_initial_angles(errs, run.alpha[:, -1, :])


def with_initial_angles(errs, alpha):
    """``errs`` (members, n_err) [SI] with its ``tilt`` and ``azimuth`` columns set to the
    platform angles ``alpha`` (members, 3) [rad] (an alignment's end state), in place; returned."""
    from inslab.errors import flat_index

    errs[:, flat_index("tilt", 0)] = alpha[:, 0]
    errs[:, flat_index("tilt", 1)] = alpha[:, 1]
    errs[:, flat_index("azimuth", None)] = alpha[:, 2]
    return errs


def align_for_navigation(scenario):
    """(navigation scenario, :class:`~inslab.alignment.run.AlignmentResult`)."""
    from inslab.alignment.run import align

    result = align(scenario)
    return navigation_scenario(scenario, result), result
