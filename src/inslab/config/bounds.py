"""Accepted names and physical bounds of a scenario's values (docs/robustness.md), and the
names the registries of layer 3 accept (read lazily, with a fallback)."""
from __future__ import annotations

from pathlib import Path

from inslab.earth import ELLIPSOIDS


#: the built-in demo scenario shipped with the package
DEFAULT_SCENARIO_PATH = Path(__file__).resolve().parent.parent / "data" / "default.toml"

#: accepted ``[earth] model`` names
EARTH_MODELS = (*ELLIPSOIDS, "sphere")
#: accepted ``[motion] kind`` names
MOTION_KINDS = ("parked", "cruise", "route", "legs", "flight", "track")
#: kinds whose run lasts, without ``run.duration``, until the motion ends (arrival, landing)
_UNTIL_ARRIVAL = ("route", "flight", "track")
#: largest time between neighbouring points of a track without motion.max_gap [s]
DEFAULT_MAX_GAP = 600.0
#: accepted ``[model] inverse_radii`` names
INVERSE_RADII = ("exact", "first_order")
#: accepted ``[model] earth`` names
COMPUTER_EARTHS = ("same", "sphere")
#: accepted ``[model] platform`` names (inslab.mechanization.contract.PLATFORM_MODELS)
PLATFORM_MODELS = ("small_angle", "exact")
#: ``[system] kind`` names while inslab.mechanization.systems cannot be imported
_FALLBACK_SYSTEMS = ("orthodromic", "geographic")

#: a route destination closer than this to the start is an error [m]
MIN_ROUTE_DISTANCE = 1.0
#: a route longer than this fraction of the half meridian is (near-)antipodal: an error
MAX_ROUTE_FRACTION = 0.999
#: relative tolerance of "output interval is a whole multiple of the step"
MULTIPLE_RTOL = 1e-9
#: physical bounds (docs/robustness.md): altitude of the vehicle [m] -- from below the
#: deepest ocean floor (10.9 km, Challenger Deep) to the 100 km Karman line, above which
#: nothing flies on wings and the near-surface gravity model (free-air term linear in h)
#: is no longer the right one
MIN_ALTITUDE = -12.0e3
MAX_ALTITUDE = 100.0e3
#: largest along-track or lateral (turn) acceleration of a leg [m/s^2]: 10 g_n, beyond the
#: sustained load of any crewed vehicle (about 9 g) and the range of navigation-grade
#: accelerometers
MAX_ACCELERATION = 10.0 * 9.80665
#: a sphere standing for the Earth (earth.radius, model.sphere_radius) and a constant
#: gravity (earth.gravity) must be within 10 % of the Earth's: mean radius 6371.0 km (IUGG),
#: normal gravity 9.780-9.832 m/s^2 (WGS-84 equator-pole) -- the model's Schuler tuning and
#: error equations assume an Earth-sized body
EARTH_RADIUS_RANGE = (0.9 * 6371.0e3, 1.1 * 6371.0e3)
GRAVITY_RANGE = (0.9 * 9.780, 1.1 * 9.832)
#: latitudes up to this much past +-90 deg (rounding of the unit conversion) are clamped [rad]
_LAT_SLACK = 1e-12

_FALLBACK_INTEGRATORS = ("rectangle", "heun", "rk4")


def integrator_names() -> tuple[str, ...]:
    """Names accepted for ``[run] integrator``.

    Returns
    -------
    tuple of str
        The keys of :data:`inslab.mechanization.schemes.METHODS`, or ``("rectangle",
        "heun", "rk4")`` while that module does not exist.
    """
    try:
        from inslab.mechanization.schemes import METHODS
    except ModuleNotFoundError as exc:
        if exc.name not in ("inslab.mechanization", "inslab.mechanization.schemes"):
            raise
        return _FALLBACK_INTEGRATORS
    return tuple(METHODS)


def system_names() -> tuple[str, ...]:
    """Names accepted for ``[system] kind``: the keys of
    :data:`inslab.mechanization.systems.SYSTEMS`."""
    try:
        from inslab.mechanization.systems import SYSTEMS
    except ModuleNotFoundError as exc:
        if not (exc.name or "").startswith("inslab.mechanization"):
            raise
        return _FALLBACK_SYSTEMS
    return tuple(SYSTEMS)


def _system_models(kind: str) -> tuple[tuple[str, ...], tuple[str, ...], tuple]:
    """(platform models, platform models taking [noise], ``[model] coriolis`` values) of the
    registered system ``kind`` (:class:`inslab.mechanization.contract.System`); the small-angle
    model and every coriolis value when the registry is not importable."""
    try:
        from inslab.mechanization.systems import SYSTEMS
    except ModuleNotFoundError as exc:
        if not (exc.name or "").startswith("inslab.mechanization"):
            raise
        return ("small_angle",), ("small_angle",), (True, False, "transport_only")
    s = SYSTEMS[kind]
    return tuple(s.platform_models), tuple(s.noise_platform_models), tuple(s.coriolis_models)
