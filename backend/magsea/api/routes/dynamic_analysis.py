"""/api/dynamic/.../analysis and identify: what a stored dynamic-bench run measured.

The analysis (frequency response or step metrics, the simulator's prediction of the
same experiment on the same axes, and the identification) is a job; identification
alone answers at once and, given a name, saves a plant parameter set that the Control
and Simulation pages pick.
"""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, BackgroundTasks, Response, WebSocket
from fastapi.responses import JSONResponse

from magsea.api.deps import DbDep, JobsDep, SettingsDep
from magsea.api.jobs import cancel_or_delete, watch_job
from magsea.api.schemas.common import Accepted, Id, errors
from magsea.api.schemas.dynamic_analysis import AnalysisIn, IdentifyIn
from magsea.api.schemas.simulations import SimulationOut
from magsea.api.services.dynamic_analysis import ANALYSIS_KIND, identify_run, start_analysis
from magsea.api.services.simulations import simulation_out, simulation_summary
from magsea.db import repo
from magsea.errors import NotFoundError

router = APIRouter(tags=["dynamic bench"])


def _record(db: Any, analysis_id: int) -> Any:
    record = repo.get_simulation_run(db, run_id=analysis_id)
    if record.kind != ANALYSIS_KIND:
        msg = f"Input analysis_id must name a dynamic-run analysis; instead received {analysis_id}."
        raise NotFoundError(msg, field="analysis_id", value=analysis_id)
    return record


@router.post(
    "/dynamic/runs/{run_id}/analysis",
    status_code=202,
    summary="Analyse a stored run against the simulator's prediction (a job)",
    response_model=Accepted,
    responses=errors(401, 404, 409, 422),
)
def create_analysis(
    run_id: Id,
    db: DbDep,
    jobs: JobsDep,
    settings: SettingsDep,
    background: BackgroundTasks,
    body: AnalysisIn | None = None,
) -> JSONResponse:
    """Queue an analysis; poll /api/dynamic/analyses/{id} or watch its websocket."""
    return start_analysis(
        db, run_id=run_id, body=body or AnalysisIn(), data_dir=settings.data_dir,
        jobs=jobs, background=background,
    )  # fmt: skip


@router.get(
    "/dynamic/analyses/{analysis_id}",
    summary="An analysis of a dynamic run: status, inputs and result",
    responses=errors(404),
)
def get_analysis(analysis_id: Id, db: DbDep) -> SimulationOut:
    """Return an analysis with its inputs and (when done) its result."""
    return simulation_out(_record(db, analysis_id))


@router.delete(
    "/dynamic/analyses/{analysis_id}",
    status_code=202,
    summary="Cancel a running analysis, or delete a finished one",
    responses={204: {"description": "Deleted"}} | errors(401, 404),
)
def delete_analysis(analysis_id: Id, db: DbDep, jobs: JobsDep) -> Response:
    """Cancel an active analysis (202) or delete a finished one (204)."""
    _record(db, analysis_id)
    return cancel_or_delete(db, jobs, "simulation", analysis_id, simulation_summary)


@router.websocket("/dynamic/analyses/{analysis_id}/progress")
async def analysis_progress(websocket: WebSocket, analysis_id: Id, jobs: JobsDep) -> None:
    """Push ``{id, kind, status, progress, error}`` until the analysis is final."""
    await watch_job(websocket, jobs, "simulation", analysis_id)


@router.post(
    "/dynamic/runs/{run_id}/identify",
    summary="Identify the plant of a stored run; save it as a plant parameter set if named",
    responses=errors(401, 404, 409, 422),
)
def identify(
    run_id: Id, db: DbDep, settings: SettingsDep, body: IdentifyIn | None = None
) -> dict[str, Any]:
    """Fit inertia, damping, friction, delay and the spring; with a name, save the set."""
    return identify_run(db, run_id=run_id, body=body or IdentifyIn(), data_dir=settings.data_dir)
