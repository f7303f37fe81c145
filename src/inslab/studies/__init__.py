"""The laboratory studies of the manual (docs/specification.md §7), one per task.

:data:`STUDIES` maps a study name to a :class:`Study`; each study runs the direct model (and
the error model where the task asks for it) on a built-in scenario that it states, or on the
user's scenario, and returns a :class:`StudyResult` of figures, tables and conclusions whose
numbers come from the run. Every output file is written atomically (:mod:`inslab.io`).

==============  ======  =====================================================================
name            task    what
==============  ======  =====================================================================
factors         1       the 13 error factors: direct vs error equations vs closed form
requirements    2       allowable value of each factor and an error budget for a given spec
sphere          3       the computer uses a sphere, the Earth is an ellipsoid
day             4       24 h parked: numeric vs analytic; Schuler, Foucault, Earth periods
coriolis        5       the computer omits the transport/Coriolis correction W
gravity         6       the horizontal projections g' of gravitation and omitting them
i21             7       comparison with an INS of the I-21 type (geographic trihedron)
refined         8, 9    refined error equations / where linearisation breaks down
noise_budget    2       allowable gyro noise (ARW, bias instability) by covariance analysis
alignment       —       the 802M preparation modes: levelling, gyrocompassing, double gyrocompassing
aided           —       aided modes (position fixes, Doppler) against 802M; outage length (not in the report)
==============  ======  =====================================================================

Use::

    from inslab.studies import STUDIES
    res = STUDIES["sphere"].run(None, "out/sphere", quick=True)
    res.conclusions_en
"""
from __future__ import annotations

from inslab.studies._base import STUDIES, Study, StudyResult, StudyUnavailable, register, report_studies

# each module registers its study on import (no dispatch on names anywhere)
from inslab.studies import factors as _factors  # noqa: E402,F401
from inslab.studies import requirements as _requirements  # noqa: E402,F401
from inslab.studies import sphere as _sphere  # noqa: E402,F401
from inslab.studies import day as _day  # noqa: E402,F401
from inslab.studies import coriolis as _coriolis  # noqa: E402,F401
from inslab.studies import gravity as _gravity  # noqa: E402,F401
from inslab.studies import i21 as _i21  # noqa: E402,F401
from inslab.studies import refined as _refined  # noqa: E402,F401
from inslab.studies import noise_budget as _noise_budget  # noqa: E402,F401
from inslab.studies import alignment as _alignment  # noqa: E402,F401
from inslab.studies import aided as _aided  # noqa: E402,F401

__all__ = ["STUDIES", "Study", "StudyResult", "StudyUnavailable", "register", "report_studies"]
