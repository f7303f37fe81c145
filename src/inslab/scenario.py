"""The scenario: everything one run needs, in SI units and radians.

A :class:`Scenario` is what :func:`inslab.config.load_scenario` makes of a TOML file or a
dict; it can also be built directly in Python. It holds no engineering units.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, asdict, replace
from typing import TYPE_CHECKING

from inslab.errors import ErrorFactors

if TYPE_CHECKING:  # no import at run time: inslab.aiding builds on this module
    from inslab.aiding.settings import AidingSettings


@dataclass(frozen=True)
class RunSettings:
    """``[run]``: duration [s] (None: a route's arrival time, a flight's whole duration, else
    3600), step tau [s], output interval [s] (a whole multiple of the step), integrator name (see
    :data:`inslab.mechanization.schemes.METHODS`)."""

    duration: float | None = 3600.0
    step: float = 0.1
    output_interval: float = 10.0
    integrator: str = "rectangle"

    @property
    def decimation(self) -> int:
        """Steps per output sample."""
        return int(round(self.output_interval / self.step))


@dataclass(frozen=True)
class EarthSettings:
    """``[earth]``: the true Earth. ``model`` WGS84 | PZ90 | Krasovsky | sphere;
    ``radius`` [m] for the sphere; ``gravity`` None for normal gravity, else a constant
    [m/s^2]."""

    model: str = "WGS84"
    radius: float = 6371.0e3
    gravity: float | None = None


@dataclass(frozen=True)
class StartPoint:
    """``[start]``: latitude, longitude, track [rad], altitude [m]."""

    latitude: float = math.radians(55.75)
    longitude: float = math.radians(37.62)
    track: float = math.radians(45.0)
    altitude: float = 0.0


@dataclass(frozen=True)
class Leg:
    """One leg of ``legs`` motion.

    duration [s]; speed: ground speed at the end of the leg [m/s] (None keeps the speed; the
    change is linear in time); turn: change of the velocity direction relative to the
    orthodrome axis xi over the leg [rad], positive to the right (clockwise seen from above),
    uniform in time; climb_rate: dh/dt during the leg [m/s].
    """

    duration: float
    speed: float | None = None
    turn: float = 0.0
    climb_rate: float = 0.0


@dataclass(frozen=True)
class Motion:
    """``[motion]``: kind parked | cruise | route | legs | flight | track; speed [m/s] (cruise, route);
    destination (lat, lon) [rad] (route; flight: cruise to it); legs (legs; flight: the cruise's
    legs, flown from the cruise speed and altitude); initial_speed [m/s] (legs).

    The other fields are the ``flight`` kind's (SI; docs/config.md, docs/model.md "Flight
    profile"): an optional taxi (``taxi_speed`` > 0: accelerate at ``taxi_acceleration``,
    roll, stop; ``taxi_duration`` in all), the take-off roll from rest to ``takeoff_speed`` at
    ``takeoff_acceleration``, the climb at ``climb_rate`` to ``cruise_altitude`` while
    accelerating to ``cruise_speed``, the cruise (``cruise_duration`` along the orthodrome
    from the start track, or to ``destination``, or ``legs``), the descent at
    ``descent_rate`` to ``landing_altitude`` (None: the start altitude) while decelerating
    to ``landing_speed``, the landing roll at ``landing_deceleration`` to a stop; then parked.
    The defaults are typical of a narrow-body jet transport (A320, B737 class):

    - take-off speed 75 m/s (146 kt): rotation and V2 speeds of 135-150 kt at usual weights;
    - take-off acceleration 2 m/s^2 (0.2 g): thrust/weight about 0.3 less drag and rolling
      friction; a 1.4 km, 38 s ground roll;
    - climb rate 10 m/s (about 2000 ft/min): the average of 2500-3000 ft/min after take-off
      falling to 1000 ft/min near the top of climb, 17 min to cruise altitude;
    - cruise altitude 10 km (FL330; cruise levels FL310-FL390);
    - cruise speed 230 m/s (447 kt): Mach 0.77 at 10 km (ISA speed of sound 299.5 m/s), no wind;
    - cruise duration 1 h (without a destination or legs);
    - descent rate 7.5 m/s (about 1500 ft/min): a 3 deg path at 280 kt needs 1500 ft/min;
    - landing speed 70 m/s (136 kt): approach speeds Vref of 130-145 kt;
    - landing deceleration 2 m/s^2: between the autobrake LO (1.7 m/s^2) and MED (3 m/s^2)
      settings; a 1.2 km, 35 s landing roll;
    - no taxi; when one is asked for, taxi acceleration 0.5 m/s^2 (0.05 g, a gentle start).
    """

    kind: str = "parked"
    speed: float = 0.0
    destination: tuple[float, float] | None = None
    legs: tuple[Leg, ...] = ()
    initial_speed: float = 0.0
    taxi_speed: float = 0.0
    taxi_duration: float = 0.0
    taxi_acceleration: float = 0.5
    takeoff_speed: float = 75.0
    takeoff_acceleration: float = 2.0
    climb_rate: float = 10.0
    cruise_altitude: float = 10.0e3
    cruise_speed: float = 230.0
    cruise_duration: float = 3600.0
    descent_rate: float = 7.5
    landing_speed: float = 70.0
    landing_deceleration: float = 2.0
    landing_altitude: float | None = None
    #: ``track`` kind (docs/model.md "Recorded track"): the points ((t [s] from the first,
    #: lat [rad], lon [rad], h [m]), ...) and whether the spline smooths (file) or interpolates
    points: tuple[tuple[float, float, float, float], ...] = ()
    smoothing: bool = False


@dataclass(frozen=True)
class ComputerModel:
    """``[model]``: what the computer's equations of real operation include.

    earth: "same" (the true Earth) or "sphere" (radius ``sphere_radius`` [m]; None means the
    mean radius (2a + b)/3 of the true ellipsoid); coriolis: include W (True), omit it (False),
    or "transport_only": omit only its Coriolis part 2 U x v'; gravity_projection:
    include g'; inverse_radii: "exact" (e'^2) or "first_order" (the manual's e^2 form);
    platform: "small_angle" (the manual's linearised platform-to-trihedron cosines and platform
    equations) or "exact" (the platform's orientation as a rotation, valid for any angle;
    docs/model.md, "Exact platform model").
    """

    earth: str = "same"
    sphere_radius: float | None = None
    coriolis: bool | str = True
    gravity_projection: bool = True
    inverse_radii: str = "exact"
    platform: str = "small_angle"


@dataclass(frozen=True)
class SystemSettings:
    """``[system]``: which INS is simulated. ``kind`` a key of
    :data:`inslab.mechanization.systems.SYSTEMS`: "orthodromic" (the laboratory manual's
    system, the default) or "geographic" (the I-21 type)."""

    kind: str = "orthodromic"


@dataclass(frozen=True)
class NoiseSettings:
    """``[noise]``: random sensor errors per axis (SI); all zero (no noise) by default.

    gyro_arw: angle random walk N of the x, y, z gyros [rad/s^0.5] (white rate noise of
    two-sided PSD N^2); gyro_bias_instability: 1-sigma of a first-order Gauss-Markov drift
    [rad/s] with correlation time gyro_correlation_time [s]; gyro_rrw: rate random walk K
    [rad/s^1.5]; accel_vrw: velocity random walk of the x, y accelerometers [m/s^1.5];
    accel_bias_instability [m/s^2] with accel_correlation_time [s]; seed: the seed of one
    realisation (``inslab run``; Monte Carlo uses ``--seed``). Models and discretisation:
    ``docs/stochastic.md`` and :mod:`inslab.noise`.
    """

    gyro_arw: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gyro_bias_instability: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gyro_correlation_time: tuple[float, float, float] = (3600.0, 3600.0, 3600.0)
    gyro_rrw: tuple[float, float, float] = (0.0, 0.0, 0.0)
    accel_vrw: tuple[float, float] = (0.0, 0.0)
    accel_bias_instability: tuple[float, float] = (0.0, 0.0)
    accel_correlation_time: tuple[float, float] = (3600.0, 3600.0)
    seed: int = 0

    def __post_init__(self):
        sizes = {"gyro_arw": 3, "gyro_bias_instability": 3, "gyro_correlation_time": 3, "gyro_rrw": 3,
                 "accel_vrw": 2, "accel_bias_instability": 2, "accel_correlation_time": 2}
        for name, n in sizes.items():
            v = getattr(self, name)
            vals = tuple(float(x) for x in (v if isinstance(v, (tuple, list)) else (v,) * n))
            if len(vals) != n or not all(math.isfinite(x) and x >= 0.0 for x in vals):
                raise ValueError(f"noise.{name}: expected {n} finite non-negative values, got {v!r}")
            if name.endswith("correlation_time") and not all(x > 0.0 for x in vals):
                raise ValueError(f"noise.{name}: expected positive times, got {v!r}")
            object.__setattr__(self, name, vals)

    @property
    def enabled(self) -> bool:
        """True when any noise intensity is not zero."""
        return any(any(getattr(self, k)) for k in ("gyro_arw", "gyro_bias_instability", "gyro_rrw",
                                                   "accel_vrw", "accel_bias_instability"))


@dataclass(frozen=True)
class AlignmentSettings:
    """``[alignment]``: the parked platform's preparation before navigation (docs/alignment.md).

    mode: a name of :data:`inslab.alignment.MODES`; model: "exact" (rotation of the platform as
    a quaternion: any initial angles) or "small_angle"; step [s]; output_interval [s];
    initial_tilt [rad] (2) and initial_azimuth [rad]: the platform's misalignment before
    alignment; turn_error [rad]: error of the measured 180 deg turn (double gyrocompassing);
    drift_change [rad/s] (3): change of the gyro drifts after the turn (a deterministic offset;
    with ``[noise]`` the bias instability also changes the drifts between the positions);
    compensate_drift: double gyrocompassing subtracts its east-drift estimate from the gyro
    drift in navigation (navigation continues in the second position); sway_amplitude [rad],
    sway_period [s], sway_lever [m]: base sway (horizontal accelerations of amplitude
    lever * amplitude * (2 pi / period)^2); stages: overrides ``((stage, ((parameter, value),
    ...)), ...)`` of the mode's stages (SI).
    """

    mode: str = "normal_15"
    model: str = "exact"
    step: float = 0.1
    output_interval: float = 1.0
    initial_tilt: tuple[float, float] = (0.0, 0.0)
    initial_azimuth: float = 0.0
    turn_error: float = 0.0
    drift_change: tuple[float, float, float] = (0.0, 0.0, 0.0)
    compensate_drift: bool = True
    sway_amplitude: float = 0.0
    sway_period: float = 5.0
    sway_lever: float = 1.0
    stages: tuple = ()


@dataclass(frozen=True)
class AttitudeOutput:
    """``[attitude]``: the pick-off errors of the roll, pitch and heading outputs [rad]
    (docs/model.md "Gimbals and attitude output"); each a pair (analogue, digital): the
    synchro/SKT resolver error e_a of the gimbal's pick-off, which the analogue output carries,
    and the digital converter's error e_d, which the digital output adds (it digitises the
    same pick-off's signal: e_a + e_d). All zero by default. The pick-offs act on the output
    channel only, not on navigation, so they are not error factors (:mod:`inslab.errors`). As
    1-sigma values (a ``--sigma-file``'s ``[attitude]``,
    :func:`inslab.config.load_attitude_sigmas`) the same fields hold the sigmas."""

    roll_pickoff: tuple[float, float] = (0.0, 0.0)
    pitch_pickoff: tuple[float, float] = (0.0, 0.0)
    heading_pickoff: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self):
        for name in ("roll_pickoff", "pitch_pickoff", "heading_pickoff"):
            v = getattr(self, name)
            vals = tuple(float(x) for x in v) if isinstance(v, (tuple, list)) else ()
            if len(vals) != 2 or not all(math.isfinite(x) for x in vals):
                raise ValueError(f"attitude.{name}: expected 2 finite angles (analogue, digital) [rad], got {v!r}")
            object.__setattr__(self, name, vals)


@dataclass(frozen=True)
class Scenario:
    """A complete run description (SI)."""

    run: RunSettings = field(default_factory=RunSettings)
    earth: EarthSettings = field(default_factory=EarthSettings)
    start: StartPoint = field(default_factory=StartPoint)
    motion: Motion = field(default_factory=Motion)
    errors: ErrorFactors = field(default_factory=ErrorFactors)
    model: ComputerModel = field(default_factory=ComputerModel)
    noise: NoiseSettings = field(default_factory=NoiseSettings)
    system: SystemSettings = field(default_factory=SystemSettings)
    #: ``[alignment]``: align the parked platform first (None: navigation starts from ``errors``)
    alignment: AlignmentSettings | None = None
    #: ``[attitude]``: pick-off errors of the roll, pitch and heading outputs (no effect on navigation)
    attitude: AttitudeOutput = field(default_factory=AttitudeOutput)
    #: ``[aiding]``: the aids and the Kalman filter of an aided run
    #: (:class:`inslab.aiding.settings.AidingSettings`; None: free inertial navigation only)
    aiding: "AidingSettings | None" = None

    def to_dict(self) -> dict:
        """The scenario as plain data (SI units, radians), for ``summary.json``."""
        return asdict(self)

    def replace(self, **sections) -> "Scenario":
        """A copy with whole sections replaced (``errors=ErrorFactors(...)``)."""
        return replace(self, **sections)
