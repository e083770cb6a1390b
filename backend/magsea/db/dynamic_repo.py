"""Data access of the dynamic bench: runs, their frames in batches, and Parquet files.

:class:`SqlFrameStore` is what the acquisition writes through (one connection, one
transaction per batch, from its writer thread). After a run, :func:`move_frames_to_parquet`
writes a long run's frames to ``<data_dir>/dynamic_runs/run-<id>.parquet`` (written to a
temporary name, checked, renamed), records the path on the run and deletes the rows;
:func:`frame_columns` and :func:`frame_page` read from whichever holds them.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from sqlalchemy import Connection, Engine, delete, func, insert, select, update
from sqlalchemy.orm import Session

from magsea.db.base import utcnow
from magsea.db.dynamic_models import DynamicFrame, DynamicRun
from magsea.errors import ConflictError, NotFoundError

#: Frame columns as stored (SQLite rows and Parquet columns alike), with their types.
FRAME_COLUMNS: dict[str, str] = {
    "sample": "int64",
    "seq": "int64",
    "t_us": "int64",
    "motor_counts": "int64",
    "output_counts": "int64",
    "load_counts": "int64",
    "setpoint": "float64",
    "current_cmd_ma": "int64",
    "current_ma": "int64",
    "flags": "int64",
    "received_at_s": "float64",
}
FRAMES_SUBDIR = "dynamic_runs"


def create_run(db: Session, **fields: Any) -> DynamicRun:
    """Add a run (status ``running``); flushed, so it has its id."""
    run = DynamicRun(**fields)
    run.started_at = run.started_at or utcnow()
    db.add(run)
    db.flush()
    return run


def get_run(db: Session, *, run_id: int) -> DynamicRun:
    run = db.get(DynamicRun, run_id)
    if run is None:
        raise NotFoundError(f"Dynamic run {run_id} does not exist.", field="run_id", value=run_id)
    return run


def list_runs(db: Session, *, limit: int = 100, offset: int = 0) -> Sequence[DynamicRun]:
    q = select(DynamicRun).order_by(DynamicRun.id.desc()).limit(limit).offset(offset)
    return db.scalars(q).all()


def update_run(db: Session, *, run_id: int, **fields: Any) -> DynamicRun:
    run = get_run(db, run_id=run_id)
    for key, value in fields.items():
        setattr(run, key, value)
    db.flush()
    return run


def delete_run(db: Session, *, run_id: int, data_dir: Path) -> None:
    run = get_run(db, run_id=run_id)
    if run.status == "running":
        raise ConflictError(
            f"Dynamic run {run_id} is running; stop it first.", field="run_id", value=run_id
        )
    if run.frames_path:
        with contextlib.suppress(FileNotFoundError):
            (Path(data_dir) / run.frames_path).unlink()
    db.execute(delete(DynamicFrame).where(DynamicFrame.run_id == run_id))
    db.delete(run)


def run_out(run: DynamicRun) -> dict[str, Any]:
    """A run as a JSON-safe dict (the controller JSON left out: ``has_controller``)."""
    return {
        "id": run.id,
        "name": run.name,
        "status": run.status,
        "mode": run.mode,
        "port": run.port,
        "board": run.board,
        "excitation": run.excitation,
        "output": run.output or {"kind": "locked"},
        "rate_hz": run.rate_hz,
        "n_samples": run.n_samples,
        "limits": run.limits,
        "has_controller": run.controller is not None,
        "truth": run.truth,
        "frames_received": run.frames_received,
        "frames_lost": run.frames_lost,
        "frames_stored": run.frames_stored,
        "bad_packets": run.bad_packets,
        "underruns": run.underruns,
        "trip_reason": run.trip_reason,
        "message": run.message,
        "created_at": run.created_at.isoformat() if run.created_at else None,
        "started_at": run.started_at.isoformat() if run.started_at else None,
        "finished_at": run.finished_at.isoformat() if run.finished_at else None,
        "frames_file": run.frames_path is not None,
    }


class SqlFrameStore:
    """The acquisition's frame store on a database: one connection, one commit a batch.

    ``insert`` runs on the acquisition's writer thread only; after an error the
    connection is dropped (the acquisition keeps the batch and retries).
    """

    def __init__(self, engine: Engine) -> None:
        self._engine = engine
        self._conn: Connection | None = None

    def create_run(self, **fields: Any) -> int:
        with Session(self._engine) as db, db.begin():
            return create_run(db, **fields).id

    def finish_run(self, run_id: int, **fields: Any) -> None:
        with Session(self._engine) as db, db.begin():
            update_run(db, run_id=run_id, finished_at=utcnow(), **fields)

    def insert(self, run_id: int, rows: Sequence[dict[str, Any]]) -> int:
        """INSERT a batch of frames of a run and COMMIT; return how many."""
        if not rows:
            return 0
        try:
            if self._conn is None:
                self._conn = self._engine.connect()
            table = DynamicFrame.__table__
            self._conn.execute(insert(table), [{"run_id": run_id, **r} for r in rows])
            self._conn.commit()
        except Exception:
            self.close()
            raise
        return len(rows)

    def count(self, run_id: int) -> int:
        with Session(self._engine) as db:
            return count_frames(db, run_id=run_id)

    def move_to_parquet(self, run_id: int, data_dir: Path) -> str:
        return move_frames_to_parquet(self._engine, run_id=run_id, data_dir=data_dir)

    def close(self) -> None:
        conn, self._conn = self._conn, None
        if conn is not None:
            with contextlib.suppress(Exception):
                conn.rollback()
            with contextlib.suppress(Exception):
                conn.close()


def count_frames(db: Session, *, run_id: int) -> int:
    q = select(func.count()).select_from(DynamicFrame).where(DynamicFrame.run_id == run_id)
    return int(db.scalar(q) or 0)


def _sql_columns(
    db: Session, run_id: int, offset: int = 0, limit: int | None = None
) -> dict[str, np.ndarray]:
    cols = [getattr(DynamicFrame, c) for c in FRAME_COLUMNS]
    q = (
        select(*cols)
        .where(DynamicFrame.run_id == run_id, DynamicFrame.sample >= offset)
        .order_by(DynamicFrame.sample)
    )
    if limit is not None:
        q = q.where(DynamicFrame.sample < offset + limit)
    rows = db.execute(q).all()
    data = np.array(rows, dtype=float).reshape(-1, len(FRAME_COLUMNS))
    return {name: data[:, i].astype(kind) for i, (name, kind) in enumerate(FRAME_COLUMNS.items())}


def frame_columns(
    db: Session,
    *,
    run_id: int,
    data_dir: Path,
    offset: int = 0,
    limit: int | None = None,
) -> dict[str, np.ndarray]:
    """A run's frames (samples ``offset .. offset + limit``) as columns, in sample order."""
    run = get_run(db, run_id=run_id)
    if run.frames_path is None:
        return _sql_columns(db, run_id, offset, limit)
    import pyarrow.compute as pc
    import pyarrow.parquet as pq

    table = pq.read_table(Path(data_dir) / run.frames_path)
    mask = pc.greater_equal(table["sample"], offset)
    if limit is not None:
        mask = pc.and_(mask, pc.less(table["sample"], offset + limit))
    table = table.filter(mask)
    return {name: table[name].to_numpy().astype(kind) for name, kind in FRAME_COLUMNS.items()}


def move_frames_to_parquet(engine: Engine, *, run_id: int, data_dir: Path) -> str:
    """Write a finished run's frames to a Parquet file, point the run at it, delete the
    rows; return the file's path relative to ``data_dir``."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    rel = f"{FRAMES_SUBDIR}/run-{run_id}.parquet"
    path = Path(data_dir) / rel
    path.parent.mkdir(parents=True, exist_ok=True)
    with Session(engine) as db:
        cols = _sql_columns(db, run_id)
    n = cols["sample"].size
    table = pa.table({name: pa.array(cols[name]) for name in FRAME_COLUMNS})
    tmp = path.with_suffix(".parquet.tmp")
    pq.write_table(table, tmp, compression="zstd")
    with open(tmp, "rb") as fh:
        os.fsync(fh.fileno())
    if pq.ParquetFile(tmp).metadata.num_rows != n:
        tmp.unlink()
        raise OSError(f"Parquet file of run {run_id} does not hold its {n} frames")
    os.replace(tmp, path)
    with Session(engine) as db, db.begin():
        db.execute(update(DynamicRun).where(DynamicRun.id == run_id).values(frames_path=rel))
        db.execute(delete(DynamicFrame).where(DynamicFrame.run_id == run_id))
    return rel
