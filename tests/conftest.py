"""Suite-wide fixtures: a deterministic hypothesis profile and the test databases.

Database tests run on SQLite and, when ``MAGSEA_TEST_POSTGRES_URL`` names a server
(``postgresql+psycopg://...``), on PostgreSQL too: each test gets a database of its own,
dropped afterwards. Without the variable the PostgreSQL cases are skipped with a reason,
unless ``MAGSEA_REQUIRE_POSTGRES=1`` (set by ``.ci/run``), which makes that a failure.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import os
import socket
import sys
import time
import uuid
from collections.abc import Callable, Coroutine, Iterator
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, settings
from sqlalchemy import text
from sqlalchemy.engine import make_url

from magsea.db.models import FINAL_STATUSES
from magsea.db.session import make_engine

settings.register_profile(
    "magsea",
    max_examples=int(os.environ.get("MAGSEA_HYPOTHESIS_EXAMPLES", "60")),
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("magsea")


def require_optional(what: str, variable: str, *, module: str | None = None) -> Any:
    """An optional part of the suite: the module imported (or the tool's path) when present.

    ``module`` names a Python module to import (an extra such as ``build123d``); without it
    ``what`` names a program looked up on ``PATH`` (``gcc``). When it is missing the test
    skips with a reason, unless ``variable`` is ``1`` (``.ci/run`` sets the
    ``MAGSEA_REQUIRE_*`` variables), which makes that a failure.
    """
    import importlib
    import shutil

    if module is not None:
        try:
            return importlib.import_module(module)
        except ImportError as exc:
            reason = f"{what} is not installed ({exc}); `make` installs it"
    else:
        found = shutil.which(what)
        if found:
            return found
        reason = f"{what} is not on PATH"
    if os.environ.get(variable) == "1":
        pytest.fail(f"{reason} ({variable}=1 makes this a failure)")
    pytest.skip(reason)


def _missing(reason: str) -> None:
    if os.environ.get("MAGSEA_REQUIRE_POSTGRES") == "1":
        pytest.fail(f"MAGSEA_REQUIRE_POSTGRES=1: {reason}")
    pytest.skip(reason)


@pytest.fixture
def postgres_url() -> Iterator[str]:
    """A fresh database on the ``MAGSEA_TEST_POSTGRES_URL`` server, dropped afterwards."""
    base = os.environ.get("MAGSEA_TEST_POSTGRES_URL")
    if not base:
        _missing("PostgreSQL tests need MAGSEA_TEST_POSTGRES_URL (postgresql+psycopg://...)")
    assert base is not None
    name = f"magsea_t_{uuid.uuid4().hex[:16]}"
    admin = make_engine(base, isolation_level="AUTOCOMMIT")
    try:
        with admin.connect() as conn:
            conn.execute(text(f'CREATE DATABASE "{name}"'))
    except Exception as exc:
        admin.dispose()
        _missing(f"PostgreSQL server at {base} is not reachable: {exc}")
    try:
        yield make_url(base).set(database=name).render_as_string(hide_password=False)
    finally:
        with admin.connect() as conn:
            conn.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
        admin.dispose()


@pytest.fixture(params=["sqlite", pytest.param("postgresql", marks=pytest.mark.postgres)])
def db_url(request: pytest.FixtureRequest, tmp_path: Path) -> str:
    """The URL of an empty database of its own, on SQLite or PostgreSQL."""
    if request.param == "sqlite":
        return f"sqlite:///{(tmp_path / 'magsea.db').as_posix()}"
    return str(request.getfixturevalue("postgres_url"))


def _run_in_fresh_thread(coro: Coroutine[Any, Any, Any]) -> Any:
    with concurrent.futures.ThreadPoolExecutor(1, thread_name_prefix="test-asyncio") as ex:
        return ex.submit(asyncio.run, coro).result()


@pytest.fixture
def run_async() -> Callable[[Coroutine[Any, Any, Any]], Any]:
    """Run a coroutine to completion in a fresh event loop on a thread of its own.

    ``asyncio.run`` in the test's own thread fails once Playwright's sync API (the
    browser tests' session fixture) has an event loop running on it, which happens when
    xdist schedules a test on the browser worker after the browser tests.
    """
    return _run_in_fresh_thread


def free_port() -> int:
    """A loopback TCP port nothing listens on (free when the socket closes)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def serve_command(data_dir: Path, port: int, log_level: str = "warning") -> list[str]:
    """The command line of a real ``magsea serve`` on loopback with the emulator."""
    return [
        sys.executable, "-c", "from magsea.cli import main; raise SystemExit(main())",
        "serve", "--host", "127.0.0.1", "--port", str(port), "--data-dir", str(data_dir),
        "--emulator", "--log-level", log_level,
    ]  # fmt: skip


def wait_until(predicate: Callable[[], Any], timeout_s: float = 10.0, step_s: float = 0.01) -> Any:
    """Poll ``predicate`` until it returns a truthy value and return that; fail after
    ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"condition not met within {timeout_s} s")
        time.sleep(step_s)


def wait_final_status(
    client: Any, url: str, *, timeout_s: float = 60.0, params: dict[str, Any] | None = None
) -> dict[str, Any]:
    """Poll the job at ``url`` until its status is final; return the job.

    Final is every status a job cannot leave (done, failed, cancelled, interrupted), so a
    job that ends in an unexpected state returns at once for the test to assert on,
    instead of the test waiting out ``timeout_s``. ``client`` is an ``httpx.Client`` or
    a ``TestClient``.
    """
    seen: list[str] = []

    def final() -> dict[str, Any] | None:
        response = client.get(url, params=params)
        assert response.status_code == 200, response.text
        job = response.json()
        seen.append(job["status"])
        return job if job["status"] in FINAL_STATUSES else None

    try:
        return wait_until(final, timeout_s, 0.02)
    except AssertionError:
        raise AssertionError(f"{url} is still {seen[-1]!r} after {timeout_s} s") from None


@pytest.fixture
def wait_final() -> Callable[..., dict[str, Any]]:
    """:func:`wait_final_status` as a fixture (test modules cannot import conftest)."""
    return wait_final_status
