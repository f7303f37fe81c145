"""The interactive lab: the laboratory work in a browser (``inslab lab``).

A local web application (FastAPI + uvicorn) with a JSON API and one page: set up the scenario
and the 13 error factors, watch the errors respond, compare direct modelling with the error
equations and the closed forms, do the manual's tasks, download the scenario (TOML), the
results (CSV) and the report (PDF). Everything the page loads is served by the package
(plotly.js from the installed ``plotly``); nothing comes from the network. ``docs/lab.md``
describes the page and the API.

Use::

    from inslab.lab import create_app, serve
    serve("127.0.0.1", 8050)              # what `inslab lab` runs
    app = create_app()                    # an ASGI app, e.g. for fastapi.testclient.TestClient

The names are loaded on first use (module ``__getattr__``): importing a submodule such as
:mod:`inslab.lab.scenario_io` does not import the web application and its models.
"""
from __future__ import annotations

import importlib

#: exported name -> the submodule that defines it
_EXPORTS = {"create_app": "inslab.lab.app", "serve": "inslab.lab.app", "resolve_access": "inslab.lab.app",
            "Limits": "inslab.lab.limits", "DEFAULT_LIMITS": "inslab.lab.limits"}

__all__ = ["create_app", "serve", "resolve_access", "Limits", "DEFAULT_LIMITS"]


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # once: later look-ups do not come here
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
