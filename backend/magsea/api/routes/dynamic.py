"""/api/dynamic: the dynamic bench (connect, run, stop, runs, frames, live stream).

``WS /api/dynamic/stream`` sends ``{"type": "frames", "frames": [...], "dropped": n}``
(every k-th frame, about 100 per second; ``stored`` tells whether a frame belongs to a
run and is in the database) and ``{"type": "status", "status": {...}}`` when the
connection or a run changes (``status.last_run`` says how the last run ended and why).
"""

from __future__ import annotations

import asyncio
from typing import Annotated, Any

from fastapi import APIRouter, Query, Response, WebSocket
from starlette.concurrency import run_in_threadpool

from magsea.api.deps import ContextDep, DbDep, SettingsDep, get_context
from magsea.api.responses import attachment
from magsea.api.schemas.common import Id, errors
from magsea.api.schemas.dynamic import DynamicConnectIn, DynamicRunIn
from magsea.api.security import accept_websocket
from magsea.api.services import dynamic as service
from magsea.api.streaming import pump, refuse
from magsea.db import dynamic_repo

router = APIRouter(tags=["dynamic bench"])


@router.get("/dynamic/status", summary="Connection, board handshake, counters, the run")
def status(context: ContextDep) -> dict[str, Any]:
    """The dynamic bench's state."""
    return service.running_bench(context).status()


@router.post(
    "/dynamic/connect",
    summary="Open the board ('emulator' or an allow-listed port) and shake hands",
    responses=errors(409, 422, 503),
)
def connect(body: DynamicConnectIn, context: ContextDep) -> dict[str, Any]:
    """Connect; the handshake states the board's protocol, firmware and rate."""
    return service.running_bench(context).connect(body.port)


@router.post("/dynamic/disconnect", summary="Stop any run (motor off) and close the board")
def disconnect(context: ContextDep) -> dict[str, Any]:
    """Disconnect."""
    bench = service.running_bench(context)
    bench.disconnect()
    return bench.status()


@router.post(
    "/dynamic/runs",
    status_code=201,
    summary="Run an experiment (connects to the emulator if nothing is connected)",
    responses=errors(409, 422, 503),
)
def create_run(body: DynamicRunIn, context: ContextDep, db: DbDep) -> dict[str, Any]:
    """Check the limits, store the run, start it; frames arrive on the stream."""
    bench = service.running_bench(context)
    run_id = service.start_run(bench, body)
    return dynamic_repo.run_out(dynamic_repo.get_run(db, run_id=run_id))


@router.post("/dynamic/stop", summary="Stop the running experiment (motor off)")
def stop(context: ContextDep) -> dict[str, Any]:
    """Stop; the run ends 'stopped' with every frame received so far stored."""
    bench = service.running_bench(context)
    run_id = bench.stop_run()
    if run_id is not None:
        bench.wait_run(run_id, 10.0)
    return {"run_id": run_id, "status": bench.status()}


@router.get("/dynamic/runs", summary="Stored runs, newest first")
def list_runs(
    db: DbDep,
    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
    offset: Annotated[int, Query(ge=0)] = 0,
) -> list[dict[str, Any]]:
    """List runs."""
    return [dynamic_repo.run_out(r) for r in dynamic_repo.list_runs(db, limit=limit, offset=offset)]


@router.get("/dynamic/runs/{run_id}", summary="One run", responses=errors(404))
def get_run(run_id: Id, db: DbDep) -> dict[str, Any]:
    """A run: request, board, limits, counters, outcome (and the emulator's truth)."""
    return dynamic_repo.run_out(dynamic_repo.get_run(db, run_id=run_id))


@router.delete(
    "/dynamic/runs/{run_id}", status_code=204, summary="Delete a run", responses=errors(404, 409)
)
def delete_run(run_id: Id, db: DbDep, settings: SettingsDep) -> None:
    """Delete a finished run and its frames."""
    dynamic_repo.delete_run(db, run_id=run_id, data_dir=settings.data_dir)


@router.get(
    "/dynamic/runs/{run_id}/frames",
    summary="A page of a run's frames as SI columns",
    responses=errors(404),
)
def frames(
    run_id: Id,
    db: DbDep,
    settings: SettingsDep,
    offset: Annotated[int, Query(ge=0, le=2**31)] = 0,
    limit: Annotated[int, Query(ge=1, le=100_000)] = 10_000,
) -> dict[str, Any]:
    """Samples ``offset .. offset + limit``: time, set-point, torque, deflection, currents."""
    return service.frames_page(
        db, run_id=run_id, data_dir=settings.data_dir, offset=offset, limit=limit
    )


@router.get(
    "/dynamic/runs/{run_id}/frames.csv",
    summary="Every frame of a run as CSV",
    response_class=Response,
    responses={200: {"content": {"text/csv": {}}, "description": "CSV"}} | errors(404, 422),
)
def frames_csv(run_id: Id, db: DbDep, settings: SettingsDep) -> Response:
    """Download the frames (SI columns)."""
    text = service.frames_csv(db, run_id=run_id, data_dir=settings.data_dir)
    return Response(text, media_type="text/csv", headers=attachment(f"dynamic-run-{run_id}.csv"))


@router.websocket("/dynamic/stream")  # messages: see the module docstring
async def stream(websocket: WebSocket) -> None:
    """Live frames (decimated) and status messages."""
    context = get_context(websocket)
    bench = context.services.get(service.SERVICE_NAME)
    await accept_websocket(websocket)
    if bench is None:
        await refuse(websocket, "The dynamic-bench service is not running.")
        return
    sub = await run_in_threadpool(bench.subscribe, asyncio.get_running_loop())

    def batch(items: str, dropped: int) -> str:
        return f'{{"type":"frames","dropped":{dropped},"frames":[{items}]}}'

    await pump(websocket, sub, bench.unsubscribe, batch)
