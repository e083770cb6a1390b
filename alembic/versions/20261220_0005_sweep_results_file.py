"""sweeps: the Parquet file of a large sweep's rows and the finished sweep's summary

Revision ID: 0005
Revises: 0004
Create Date: 2026-12-20 11:20:00.000000
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op
from sqlalchemy.dialects import postgresql

revision: str = "0005"
down_revision: str | None = "0004"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.add_column("sweeps", sa.Column("results_file", sa.String(length=500), nullable=True))
    op.add_column(
        "sweeps",
        sa.Column(
            "summary",
            sa.JSON().with_variant(postgresql.JSONB(astext_type=sa.Text()), "postgresql"),
            nullable=True,
        ),
    )


def downgrade() -> None:
    with op.batch_alter_table("sweeps") as batch:
        batch.drop_column("summary")
        batch.drop_column("results_file")
