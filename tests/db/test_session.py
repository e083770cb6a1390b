"""Engine set-up: SQLite files get WAL and foreign keys; the directory is created."""

from __future__ import annotations

from pathlib import Path

from sqlalchemy import text

from magsea.config import Settings
from magsea.db.session import make_engine


def test_sqlite_file_uses_wal_and_foreign_keys(tmp_path: Path) -> None:
    settings = Settings(data_dir=tmp_path / "new" / "dir")
    engine = make_engine(settings.resolved_database_url)
    try:
        with engine.connect() as conn:
            assert conn.execute(text("PRAGMA journal_mode")).scalar() == "wal"
            assert conn.execute(text("PRAGMA foreign_keys")).scalar() == 1
        assert (tmp_path / "new" / "dir" / "magsea.db").is_file()
    finally:
        engine.dispose()


def test_database_url_setting_wins_over_data_dir(tmp_path: Path) -> None:
    url = f"sqlite:///{tmp_path / 'other.db'}"
    assert Settings(data_dir=tmp_path, database_url=url).resolved_database_url == url
    assert Settings(data_dir=tmp_path).resolved_database_url.endswith("/magsea.db")
