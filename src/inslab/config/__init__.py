"""Scenario configuration: a TOML file (or a dict of the same shape) to a :class:`Scenario`.

The structure (sections, keys, tables and lists) is checked by pydantic models with
``extra="forbid"``; the quantities are then read with pint (:mod:`inslab.units`) into SI
floats. Every problem is reported as one :class:`ConfigError` naming the dotted key, the value
as written and what was expected, e.g.::

    errors.accel_bias[1] = "5 m": expected an acceleration (e.g. "100 ug", "1e-4 g",
    "0.001 m/s^2"), got a length

``docs/config.md`` documents every key.

The package's modules, by job (everything is importable from ``inslab.config`` itself):
:mod:`.bounds` (accepted names, physical bounds, the registries' names), :mod:`.schema`
(pydantic models of the raw tables), :mod:`.messages` (pydantic errors as one
:class:`ConfigError`), :mod:`.values` (checks of single values), :mod:`.tables` (``[run]``,
``[earth]``, ``[start]``, ``[errors]``, ``[model]``, ``[system]``), :mod:`.motion`
(``[motion]``), :mod:`.noise_tables` (``[noise]``, ``[alignment]``, ``[attitude]``),
:mod:`.reading` (the TOML file and the public loaders), :mod:`.sigmas` (sigma files).
"""
from __future__ import annotations

from inslab._exceptions import (  # noqa: F401
    MISSING,
    ConfigError,
    show_value,
)
from inslab.earth import (  # noqa: F401
    ELLIPSOIDS,
    earth_model,
)
from inslab.errors import (  # noqa: F401
    FACTORS,
    ErrorFactors,
)
from inslab.scenario import (  # noqa: F401
    AlignmentSettings,
    AttitudeOutput,
    ComputerModel,
    EarthSettings,
    Leg,
    Motion,
    NoiseSettings,
    RunSettings,
    Scenario,
    StartPoint,
    SystemSettings,
)
from inslab.units import (  # noqa: F401
    expected_text,
    parse_any,
    parse_quantity,
)
from inslab.config.bounds import (  # noqa: F401
    DEFAULT_SCENARIO_PATH,
    EARTH_MODELS,
    MOTION_KINDS,
    _UNTIL_ARRIVAL,
    INVERSE_RADII,
    COMPUTER_EARTHS,
    PLATFORM_MODELS,
    _FALLBACK_SYSTEMS,
    MIN_ROUTE_DISTANCE,
    MAX_ROUTE_FRACTION,
    MULTIPLE_RTOL,
    MIN_ALTITUDE,
    MAX_ALTITUDE,
    MAX_ACCELERATION,
    EARTH_RADIUS_RANGE,
    GRAVITY_RANGE,
    _LAT_SLACK,
    _FALLBACK_INTEGRATORS,
    integrator_names,
    system_names,
    _system_models,
)
from inslab.config.schema import (  # noqa: F401
    _Section,
    _RunIn,
    _EarthIn,
    _StartIn,
    _PointIn,
    _LegIn,
    _MotionIn,
    _ErrorsIn,
    _ModelIn,
    _SystemIn,
    _NoiseIn,
    _SwayIn,
    _AlignmentIn,
    _AttitudeIn,
    _ScenarioIn,
)
from inslab.config.messages import (  # noqa: F401
    _dotted,
    _model_of,
    _parent_model,
    _suggest,
    _TYPE_NOUNS,
    _type_noun,
    _translate,
)
from inslab.config.values import (  # noqa: F401
    _wrap_pi,
    _name,
    _positive,
    _latitude,
    _orbital_velocity,
    _speed,
    _in_range,
    _altitude,
    _check_altitude,
    _unused,
)
from inslab.config.tables import (  # noqa: F401
    _build_run,
    _build_earth,
    _build_start,
    _position_component,
    _build_errors,
    _build_model,
    _build_system,
)
from inslab.config.motion import (  # noqa: F401
    _check_route,
    _build_motion,
    _read_legs,
    _FLIGHT_KEYS,
    _read_flight,
    _flight_bound,
    _check_flight,
    _check_legs,
)
from inslab.config.noise_tables import (  # noqa: F401
    NOISE_KEYS,
    _NOISE_NOUNS,
    _density,
    _build_noise,
    _quantity_list,
    _build_alignment,
    ATTITUDE_KEYS,
    _build_attitude,
)
from inslab.config.reading import (  # noqa: F401
    _build,
    _read_toml,
    load_scenario,
    load_default,
    parse_factor_value,
)
from inslab.config.sigmas import (  # noqa: F401
    SIGMA_TABLES,
    _sigma_file,
    load_sigmas,
    load_attitude_sigmas,
)

__all__ = [
    "ConfigError",
    "load_scenario",
    "load_default",
    "DEFAULT_SCENARIO_PATH",
    "EARTH_MODELS",
    "MOTION_KINDS",
    "INVERSE_RADII",
    "COMPUTER_EARTHS",
    "integrator_names",
    "load_attitude_sigmas",
]
