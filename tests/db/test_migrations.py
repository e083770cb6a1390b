"""The Alembic migrations: upgrade and downgrade work and agree with the models."""

from __future__ import annotations

from pathlib import Path

from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from sqlalchemy import Engine, inspect

from magsea.db import bench_models, models  # noqa: F401  (registers the tables)
from magsea.db.base import Base
from magsea.db.migrate import current_revision, downgrade, head_revision, upgrade

# Every table of the models, studio and bench alike.
TABLES = set(Base.metadata.tables)


def test_upgrade_head_creates_every_table_and_downgrade_base_drops_them(
    engine: Engine, migrations: Path
) -> None:
    upgrade(engine, migrations)
    assert current_revision(engine) == head_revision(migrations)
    names = set(inspect(engine).get_table_names())
    assert names >= TABLES
    downgrade(engine, migrations, "base")
    assert current_revision(engine) is None
    assert not (TABLES & set(inspect(engine).get_table_names()))
    upgrade(engine, migrations)
    assert set(inspect(engine).get_table_names()) >= TABLES


def test_models_and_migrations_agree(engine: Engine, migrations: Path) -> None:
    upgrade(engine, migrations)
    with engine.connect() as conn:
        context = MigrationContext.configure(
            conn, opts={"compare_type": True, "render_as_batch": True}
        )
        diff = compare_metadata(context, Base.metadata)
    assert diff == []


def test_constraints_follow_the_naming_convention(engine: Engine, migrations: Path) -> None:
    upgrade(engine, migrations)
    insp = inspect(engine)
    fks = {fk["name"] for fk in insp.get_foreign_keys("designs")}
    assert fks == {
        "fk_designs_magnet_dataset_id_magnet_datasets",
        "fk_designs_requirement_set_id_requirement_sets",
    }
    uniques = {u["name"] for u in insp.get_unique_constraints("sweep_rows")}
    assert "uq_sweep_rows_sweep_id_position" in uniques
    assert insp.get_pk_constraint("sweeps")["name"] in ("pk_sweeps", None)  # SQLite: unnamed
    if engine.dialect.name == "postgresql":
        assert insp.get_pk_constraint("sweeps")["name"] == "pk_sweeps"
