"""Fixtures of the API tests: the real app served by uvicorn on a free loopback port,
on a fresh SQLite file per test, talked to with httpx and websockets."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from magsea.api.server import ServerThread
from magsea.config import Settings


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
