"""The registry of simulated systems: ``[system] kind`` -> its contract implementation.

Like :data:`inslab.mechanization.schemes.METHODS` for the integrators. A new system is one
module implementing :class:`inslab.mechanization.contract.System` and one entry here.
"""
from __future__ import annotations

from inslab.mechanization import geographic, orthodromic
from inslab.mechanization.contract import System

#: registered systems by name
SYSTEMS: dict[str, System] = {s.name: s for s in (orthodromic.SYSTEM, geographic.SYSTEM)}


def get_system(name: str) -> System:
    """The system registered under ``name``; ValueError naming the valid ones otherwise."""
    try:
        return SYSTEMS[name]
    except KeyError:
        raise ValueError(f"system.kind: unknown system {name!r}; expected one of {', '.join(SYSTEMS)}") from None


def system_of(scenario) -> System:
    """The system a scenario asks for (``scenario.system.kind``), checked against its options."""
    system = get_system(scenario.system.kind)
    system.check(scenario)
    return system
