"""GET /api/health."""

from __future__ import annotations

from fastapi import APIRouter
from sqlalchemy import text

from magsea import __version__
from magsea.api.deps import ContextDep, SessionDep
from magsea.api.schemas.health import Health
from magsea.db.migrate import head_revision

router = APIRouter(tags=["health"])


@router.get("/health", summary="Server status, version, database backend and revision")
def health(context: ContextDep, session: SessionDep) -> Health:
    """Report that the server and its database answer."""
    revision = session.execute(text("SELECT version_num FROM alembic_version")).scalar()
    return Health(
        status="ok",
        version=__version__,
        database_backend=context.engine.dialect.name,
        migration_revision=revision,
        migration_head=head_revision(context.settings.resolved_migrations_dir),
    )
