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
"""
from __future__ import annotations

from inslab.lab.app import create_app, resolve_access, serve
from inslab.lab.limits import DEFAULT_LIMITS, Limits

__all__ = ["create_app", "serve", "resolve_access", "Limits", "DEFAULT_LIMITS"]
