"""/api/sweeps: design sweeps as background jobs, with websocket progress."""

from __future__ import annotations

import csv
import io
import logging
import math
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from fastapi import APIRouter, BackgroundTasks, Query, Response, WebSocket, WebSocketDisconnect
from fastapi.responses import JSONResponse
from sqlalchemy.orm import Session
from starlette.concurrency import run_in_threadpool

from magsea.api.deps import JobsDep, SessionDep, SettingsDep, get_context
from magsea.api.evaluate import build_design, requirement_set
from magsea.api.jobs import JobContext, JobManager, Store
from magsea.api.schemas.common import Accepted, Id, errors
from magsea.api.schemas.sweeps import SweepCreate, SweepOut, SweepSummary, sweep_summary
from magsea.core.sweep import AXES, InlineExecutor, SweepSpec, run_sweep, sweep_from_dict
from magsea.db import repo
from magsea.db.models import FINAL_STATUSES
from magsea.db.session import session_scope
from magsea.errors import ConflictError, InputError, MagseaError, NotFoundError

router = APIRouter(tags=["sweeps"])
log = logging.getLogger("magsea.api")

DEFAULT_PRESET = "okken2021-prototype"


def _plain(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if hasattr(value, "item"):  # numpy scalar
        return _plain(value.item())
    return value


def _spec(session: Session, body: SweepCreate, max_designs: int) -> tuple[SweepSpec, dict]:
    if body.preset is None and body.design is None and body.magnet_id is None:
        body = body.model_copy(update={"preset": DEFAULT_PRESET})
    base = build_design(session, body)
    reqs = requirement_set(session, body.requirement_set_id, body.requirements)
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
        msg = (
            f"Input sweep must have at most {max_designs} designs (MAGSEA_MAX_SWEEP_DESIGNS); "
            f"instead received {spec.size}."
        )
        raise InputError(msg, field="grid" if body.grid else "samples", value=spec.size)
    return spec, {"base": base.to_dict(), "sweep": sweep}


#: Designs per chunk; sweeps of more than two chunks run in worker processes.
CHUNK_SIZE = 4096


def _sweep_work(sweep_id: int, spec: SweepSpec, jobs: JobManager) -> Any:
    def work(ctx: JobContext) -> Store:
        large = spec.size > 2 * CHUNK_SIZE and spec.force_model == "scaled"
        pool = jobs.process_pool() if large else None
        try:
            result = run_sweep(
                spec,
                progress=ctx.progress,
                cancel=ctx.cancelled,
                executor=pool or InlineExecutor(),
                chunk_size=CHUNK_SIZE,
            )
        except BrokenProcessPool:
            # A worker process died (or could not start): evaluate here instead.
            assert pool is not None
            log.warning("sweep %s: worker processes failed; evaluating in this process", sweep_id)
            jobs.discard_process_pool(pool)
            result = run_sweep(
                spec,
                progress=ctx.progress,
                cancel=ctx.cancelled,
                executor=InlineExecutor(),
                chunk_size=CHUNK_SIZE,
            )
        rows = [{k: _plain(v) for k, v in row.items()} for row in result.rows]

        def store(session: Session) -> None:
            repo.add_sweep_rows(session, sweep_id=sweep_id, rows=rows)

        return store

    return work


@router.post(
    "/sweeps",
    status_code=202,
    summary="Start a design sweep in the background",
    responses=errors(401, 404, 422),
)
def create_sweep(
    body: SweepCreate,
    session: SessionDep,
    jobs: JobsDep,
    settings: SettingsDep,
    background: BackgroundTasks,
) -> Accepted:
    """Validate a sweep, store it and queue it; poll it or watch its websocket."""
    spec, stored = _spec(session, body, settings.max_sweep_designs)
    record = repo.create_sweep(session, spec=stored, n_designs=spec.size, name=body.name)
    # Queued once the request's transaction has committed.
    background.add_task(jobs.submit, "sweep", record.id, _sweep_work(record.id, spec, jobs))
    return Accepted(
        id=record.id,
        status="queued",
        url=f"/api/sweeps/{record.id}",
        progress_url=f"/api/sweeps/{record.id}/progress",
    )


@router.get("/sweeps", summary="List sweeps, newest first")
def list_sweeps(session: SessionDep) -> list[SweepSummary]:
    """List every sweep with its status (without rows)."""
    return [SweepSummary.model_validate(sweep_summary(r)) for r in repo.list_sweeps(session)]


@router.get(
    "/sweeps/{sweep_id}",
    summary="A sweep's status, progress and (when done) a page of its rows",
    responses=errors(404, 422),
)
def get_sweep(
    sweep_id: Id,
    session: SessionDep,
    offset: int = Query(default=0, ge=0, le=2_000_000),
    limit: int = Query(default=100, ge=1, le=1000),
) -> SweepOut:
    """Return a sweep; rows are paged with ``offset`` and ``limit``."""
    record = repo.get_sweep(session, sweep_id=sweep_id)
    rows = repo.list_sweep_rows(session, sweep_id=sweep_id, offset=offset, limit=limit)
    return SweepOut.model_validate(
        {
            **sweep_summary(record),
            "spec": record.spec,
            "offset": offset,
            "limit": limit,
            "rows": [r.data for r in rows],
        }
    )


@router.get(
    "/sweeps/{sweep_id}/export.csv",
    summary="Export every row of a sweep as CSV",
    response_class=Response,
    responses={200: {"content": {"text/csv": {}}, "description": "CSV"}} | errors(404, 409, 422),
)
def export_sweep_csv(sweep_id: Id, session: SessionDep) -> Response:
    """All rows of a finished sweep, one line per design, units in the column names."""
    record = repo.get_sweep(session, sweep_id=sweep_id)
    if record.status != "done":
        msg = f"Sweep {sweep_id} is {record.status}; only a finished sweep can be exported."
        raise ConflictError(msg, field="status", value=record.status)
    rows = [r.data for r in repo.list_sweep_rows(session, sweep_id=sweep_id, limit=None)]
    buf = io.StringIO()
    columns = list(rows[0]) if rows else []
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return Response(
        buf.getvalue(),
        media_type="text/csv",
        headers={"Content-Disposition": f'attachment; filename="sweep-{sweep_id}.csv"'},
    )


@router.delete(
    "/sweeps/{sweep_id}",
    status_code=202,
    summary="Cancel a running sweep, or delete a finished one",
    responses={204: {"description": "Deleted"}} | errors(401, 404),
)
def delete_sweep(sweep_id: Id, session: SessionDep, jobs: JobsDep) -> Response:
    """Cancel a queued or running sweep (202, rows so far are dropped); delete a finished
    one with its rows (204)."""
    record = repo.get_sweep(session, sweep_id=sweep_id)
    if record.status not in FINAL_STATUSES:
        jobs.cancel("sweep", sweep_id)
        summary = SweepSummary.model_validate(sweep_summary(record))
        return JSONResponse(summary.model_dump(mode="json") | {"status": "cancelled"}, 202)
    repo.delete_sweep(session, sweep_id=sweep_id)
    return Response(status_code=204)


@router.websocket("/sweeps/{sweep_id}/progress")
async def sweep_progress(websocket: WebSocket, sweep_id: Id) -> None:
    """Push ``{id, kind, status, progress, error}`` until the sweep is final."""
    await watch_job(websocket, "sweep", sweep_id)


async def watch_job(websocket: WebSocket, kind: str, job_id: int) -> None:
    """Serve a job's progress websocket (close code 4404 when the job does not exist)."""
    context = get_context(websocket)

    def snapshot() -> dict[str, Any]:
        with session_scope(context.session_factory) as session:
            if kind == "sweep":
                record: Any = repo.get_sweep(session, sweep_id=job_id)
            else:
                record = repo.get_simulation_run(session, run_id=job_id)
            return {
                "id": record.id,
                "kind": kind,
                "status": record.status,
                "progress": record.progress,
                "error": record.error,
            }

    await websocket.accept()
    try:
        await run_in_threadpool(snapshot)
    except NotFoundError as exc:
        await websocket.close(code=4404, reason=exc.message[:120])
        return
    try:
        async for message in context.jobs.watch(kind, job_id, snapshot):
            await websocket.send_json(message)
    except WebSocketDisconnect:
        return
    await websocket.close(code=1000)
