"""Request dependencies: settings, a database handle (``db``) per request, the job runner,
and the API-token check.

Token rule (when ``Settings.api_token`` is set): every request that changes state
(POST, PUT, PATCH, DELETE, except the pure computations listed in
:data:`COMPUTE_ONLY_PATHS`) needs ``Authorization: Bearer <token>``; reads need it
only from clients that are not on the loopback interface. Websockets pass the token
in their subprotocol offer (``magsea.token.<base64url>``) since browsers cannot set
headers on them; a token in the URL is not accepted (URLs end up in logs).
"""

from __future__ import annotations

import hmac
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Annotated, Any

from fastapi import Depends, WebSocketException
from sqlalchemy import Engine
from sqlalchemy.orm import Session, sessionmaker
from starlette.requests import HTTPConnection

from magsea.api.errors import UnauthorizedError
from magsea.api.jobs import JobManager
from magsea.api.security import token_from_subprotocols
from magsea.api.services.bench import running_acquisition
from magsea.bench.acquisition import Acquisition
from magsea.compute.engines import Compute
from magsea.config import Settings
from magsea.db.session import session_scope
from magsea.errors import DeviceError

#: POST routes that compute and return a result without storing anything.
COMPUTE_ONLY_PATHS = frozenset(
    {
        "/api/element/curve",
        "/api/control/lqr",
        "/api/control/schedule",
        # Stores only with "save": true, and then checks the token itself.
        "/api/magnets/physics",
    }
)
_SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})
_LOOPBACK = frozenset({"127.0.0.1", "::1", "localhost"})


@dataclass
class AppContext:
    """What the app holds for its lifetime (``app.state.magsea``)."""

    settings: Settings
    engine: Engine
    session_factory: sessionmaker[Session]
    jobs: JobManager
    #: Where sweeps and optimisations run (Settings.engine).
    compute: Compute
    #: Services started in the lifespan (e.g. the bench acquisition), by name.
    services: dict[str, Any] = field(default_factory=dict)
    migration_revision: str | None = None
    #: The last database failure a request met (None: none seen, or checked since).
    database_problem: str | None = None
    #: time.monotonic() of the last full integrity check (``/api/health``).
    database_checked_at: float | None = None


def get_context(conn: HTTPConnection) -> AppContext:
    """The application context."""
    return conn.app.state.magsea  # type: ignore[no-any-return]


def get_settings(conn: HTTPConnection) -> Settings:
    """The application's settings."""
    return get_context(conn).settings


def get_db(conn: HTTPConnection) -> Iterator[Session]:
    """The database handle of one request, committed when the route returns without error."""
    with session_scope(get_context(conn).session_factory) as db:
        yield db


def get_jobs(conn: HTTPConnection) -> JobManager:
    """The background job runner."""
    return get_context(conn).jobs


def get_compute(conn: HTTPConnection) -> Compute:
    """The engine sweeps and optimisations run on."""
    return get_context(conn).compute


def get_acquisition(conn: HTTPConnection) -> Acquisition:
    """The running bench acquisition (503 when the bench service is not running)."""
    acq = running_acquisition(get_context(conn))
    if acq is None:
        raise DeviceError("The bench service is not running.", field="bench")
    return acq


def _token_matches(expected: str, given: str | None) -> bool:
    return given is not None and hmac.compare_digest(expected.encode(), given.encode())


def is_loopback(conn: HTTPConnection) -> bool:
    """Whether the client connects from the loopback interface."""
    host = conn.client.host if conn.client else ""
    return host in _LOOPBACK or host.startswith("127.")


def check_token(conn: HTTPConnection, *, changes_state: bool, given: str | None) -> None:
    """Raise :class:`UnauthorizedError` when the request needs the token and lacks it."""
    expected = get_settings(conn).api_token_value
    if expected is None:
        return
    if not changes_state and is_loopback(conn):
        return
    if not _token_matches(expected, given):
        what = "changes state" if changes_state else "comes from outside the loopback interface"
        msg = f"This request {what} and needs the API token: send 'Authorization: Bearer <token>'."
        raise UnauthorizedError(msg, field="Authorization")


def bearer_token(conn: HTTPConnection) -> str | None:
    """The token of an ``Authorization: Bearer`` header (on websockets also the
    ``magsea.token.<base64url>`` subprotocol, see :mod:`magsea.api.security`)."""
    header = conn.headers.get("authorization", "")
    scheme, _, value = header.partition(" ")
    if scheme.lower() == "bearer" and value.strip():
        return value.strip()
    if conn.scope["type"] == "websocket":
        # Browsers cannot set headers on websockets: the token rides in the subprotocol
        # offer (never in the URL, which servers and proxies log).
        return token_from_subprotocols(conn.scope.get("subprotocols") or [])
    return None


def authorize(conn: HTTPConnection) -> None:
    """Router-level dependency enforcing the token rule of this module."""
    if conn.scope["type"] == "websocket":
        try:
            check_token(conn, changes_state=False, given=bearer_token(conn))
        except UnauthorizedError as exc:
            raise WebSocketException(code=4401, reason=exc.message[:120]) from None
        return
    method = conn.scope.get("method", "GET")
    changes_state = method not in _SAFE_METHODS and conn.url.path not in COMPUTE_ONLY_PATHS
    check_token(conn, changes_state=changes_state, given=bearer_token(conn))


def require_write_token(conn: HTTPConnection) -> None:
    """Enforce the token for a compute route that was asked to store its result."""
    check_token(conn, changes_state=True, given=bearer_token(conn))


# Cheap dependencies are coroutines so that FastAPI runs them on the event loop instead of
# handing each to the thread pool; they do no I/O.
async def _context_dep(conn: HTTPConnection) -> AppContext:
    return get_context(conn)


async def _settings_dep(conn: HTTPConnection) -> Settings:
    return get_settings(conn)


async def _jobs_dep(conn: HTTPConnection) -> JobManager:
    return get_jobs(conn)


async def _compute_dep(conn: HTTPConnection) -> Compute:
    return get_compute(conn)


async def authorize_dep(conn: HTTPConnection) -> None:
    """:func:`authorize` as a router dependency (no I/O, so it runs on the event loop)."""
    authorize(conn)


DbDep = Annotated[Session, Depends(get_db, scope="function")]
SettingsDep = Annotated[Settings, Depends(_settings_dep)]
JobsDep = Annotated[JobManager, Depends(_jobs_dep)]
ComputeDep = Annotated[Compute, Depends(_compute_dep)]
ContextDep = Annotated[AppContext, Depends(_context_dep)]
AcquisitionDep = Annotated[Acquisition, Depends(get_acquisition)]
