"""Run the Alembic migrations from code (``magsea db upgrade``, app start-up)."""

from __future__ import annotations

import functools
from pathlib import Path

from alembic import command
from alembic.config import Config
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy import Engine

from magsea.errors import InputError


def alembic_config(migrations_dir: Path, engine: Engine | None = None) -> Config:
    """Build an Alembic configuration for ``migrations_dir``.

    When ``engine`` is given, ``alembic/env.py`` migrates through it instead of
    reading the URL from the settings.
    """
    if not (Path(migrations_dir) / "env.py").is_file():
        msg = (
            f"Input migrations_dir must be a directory holding Alembic's env.py; "
            f"instead received {str(migrations_dir)!r}."
        )
        raise InputError(msg, field="migrations_dir", value=str(migrations_dir))
    config = Config()
    config.set_main_option("script_location", str(migrations_dir))
    if engine is not None:
        config.attributes["engine"] = engine
    return config


def upgrade(engine: Engine, migrations_dir: Path, revision: str = "head") -> None:
    """Upgrade the database behind ``engine`` to ``revision``."""
    command.upgrade(alembic_config(migrations_dir, engine), revision)


def downgrade(engine: Engine, migrations_dir: Path, revision: str = "base") -> None:
    """Downgrade the database behind ``engine`` to ``revision``."""
    command.downgrade(alembic_config(migrations_dir, engine), revision)


def current_revision(engine: Engine) -> str | None:
    """Return the revision the database is at, or None when it is not migrated."""
    with engine.connect() as connection:
        return MigrationContext.configure(connection).get_current_revision()


@functools.lru_cache(maxsize=8)
def head_revision(migrations_dir: Path) -> str | None:
    """Return the newest revision in ``migrations_dir`` (read once per directory)."""
    return ScriptDirectory.from_config(alembic_config(migrations_dir)).get_current_head()
