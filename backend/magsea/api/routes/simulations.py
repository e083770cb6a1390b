"""/api/simulations: closed-loop simulations, stored with their inputs."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, BackgroundTasks, Response, WebSocket

from magsea.api.deps import DbDep, JobsDep, SettingsDep
from magsea.api.jobs import cancel_or_delete, watch_job
from magsea.api.schemas.common import Accepted, Id, errors
from magsea.api.schemas.simulations import (
    SimulationCreate,
    SimulationOut,
    SimulationSummary,
    run_summary,
)
from magsea.api.services.dynamic_analysis import ANALYSIS_KIND
from magsea.api.services.simulations import (
    simulation_out,
    simulation_summary,
    start_paper,
    start_simulation,
)
from magsea.api.services.verify import VERIFY_KIND, start_verify
from magsea.db import repo
from magsea.errors import input_error

router = APIRouter(tags=["simulations"])


@router.post(
    "/simulations",
    status_code=201,
    summary="Run a simulation (plant, spring, controller, scenario); long runs become jobs",
    response_model=SimulationOut,
    responses={202: {"model": Accepted, "description": "Started as a job"}} | errors(401, 404, 422),
)
def create_simulation(
    body: SimulationCreate,
    db: DbDep,
    jobs: JobsDep,
    settings: SettingsDep,
    background: BackgroundTasks,
) -> Any:
    """Simulate now (201 with the result) or, for long runs, as a job (202)."""
    return start_simulation(body, db, jobs, settings, background)


@router.get("/simulations", summary="List simulation runs, newest first")
def list_simulations(db: DbDep) -> list[SimulationSummary]:
    """List stored runs (simulations and paper comparisons) without their results."""
    # 3-D verifications and dynamic-run analyses share the table but are the element's
    # (/api/element/verify) and the dynamic bench's (/api/dynamic/analyses)
    return [
        SimulationSummary.model_validate(run_summary(r))
        for r in repo.list_simulation_runs(db)
        if r.kind not in (VERIFY_KIND, ANALYSIS_KIND)
    ]


@router.get(
    "/simulations/{run_id}",
    summary="A simulation run: status, inputs and result",
    responses=errors(404),
)
def get_simulation(run_id: Id, db: DbDep) -> SimulationOut:
    """Return a stored run with its inputs and result."""
    return simulation_out(repo.get_simulation_run(db, run_id=run_id))


@router.post(
    "/simulations/{run_id}/repeat",
    status_code=201,
    summary="Run a stored simulation again with the same inputs",
    response_model=SimulationOut,
    responses={202: {"model": Accepted, "description": "Started as a job"}} | errors(401, 404, 422),
)
def repeat_simulation(
    run_id: Id,
    db: DbDep,
    jobs: JobsDep,
    settings: SettingsDep,
    background: BackgroundTasks,
) -> Any:
    """Repeat a stored simulation (a new run with the stored inputs)."""
    record = repo.get_simulation_run(db, run_id=run_id)
    if record.kind == VERIFY_KIND:
        return start_verify(record.inputs, db, jobs, background, settings.max_verify_cost_s)
    if record.kind == ANALYSIS_KIND:
        raise input_error(
            "run_id",
            "name a simulation (repeat an analysis with POST /api/dynamic/runs/{id}/analysis)",
            run_id,
        )
    if record.kind != "simulation":
        return start_paper(record.inputs, db, jobs, background, settings)
    body = SimulationCreate.model_validate(record.inputs)
    return start_simulation(body, db, jobs, settings, background)


@router.delete(
    "/simulations/{run_id}",
    status_code=202,
    summary="Cancel a queued or running simulation, or delete a finished one",
    responses={204: {"description": "Deleted"}} | errors(401, 404),
)
def delete_simulation(run_id: Id, db: DbDep, jobs: JobsDep) -> Response:
    """Cancel an active run (202; a running integration finishes but is discarded) or
    delete a finished one (204)."""
    return cancel_or_delete(db, jobs, "simulation", run_id, simulation_summary)


@router.websocket("/simulations/{run_id}/progress")
async def simulation_progress(websocket: WebSocket, run_id: Id, jobs: JobsDep) -> None:
    """Push ``{id, kind, status, progress, error}`` until the run is final."""
    await watch_job(websocket, jobs, "simulation", run_id)
