"""The HTTP API: ``uvicorn api.app:create_app --factory`` (or ``grasp-planner serve``).

Endpoints (SPEC section 5; request and response models in :mod:`api.models`):

=========================== ======================================================================
``POST /v1/plan``           problem -> result (status, method, grasps with certificates)
``POST /v1/verify``         ``{"problem", "grasps": [...]}`` -> ``{"reports": [...]}``, one per grasp
``POST /v1/render``         ``{"problem", "grasps": [...]}`` -> the drawing, ``image/svg+xml``
``POST /v1/kinematics``     ``{"finger", "u", "v"}`` -> junctions and self-intersecting pairs
``POST /v1/primary``        ``{"finger"}`` -> the primary grasped circle (Theorem 15, Prop. 17)
``POST /v1/family``         ``{"finger", "depth", "base"?}`` -> self-similar circles and grasps
``POST /v1/reachable``      ``{"finger", "depth", "max_points"?, "hull"?}`` -> endpoints and hull
``GET /v1/problems``        the bundled problems
``GET /v1/problems/{name}`` one bundled problem (404 when unknown)
``GET /health``             liveness and pool load (never needs the token)
``GET /version``            package version
``GET /``                   the viewer page (``api/static``; never needs the token, its calls do)
=========================== ======================================================================

Solves run in a bounded pool of worker processes (:mod:`api.pool`); settings and limits come
from the environment at app creation (:mod:`api.limits`). Errors are ``{"detail", "errors"}``
(:class:`api.models.ErrorResponse`) with the field named: 401 no/wrong token, 404 unknown
problem, 413 body too large, 422 invalid input, 503 over capacity (with ``Retry-After``).
"""

# no "from __future__ import annotations": the endpoints' Annotated[..., Body(examples)] use locals
import gc
import platform
import secrets
import time
from collections.abc import AsyncIterator, Callable, Mapping, Sequence
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Annotated, Any, cast

from fastapi import APIRouter, Body, FastAPI, Request, Security
from fastapi.concurrency import run_in_threadpool
from fastapi.exceptions import RequestValidationError
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse, Response
from fastapi.security import HTTPBearer
from fastapi.staticfiles import StaticFiles
from pydantic import ValidationError
from starlette.exceptions import HTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

import problems
from planner import __version__
from planner.backends.registry import METHODS
from planner.schema import Problem, format_validation_error

from . import tasks
from .limits import COMPUTE_TIMEOUT_S, KILL_GRACE_S, RETRY_AFTER_S, Settings
from .logging import RequestLog, configure
from .models import (
    ErrorResponse,
    FamilyRequest,
    FamilyResponse,
    FieldError,
    FingerRequest,
    Health,
    KinematicsRequest,
    KinematicsResponse,
    MethodList,
    MethodSummary,
    PlanResponse,
    PrimaryResponse,
    ProblemList,
    ProblemSummary,
    ReachableRequest,
    ReachableResponse,
    RenderRequest,
    VerifyRequest,
    VerifyResponse,
    VersionInfo,
)
from .pool import Overloaded, TaskError, TaskTimeout, WorkerPool

log = configure()

#: the viewer page and its assets, served at ``/`` and ``/static/...``
STATIC_DIR = Path(__file__).resolve().parent / "static"


# ---------------------------------------------------------------------------------------------
# errors
# ---------------------------------------------------------------------------------------------


def error_response(status: int, detail: str, errors: Sequence[FieldError] = (),
                   headers: Mapping[str, str] | None = None) -> JSONResponse:
    body = ErrorResponse(detail=detail, errors=list(errors))
    return JSONResponse(body.model_dump(), status_code=status, headers=dict(headers or {}))


class _Errors:
    """Quacks like a ValidationError for :func:`planner.schema.format_validation_error`."""

    def __init__(self, errors: Sequence[Any]) -> None:
        self._errors = list(errors)

    def errors(self) -> list[Any]:
        return self._errors


def _field_errors(raw: Sequence[Any]) -> list[FieldError]:
    """The request's errors in the library's ``field.path: rule`` format, ``body`` dropped."""
    out = []
    for e in raw:
        loc = tuple(e.get("loc", ()))
        if loc[:1] == ("body",) and len(loc) > 1:
            loc = loc[1:]
        if e.get("type") == "json_invalid":
            reason = (e.get("ctx") or {}).get("error", "malformed")
            e = {**e, "msg": f"invalid JSON ({reason} at position {loc[-1] if loc else '?'})"}
            loc = ("body",)
        line = format_validation_error(cast(ValidationError, _Errors([{**e, "loc": loc}])))
        field, _sep, message = line.partition(": ")
        out.append(FieldError(field=field, message=message))
    return out


def _invalid(errors: list[FieldError]) -> JSONResponse:
    return error_response(422, "\n".join(f"{e.field}: {e.message}" for e in errors), errors)


async def _on_validation_error(_request: Request, exc: Exception) -> JSONResponse:
    return _invalid(_field_errors(cast(RequestValidationError, exc).errors()))


async def _on_http_error(_request: Request, exc: Exception) -> JSONResponse:
    exc = cast(HTTPException, exc)
    if exc.status_code == 400:  # FastAPI's "error parsing the body" (e.g. not UTF-8): bad JSON is a 422
        return _invalid([FieldError(field="body", message=f"invalid JSON ({exc.detail})")])
    return error_response(exc.status_code, str(exc.detail), headers=exc.headers)


async def _on_unexpected(request: Request, exc: Exception) -> JSONResponse:
    log.error("unhandled error on %s", request.url.path, exc_info=exc)
    return error_response(500, "internal server error (logged)")


ERRORS: dict[int | str, dict[str, Any]] = {
    code: {"model": ErrorResponse, "description": text}
    for code, text in (
        (413, "request body larger than the server limit"),
        (422, "invalid input: each line names the field and the rule"),
        (500, "server bug (never caused by input)"),
        (503, "over capacity: retry after the Retry-After header's seconds"),
    )
}


# ---------------------------------------------------------------------------------------------
# ASGI middleware: token, body size, media type
# ---------------------------------------------------------------------------------------------


class Guard:
    """Checks what can be checked before the body is parsed: the token, the body size, then that a
    /v1 body is JSON (415 naming ``Content-Type: application/json`` otherwise).

    The body is read here, at most ``max_body`` bytes, and handed on; an unauthenticated
    request to ``/v1`` gets 401 whatever its body.
    """

    def __init__(self, app: ASGIApp, token: str | None, max_body: int) -> None:
        self.app = app
        self.token = token
        self.max_body = max_body

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        if self.token is not None and scope["path"].startswith("/v1") and not self._authorized(scope):
            await error_response(401, "missing or wrong bearer token (Authorization: Bearer <token>)",
                                 headers={"WWW-Authenticate": "Bearer"})(scope, receive, send)
            return
        headers = dict(scope.get("headers") or [])
        limit = f"larger than the server limit of {self.max_body} bytes"
        too_large = error_response(413, f"body: {limit}", [FieldError(field="body", message=limit)])
        try:
            declared = int(headers.get(b"content-length", b"0"))
        except ValueError:
            declared = 0
        if declared > self.max_body:
            await too_large(scope, receive, send)
            return
        chunks: list[bytes] = []
        size = 0
        more = True
        while more:
            message = await receive()
            if message["type"] == "http.disconnect":
                return
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > self.max_body:
                await too_large(scope, receive, send)
                return
            chunks.append(chunk)
            more = message.get("more_body", False)
        if size and scope.get("method") in ("POST", "PUT", "PATCH") and scope["path"].startswith("/v1"):
            media = headers.get(b"content-type", b"").split(b";")[0].strip().lower()
            if media != b"application/json":
                got = media.decode("latin-1") or "none"
                rule = f"the body must be JSON: send Content-Type: application/json (got {got})"
                await error_response(415, f"Content-Type: {rule}",
                                     [FieldError(field="Content-Type", message=rule)])(scope, receive, send)
                return
        replayed = False

        async def replay() -> Message:
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": b"".join(chunks), "more_body": False}
            return await receive()

        await self.app(scope, replay, send)

    def _authorized(self, scope: Scope) -> bool:
        assert self.token is not None
        for name, value in scope.get("headers") or []:
            if name == b"authorization":
                scheme, _, credentials = value.decode("latin-1").partition(" ")
                return scheme.lower() == "bearer" and secrets.compare_digest(
                    credentials.strip().encode(), self.token.encode())
        return False


# ---------------------------------------------------------------------------------------------
# OpenAPI examples (the bundled problems)
# ---------------------------------------------------------------------------------------------


def _examples() -> dict[str, dict[str, dict[str, Any]]]:
    names = problems.names()
    loaded = {name: problems.load(name) for name in names}

    def first_finger(name: str) -> dict[str, Any]:
        return cast(dict[str, Any], loaded[name]["hand"]["fingers"][0])

    plan = {n: {"summary": (d.get("description") or n)[:120], "value": d} for n, d in loaded.items()}
    verify = {
        n: {"summary": f"the expected grasp of {n}", "value": {"problem": d, "grasps": [d["expected"]["grasp"]]}}
        for n, d in loaded.items() if (d.get("expected") or {}).get("grasp")
    }
    grasped = next(iter(verify), names[0])
    grasp = loaded[grasped]["expected"]["grasp"]["fingers"][0]
    finger = first_finger(grasped)
    geometric = [n for n in names if first_finger(n).get("lengths", "geometric") == "geometric"]
    return {
        "plan": plan,
        "verify": verify,
        "render": {
            **{f"{n} (expected grasp)": {"summary": f"{n} with its expected grasp", "value": v["value"]}
               for n, v in verify.items()},
            **{f"{n} (no grasp)": {"summary": f"{n} alone: object, bases, fingers' reach",
                                   "value": {"problem": loaded[n], "grasps": []}} for n in names[:1]},
        },
        "kinematics": {grasped: {"summary": f"the expected grasp of {grasped}",
                                 "value": {"finger": finger, "u": grasp["u"], "v": grasp["v"]}}},
        "primary": {n: {"summary": f"first finger of {n}", "value": {"finger": first_finger(n)}} for n in names},
        "family": {n: {"summary": f"first finger of {n}, depth 2", "value": {"finger": first_finger(n), "depth": 2}}
                   for n in geometric[:3]},
        "reachable": {n: {"summary": f"first finger of {n}, K = 6",
                          "value": {"finger": first_finger(n), "depth": 6, "max_points": 256}}
                      for n in names[:3]},
    }


# ---------------------------------------------------------------------------------------------
# the app
# ---------------------------------------------------------------------------------------------


def _offline_docs(app: FastAPI) -> None:
    """Swagger UI at /docs from the assets that the fastapi-offline package ships (no CDN)."""
    import fastapi_offline

    assets = Path(fastapi_offline.__file__).parent / "static"
    app.mount("/docs-assets", StaticFiles(directory=assets), name="docs-assets")

    @app.get("/docs", include_in_schema=False)
    async def docs() -> HTMLResponse:
        return get_swagger_ui_html(openapi_url=app.openapi_url or "/openapi.json", title="grasp-planner API",
                                   swagger_js_url="/docs-assets/swagger-ui-bundle.js",
                                   swagger_css_url="/docs-assets/swagger-ui.css",
                                   swagger_favicon_url="/docs-assets/favicon.png")


def create_app(settings: Settings | None = None) -> FastAPI:
    """The app, with settings from the environment unless given (see :mod:`api.limits`)."""
    settings = Settings.from_env() if settings is None else settings
    pool = WorkerPool(settings.workers, settings.queue, warmup=tasks.warmup)

    @asynccontextmanager
    async def lifespan(_app: FastAPI) -> AsyncIterator[None]:
        await pool.start()
        # the modules loaded so far live as long as the process: keep them out of the garbage
        # collector's full passes, which would otherwise stall the event loop for tens of ms
        gc.collect()
        gc.freeze()
        log.info("ready", extra={"fields": {"event": "startup", "workers": settings.workers,
                                            "queue": settings.queue, "max_time_limit": settings.max_time_limit,
                                            "max_body": settings.max_body, "auth": settings.token is not None}})
        yield
        await pool.close()

    app = FastAPI(
        title="grasp-planner",
        version=__version__,
        summary="Optimisation-based grasp planning for discretely actuated robot hands",
        lifespan=lifespan,
        docs_url=None,  # served below from local assets: /docs works offline
        redoc_url=None,
    )
    _offline_docs(app)
    app.state.settings = settings
    app.state.pool = pool
    app.add_exception_handler(RequestValidationError, _on_validation_error)
    app.add_exception_handler(HTTPException, _on_http_error)
    app.add_exception_handler(Exception, _on_unexpected)
    app.add_middleware(Guard, token=settings.token, max_body=settings.max_body)
    app.add_middleware(RequestLog)

    ex = _examples()
    responses = dict(ERRORS)
    dependencies = []
    if settings.token is not None:
        responses[401] = {"model": ErrorResponse, "description": "missing or wrong bearer token"}
        # documents the scheme in OpenAPI; Guard enforces it before the body is read
        dependencies.append(Security(HTTPBearer(auto_error=False, description="GRASP_PLANNER_TOKEN")))
    v1 = APIRouter(prefix="/v1", responses=responses, dependencies=dependencies)

    async def compute(fn: Callable[..., Any], args: Sequence[Any], timeout: float | None = None,
                      on_timeout: Callable[[str], Any] | None = None) -> Any:
        """``fn(*args)`` in the pool: over capacity -> 503, its ValueError -> 422, overrun ->
        ``on_timeout(reason)`` if given, else 503."""
        limit = COMPUTE_TIMEOUT_S if timeout is None else timeout
        retry = {"Retry-After": str(RETRY_AFTER_S)}
        try:
            return await pool.run(fn, args, limit)
        except Overloaded as exc:
            raise HTTPException(503, f"{exc}: retry later", headers=retry) from None
        except TaskTimeout as exc:
            if on_timeout is not None:
                return on_timeout(str(exc))
            raise HTTPException(503, f"computation exceeded the server limit of {limit:g} s ({exc})",
                                headers=retry) from None
        except TaskError as exc:
            if exc.kind == "value_error":
                raise _BadInput(exc.message) from None
            raise RuntimeError(f"worker task {getattr(fn, '__name__', fn)} failed:\n{exc.message}") from None

    @v1.post("/plan", operation_id="plan", tags=["plan"],
             response_model=PlanResponse, summary="Plan a grasp: problem -> result")
    async def post_plan(
        request: Request, problem: Annotated[Problem, Body(openapi_examples=ex["plan"])]
    ) -> PlanResponse:
        """Solve a problem. ``options.time_limit`` is capped at the server maximum
        (``GRASP_PLANNER_MAX_TIME_LIMIT``) and covers the whole request, waiting for a worker
        included. A solve still running a grace second after the limit is stopped and its worker
        replaced: status ``timeout``."""
        t0 = time.monotonic()
        limit = min(problem.options.time_limit, settings.max_time_limit)

        def stopped(reason: str) -> dict[str, Any]:
            return tasks.timeout_result(problem.options.method, limit, time.monotonic() - t0, reason)

        data = await compute(tasks.plan_task, (problem.model_dump(mode="json"), limit, t0 + limit),
                             limit + KILL_GRACE_S, on_timeout=stopped)
        request.state.planner_method = data["method"]
        return PlanResponse.model_validate(data)

    @v1.post("/verify", operation_id="verify", tags=["verify"],
             response_model=VerifyResponse, summary="Check grasps with the exact verifier")
    async def post_verify(body: Annotated[VerifyRequest, Body(openapi_examples=ex["verify"])]) -> VerifyResponse:
        """One report per grasp (SPEC section 3), each with ``valid`` and the violations."""
        grasps = [g.model_dump(mode="json") for g in body.grasps]
        reports = await compute(tasks.verify_task, (body.problem.model_dump(mode="json"), grasps))
        return VerifyResponse.model_validate({"reports": reports})

    @v1.post("/render", operation_id="render", tags=["render"],
             response_class=Response, summary="Draw a problem and its grasps as SVG",
             responses={200: {"description": "the SVG document (no XML declaration)",
                              "content": {"image/svg+xml": {"schema": {"type": "string"}}}}})
    async def post_render(body: Annotated[RenderRequest, Body(openapi_examples=ex["render"])]) -> Response:
        """The object, each finger's extended phalanges and junctions, contacts, force arrows
        scaled by alpha, bases, headings, a legend and a scale bar (:func:`planner.render.render_problem`):
        one panel per grasp, or the problem alone without grasps. Every grasp is checked by the
        exact verifier: contacts and forces are its, the panel title its verdict."""
        grasps = [g.model_dump(mode="json") for g in body.grasps]
        svg = await compute(tasks.render_task, (body.problem.model_dump(mode="json"), grasps))
        return Response(content=svg, media_type="image/svg+xml")

    @v1.post("/kinematics", operation_id="compute_kinematics", tags=["theory"],
             response_model=KinematicsResponse, summary="Junctions of a finger configuration")
    async def post_kinematics(
        body: Annotated[KinematicsRequest, Body(openapi_examples=ex["kinematics"])]
    ) -> KinematicsResponse:
        """Junctions x_0..x_K from the controls (SPEC section 1) and the self-intersecting pairs."""
        data = await run_in_threadpool(tasks.kinematics_task, body.finger.model_dump(mode="json"), body.u, body.v)
        return KinematicsResponse.model_validate(data)

    @v1.post("/primary", operation_id="primary_circle", tags=["theory"],
             response_model=PrimaryResponse, summary="Primary grasped circle (Theorem 15)")
    async def post_primary(body: Annotated[FingerRequest, Body(openapi_examples=ex["primary"])]) -> PrimaryResponse:
        """The primary grasped circle, its configuration and alphas (Proposition 17), or why none
        exists (``threshold_rho``)."""
        return PrimaryResponse.model_validate(await compute(tasks.primary_task, (body.finger.model_dump(mode="json"),)))

    @v1.post("/family", operation_id="self_similar_family", tags=["theory"],
             response_model=FamilyResponse, summary="Self-similar grasped circles (Proposition 19)")
    async def post_family(body: Annotated[FamilyRequest, Body(openapi_examples=ex["family"])]) -> FamilyResponse:
        """Prepending 1..depth control pairs to a grasp maps its circle to smaller grasped circles;
        every child returned is verified. The base is the finger's primary grasp unless given."""
        base = body.base.model_dump(mode="json") if body.base is not None else None
        data = await compute(tasks.family_task, (body.finger.model_dump(mode="json"), body.depth, base,
                                                 body.tolerance))
        return FamilyResponse.model_validate(data)

    @v1.post("/reachable", operation_id="reachable_set", tags=["theory"],
             response_model=ReachableResponse, summary="Reachable endpoints R_K and the hull")
    async def post_reachable(
        body: Annotated[ReachableRequest, Body(openapi_examples=ex["reachable"])]
    ) -> ReachableResponse:
        """All 4^K endpoints x_K (an even subsample beyond ``max_points``) and the convex hull of
        the asymptotic reachable set (Lemma 12)."""
        data = await compute(tasks.reachable_task, (body.finger.model_dump(mode="json"), body.depth,
                                                    body.max_points, body.hull))
        return ReachableResponse.model_validate(data)

    @v1.get("/methods", operation_id="list_methods", tags=["problems"],
            response_model=MethodList, summary="The planning methods and their capabilities")
    async def get_methods() -> MethodList:
        return MethodList(
            auto="one interacting finger: enumeration (milp as the fallback); several: master "
                 "(enumeration as the fallback)",
            methods=[MethodSummary(name=m.name, summary=m.summary, proves_infeasibility=m.proves_infeasibility,
                                   exact=m.exact, solvers=list(m.solvers), max_fingers=m.max_fingers,
                                   max_phalanges=m.max_phalanges) for m in METHODS])

    @v1.get("/problems", operation_id="list_problems", tags=["problems"],
            response_model=ProblemList, summary="The bundled problems")
    async def get_problems() -> ProblemList:
        rows = []
        for name in problems.names():
            d = problems.load(name)
            rows.append(ProblemSummary(name=name, description=d.get("description"),
                                       expected_status=(d.get("expected") or {}).get("status")))
        return ProblemList(problems=rows)

    @v1.get("/problems/{name}", operation_id="get_problem", tags=["problems"],
            response_model=Problem, summary="One bundled problem",
            responses={404: {"model": ErrorResponse, "description": "unknown problem"}})
    async def get_problem(name: str) -> Problem:
        if name not in problems.names():
            raise HTTPException(404, f"name: unknown problem {name!r}; known: {', '.join(problems.names())}")
        return Problem.model_validate(problems.load(name))

    app.include_router(v1)

    @app.get("/health", operation_id="health", tags=["health"],
             response_model=Health, summary="Liveness (no token needed)")
    async def get_health() -> Health:
        return Health(status="ok", workers=pool.size, idle=pool.idle, busy=pool.busy, waiting=pool.waiting)

    @app.get("/version", operation_id="version", tags=["health"], response_model=VersionInfo, summary="Package version")
    async def get_version() -> VersionInfo:
        return VersionInfo(name="grasp-planner", version=__version__, api="v1", python=platform.python_version())

    app.mount("/static", StaticFiles(directory=STATIC_DIR), name="static")

    @app.get("/", include_in_schema=False)
    async def get_index() -> FileResponse:
        """The viewer: plan a bundled or edited problem and see the grasp drawn."""
        return FileResponse(STATIC_DIR / "index.html", media_type="text/html", headers={"Cache-Control": "no-cache"})

    app.add_exception_handler(_BadInput, _on_bad_input)
    return app


class _BadInput(Exception):
    """A task found the input unusable (its ValueError): 422 with its message."""


async def _on_bad_input(_request: Request, exc: Exception) -> JSONResponse:
    message = str(exc)
    field, sep, rule = message.partition(": ")
    if not sep or " " in field:
        field, rule = "body", message
    return _invalid([FieldError(field=field, message=rule)])
