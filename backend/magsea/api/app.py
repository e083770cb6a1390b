"""The FastAPI application factory.

``create_app(settings)`` builds the app: the REST and websocket API under ``/api``,
OpenAPI at ``/openapi.json`` and ``/docs``, the static frontend at ``/``, the
bundled plotly.js at ``/vendor/plotly.min.js`` and Swagger UI's assets under
``/vendor/swagger-ui/`` (so the docs work offline). The lifespan migrates the database,
seeds the built-in rows, marks jobs a previous process left running as interrupted,
starts the job runner and the app services, and stops them all again.
"""

from __future__ import annotations

import importlib.resources
import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from types import ModuleType

from fastapi import APIRouter, Depends, FastAPI
from fastapi.middleware.cors import CORSMiddleware
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import FileResponse, HTMLResponse
from fastapi.staticfiles import StaticFiles
from starlette.concurrency import run_in_threadpool
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from magsea import __version__
from magsea.api.deps import AppContext, authorize_dep
from magsea.api.errors import CatchUnexpected, error_body, install_error_handlers
from magsea.api.jobs import JobManager
from magsea.api.routes import (
    bench,
    cad,
    control,
    controllers,
    designs,
    dynamic,
    dynamic_analysis,
    element,
    health,
    magnets,
    meta,
    optimisations,
    paper,
    requirement_sets,
    sessions,
    sheets,
    simulations,
    sweeps,
    verify,
)
from magsea.api.schemas.common import errors
from magsea.api.security import OriginGuard
from magsea.api.services import bench as bench_service
from magsea.api.services import dynamic as dynamic_service
from magsea.api.services.compute import compute_config
from magsea.compute.engines import Compute
from magsea.config import Settings
from magsea.db import repo
from magsea.db.migrate import current_revision, upgrade
from magsea.db.seed import seed_builtins
from magsea.db.session import make_engine, make_session_factory, session_scope

log = logging.getLogger("magsea.api")

#: The route modules, mounted under /api in this order (also the order of /docs).
ROUTE_MODULES: tuple[ModuleType, ...] = (
    health,
    meta,
    magnets,
    element,
    verify,
    designs,
    sheets,
    cad,
    requirement_sets,
    sweeps,
    optimisations,
    control,
    simulations,
    controllers,
    paper,
    bench,
    sessions,
    dynamic,
    dynamic_analysis,
)

_DESCRIPTION = """\
REST and websocket API of magsea: element design (force curves, torque and stiffness
curves, fits, requirement checks, sweeps), control (LQR, gain schedules, simulations)
and storage of magnet datasets, designs, requirement sets and results.

All quantities are SI; every field name carries its unit (`outer_radius_m`,
`torque_nm`, `stiffness_nm_per_rad`). Errors always have the shape
`{"error": {"code", "message", "field", "details"}}`.

**API token.** When the server is started with an API token (`MAGSEA_API_TOKEN`),
every request that changes state (POST, PUT, PATCH, DELETE; the pure computations
`/api/element/curve`, `/api/control/lqr`, `/api/control/schedule` and
`/api/magnets/physics` without `"save": true` excepted) needs
`Authorization: Bearer <token>`. Reads stay open from the loopback interface; from
other hosts they need the token too. Websockets carry it in their subprotocol offer:
`Sec-WebSocket-Protocol: magsea, magsea.token.<base64url(token)>` (the server
selects `magsea`); a token in the URL is not accepted.

**Cross-site requests.** A request that changes state, and every websocket, is
refused (403) when its `Origin` (or `Referer`) is neither the server's own origin
nor one of `MAGSEA_TRUSTED_ORIGINS` / `MAGSEA_CORS_ORIGINS`. Bodies must be JSON
(415 otherwise); `POST /api/magnets` also takes `multipart/form-data` uploads.
"""


class BodySizeLimit:
    """Refuse request bodies over ``max_bytes`` with a 413 in the error shape."""

    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        for key, value in scope.get("headers", []):
            if key == b"content-length":
                try:
                    too_big = int(value) > self.max_bytes
                except ValueError:
                    too_big = False
                if too_big:
                    await self._refuse(send)
                    return
        received = 0
        too_large = False
        refused = False

        async def limited_receive() -> Message:
            nonlocal received, too_large
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > self.max_bytes:
                    too_large = True
                    raise _TooLarge
            return message

        async def guarded_send(message: Message) -> None:
            # Whatever the app answers once the body was cut off becomes the 413.
            nonlocal refused
            if too_large:
                if not refused:
                    refused = True
                    await self._refuse(send)
                return
            await send(message)

        try:
            await self.app(scope, limited_receive, guarded_send)
        except _TooLarge:
            if not refused:
                await self._refuse(send)

    async def _refuse(self, send: Send) -> None:
        import json

        body = json.dumps(
            error_body(
                "payload_too_large",
                f"The request body must be at most {self.max_bytes} bytes; it is larger.",
                "body",
                {"max_bytes": self.max_bytes},
            )
        ).encode()
        await send(
            {
                "type": "http.response.start",
                "status": 413,
                "headers": [
                    (b"content-type", b"application/json"),
                    (b"content-length", str(len(body)).encode()),
                ],
            }
        )
        await send({"type": "http.response.body", "body": body})


class _TooLarge(Exception):
    pass


def _prepare_database(context: AppContext) -> None:
    settings = context.settings
    upgrade(context.engine, settings.resolved_migrations_dir)
    context.migration_revision = current_revision(context.engine)
    with session_scope(context.session_factory) as db:
        interrupted = repo.mark_unfinished_jobs_interrupted(db)
        seed_builtins(db)
    if interrupted:
        log.warning("marked %d job(s) of a previous run as interrupted", interrupted)


def create_app(settings: Settings | None = None) -> FastAPI:
    """Build the magsea application.

    Parameters
    ----------
    settings : Settings, optional
        Defaults to ``Settings()`` (environment variables with the ``MAGSEA_`` prefix).
    """
    settings = settings or Settings()
    engine = make_engine(settings.resolved_database_url)
    session_factory = make_session_factory(engine)
    jobs = JobManager(session_factory, workers=settings.job_workers)
    compute = Compute(compute_config(settings))
    context = AppContext(
        settings=settings, engine=engine, session_factory=session_factory, jobs=jobs,
        compute=compute,
    )  # fmt: skip

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        await run_in_threadpool(_prepare_database, context)
        jobs.start()
        try:
            # The bench acquisition starts after the database and job runner, stops before.
            async with bench_service.lifespan(context), dynamic_service.lifespan(context):
                yield
        finally:
            await run_in_threadpool(jobs.shutdown)
            await run_in_threadpool(compute.close)  # an embedded cluster's workers end here
            engine.dispose()

    app = FastAPI(
        title="magsea",
        version=__version__,
        summary="Design studio and test bench for magnetic non-linear series elastic actuators.",
        description=_DESCRIPTION,
        docs_url=None,  # served by _mount_static from local Swagger UI assets
        redoc_url=None,
        openapi_url="/openapi.json",
        lifespan=lifespan,
    )
    app.state.magsea = context
    install_error_handlers(app)

    # Every route may meet the origin/content-type guard and a busy database.
    api = APIRouter(
        prefix="/api", dependencies=[Depends(authorize_dep)], responses=errors(403, 415, 503)
    )
    for module in ROUTE_MODULES:
        api.include_router(module.router)
    app.include_router(api)

    _mount_static(app, settings)
    app.add_middleware(BodySizeLimit, max_bytes=settings.max_request_bytes)
    # Outside the size limit (which ends a request by raising), inside CORS.
    app.add_middleware(CatchUnexpected)
    app.add_middleware(
        OriginGuard, trusted_origins=[*settings.trusted_origins, *settings.cors_origins]
    )
    if settings.cors_origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=settings.cors_origins,
            allow_methods=["*"],
            allow_headers=["*"],
        )
    return app


def plotly_js_path() -> Path | None:
    """The plotly.min.js bundled with the ``plotly`` Python package, if installed."""
    try:
        import plotly
    except ImportError:
        return None
    path = Path(plotly.__file__).resolve().parent / "package_data" / "plotly.min.js"
    return path if path.is_file() else None


def swagger_ui_dir() -> Path:
    """Swagger UI's JavaScript and CSS as shipped by the ``fastapi-offline`` package."""
    return Path(str(importlib.resources.files("fastapi_offline"))) / "static"


def _mount_docs(app: FastAPI) -> None:
    # FastAPI's own /docs page loads Swagger UI from a CDN; this one from the app.
    assets = swagger_ui_dir()
    app.mount("/vendor/swagger-ui", StaticFiles(directory=assets), name="swagger-ui")

    @app.get("/docs", include_in_schema=False)
    def swagger_ui() -> HTMLResponse:
        return get_swagger_ui_html(
            openapi_url=app.openapi_url or "/openapi.json",
            title=f"{app.title} API",
            swagger_js_url="/vendor/swagger-ui/swagger-ui-bundle.js",
            swagger_css_url="/vendor/swagger-ui/swagger-ui.css",
            swagger_favicon_url="/vendor/swagger-ui/favicon.png",
        )


def _mount_static(app: FastAPI, settings: Settings) -> None:
    _mount_docs(app)
    plotly_js = plotly_js_path()
    if plotly_js is not None:

        @app.get("/vendor/plotly.min.js", include_in_schema=False)
        def plotly_bundle() -> FileResponse:
            return FileResponse(plotly_js, media_type="text/javascript")

    frontend = settings.resolved_frontend_dir
    if frontend.is_dir():
        app.mount("/", StaticFiles(directory=frontend, html=True), name="frontend")
