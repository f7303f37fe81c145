"""The lab's HTTP contract, beside the routes of :mod:`inslab.lab.app`: the answers each
operation documents (and the completion of the OpenAPI description for routers added later),
error bodies, ``Allow`` of a 405, the body bound (413), and how a request the schema refuses
gets the CLI's message (the loader's own readers run on the refused part)."""
from __future__ import annotations

import json

from fastapi import Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse

from inslab.lab import models as M
from inslab.lab import service as S


#: every answer an operation may give besides 200 (the error body is ErrorResponse)
_ANSWERS = {
    401: "no or a wrong access token (a server started with a token)",
    403: "a foreign Host header (a server without a token answers loopback names only)",
    404: "no such job, job file or task",
    413: "request body larger than the server's bound (Limits.max_body_bytes)",
    415: "a POST body that is not application/json",
    422: "bad input (the CLI's message, naming the key) or a run above the lab's bounds",
    429: "busy: too many runs at once, or a study/report process already running (Retry-After: seconds)",
}


def _responses(*codes: int, ok: dict | None = None) -> dict:
    """The ``responses`` of an operation: 401, 403 always, ``codes`` besides; ``ok`` the 200's
    content types when it is not JSON."""
    out: dict = {}
    if ok is not None:
        out[200] = {"content": ok}
    for code in (401, 403, *codes):
        out[code] = {"model": M.ErrorResponse, "description": _ANSWERS[code]}
        if code == 429:
            out[code]["headers"] = {"Retry-After": {"description": "seconds to wait before trying again",
                                                    "schema": {"type": "integer", "minimum": 1}}}
    return out


def _complete_openapi(doc: dict) -> dict:
    """Document on every ``/api`` operation of the description (routers included later too) the
    answers the app's middleware and handlers give: 401 and 403 always, 413 and 415 for a POST,
    422 (bad input) wherever there is a parameter or a body (405 is the router's, with Allow);
    every error answer as JSON with the ErrorResponse schema, as the handlers write it."""
    ref = {"application/json": {"schema": {"$ref": "#/components/schemas/ErrorResponse"}}}
    for path, ops in doc.get("paths", {}).items():
        if not path.startswith("/api"):
            continue
        for method, op in ops.items():
            codes = [401, 403]
            if method == "post":
                codes += [413, 415, 422]
            elif op.get("parameters") or op.get("requestBody"):
                codes.append(422)
            responses = op.setdefault("responses", {})
            for code in codes:
                responses.setdefault(str(code), {"description": _ANSWERS[code]})
            for code, resp in responses.items():
                if code[0] in "45":
                    resp["content"] = ref
    return doc


_POST = (413, 415, 422)          # any POST with a body
_RUN = (*_POST, 429)             # a POST that runs on the compute pool
def _err(status: int, message: str, key: str | None = None, headers: dict | None = None) -> JSONResponse:
    body = {"error": message.encode("utf-8", "backslashreplace").decode("utf-8")}  # a lone surrogate sent back
    if key is not None:
        body["key"] = key
    return JSONResponse(body, status_code=status, headers=headers)


def _validation_message(exc: RequestValidationError) -> str:
    """One line for a request FastAPI could not parse (bad JSON, a wrong type)."""
    err = exc.errors()[0]
    loc = [p for p in err.get("loc", ()) if p != "body"]
    kind = err.get("type", "")
    where = ".".join(str(p) for p in loc) if loc else "request body"
    if kind == "json_invalid":
        ctx = err.get("ctx", {}).get("error", "")
        return f"invalid JSON in the request body{': ' + str(ctx) if ctx else ''}"
    if kind == "missing":
        return f"missing {where}" if loc else "missing request body: expected a JSON object"
    if kind == "dict_type":
        return f"{where}: expected a JSON object, got {S._json_type(err.get('input'))}"
    if kind == "extra_forbidden":
        return f"unknown key {where!r}"
    value = err.get("input")
    shown = json.dumps(value, ensure_ascii=False, default=str)[:200]
    return f"{where} = {shown}: {err.get('msg', 'invalid value')}"


class BodyLimit:
    """ASGI middleware: read at most ``limit`` bytes of a request body, else answer 413."""

    def __init__(self, app, limit: int):
        self.app = app
        self.limit = limit

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        headers = dict(scope.get("headers") or [])
        length = headers.get(b"content-length")
        too_big = False
        if length is not None:
            try:
                too_big = int(length) > self.limit
            except ValueError:
                too_big = True
        chunks, size = [], 0
        if not too_big:
            more = True
            while more:
                msg = await receive()
                if msg["type"] == "http.disconnect":
                    return
                body = msg.get("body", b"")
                size += len(body)
                if size > self.limit:
                    too_big = True
                    break
                chunks.append(body)
                more = msg.get("more_body", False)
        if too_big:
            resp = _err(413, f"request body larger than the lab's bound of {self.limit} bytes")
            return await resp(scope, receive, send)
        data = b"".join(chunks)
        sent = False

        async def replay():
            nonlocal sent
            if not sent:
                sent = True
                return {"type": "http.request", "body": data, "more_body": False}
            return await receive()

        return await self.app(scope, replay, send)


def _allowed_methods(app, scope) -> str:
    """The methods every route of the request's path answers (``Allow`` of a 405, RFC 9110)."""
    from starlette.routing import Match

    methods = set()
    for r in app.router.routes:  # the path with each method (an included router's routes too)
        for m in ("GET", "POST", "PUT", "PATCH", "DELETE"):
            if m not in methods and r.matches({**scope, "method": m})[0] == Match.FULL:
                methods.add(m)
    if "GET" in methods:
        methods.add("HEAD")
    order = ("GET", "HEAD", "POST", "PUT", "PATCH", "DELETE")
    return ", ".join(m for m in order if m in methods)


def _is_post_route(app, scope) -> bool:
    """True when the request's path is one of the app's POST operations."""
    from starlette.routing import Match

    return any(r.matches(scope)[0] == Match.FULL for r in app.router.routes)


#: query parameters whose refusal the service words itself (``inslab align --mode``'s message, ...)
_QUERY_READERS = {"mode": lambda v: S._with_mode({}, str(v)), "kind": lambda v: S.compare_kind(str(v))}


def _whole(x):
    """A whole number of a request as sent (5, 5.0 or a big integer) as an int; None stays None."""
    return None if x is None else int(x)


def _rechecks(scenario_body: bool = False, **parts):
    """Mark an operation with how its body's parts are read by the CLI's own readers: the whole
    body is a scenario (``scenario_body``), or ``part=reader`` (``"scenario"``: a scenario).
    :func:`_recheck` uses it to answer a request the schema refuses with the CLI's message."""
    def mark(fn):
        fn._inslab_rechecks = {"": S.load} if scenario_body else {
            k: (S.load if v == "scenario" else v) for k, v in parts.items()}
        return fn
    return mark


def _recheck(request: Request, exc: RequestValidationError):
    """The :class:`LabError` (the CLI's message and key) that the CLI's reader gives for the body
    part the schema refused, or None (then the schema's own message is used)."""
    for err in exc.errors():  # a query value: the message the service itself gives for it
        loc = err.get("loc", ())
        if len(loc) == 2 and loc[0] == "query" and loc[1] in _QUERY_READERS:
            try:
                _QUERY_READERS[loc[1]](err.get("input"))
            except S.LabError as lab:
                return lab
            except Exception:  # noqa: BLE001
                pass
    route = request.scope.get("route")
    readers = getattr(getattr(route, "endpoint", None), "_inslab_rechecks", None)
    body = getattr(exc, "body", None)
    if not readers or not isinstance(body, dict):
        return None
    loc = next((e.get("loc", ()) for e in exc.errors() if e.get("loc", ("",))[0] == "body"), None)
    if loc is None:
        return None
    loc = tuple(loc)
    if len(loc) > 2 and body.get("kind") == loc[1]:  # a tagged union (jobs): the tag comes first
        loc = loc[:1] + loc[2:]
    part = "" if "" in readers else (str(loc[1]) if len(loc) > 1 else None)
    if part not in readers:
        return None
    value = body if part == "" else body.get(part)
    if value is None:
        return None
    try:
        readers[part](value)
    except S.LabError as err:
        return err
    except Exception:  # noqa: BLE001 - the reader failed otherwise: the schema's message
        return None
    return None


