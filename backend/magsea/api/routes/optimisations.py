"""/api/optimisations: design synthesis as long background jobs, with websocket progress."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, BackgroundTasks, Response, WebSocket

from magsea.api.deps import ComputeDep, DbDep, JobsDep, SettingsDep
from magsea.api.jobs import cancel_or_delete, watch_job
from magsea.api.schemas.common import Accepted, Id, errors
from magsea.api.schemas.optimisations import (
    OptimisationCreate,
    OptimisationOut,
    OptimisationSummary,
    optimisation_summary,
)
from magsea.api.services.optimisations import options, start_optimisation
from magsea.db import repo

router = APIRouter(tags=["optimisations"])


@router.post(
    "/optimisations",
    status_code=202,
    summary="Start a design optimisation in the background",
    responses=errors(401, 404, 422),
)
def create_optimisation(
    body: OptimisationCreate,
    db: DbDep,
    jobs: JobsDep,
    compute: ComputeDep,
    settings: SettingsDep,
    background: BackgroundTasks,
) -> Accepted:
    """Validate an optimisation, store it and queue it; poll it or watch its websocket."""
    limit = settings.max_optimisation_evaluations
    return start_optimisation(body, db, jobs, compute, limit, background)


@router.get("/optimisations", summary="List optimisations, newest first")
def list_optimisations(db: DbDep) -> list[OptimisationSummary]:
    """List every optimisation with its status (without results)."""
    return [
        OptimisationSummary.model_validate(optimisation_summary(r))
        for r in repo.list_optimisations(db)
    ]


@router.get("/optimisations/options", summary="What an optimisation can be asked for")
def optimisation_options(settings: SettingsDep) -> dict[str, Any]:
    """Objective metrics with units, variables with default ranges and limits, the magnet
    catalogue, grades, magnet types, requirement sets and the largest budget."""
    return options(settings.max_optimisation_evaluations)


@router.get(
    "/optimisations/{optimisation_id}",
    summary="An optimisation's status, progress and (when done) its result",
    responses=errors(404, 422),
)
def get_optimisation(optimisation_id: Id, db: DbDep) -> OptimisationOut:
    """Return an optimisation with its inputs and result."""
    record = repo.get_optimisation(db, optimisation_id=optimisation_id)
    return OptimisationOut.model_validate(
        {**optimisation_summary(record), "spec": record.spec, "result": record.result}
    )


@router.delete(
    "/optimisations/{optimisation_id}",
    status_code=202,
    summary="Cancel a running optimisation, or delete a finished one",
    responses={204: {"description": "Deleted"}} | errors(401, 404),
)
def delete_optimisation(optimisation_id: Id, db: DbDep, jobs: JobsDep) -> Response:
    """Cancel a queued or running optimisation (202), delete a finished one (204)."""
    return cancel_or_delete(
        db, jobs, "optimisation", optimisation_id,
        lambda r: OptimisationSummary.model_validate(optimisation_summary(r)),
    )  # fmt: skip


@router.websocket("/optimisations/{optimisation_id}/progress")
async def optimisation_progress(websocket: WebSocket, optimisation_id: Id, jobs: JobsDep) -> None:
    """Push ``{id, kind, status, progress, error}`` until the optimisation is final."""
    await watch_job(websocket, jobs, "optimisation", optimisation_id)
