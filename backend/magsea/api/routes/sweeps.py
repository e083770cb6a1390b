"""/api/sweeps: design sweeps as background jobs, with websocket progress."""

from __future__ import annotations

from fastapi import APIRouter, BackgroundTasks, Query, Response, WebSocket
from fastapi.responses import StreamingResponse

from magsea.api.deps import ComputeDep, DbDep, JobsDep, SettingsDep
from magsea.api.jobs import cancel_or_delete, watch_job
from magsea.api.responses import attachment
from magsea.api.schemas.common import Accepted, Id, errors
from magsea.api.schemas.sweeps import SweepCreate, SweepOut, SweepSummary, sweep_summary
from magsea.api.services.sweeps import remove_results, start_sweep, sweep_csv, sweep_rows
from magsea.db import repo

router = APIRouter(tags=["sweeps"])


@router.post(
    "/sweeps",
    status_code=202,
    summary="Start a design sweep in the background",
    responses=errors(401, 404, 422),
)
def create_sweep(
    body: SweepCreate,
    db: DbDep,
    jobs: JobsDep,
    compute: ComputeDep,
    settings: SettingsDep,
    background: BackgroundTasks,
) -> Accepted:
    """Validate a sweep, store it and queue it; poll it or watch its websocket."""
    return start_sweep(body, db, jobs, compute, settings, background)


@router.get("/sweeps", summary="List sweeps, newest first")
def list_sweeps(db: DbDep) -> list[SweepSummary]:
    """List every sweep with its status (without rows)."""
    return [SweepSummary.model_validate(sweep_summary(r)) for r in repo.list_sweeps(db)]


@router.get(
    "/sweeps/{sweep_id}",
    summary="A sweep's status, progress and (when done) a page of its rows",
    responses=errors(404, 422),
)
def get_sweep(
    sweep_id: Id,
    db: DbDep,
    settings: SettingsDep,
    offset: int = Query(default=0, ge=0, le=2_000_000),
    limit: int = Query(default=100, ge=1, le=1000),
) -> SweepOut:
    """Return a sweep; rows are paged with ``offset`` and ``limit``."""
    record = repo.get_sweep(db, sweep_id=sweep_id)
    rows = sweep_rows(db, settings, record, offset=offset, limit=limit)
    page = {"spec": record.spec, "offset": offset, "limit": limit, "rows": rows}
    return SweepOut.model_validate(sweep_summary(record) | page)


@router.get(
    "/sweeps/{sweep_id}/export.csv",
    summary="Export every row of a sweep as CSV",
    response_class=Response,
    responses={200: {"content": {"text/csv": {}}, "description": "CSV"}} | errors(404, 409, 422),
)
def export_sweep_csv(sweep_id: Id, db: DbDep, settings: SettingsDep) -> Response:
    """All rows of a finished sweep, one line per design, units in the column names."""
    record = repo.get_sweep(db, sweep_id=sweep_id)
    return StreamingResponse(
        sweep_csv(db, settings, record),
        media_type="text/csv",
        headers=attachment(f"sweep-{sweep_id}.csv"),
    )


@router.delete(
    "/sweeps/{sweep_id}",
    status_code=202,
    summary="Cancel a running sweep, or delete a finished one",
    responses={204: {"description": "Deleted"}} | errors(401, 404),
)
def delete_sweep(
    sweep_id: Id, db: DbDep, jobs: JobsDep, settings: SettingsDep, background: BackgroundTasks
) -> Response:
    """Cancel a queued or running sweep (202, rows so far are dropped); delete a finished
    one with its rows (204)."""
    response = cancel_or_delete(
        db, jobs, "sweep", sweep_id, lambda r: SweepSummary.model_validate(sweep_summary(r))
    )
    if response.status_code == 204:  # the file goes once the deletion is committed
        background.add_task(remove_results, settings, sweep_id)
    return response


@router.websocket("/sweeps/{sweep_id}/progress")
async def sweep_progress(websocket: WebSocket, sweep_id: Id, jobs: JobsDep) -> None:
    """Push ``{id, kind, status, progress, error}`` until the sweep is final."""
    await watch_job(websocket, jobs, "sweep", sweep_id)
