"""dynamic runs: the output (locked, or driven by the output motor)

Revision ID: 0008
Revises: 0007
Create Date: 2026-12-20 12:20:00
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op
from sqlalchemy.dialects import postgresql

revision: str = "0008"
down_revision: str | None = "0007"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("dynamic_runs", schema=None) as batch_op:
        batch_op.add_column(
            sa.Column(
                "output",
                sa.JSON().with_variant(postgresql.JSONB(astext_type=sa.Text()), "postgresql"),
                nullable=False,
                server_default=sa.text("'{}'"),
            )
        )


def downgrade() -> None:
    with op.batch_alter_table("dynamic_runs", schema=None) as batch_op:
        batch_op.drop_column("output")
