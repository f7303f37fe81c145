"""The structure of a scenario's raw (unit-bearing) input: pydantic models, one per table."""
from __future__ import annotations

from typing import Any, Optional

from pydantic import BaseModel, ConfigDict, StrictBool, StrictStr, create_model

from inslab.errors import FACTORS


# --------------------------------------------------------------------------------------------
# structure: pydantic models of the raw (unit-bearing) input
# --------------------------------------------------------------------------------------------
class _Section(BaseModel):
    """Base of the raw-input models: unknown keys are errors, quantities stay as written."""

    model_config = ConfigDict(extra="forbid", frozen=True, protected_namespaces=())


class _RunIn(_Section):
    duration: Any = None
    step: Any = None
    output_interval: Any = None
    integrator: Optional[StrictStr] = None


class _EarthIn(_Section):
    model: Optional[StrictStr] = None
    radius: Any = None
    gravity: Any = None


class _StartIn(_Section):
    latitude: Any = None
    longitude: Any = None
    track: Any = None
    altitude: Any = None


class _PointIn(_Section):
    latitude: Any
    longitude: Any


class _LegIn(_Section):
    duration: Any
    speed: Any = None
    turn: Any = None
    climb_rate: Any = None


class _MotionIn(_Section):
    kind: Optional[StrictStr] = None
    speed: Any = None
    to: Optional[_PointIn] = None
    initial_speed: Any = None
    legs: Optional[list[_LegIn]] = None
    taxi_speed: Any = None
    taxi_duration: Any = None
    taxi_acceleration: Any = None
    takeoff_speed: Any = None
    takeoff_acceleration: Any = None
    climb_rate: Any = None
    cruise_altitude: Any = None
    cruise_speed: Any = None
    cruise_duration: Any = None
    descent_rate: Any = None
    landing_speed: Any = None
    landing_deceleration: Any = None
    landing_altitude: Any = None
    file: Optional[StrictStr] = None
    waypoints: Optional[list[list[Any]]] = None
    max_gap: Any = None
    smoothing: Optional[StrictBool] = None


_ErrorsIn = create_model(
    "_ErrorsIn", __base__=_Section, **{key: (Any, None) for key in FACTORS}
)


class _ModelIn(_Section):
    earth: Optional[StrictStr] = None
    sphere_radius: Any = None
    coriolis: Optional[StrictBool | StrictStr] = None
    gravity_projection: Optional[StrictBool] = None
    inverse_radii: Optional[StrictStr] = None
    platform: Optional[StrictStr] = None


class _SystemIn(_Section):
    kind: Optional[StrictStr] = None


class _NoiseIn(_Section):
    gyro_arw: Any = None
    gyro_bias_instability: Any = None
    gyro_correlation_time: Any = None
    gyro_rrw: Any = None
    accel_vrw: Any = None
    accel_bias_instability: Any = None
    accel_correlation_time: Any = None
    gyro_bias_instability_floor: Any = None
    gyro_floor_time: Any = None
    accel_bias_instability_floor: Any = None
    accel_floor_time: Any = None
    gyro_arw_psd: Any = None
    accel_vrw_psd: Any = None
    psd_sided: Optional[StrictStr] = None
    seed: Optional[int] = None


class _SwayIn(_Section):
    amplitude: Any = None
    period: Any = None
    lever: Any = None


class _AlignmentIn(_Section):
    mode: Optional[StrictStr] = None
    model: Optional[StrictStr] = None
    step: Any = None
    output_interval: Any = None
    initial_tilt: Any = None
    initial_azimuth: Any = None
    turn_error: Any = None
    drift_change: Any = None
    compensate_drift: Optional[StrictBool] = None
    sway: Optional[_SwayIn] = None
    stages: Optional[dict[str, Any]] = None


class _AttitudeIn(_Section):
    roll_pickoff: Any = None
    pitch_pickoff: Any = None
    heading_pickoff: Any = None


class _ScenarioIn(_Section):
    run: _RunIn = _RunIn()
    earth: _EarthIn = _EarthIn()
    start: _StartIn = _StartIn()
    motion: _MotionIn = _MotionIn()
    errors: _ErrorsIn = _ErrorsIn()
    model: _ModelIn = _ModelIn()
    noise: _NoiseIn = _NoiseIn()
    system: _SystemIn = _SystemIn()
    alignment: Optional[_AlignmentIn] = None
    attitude: _AttitudeIn = _AttitudeIn()
    aiding: Optional[dict[str, Any]] = None  # validated by inslab.aiding.settings.build_aiding
