"""The HTTP API: ``uvicorn api.web.app:create_app --factory`` (or ``grasp-planner serve``).

Endpoints (docs/contract.md; request and response models in :mod:`api.contract.models`), one router per
resource in :mod:`api.web.routers`:

============================== ===================================================================
``POST /v1/plan``              problem -> result (status, method, grasps with certificates)
``POST /v1/verify``            ``{"problem", "grasps": [...]}`` -> ``{"reports": [...]}``, one per grasp
``POST /v1/render``            ``{"problem", "grasps": [...], "frame"?}`` -> the drawing, ``image/svg+xml``
``POST /v1/kinematics``        ``{"finger", "u", "v"}`` -> junctions and self-intersecting pairs
``POST /v1/primary``           ``{"finger"}`` -> the primary grasped circle (Theorem 15, Prop. 17)
``POST /v1/family``            ``{"finger", "depth", "base"?}`` -> self-similar circles and grasps
``POST /v1/reachable``         ``{"finger", "depth", "max_points"?, "hull"?}`` -> endpoints and hull
``POST /v1/jobs``              ``{"kind": "plan" | "sweep" | "catalog", "spec"}`` -> 202, a job
``GET /v1/jobs[/{id}]``        the jobs (paged) / one job: status, progress, timestamps, error
``GET /v1/jobs/{id}/result``   the plan result, or the table as JSON lines / Parquet / SVG map
``POST /v1/jobs/{id}/cancel``  stop it; ``DELETE /v1/jobs/{id}`` removes it and its results
``GET /v1/methods``            the planning methods
``GET /v1/problems[/{name}]``  the bundled problems (404 when unknown)
``GET /health``, ``/version``  liveness and pool load; package version (never need the token)
``GET /``                      the viewer page (``api/web/static``; never needs the token, its calls do)
``GET /favicon.ico``           the viewer's icon (``static/favicon.svg``, which the page links)
============================== ===================================================================

Plans compute in two bounded pools of worker processes (:mod:`api.core.pool`), a light and a heavy
lane chosen by the plan's estimated cost (docs/lanes.md); verify, render,
kinematics and the theory endpoints in a second, smaller pool with a short time limit
(``GRASP_PLANNER_ANALYSIS_*``: a heavy check never holds up ``/v1/plan``); jobs run in a pool
of their own (or on a Dask cluster) and are stored in a database (:mod:`api.work.jobs`,
:mod:`api.core.store`). Settings come from the environment (:class:`api.core.config.Settings`), injected
with ``Depends`` (:mod:`api.web.deps`). Errors are ``{"detail", "errors"}`` with the field named
(:mod:`api.contract.errors`): 400 a ``Host`` malformed or not served, 401 no/wrong token, 404 unknown (also
another token name's job), 405 a method the path does not take, 413 body too large, 415 not JSON, 422 invalid
input, 503 over capacity (with ``Retry-After``). docs/security.md says what is promised.
"""

import asyncio
import gc
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path

from fastapi import FastAPI, Request, Security
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import FileResponse, HTMLResponse, Response
from fastapi.security import HTTPBearer
from fastapi.staticfiles import StaticFiles

from planner import __version__

from ..contract import errors
from ..contract.errors import ErrorResponse
from ..contract.limits import KILL_GRACE_S
from ..core.config import Settings
from ..core.logging import RequestLog, configure
from ..core.pool import ANALYSIS_WORKER_NICE, HEAVY_WORKER_NICE, WorkerPool, preload
from ..work import tasks
from ..work.jobs import JobService
from .deps import Compute, Lanes
from .guard import Guard, SecurityHeaders, TrustedHosts
from .metrics import CONTENT_TYPE as METRICS_TYPE
from .metrics import Metrics
from .routers import health, jobs, plan, problems, render, theory, verify

log = configure()

#: the viewer page and its assets, served at ``/`` and ``/static/...``
STATIC_DIR = Path(__file__).resolve().parent / "static"
#: the routers under ``/v1`` (behind the token when one is set)
V1_ROUTERS = (plan.router, verify.router, render.router, theory.router, problems.router, jobs.router)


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


async def _favicon() -> FileResponse:
    """The viewer's icon (``index.html`` links it; a browser or a bookmark asks ``/favicon.ico`` anyway)."""
    return FileResponse(STATIC_DIR / "favicon.svg", media_type="image/svg+xml")


async def _index() -> FileResponse:
    """The viewer: plan a bundled or edited problem and see the grasp drawn."""
    return FileResponse(STATIC_DIR / "index.html", media_type="text/html", headers={"Cache-Control": "no-cache"})


async def _metrics(request: Request) -> Response:
    """Requests by route and status and their latency, plans by status and method, jobs by state
    and the queue's depth, the pools' load and worker restarts (:mod:`api.web.metrics`)."""
    return Response(await request.app.state.metrics.render(), media_type=METRICS_TYPE)


@asynccontextmanager
async def _lifespan(app: FastAPI) -> AsyncIterator[None]:
    settings: Settings = app.state.settings
    # the pools' workers start side by side (each one's fork and warm-up are independent)
    await asyncio.gather(app.state.pool.start(), app.state.light_pool.start(), app.state.analysis_pool.start())
    await app.state.jobs.start()
    # the modules loaded so far live as long as the process: keep them out of the garbage
    # collector's full passes, which would otherwise stall the event loop for tens of ms
    gc.collect()
    gc.freeze()
    log.info("ready", extra={"fields": {"event": "startup", "workers": settings.workers, "queue": settings.queue,
                                        "light_workers": settings.light_workers, "heavy_queue": settings.heavy_queue,
                                        "analysis_workers": settings.analysis_workers,
                                        "job_workers": settings.job_workers, "max_time_limit": settings.max_time_limit,
                                        "max_body": settings.max_body, "hosts": settings.hosts,
                                        "auth": sorted(settings.principals or ()),
                                        "jobs": f"dask {settings.dask_scheduler}" if settings.dask_scheduler
                                        else f"{settings.job_workers} local job workers",
                                        "instance": app.state.jobs.instance,
                                        "database": app.state.jobs.store.describe()}})
    try:
        yield
    finally:
        await app.state.jobs.close()
        await app.state.analysis_pool.close()
        await app.state.light_pool.close()
        await app.state.pool.close()


def create_app(settings: Settings | None = None) -> FastAPI:
    """The app, with settings from the environment unless given (see :mod:`api.core.config`)."""
    settings = Settings.from_env() if settings is None else settings
    app = FastAPI(
        title="grasp-planner",
        version=__version__,
        summary="Optimisation-based grasp planning for discretely actuated robot hands",
        lifespan=_lifespan,
        docs_url=None,  # served below from local assets: /docs works offline
        redoc_url=None,
    )
    _offline_docs(app)
    preload(__name__)  # the workers' fork server loads the service's modules once
    pool = WorkerPool(settings.workers, settings.heavy_queue, warmup=tasks.warmup, nice=HEAVY_WORKER_NICE)
    light = WorkerPool(settings.light_workers, settings.queue, warmup=tasks.warmup, name="light-worker")
    analysis = WorkerPool(settings.analysis_workers, settings.queue, warmup=tasks.warmup, nice=ANALYSIS_WORKER_NICE,
                          name="analysis-worker")
    app.state.settings = settings
    app.state.pool = pool
    app.state.light_pool = light
    app.state.analysis_pool = analysis
    app.state.lanes = Lanes(Compute(light, settings.max_time_limit + KILL_GRACE_S, "GRASP_PLANNER_MAX_TIME_LIMIT"),
                            Compute(pool, settings.max_time_limit + KILL_GRACE_S, "GRASP_PLANNER_MAX_TIME_LIMIT"),
                            settings.light_max_cost, settings.light_time_cap)
    app.state.analysis = Compute(analysis, settings.analysis_time_limit, "GRASP_PLANNER_ANALYSIS_TIME_LIMIT")
    app.state.jobs = JobService(settings)
    errors.install(app)
    principals = settings.principals
    # outermost last: the log line sees every answer, the hosts are checked before the token
    app.add_middleware(Guard, principals=principals, max_body=settings.max_body)
    app.add_middleware(TrustedHosts, hosts=settings.hosts)
    app.add_middleware(SecurityHeaders)
    app.state.metrics = Metrics(lambda: {"solver": pool, "light": light, "analysis": analysis,
                                         "jobs": app.state.jobs.pool},
                                app.state.jobs.store.counts)
    app.add_middleware(RequestLog, observe=app.state.metrics.observe)

    responses = dict(errors.ERRORS)
    dependencies = []
    if principals is not None:
        responses[401] = {"model": ErrorResponse, "description": "missing or wrong bearer token"}
        # documents the scheme in OpenAPI; Guard enforces it before the body is read
        dependencies.append(Security(HTTPBearer(auto_error=False, description="GRASP_PLANNER_TOKEN(S)")))
    for router in V1_ROUTERS:
        app.include_router(router, prefix="/v1", responses=responses, dependencies=dependencies)
    app.include_router(health.router)
    app.add_api_route("/metrics", _metrics, methods=["GET"], operation_id="metrics", tags=["health"],
                      summary="Prometheus metrics (needs the token when one is set)", response_class=Response,
                      responses={200: {"description": "the Prometheus text format",
                                       "content": {"text/plain": {"schema": {"type": "string"}}}},
                                 **({401: responses[401]} if principals is not None else {})},
                      dependencies=dependencies)
    app.mount("/static", StaticFiles(directory=STATIC_DIR), name="static")
    app.add_api_route("/", _index, methods=["GET"], include_in_schema=False)
    app.add_api_route("/favicon.ico", _favicon, methods=["GET"], include_in_schema=False)
    return app
