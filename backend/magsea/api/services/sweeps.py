"""Design sweeps as background jobs: the spec a request describes, its work, its export."""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Iterator
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fastapi import BackgroundTasks
from sqlalchemy.orm import Session

from magsea.api.jobs import JobContext, JobManager, Lane, Store, accepted
from magsea.api.schemas.common import Accepted
from magsea.api.schemas.sweeps import SweepCreate
from magsea.api.services.designs import build_design, requirement_set
from magsea.compute.engines import Compute
from magsea.compute.results import iter_rows, read_rows, write_rows
from magsea.config import Settings
from magsea.core.element import ElementDesign
from magsea.core.encoding import plain
from magsea.core.presets import DEFAULT_PRESET
from magsea.core.sweep import (
    AXES,
    Executor,
    InlineExecutor,
    SweepResult,
    SweepSpec,
    SweepTally,
    iter_csv,
    iter_sweep,
    sweep_from_dict,
    warnings_for,
)
from magsea.db import repo
from magsea.db.models import Sweep
from magsea.errors import ConflictError, InputError, JobCancelled, MagseaError, NotFoundError

log = logging.getLogger("magsea.api")


def sweep_spec(db: Session, body: SweepCreate, max_designs: int) -> tuple[SweepSpec, dict]:
    """The sweep a request describes, and what is stored of it (``base`` and ``sweep``)."""
    if body.preset is None and body.design is None and body.magnet_id is None:
        body = body.model_copy(update={"preset": DEFAULT_PRESET})
    base = build_design(db, body)
    reqs = requirement_set(db, body.requirement_set_id, body.requirements)
    sweep: dict[str, Any] = {
        "points": body.points,
        "force_model": body.force_model,
        "requirements": reqs.to_dict(),
    }
    if body.grid is not None:
        sweep["grid"] = body.grid.model_dump(exclude_none=True)
    if body.ranges is not None:
        sweep["ranges"] = body.ranges.model_dump(exclude_none=True)
        sweep["samples"] = body.samples
        sweep["seed"] = body.seed
    if body.sizing is not None:
        sweep["sizing"] = body.sizing
    _check_size(body, max_designs)
    try:
        spec = sweep_from_dict(base, sweep)
    except MagseaError as exc:
        mode = "grid" if body.grid is not None else "ranges"
        if exc.field in AXES:
            exc.field = f"{mode}.{exc.field}"
        elif exc.field in ("axes", "axis") or (exc.field == "grid" and body.grid is None):
            exc.field = mode if (body.grid or body.ranges) else "grid"
        raise
    if spec.size > max_designs:
        raise _too_many(spec.size, max_designs, field="grid" if body.grid else "samples")
    return spec, {"base": base.to_dict(), "sweep": sweep}


def _too_many(size: int, max_designs: int, *, field: str) -> InputError:
    msg = (
        f"Input sweep must have at most {max_designs} designs (MAGSEA_MAX_SWEEP_DESIGNS); "
        f"instead received {size}."
    )
    return InputError(msg, field=field, value=size)


def _check_size(body: SweepCreate, max_designs: int) -> None:
    # The server's limit is the one limit a request meets: checked before the core's own
    # (larger) bound, so that no message names a different maximum.
    if body.grid is not None:
        size = math.prod(len(v) for v in body.grid.model_dump(exclude_none=True).values())
        if size > max_designs:
            raise _too_many(size, max_designs, field="grid")
    elif body.ranges is not None and not 1 <= body.samples <= max_designs:
        msg = (
            f"Input samples must lie in [1, {max_designs}] (MAGSEA_MAX_SWEEP_DESIGNS); "
            f"instead received {body.samples}."
        )
        raise InputError(msg, field="samples", value=body.samples)


#: Designs per chunk; sweeps of more than two chunks run in worker processes.
CHUNK_SIZE = 4096


def sweep_lane(spec: SweepSpec) -> Lane:
    """Physics sweeps (Magpylib per magnet size) and multi-chunk sweeps are long jobs."""
    return "long" if spec.force_model != "scaled" or spec.size > 2 * CHUNK_SIZE else "short"


def results_file(sweep_id: int) -> str:
    """Where a sweep's Parquet rows are, relative to the data directory."""
    return f"results/sweep-{sweep_id}.parquet"


def _results_path(settings: Settings, relative: str) -> Path:
    return Path(settings.data_dir) / relative


@dataclass
class _Outcome:
    """A finished sweep's rows (None: they are in the file) and counts."""

    rows: list[dict[str, Any]] | None
    tally: SweepTally


def _collect(spec: SweepSpec, chunks: Iterator[list[dict]], path: Path | None) -> _Outcome:
    """The rows of ``chunks``: in memory, or (``path``) in a Parquet file, chunk by chunk."""
    if path is None:
        rows = [plain(row) for chunk in chunks for row in chunk]
        tally = SweepTally()
        tally.add(rows)
        return _Outcome(rows, tally)
    return _Outcome(None, write_rows(path, spec, chunks))


def _rows_in_child(
    spec: SweepSpec, path: Path | None, *, progress: Callable[[float], None]
) -> _Outcome:
    # Runs in a job process: cancel ends the process, so no cancel check is needed here.
    chunks = iter_sweep(spec, progress=progress, executor=InlineExecutor(), chunk_size=CHUNK_SIZE)
    return _collect(spec, chunks, path)


def _rows_here(ctx: JobContext, spec: SweepSpec, jobs: JobManager, path: Path | None) -> _Outcome:
    # Scaled designs take well under a millisecond: cancel is checked between chunks.
    large = spec.size > 2 * CHUNK_SIZE
    pool = jobs.process_pool() if large else None

    def run(executor: Executor) -> _Outcome:
        chunks = iter_sweep(
            spec,
            progress=ctx.progress,
            cancel=ctx.cancelled,
            executor=executor,
            chunk_size=CHUNK_SIZE,
        )
        return _collect(spec, chunks, path)

    try:
        return run(pool or InlineExecutor())
    except BrokenProcessPool:
        if ctx.cancelled():
            raise JobCancelled("The job was cancelled.") from None
        # A worker process died (or could not start): evaluate here instead.
        assert pool is not None
        log.warning("sweep %s: worker processes failed; evaluating in this process", ctx.job_id)
        jobs.discard_process_pool(pool)
        return run(InlineExecutor())


def _rows_on_cluster(
    ctx: JobContext, spec: SweepSpec, compute: Compute, path: Path | None
) -> _Outcome:
    # The job thread waits on the cluster's futures, checking cancel every 0.1 s; a
    # cancel drops the chunks in flight on the cluster.
    chunks = iter_sweep(
        spec,
        progress=ctx.progress,
        cancel=ctx.cancelled,
        executor=compute.executor(),
        chunk_size=CHUNK_SIZE,
    )
    return _collect(spec, chunks, path)


def sweep_work(
    sweep_id: int, spec: SweepSpec, jobs: JobManager, compute: Compute, settings: Settings
) -> Any:
    """The job of a stored sweep: rows in the database, or (at least
    ``Settings.sweep_parquet_designs`` designs) in a Parquet file with a summary."""
    relative = results_file(sweep_id) if spec.size >= settings.sweep_parquet_designs else None
    path = _results_path(settings, relative) if relative else None

    def work(ctx: JobContext) -> Store:
        try:
            if compute.name == "dask":
                outcome = _rows_on_cluster(ctx, spec, compute, path)
            elif spec.force_model != "scaled":
                # Seconds per magnet size: in a process of its own, ended at once on cancel.
                outcome = ctx.run_in_process(_rows_in_child, spec, path)
            else:
                outcome = _rows_here(ctx, spec, jobs, path)
        finally:
            if path is not None:  # a child ended mid-write leaves its partial file
                path.with_name(path.name + ".part").unlink(missing_ok=True)
        tally = outcome.tally
        summary = {
            "engine": compute.describe(),
            "storage": "parquet" if relative else "database",
            **tally.to_dict(),
            "warnings": warnings_for(spec, flagged=tally.flagged, total=tally.rows),
        }

        def store(db: Session) -> None:
            if outcome.rows is not None:
                repo.add_sweep_rows(db, sweep_id=sweep_id, rows=outcome.rows)
            repo.set_sweep_results(
                db,
                sweep_id=sweep_id,
                summary=summary,
                results_file=relative,
                n_rows=tally.rows if relative else None,
                n_feasible=tally.feasible if relative else None,
            )

        return store

    return work


def start_sweep(
    body: SweepCreate,
    db: Session,
    jobs: JobManager,
    compute: Compute,
    settings: Settings,
    background: BackgroundTasks,
) -> Accepted:
    """Validate a sweep, store it and queue it (once the request's transaction commits)."""
    spec, stored = sweep_spec(db, body, settings.max_sweep_designs)
    record = repo.create_sweep(db, spec=stored, n_designs=spec.size, name=body.name)
    work = sweep_work(record.id, spec, jobs, compute, settings)
    background.add_task(jobs.submit, "sweep", record.id, work, sweep_lane(spec))
    return accepted("sweep", record.id)


def _stored_spec(record: Sweep) -> SweepSpec:
    stored = record.spec
    return sweep_from_dict(ElementDesign.from_dict(stored["base"]), stored["sweep"])


def _results_of(settings: Settings, record: Sweep) -> Path:
    assert record.results_file is not None
    path = _results_path(settings, record.results_file)
    if not path.exists():
        msg = (
            f"The rows of sweep {record.id} are kept in {record.results_file}, which is "
            "missing from the data directory."
        )
        raise NotFoundError(msg, field="results_file", value=record.results_file)
    return path


def sweep_rows(
    db: Session, settings: Settings, record: Sweep, *, offset: int, limit: int
) -> list[dict[str, Any]]:
    """A page of a sweep's rows, from its Parquet file or the database."""
    if record.results_file is None:
        rows = repo.list_sweep_rows(db, sweep_id=record.id, offset=offset, limit=limit)
        return [r.data for r in rows]
    if record.status != "done":
        return []
    return [plain(r) for r in read_rows(_results_of(settings, record), offset=offset, limit=limit)]


def sweep_csv(db: Session, settings: Settings, record: Sweep) -> Iterator[str]:
    """Every row of a finished sweep as CSV text in pieces (:func:`magsea.core.sweep.iter_csv`;
    a file-backed sweep is read a batch at a time)."""
    if record.status != "done":
        msg = f"Sweep {record.id} is {record.status}; only a finished sweep can be exported."
        raise ConflictError(msg, field="status", value=record.status)
    spec = _stored_spec(record)
    if record.results_file is not None:
        return iter_csv(spec, iter_rows(_results_of(settings, record), batch_size=CHUNK_SIZE))
    rows = [r.data for r in repo.list_sweep_rows(db, sweep_id=record.id, limit=None)]
    return iter([SweepResult(spec, rows).to_csv()])


def remove_results(settings: Settings, sweep_id: int) -> None:
    """Delete a sweep's Parquet file (and a partial one), if any (after the sweep's row
    is deleted)."""
    path = _results_path(settings, results_file(sweep_id))
    path.unlink(missing_ok=True)
    path.with_name(path.name + ".part").unlink(missing_ok=True)
