"""optimisations: design synthesis jobs (magsea.core.optimize) with their inputs and result

Revision ID: 0007
Revises: 0006
Create Date: 2026-12-20 11:30:00
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op
from sqlalchemy.dialects import postgresql

import magsea.db.base

revision: str = "0007"
down_revision: str | None = "0006"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

_JSON = sa.JSON().with_variant(postgresql.JSONB(astext_type=sa.Text()), "postgresql")


def upgrade() -> None:
    op.create_table(
        "optimisations",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("name", sa.String(length=200), nullable=False),
        sa.Column("spec", _JSON, nullable=False),
        sa.Column("budget", sa.Integer(), nullable=False),
        sa.Column("n_evaluations", sa.Integer(), nullable=False),
        sa.Column("n_front", sa.Integer(), nullable=False),
        sa.Column("result", _JSON, nullable=True),
        sa.Column("status", sa.String(length=20), nullable=False),
        sa.Column("progress", sa.Float(), nullable=False),
        sa.Column("error", _JSON, nullable=True),
        sa.Column("created_at", magsea.db.base.UTCDateTime(timezone=True), nullable=False),
        sa.Column("started_at", magsea.db.base.UTCDateTime(timezone=True), nullable=True),
        sa.Column("finished_at", magsea.db.base.UTCDateTime(timezone=True), nullable=True),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_optimisations")),
    )
    with op.batch_alter_table("optimisations", schema=None) as batch_op:
        batch_op.create_index(batch_op.f("ix_optimisations_status"), ["status"], unique=False)


def downgrade() -> None:
    with op.batch_alter_table("optimisations", schema=None) as batch_op:
        batch_op.drop_index(batch_op.f("ix_optimisations_status"))
    op.drop_table("optimisations")
