"""Alembic environment: the URL comes from magsea's Settings, the metadata from db.base.

Every model module is imported so that autogenerate sees all tables. Code that
already holds an engine (``magsea.db.migrate``) passes it in ``config.attributes``.
"""

from __future__ import annotations

import importlib
import logging.config

from alembic import context
from sqlalchemy import Engine

from magsea.config import Settings
from magsea.db.base import Base
from magsea.db.session import make_engine

# Model modules whose tables belong to the schema; optional ones may be absent.
MODEL_MODULES = ("magsea.db.models",)
OPTIONAL_MODEL_MODULES = ("magsea.db.bench_models", "magsea.db.dynamic_models")

for _name in MODEL_MODULES:
    importlib.import_module(_name)
for _name in OPTIONAL_MODEL_MODULES:
    try:
        importlib.import_module(_name)
    except ModuleNotFoundError as exc:
        if exc.name != _name:
            raise

config = context.config
if config.config_file_name is not None and not config.attributes.get("engine"):
    logging.config.fileConfig(config.config_file_name, disable_existing_loggers=False)

target_metadata = Base.metadata


def _url() -> str:
    x_args = context.get_x_argument(as_dictionary=True)
    if x_args.get("url"):
        return str(x_args["url"])
    return Settings().resolved_database_url


def _configure(connection: object) -> None:
    context.configure(
        connection=connection,
        target_metadata=target_metadata,
        render_as_batch=True,
        compare_type=True,
    )


def run_migrations_offline() -> None:
    """Emit SQL to stdout instead of running it."""
    context.configure(
        url=_url(),
        target_metadata=target_metadata,
        literal_binds=True,
        render_as_batch=True,
        compare_type=True,
    )
    with context.begin_transaction():
        context.run_migrations()


def run_migrations_online() -> None:
    """Run the migrations against a live connection."""
    engine: Engine | None = config.attributes.get("engine")
    owned = engine is None
    if engine is None:
        engine = make_engine(_url())
    try:
        with engine.connect() as connection:
            _configure(connection)
            with context.begin_transaction():
                context.run_migrations()
            connection.commit()
    finally:
        if owned:
            engine.dispose()


if context.is_offline_mode():
    run_migrations_offline()
else:
    run_migrations_online()
