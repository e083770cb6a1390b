"""Database fixtures on top of the suite's ``db_url`` (SQLite and PostgreSQL)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from sqlalchemy import Engine

from magsea.db.session import make_engine

MIGRATIONS = Path(__file__).resolve().parents[2] / "alembic"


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
