"""Database fixtures: every test gets its own SQLite file, and (when
MAGSEA_TEST_POSTGRES_URL is set) its own database on that PostgreSQL server."""

from __future__ import annotations

import os
import uuid
from collections.abc import Iterator
from pathlib import Path

import pytest
from sqlalchemy import Engine, text
from sqlalchemy.engine import make_url

from magsea.db.session import make_engine

MIGRATIONS = Path(__file__).resolve().parents[2] / "alembic"
_NO_SERVER = "PostgreSQL tests need MAGSEA_TEST_POSTGRES_URL (postgresql+psycopg://...)"


def _postgres_url() -> str | None:
    url = os.environ.get("MAGSEA_TEST_POSTGRES_URL")
    if not url:
        if os.environ.get("MAGSEA_REQUIRE_POSTGRES") == "1":
            pytest.fail("MAGSEA_REQUIRE_POSTGRES=1 but MAGSEA_TEST_POSTGRES_URL is not set")
        pytest.skip(_NO_SERVER)
    return url


@pytest.fixture(params=["sqlite", pytest.param("postgresql", marks=pytest.mark.postgres)])
def db_url(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[str]:
    """A URL of an empty database of its own, on SQLite or PostgreSQL."""
    if request.param == "sqlite":
        yield f"sqlite:///{(tmp_path / 'magsea.db').as_posix()}"
        return
    base = _postgres_url()
    assert base is not None
    name = f"magsea_t_{uuid.uuid4().hex[:16]}"
    admin = make_engine(base, isolation_level="AUTOCOMMIT")
    try:
        with admin.connect() as conn:
            conn.execute(text(f'CREATE DATABASE "{name}"'))
    except Exception as exc:
        admin.dispose()
        if os.environ.get("MAGSEA_REQUIRE_POSTGRES") == "1":
            pytest.fail(f"PostgreSQL server at {base} is not reachable: {exc}")
        pytest.skip(f"PostgreSQL server at {base} is not reachable: {exc}")
    try:
        yield make_url(base).set(database=name).render_as_string(hide_password=False)
    finally:
        with admin.connect() as conn:
            conn.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
        admin.dispose()


@pytest.fixture
def migrations() -> Path:
    """The checked-in Alembic script directory."""
    return MIGRATIONS


@pytest.fixture
def engine(db_url: str) -> Iterator[Engine]:
    """An engine on :func:`db_url`, disposed afterwards."""
    eng = make_engine(db_url)
    yield eng
    eng.dispose()
