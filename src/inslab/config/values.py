"""Checks of single values: quantities, names, ranges, angles [rad], altitudes [m], speeds [m/s]."""
from __future__ import annotations

import math

from inslab._exceptions import ConfigError, show_value
from inslab.earth import earth_model
from inslab.scenario import EarthSettings
from inslab.units import expected_text, parse_quantity
from inslab.config.bounds import MAX_ALTITUDE, MIN_ALTITUDE, _LAT_SLACK
from inslab.config.messages import _suggest


# --------------------------------------------------------------------------------------------
# quantities and names
# --------------------------------------------------------------------------------------------
def _wrap_pi(x: float) -> float:
    """Wrap an angle to (-pi, pi] [rad] (values already in range are returned unchanged)."""
    y = math.remainder(x, 2.0 * math.pi)
    return math.pi if y == -math.pi else y


def _name(value: str, key: str, choices) -> str:
    """Match a name case-insensitively against ``choices``; return the canonical spelling."""
    for c in choices:
        if value.strip().lower() == str(c).lower():
            return c
    best = _suggest(value, choices)
    hint = f'; did you mean "{best}"?' if best else ""
    raise ConfigError(key, value, "one of " + ", ".join(f'"{c}"' for c in choices), hint=hint)


def _positive(value, dimension: str, key: str, *, allow_zero: bool = False) -> float:
    x = parse_quantity(value, dimension, key)
    if x < 0 or (x == 0 and not allow_zero):
        need = "non-negative" if allow_zero else "positive"
        noun = expected_text(dimension).split(" ", 1)[1]
        raise ConfigError(key, value, f"a {need} {noun}",
                          got="a negative value" if x < 0 else "zero")
    return x


def _latitude(value, key: str) -> float:
    lat = parse_quantity(value, "angle", key)
    if abs(lat) > math.pi / 2 + _LAT_SLACK:
        raise ConfigError(key, value, "a latitude between -90 deg and 90 deg",
                          got=f"{math.degrees(lat):.10g} deg")
    return max(-math.pi / 2, min(math.pi / 2, lat))


def _orbital_velocity(earth: EarthSettings) -> float:
    """sqrt(GM / a) of the true Earth [m/s] (7.9 km/s for WGS-84)."""
    ell = earth_model(earth.model, earth.radius)
    return math.sqrt(ell.gm / ell.a)


def _speed(value, key: str, earth: EarthSettings, *, allow_zero: bool = False) -> float:
    """A non-negative (or positive) speed below the orbital velocity [m/s]."""
    x = _positive(value, "speed", key, allow_zero=allow_zero)
    v_orb = _orbital_velocity(earth)
    if x >= v_orb:
        raise ConfigError(key, value, f"a speed below the orbital velocity sqrt(GM/a) = "
                                      f"{v_orb:.1f} m/s (above it no vehicle follows the Earth's "
                                      f"surface)", got=f"{x:.6g} m/s")
    return x


def _in_range(x: float, key: str, value, bounds, unit: str, what: str) -> float:
    lo, hi = bounds
    if not lo <= x <= hi:
        raise ConfigError(key, value, f"{what} between {lo:.6g} {unit} and {hi:.6g} {unit} "
                                      f"(within 10 % of the Earth's)", got=f"{x:.6g} {unit}")
    return x


def _altitude(value, key: str) -> float:
    h = parse_quantity(value, "length", key)
    _check_altitude(h, key, value)
    return h


def _check_altitude(h: float, key: str, value, what: str = "") -> None:
    if not MIN_ALTITUDE <= h <= MAX_ALTITUDE:
        raise ConfigError(key, value, f"an altitude between {MIN_ALTITUDE / 1e3:g} km (below the "
                                      f"deepest ocean floor) and {MAX_ALTITUDE / 1e3:g} km (the "
                                      f"Karman line){what}", got=f"{h:.6g} m")


def _unused(value, key: str, reason: str):
    if value is not None:
        raise ConfigError(key, value, f"no {key} {reason}", message=(
            f"{key} = {show_value(value)} is not used {reason}; remove it"))
