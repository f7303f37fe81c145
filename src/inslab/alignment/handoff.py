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


def align_for_navigation(scenario):
    """(navigation scenario, :class:`~inslab.alignment.run.AlignmentResult`)."""
    from inslab.alignment.run import align

    result = align(scenario)
    return navigation_scenario(scenario, result), result
