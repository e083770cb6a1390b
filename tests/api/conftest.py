"""Fixtures of the API tests: the real app served by uvicorn on a free loopback port,
on a fresh SQLite file per test, talked to with httpx and websockets."""

from __future__ import annotations

import os
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from sqlalchemy import text
from sqlalchemy.engine import make_url

from magsea.api.server import ServerThread
from magsea.config import Settings
from magsea.db.session import make_engine


@pytest.fixture
def make_server(tmp_path: Path) -> Iterator[Callable[..., ServerThread]]:
    """Start servers with settings overrides; every one is stopped after the test."""
    started: list[ServerThread] = []

    def make(**overrides: Any) -> ServerThread:
        values: dict[str, Any] = {"data_dir": tmp_path / "data"}
        values.update(overrides)
        server = ServerThread(Settings(**values)).start()
        started.append(server)
        return server

    yield make
    for server in reversed(started):
        if server.running:
            server.stop()


@pytest.fixture
def server(make_server: Callable[..., ServerThread]) -> ServerThread:
    """A server on a fresh SQLite file."""
    return make_server()


@pytest.fixture
def client(server: ServerThread) -> Iterator[httpx.Client]:
    """An httpx client of :func:`server`."""
    with httpx.Client(base_url=server.url, timeout=120) as c:
        yield c


def assert_error(response: httpx.Response, status: int, *, field: str | None = None) -> dict:
    """Check the one error shape and return its ``error`` part."""
    assert response.status_code == status, response.text
    assert response.headers["content-type"].startswith("application/json")
    body = response.json()
    assert set(body) == {"error"}, body
    error = body["error"]
    assert set(error) == {"code", "message", "field", "details"}, error
    assert isinstance(error["message"], str) and error["message"]
    assert "Traceback" not in response.text
    if field is not None:
        assert error["field"] == field, error
    return error


@pytest.fixture
def check_error() -> Callable[..., dict]:
    """:func:`assert_error` as a fixture (test modules cannot import conftest)."""
    return assert_error


@pytest.fixture
def postgres_url() -> Iterator[str]:
    """A fresh database on the MAGSEA_TEST_POSTGRES_URL server, dropped afterwards.

    Skipped without the variable, unless MAGSEA_REQUIRE_POSTGRES=1 (then it fails).
    """
    base = os.environ.get("MAGSEA_TEST_POSTGRES_URL")
    required = os.environ.get("MAGSEA_REQUIRE_POSTGRES") == "1"
    if not base:
        if required:
            pytest.fail("MAGSEA_REQUIRE_POSTGRES=1 but MAGSEA_TEST_POSTGRES_URL is not set")
        pytest.skip("PostgreSQL tests need MAGSEA_TEST_POSTGRES_URL (postgresql+psycopg://...)")
    name = f"magsea_api_{uuid.uuid4().hex[:16]}"
    admin = make_engine(base, isolation_level="AUTOCOMMIT")
    try:
        with admin.connect() as conn:
            conn.execute(text(f'CREATE DATABASE "{name}"'))
    except Exception as exc:
        admin.dispose()
        (pytest.fail if required else pytest.skip)(f"PostgreSQL at {base} unreachable: {exc}")
    try:
        yield make_url(base).set(database=name).render_as_string(hide_password=False)
    finally:
        with admin.connect() as conn:
            conn.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
        admin.dispose()
