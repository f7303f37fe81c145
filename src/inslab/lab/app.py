"""The lab's web application: :func:`create_app` builds it, :func:`serve` runs it with uvicorn.

Routes (the OpenAPI schema at ``/docs`` documents every body):

=======================================  =================================================================
``GET  /``                               the page (``?lang=en|ru``)
``GET  /static/...``                     its script, style sheet and plotly.js (from the plotly package)
``GET  /api/health``                     liveness, version, runs in progress, the server's bounds
``GET  /api/meta``                       factors (registry, units), defaults, choices, 802M, task 1 factors
``GET  /api/tasks``                      the manual's tasks as guided pages; ``/api/tasks/{name}/preset``
``POST /api/validate``                   check a scenario and size its run
``POST /api/simulate``                   direct simulation -> columns, summary, warnings, 802M lines
``POST /api/simulate/csv``               the same run as ``timeseries.csv``
``POST /api/compare``                    direct vs linear error equations vs closed form
``POST /api/montecarlo``                 Monte Carlo set (bounded members)
``POST /api/align``                      alignment of the parked platform (``?mode=``) -> columns, final angles
``POST /api/covariance``                 covariance analysis: 2-sigma envelopes and the error budget
``POST /api/aided``                      free vs aided errors and the filter's 2-sigma bands (``[aiding]``)
``POST /api/scenario/toml``              the scenario as a TOML file; ``/api/scenario/parse``: TOML -> JSON
``POST /api/jobs``                       background job (progress); ``GET /api/jobs/{id}``, files, cancel
=======================================  =================================================================

Safety: a bad request of any kind gets a 4xx with ``{"error": ...}`` (a bad scenario: the
message the CLI prints, HTTP 422); request bodies, run sizes and concurrent runs are bounded
(:class:`~inslab.lab.limits.Limits`); with a token every request needs it (header
``Authorization: Bearer <token>``, or ``?token=`` once, which sets a cookie) or gets 401;
without one only loopback ``Host`` names are served (no DNS rebinding); POST bodies must be
JSON (no cross-site form posts). No request names a file-system path.
"""
from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import secrets
import threading
from pathlib import Path
from typing import Any, Literal, Optional

from fastapi import Body, FastAPI, Query, Request
from fastapi import Path as Path_
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, HTMLResponse, Response
from fastapi.staticfiles import StaticFiles
from starlette.exceptions import HTTPException as StarletteHTTPException

from inslab import __version__
from inslab._exceptions import BudgetError, NumericalError
from inslab.lab import models as M
from inslab.lab import service as S
from inslab.lab.contract import (_POST, _RUN, BodyLimit, _allowed_methods, _complete_openapi,  # noqa: F401
                                 _err, _is_post_route, _recheck, _rechecks, _responses, _validation_message,
                                 _whole)
from inslab.lab.jobs import Compute, Jobs
from inslab.lab.limits import DEFAULT_LIMITS, Limits

log = logging.getLogger("inslab.lab")

STATIC = Path(__file__).with_name("static")
LOOPBACK_NAMES = ("127.0.0.1", "localhost", "::1", "[::1]")
TOKEN_COOKIE = "inslab_token"

_SCENARIO_BODY = Body(..., description="the scenario in the TOML's structure (quantities as strings with units)",
                      examples=[{"run": {"duration": "1 h", "step": "0.1 s", "output_interval": "10 s"},
                                 "start": {"latitude": "55.75 deg", "longitude": "37.62 deg"},
                                 "errors": {"gyro_drift": ["0.01 deg/h", "0.01 deg/h", "0.05 deg/h"]}}])

_ALIGN_BODY = Body(..., description="the scenario in the TOML's structure, with an [alignment] table",
                   examples=[{"start": {"latitude": "55.75 deg", "longitude": "37.62 deg"},
                              "alignment": {"mode": "normal_15", "initial_tilt": ["30 arcmin", "-20 arcmin"],
                                            "initial_azimuth": "2 deg"},
                              "errors": {"gyro_drift": ["0.01 deg/h", "0.01 deg/h", "0.05 deg/h"]}}])


def plotly_js() -> Path:
    """The plotly.js bundle shipped inside the installed ``plotly`` Python package."""
    import plotly

    path = Path(plotly.__file__).with_name("package_data") / "plotly.min.js"
    if not path.exists():  # pragma: no cover - a broken plotly installation
        raise RuntimeError(f"plotly.min.js not found in the plotly package ({path})")
    return path


def _host_name(header: str) -> str:
    """The name part of a ``Host`` header (``127.0.0.1:8050`` -> ``127.0.0.1``, ``[::1]:80`` -> ``[::1]``)."""
    if header.startswith("["):
        return header.split("]", 1)[0] + "]"
    return header.rsplit(":", 1)[0] if header.count(":") == 1 else header


def create_app(*, limits: Limits = DEFAULT_LIMITS, token: str | None = None, lang: str = "en",
               allowed_hosts: tuple[str, ...] | None = None, warm: bool = True) -> FastAPI:
    """The lab's FastAPI application.

    Parameters
    ----------
    limits : Limits
        Bounds of request and run sizes and of concurrency.
    token : str, optional
        Access token: when given, every request must carry it (else 401).
    lang : "en" or "ru"
        Default language of the page.
    allowed_hosts : tuple of str, optional
        ``Host`` names served without a token (default: the loopback names).
    warm : bool
        Run a small simulation at start-up so the first user run is quick (numba cache).
    """
    if lang not in ("en", "ru"):
        raise ValueError(f"lang: expected 'en' or 'ru', got {lang!r}")
    compute = Compute(limits)
    jobs = Jobs(compute, limits)
    hosts = LOOPBACK_NAMES if allowed_hosts is None else tuple(allowed_hosts)

    @contextlib.asynccontextmanager
    async def lifespan(app):
        if warm:
            threading.Thread(target=_warm, args=(compute,), daemon=True, name="inslab-lab-warm").start()
        try:
            yield
        finally:
            jobs.shutdown()
            compute.shutdown()

    app = FastAPI(title="inslab lab", version=__version__, lifespan=lifespan,
                  description="The interactive laboratory of inslab: simulate a platform INS with an orthodromic "
                              "trihedron, compare direct modelling with the error equations and the closed forms, "
                              "run the manual's tasks. Scenarios are JSON objects with the TOML's structure "
                              "(docs/config.md).")
    app.state.compute, app.state.jobs, app.state.limits, app.state.token = compute, jobs, limits, token

    # -- errors: always {"error": ...}, never a trace -------------------------------------------
    @app.exception_handler(S.LabError)
    async def _lab_error(request, exc: S.LabError):
        headers = {"Retry-After": str(exc.retry_after)} if exc.retry_after is not None else None
        return _err(exc.status, exc.message, exc.key, headers)

    @app.exception_handler(NumericalError)
    @app.exception_handler(BudgetError)
    async def _run_refused(request, exc):
        # a run that stopped being finite or is over the resource limits: the CLI's message
        # (its exit codes 3 and 2), as data
        return _err(422, str(exc))

    @app.exception_handler(RequestValidationError)
    async def _bad_request(request, exc: RequestValidationError):
        # a value the API's schema refuses is one the loader refuses too: its message (the CLI's)
        cli = _recheck(request, exc)
        if cli is not None:
            return _err(422, cli.message, cli.key)
        return _err(422, _validation_message(exc))

    @app.exception_handler(StarletteHTTPException)
    async def _http_error(request, exc: StarletteHTTPException):
        # 405 carries Allow (RFC 9110 15.5.6), as Starlette sets it
        headers = getattr(exc, "headers", None)
        message = str(exc.detail)
        if exc.status_code == 400:  # a body FastAPI could not decode (not UTF-8, not JSON): bad input
            return _err(422, f"invalid JSON in the request body ({message})")
        if exc.status_code == 405 and headers and "Allow" in headers:
            allow = _allowed_methods(app, request.scope) or headers["Allow"]
            headers = {**headers, "Allow": allow}
            message = f"method {request.method} not allowed on {request.url.path}: it answers {allow}"
        return _err(exc.status_code, message, headers=headers)

    @app.exception_handler(Exception)
    async def _internal(request, exc: Exception):  # a bug: say so, log the trace
        log.exception("internal error on %s", request.url.path)
        return _err(500, f"internal error: {type(exc).__name__}: {exc}")

    # -- access: token, loopback Host, JSON bodies -----------------------------------------------
    @app.middleware("http")
    async def _guard(request: Request, call_next):
        set_cookie = False
        if token is not None:
            supplied = request.headers.get("authorization", "")
            supplied = supplied[7:] if supplied.lower().startswith("bearer ") else ""
            supplied = supplied or request.headers.get("x-inslab-token", "") or request.cookies.get(TOKEN_COOKIE, "")
            query = request.query_params.get("token", "")
            if query and secrets.compare_digest(query.encode(), token.encode()):
                supplied, set_cookie = query, True
            if not (supplied and secrets.compare_digest(supplied.encode(), token.encode())):
                return _err(401, "access token required: open the address printed by 'inslab lab' (it ends in "
                                 "?token=...) or send the header 'Authorization: Bearer <token>'")
        else:
            host = _host_name(request.headers.get("host", ""))
            if host not in hosts:
                return _err(403, f"host {host!r} not served: without a token the lab answers only loopback "
                                 f"addresses ({', '.join(hosts)})")
        if request.method == "POST" and _is_post_route(app, request.scope):  # else: 404 or 405 with Allow
            ctype = request.headers.get("content-type", "").split(";")[0].strip().lower()
            if ctype != "application/json":
                return _err(415, f"POST bodies must be JSON (Content-Type: application/json), got {ctype or 'none'!r}")
        resp = await call_next(request)
        if set_cookie:
            resp.set_cookie(TOKEN_COOKIE, token, httponly=True, samesite="strict")
        return resp

    app.add_middleware(BodyLimit, limit=limits.max_body_bytes)  # outermost: before anything reads the body

    # -- the page ---------------------------------------------------------------------------
    @app.get("/", response_class=HTMLResponse, include_in_schema=False)
    async def index():
        html = (STATIC / "index.html").read_text(encoding="utf-8")
        return HTMLResponse(html.replace("__DEFAULT_LANG__", lang).replace("__VERSION__", __version__))

    @app.get("/static/vendor/plotly.min.js", include_in_schema=False)
    async def plotly_bundle():
        return FileResponse(plotly_js(), media_type="text/javascript",
                            headers={"Cache-Control": "public, max-age=86400"})

    app.mount("/static", StaticFiles(directory=STATIC), name="static")
    from inslab.lab.instructor import make_router as _class_router  # the class pages (docs/instructor.md)

    app.include_router(_class_router())
    from inslab.lab.inputs import make_router as _inputs_router  # uploaded log and track (issue 24)

    app.include_router(_inputs_router())
    from inslab.lab.aided import make_router as _aided_router  # the Aided tab (issue 23)

    app.include_router(_aided_router())

    # -- information ------------------------------------------------------------------------
    @app.get("/api/health", response_model=M.Health, responses=_responses())
    async def health():
        """Liveness: version, runs in progress, the server's bounds."""
        return {"status": "ok", "version": __version__, "running": compute.pending, "limits": vars(limits)}

    @app.get("/api/meta", response_model=dict[str, Any], responses=_responses())
    async def meta():
        """What the page needs to build its panels: the factor registry (keys, sizes, units,
        manual numbers), the default scenario, the accepted names, the 802M figures, task 1's
        factors at their typical magnitudes, the server's bounds."""
        return await asyncio.to_thread(_meta, limits, lang)

    @app.get("/api/tasks", response_model=list[dict[str, Any]], responses=_responses(422))
    async def tasks(lang_: Literal["en", "ru"] = Query("en", alias="lang")):
        """The manual's tasks as guided pages (goal, what to set, what to look for, control questions)."""
        from inslab.lab.tasks import tasks as all_tasks

        return all_tasks(lang_)

    @app.get("/api/tasks/{name}/preset", response_model=M.ScenarioDict, responses=_responses(404, 422))
    async def preset(name: str = Path_(..., max_length=64, description="a study's name (GET /api/tasks)"),
                     factor: Optional[str] = Query(None, max_length=8, description="task 1: the manual's "
                                                   "number of the factor, e.g. 5 or 2b")):
        """The scenario a task page loads (task 1: ``factor`` = the manual's number, e.g. 5)."""
        from inslab.lab.tasks import preset as make

        return await asyncio.to_thread(make, name, factor)

    # -- computations -----------------------------------------------------------------------
    @app.post("/api/validate", response_model=M.ValidateResponse, responses=_responses(*_POST))
    @_rechecks(scenario_body=True)
    async def validate(request: Request, scenario: M.Scenario = _SCENARIO_BODY):
        """Check a scenario (the CLI's checks) and size its run, without running it."""
        raw = await request.json()

        def work():
            steps, rows = S.check_size(S.load(raw), limits)
            return {"ok": True, "steps": steps, "rows": rows}

        return await asyncio.to_thread(work)

    @app.post("/api/simulate", response_model=M.SimulateResponse, responses=_responses(*_RUN))
    @_rechecks(scenario_body=True)
    async def simulate(request: Request, scenario: M.Scenario = _SCENARIO_BODY):
        """The direct simulation (``inslab.simulate``) of a scenario."""
        return _json(await compute.run(S.simulate, await request.json(), limits))

    @app.post("/api/simulate/csv", response_class=Response,
              responses=_responses(*_RUN, ok={"text/csv": {"schema": {"type": "string"}}}))
    @_rechecks(scenario_body=True)
    async def simulate_csv(request: Request, scenario: M.Scenario = _SCENARIO_BODY):
        """The run's ``timeseries.csv`` (as ``inslab run`` writes it)."""
        text = await compute.run(S.simulate_csv, await request.json(), limits)
        return Response(text, media_type="text/csv",
                        headers={"Content-Disposition": 'attachment; filename="timeseries.csv"'})

    @app.post("/api/compare", response_model=M.CompareResponse, responses=_responses(*_RUN))
    @_rechecks(scenario_body=True)
    async def compare(request: Request, scenario: M.Scenario = _SCENARIO_BODY,
                      kind: M.CompareKind = Query("auto", description="closed-form kind")):
        """Direct modelling vs the linear error equations vs the closed form (``inslab compare``)."""
        return _json(await compute.run(S.compare, await request.json(), limits, kind))

    @app.post("/api/align", response_model=M.AlignResponse, responses=_responses(*_RUN))
    @_rechecks(scenario_body=True)
    async def align(request: Request, scenario: M.AlignScenario = _ALIGN_BODY,
                    mode: Optional[M.AlignModeName] = Query(None, description="alignment mode (overrides "
                                                            "[alignment] mode, like inslab align --mode)")):
        """The alignment of the parked platform (``inslab align``): levelling, gyrocompassing, double
        gyrocompassing of the scenario's ``[alignment]`` table."""
        return _json(await compute.run(S.align, await request.json(), limits, mode))

    @app.post("/api/covariance", response_model=M.CovarianceResponse, responses=_responses(*_RUN))
    @_rechecks(scenario="scenario", sigmas=S.covariance_sigmas)
    async def covariance(request: Request, req: M.CovarianceRequest):
        """The covariance analysis of the linear error model (``inslab covariance``): the 1-sigma
        and 2-sigma of every error column at the run's output times, from the scenario's
        ``noise`` table and the random constants ``sigmas``, and each source's share of the
        variance (the error budget)."""
        raw = await request.json()
        return _json(await compute.run(S.covariance, raw.get("scenario", {}), raw.get("sigmas"), limits))

    @app.post("/api/montecarlo", response_model=M.MonteCarloResponse, responses=_responses(*_RUN))
    @_rechecks(scenario="scenario", sigmas=S.sigmas)
    async def montecarlo(request: Request, req: M.MonteCarloRequest):
        """A Monte Carlo set of random constant errors (``inslab montecarlo``)."""
        raw = await request.json()
        return _json(await compute.run(S.montecarlo, raw.get("scenario", {}), raw["sigmas"], int(req.members),
                                       _whole(raw.get("seed")), limits))

    @app.post("/api/scenario/toml", response_class=Response,
              responses=_responses(*_POST, ok={"application/toml": {"schema": {"type": "string"}}}))
    @_rechecks(scenario_body=True)
    async def scenario_toml(request: Request, scenario: M.Scenario = _SCENARIO_BODY):
        """The scenario (checked first) as a TOML file for ``inslab run``."""
        text = await asyncio.to_thread(S.scenario_toml, await request.json())
        return Response(text, media_type="application/toml",
                        headers={"Content-Disposition": 'attachment; filename="scenario.toml"'})

    @app.post("/api/scenario/parse", response_model=M.ParseResponse, responses=_responses(*_POST))
    async def scenario_parse(req: M.ParseRequest):
        """A scenario TOML file's text to the JSON scenario (checked)."""
        return {"scenario": await asyncio.to_thread(S.scenario_from_toml, req.toml)}

    # -- jobs ------------------------------------------------------------------------------
    @app.post("/api/jobs", response_model=M.JobStatus, responses=_responses(*_RUN))
    @_rechecks(scenario="scenario", sigmas=S.sigmas)
    async def start_job(request: Request, req: M.JobRequest,
                        wait: float = Query(0.0, ge=0.0, le=5.0, description="wait up to this long [s] for the result")):
        """Start a background job; poll ``GET /api/jobs/{id}``."""
        job = _start(jobs, limits, req, await request.json())
        t_end = asyncio.get_running_loop().time() + wait
        while job.state in ("queued", "running") and asyncio.get_running_loop().time() < t_end:
            await asyncio.sleep(0.01)
        return _json(job.status())

    @app.get("/api/jobs/{job_id}", response_model=M.JobStatus, responses=_responses(404, 422))
    async def job_status(job_id: str = Path_(..., max_length=64),
                         wait: float = Query(0.0, ge=0.0, le=5.0, description="wait up to this long [s] for the end")):
        """A job's state and progress (and its result when done)."""
        job = jobs.get(job_id)
        t_end = asyncio.get_running_loop().time() + wait
        while job.state in ("queued", "running") and asyncio.get_running_loop().time() < t_end:
            await asyncio.sleep(0.02)
        return _json(job.status())

    @app.delete("/api/jobs/{job_id}", response_model=M.JobStatus, responses=_responses(404, 422))
    async def job_delete(job_id: str = Path_(..., max_length=64)):
        """Stop a job if it runs and remove it with its files (afterwards: 404); its last status."""
        return _json(jobs.delete(job_id).status(with_result=False))

    @app.get("/api/jobs/{job_id}/files/{name}", responses=_responses(404, 422, ok={
        t: {"schema": {"type": "string", "format": "binary"}} for t in (*FILE_TYPES.values(), "application/octet-stream")}))
    async def job_file(job_id: str = Path_(..., max_length=64), name: str = Path_(..., max_length=255)):
        """A file a job produced (the names are in its status' ``files``)."""
        path = jobs.file(job_id, name)
        disp = "inline" if path.suffix in (".png", ".html") else "attachment"
        return FileResponse(path, media_type=FILE_TYPES.get(path.suffix, "application/octet-stream"),
                            headers={"Content-Disposition": f'{disp}; filename="{path.name}"'})

    describe = app.openapi

    def openapi():  # the generated description, completed once (docs/lab.md, "The JSON API")
        if not getattr(app.state, "openapi_completed", False):
            app.openapi_schema = _complete_openapi(describe())
            app.state.openapi_completed = True
        return app.openapi_schema

    app.openapi = openapi
    return app


#: media types of the files a job may produce (by suffix)
FILE_TYPES = {".pdf": "application/pdf", ".png": "image/png", ".html": "text/html", ".csv": "text/csv",
              ".json": "application/json"}


def _json(doc: Any) -> Response:
    """A JSON response written without pydantic re-validation (columns are long)."""
    return Response(json.dumps(doc, ensure_ascii=False, allow_nan=False, separators=(",", ":")),
                    media_type="application/json")


def _start(jobs: Jobs, limits: Limits, req, raw: dict):
    """Start the job of a validated request ``req`` (its values as sent: ``raw``)."""
    scenario = raw.get("scenario")
    if req.kind == "simulate":
        return jobs.start_compute("simulate", S.simulate, scenario or {}, limits)
    if req.kind == "compare":
        return jobs.start_compute("compare", lambda sc, lim, progress=None: S.compare(sc, lim), scenario or {},
                                  limits)
    if req.kind == "montecarlo":
        return jobs.start_compute("montecarlo", S.montecarlo, scenario or {}, raw["sigmas"], int(req.members),
                                  _whole(raw.get("seed")), limits)
    if scenario is not None:
        S.load(scenario)  # a bad scenario fails here, with the CLI's message
    if req.kind == "study":
        params = {"kind": "study", "study": req.study, "scenario": scenario, "lang": req.lang, "quick": req.quick}
        return jobs.start_process("study", params)
    from inslab.studies import report_studies

    names = report_studies() if req.studies is None else list(dict.fromkeys(req.studies))
    params = {"kind": "report", "studies": names, "scenario": scenario, "lang": req.lang, "quick": req.quick}
    return jobs.start_process("report", params, expected=names)


def _meta(limits: Limits, lang: str) -> dict:
    from inslab.alignment.modes import MODELS as ALIGN_MODELS, MODES as ALIGN_MODES
    from inslab.config import (COMPUTER_EARTHS, EARTH_MODELS, INVERSE_RADII, MOTION_KINDS, PLATFORM_MODELS,
                               integrator_names, system_names)
    from inslab.errormodel.covariance import COLUMNS as COV_COLUMNS
    from inslab.errors import FACTOR_TITLES_RU, FACTORS
    from inslab.lab.tasks import manual_factors
    from inslab.simulation import COLUMNS, ERROR_COLUMNS, METHOD_COLUMNS
    from inslab.studies import STUDIES
    from inslab.studies.requirements import SPEC_802M

    return {
        "version": __version__, "default_lang": lang,
        "factors": [{"key": f.key, "size": f.size, "dimension": f.dimension, "unit": f.display_unit,
                     "si_unit": f.si_unit, "number": f.manual_number, "title": f.title,
                     "title_ru": FACTOR_TITLES_RU.get(f.key, f.title)} for f in FACTORS.values()],
        "default_scenario": S.default_raw(),
        "choices": {"motion.kind": list(MOTION_KINDS), "earth.model": list(EARTH_MODELS),
                    "run.integrator": list(integrator_names()), "model.earth": list(COMPUTER_EARTHS),
                    "model.inverse_radii": list(INVERSE_RADII), "model.coriolis": [True, False, "transport_only"],
                    "model.platform": list(PLATFORM_MODELS), "system.kind": list(system_names()),
                    "alignment.mode": list(ALIGN_MODES), "alignment.model": list(ALIGN_MODELS)},
        "columns": list(COLUMNS), "error_columns": list(ERROR_COLUMNS), "method_columns": list(METHOD_COLUMNS),
        "spec": {"name": SPEC_802M.name, "duration_s": SPEC_802M.duration,
                 "figures": [{"key": f.key, "title_en": f.title_en, "title_ru": f.title_ru} for f in SPEC_802M.figures]},
        "studies": [{"name": st.name, "task": list(st.task), "title_en": st.title_en, "title_ru": st.title_ru}
                    for st in STUDIES.values()],
        "manual_factors": manual_factors(),
        "noise": S.noise_meta(),
        "covariance_columns": list(COV_COLUMNS),
        "limits": vars(limits),
    }


def _warm(compute: Compute):
    """A 10-step run through the pool: loads the numba cache, learns the threading layer."""
    try:
        compute.admit()
        try:
            compute.submit(S.simulate, {"run": {"duration": "1 s", "step": "0.1 s", "output_interval": "0.1 s"}}).result()
            # the parked covariance (SciPy's expm: imports only; quick)
            compute.submit(S.covariance, {"run": {"duration": "20 s", "step": "0.1 s", "output_interval": "10 s"},
                                          "noise": {"gyro_arw": "0.002 deg/h**0.5"}}).result()
        finally:
            compute.release()
    except Exception:  # pragma: no cover - the warm-up is an optimisation only
        log.exception("warm-up run failed")
    try:
        # the moving covariance kernel: outside the pool (no parallel region, so it may run beside
        # the users' runs), so that loading or compiling it does not hold them up
        S.warm_covariance_kernel()
    except Exception:  # pragma: no cover
        log.exception("warm-up of the covariance kernel failed")
    try:
        from inslab.lab.aided import warm_aided_kernels  # the Aided tab's filter (issue 23): it runs a direct run too

        compute.admit()
        try:
            compute.submit(warm_aided_kernels).result()
        finally:
            compute.release()
    except Exception:  # pragma: no cover
        log.exception("warm-up of the aided filter's kernels failed")


def resolve_access(host: str, token: str | None) -> tuple[str | None, bool]:
    """(token to require, whether it was generated) for a bind address.

    A loopback ``host`` needs no token (one given is still required); any other address
    requires one: the given ``token``, or a new random one.
    """
    import ipaddress

    if token is not None and not token.strip():
        raise ValueError("--token: expected a non-empty token")
    try:
        loopback = host == "localhost" or ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        loopback = False
    if loopback or token is not None:
        return token, False
    return secrets.token_urlsafe(18), True


def serve(host: str = "127.0.0.1", port: int = 8050, *, token: str | None = None, lang: str = "en",
          open_browser: bool = True, limits: Limits = DEFAULT_LIMITS, echo=print) -> None:
    """Run the lab with uvicorn until interrupted (``inslab lab``)."""
    import uvicorn

    token, generated = resolve_access(host, token)
    app = create_app(limits=limits, token=token, lang=lang,
                     allowed_hosts=None if token is None else ())
    shown = "127.0.0.1" if host in ("0.0.0.0", "::") else host
    shown = f"[{shown}]" if ":" in shown and not shown.startswith("[") else shown
    url = f"http://{shown}:{port}/?lang={lang}" + (f"&token={token}" if token else "")
    if generated:
        echo(f"access token (required for every request): {token}")
    echo(f"inslab lab: {url}  (Ctrl+C stops it)")
    if open_browser:
        import webbrowser

        threading.Timer(1.0, webbrowser.open, args=(url,)).start()
    uvicorn.run(app, host=host, port=port, log_level="warning")
