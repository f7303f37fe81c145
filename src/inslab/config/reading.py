"""Reading a scenario: the TOML file, the whole-scenario checks, the public loaders."""
from __future__ import annotations

import os
import tomllib
from pathlib import Path

from pydantic import ValidationError

from inslab._exceptions import ConfigError
from inslab.errors import FACTORS
from inslab.scenario import Scenario
from inslab.units import parse_quantity
from inslab.config.bounds import DEFAULT_SCENARIO_PATH, MOTION_KINDS, _system_models
from inslab.config.schema import _ScenarioIn
from inslab.config.messages import _translate
from inslab.config.values import _name
from inslab.config.tables import (
    _build_earth,
    _build_errors,
    _build_model,
    _build_run,
    _build_start,
    _build_system,
    _position_component,
)
from inslab.config.motion import _build_motion
from inslab.config.track import resolve_file, track_start
from inslab.config.noise_tables import _build_alignment, _build_attitude, _build_noise


def _build(data) -> Scenario:
    try:
        raw = _ScenarioIn.model_validate(data)
    except ValidationError as exc:
        raise _translate(exc) from None
    kind = (_name(raw.motion.kind, "motion.kind", MOTION_KINDS)
            if raw.motion.kind is not None else "parked")
    run = _build_run(raw.run, kind)
    earth = _build_earth(raw.earth)
    start = _build_start(raw.start)
    motion = _build_motion(raw.motion, start, earth)
    start = track_start(raw.start, motion, start, earth)
    errors = _build_errors(raw.errors, start, earth)
    model = _build_model(raw.model)
    noise = _build_noise(raw.noise)
    system = _build_system(raw.system, model)
    if noise.enabled and model.platform not in _system_models(system.kind)[1]:
        raise ConfigError("model.platform", model.platform, '"small_angle" with a [noise] table (the exact '
                          f'platform kernel of the {system.kind} system has no noise terms)')
    alignment = (None if raw.alignment is None
                 else _build_alignment(raw.alignment, start, raw.errors))
    attitude = _build_attitude(raw.attitude)
    aiding = None
    if raw.aiding is not None:  # [aiding] (docs/aiding.md): its own package validates it
        from inslab.aiding.settings import build_aiding

        aiding = build_aiding(raw.aiding, run.output_interval)
    return Scenario(run=run, earth=earth, start=start, motion=motion, errors=errors,
                    model=model, noise=noise, system=system, alignment=alignment, attitude=attitude,
                    aiding=aiding)


def _read_toml(path: Path) -> dict:
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except FileNotFoundError:
        raise ConfigError(None, str(path), message=f"scenario file not found: {path}") from None
    except IsADirectoryError:
        raise ConfigError(None, str(path),
                          message=f"scenario path is a directory, not a file: {path}") from None
    except OSError as exc:
        raise ConfigError(None, str(path), message=(
            f"cannot read scenario file {path}: {exc.strerror or exc}")) from None
    except UnicodeDecodeError as exc:
        raise ConfigError(None, str(path),
                          message=f"scenario file {path} is not UTF-8 text: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(None, str(path), message=f"invalid TOML in {path}: {exc}") from None


# --------------------------------------------------------------------------------------------
# public
# --------------------------------------------------------------------------------------------
def load_scenario(source) -> Scenario:
    """Build a :class:`~inslab.scenario.Scenario` from a TOML file, a dict or a Scenario.

    Parameters
    ----------
    source : str, os.PathLike, dict or Scenario
        A path to a TOML file; a dict with the same structure (sections ``run``, ``earth``,
        ``start``, ``motion``, ``errors``, ``model``, ``alignment``, ``attitude``; quantities as strings with units); or a
        ready :class:`Scenario`, returned as is. Every section and key is optional; missing
        ones take the defaults of :mod:`inslab.scenario` (``docs/config.md``).

    Returns
    -------
    Scenario
        The scenario in SI units and radians.

    Raises
    ------
    ConfigError
        For any problem: a missing or unreadable file, invalid TOML, an unknown section or key
        (with the nearest valid name), a value of the wrong type or dimension, a value out of
        range, an inconsistent combination. The error's ``key`` is the dotted path of the
        entry (``"errors.accel_bias[1]"``), ``value`` the value as written; errors from a file
        also carry ``path`` and start with it.
    TypeError
        ``source`` is none of the accepted types.

    Examples
    --------
    >>> sc = load_scenario({"motion": {"kind": "cruise", "speed": "250 m/s"},
    ...                     "errors": {"accel_bias": ["100 ug", "0 ug"]}})
    >>> sc.errors.accel_bias
    (0.000980665, 0.0)
    """
    if isinstance(source, Scenario):
        return source
    if isinstance(source, dict):
        return _build(source)
    if isinstance(source, (str, os.PathLike)):
        path = Path(source)
        data = resolve_file(_read_toml(path), path.parent)
        try:
            return _build(data)
        except ConfigError as err:
            raise err.with_path(path) from None
    raise TypeError(f"load_scenario: expected a path, a dict or a Scenario, got "
                    f"{type(source).__name__}")


def load_default() -> Scenario:
    """The built-in demo scenario (``inslab/data/default.toml``).

    A platform INS parked in Moscow (55.75 N, 37.62 E, track 45 deg) for 1 h, WGS-84, with
    typical mid-grade errors: tilt 1 arcmin, azimuth 5 arcmin, gyro drift 0.01/0.01/0.05
    deg/h, accelerometer bias 100 ug.

    Returns
    -------
    Scenario
    """
    return load_scenario(DEFAULT_SCENARIO_PATH)


def parse_factor_value(text, key: str, index: int | None, scenario: Scenario) -> float:
    """One component of an error factor, as written in a config (``"0.01 deg/h"``), in SI.

    Position components may be lengths, converted at the scenario's start point on its true
    Earth exactly as in ``[errors] position``. Raises :class:`ConfigError` naming
    ``errors.KEY[INDEX]``.
    """
    info = FACTORS[key]
    dotted = f"errors.{key}" if index is None else f"errors.{key}[{index}]"
    if info.dimension == "angle_or_length":
        return _position_component(text, dotted, index or 0, scenario.start, scenario.earth)
    return parse_quantity(text, info.dimension, dotted)
