"""Schemas of /api/health."""

from __future__ import annotations

from pydantic import BaseModel, Field


class Health(BaseModel):
    """Server status."""

    status: str = Field(examples=["ok"])
    version: str = Field(examples=["0.1.0"])
    database_backend: str = Field(description="sqlite or postgresql.", examples=["sqlite"])
    migration_revision: str | None = Field(description="Alembic revision of the database.")
    migration_head: str | None = Field(description="Newest revision this version knows.")
