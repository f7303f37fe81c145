"""Sigma files: the 1-sigma values of a Monte Carlo's error factors and pick-offs."""
from __future__ import annotations

from pathlib import Path

from pydantic import ValidationError

from inslab._exceptions import ConfigError
from inslab.errors import ErrorFactors
from inslab.scenario import AttitudeOutput
from inslab.config.schema import _ScenarioIn
from inslab.config.messages import _translate
from inslab.config.noise_tables import _build_attitude
from inslab.config.reading import _read_toml, load_scenario


#: the tables a sigma file may hold
SIGMA_TABLES = ("errors", "attitude")


def _sigma_file(path) -> tuple[Path, dict]:
    """The path and TOML data of a sigma file, whose tables are :data:`SIGMA_TABLES`."""
    path = Path(path)
    data = _read_toml(path)
    extra = [k for k in data if k not in SIGMA_TABLES]
    if extra:
        raise ConfigError(extra[0], message=f"unknown table {extra[0]!r} in a sigma file: "
                          "expected only an [errors] and an [attitude] table", path=str(path))
    return path, data


def load_sigmas(path) -> ErrorFactors:
    """The ``[errors]`` table of a sigma file (Monte Carlo 1-sigma values), in SI.

    The file holds an ``[errors]`` table with the config's keys (any subset); each value is
    a 1-sigma. It may also hold an ``[attitude]`` table, the pick-offs' 1-sigma, which this
    function leaves to :func:`load_attitude_sigmas`. Other tables are not allowed.
    """
    path, data = _sigma_file(path)
    try:
        return load_scenario({"errors": data.get("errors", {})}).errors
    except ConfigError as exc:
        raise exc.with_path(path) from None


def load_attitude_sigmas(path) -> AttitudeOutput:
    """The ``[attitude]`` table of a sigma file: the 1-sigma [rad] of the pick-off errors
    (analogue, digital) of the roll, pitch and heading outputs, as an
    :class:`~inslab.scenario.AttitudeOutput` of sigmas (zeros where the file has none; see
    :func:`inslab.gimbals.channel_pickoff_sigmas` for each output channel's). Values must not be
    negative; the keys are those of a scenario's ``[attitude]`` (docs/config.md)."""
    path, data = _sigma_file(path)
    try:
        try:
            raw = _ScenarioIn.model_validate({"attitude": data.get("attitude", {})}).attitude
        except ValidationError as exc:
            raise _translate(exc) from None
        return _build_attitude(raw, sigmas=True)
    except ConfigError as exc:
        raise exc.with_path(path) from None
