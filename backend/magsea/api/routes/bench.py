"""/api/bench: ports, connection, live readings (REST and websocket), tare, calibrations
and the emulator's controls.

``WS /api/bench/stream`` sends ``{"type": "readings", "readings": [...], "dropped": n,
"sent_at": t}`` (``dropped`` counts the readings this client lost because it read too
slowly; ``sent_at`` is the server's clock) and ``{"type": "status", "status": {...}}``
when the port's state changes. ``?queue=N`` sets the client's queue length.
"""

from __future__ import annotations

import asyncio
import time
from typing import Annotated, Any

from fastapi import APIRouter, Query, WebSocket
from starlette.concurrency import run_in_threadpool

from magsea.api.deps import AcquisitionDep, ContextDep, DbDep, get_context
from magsea.api.schemas.bench import (
    ActiveCalibrationIn,
    CalibrationIn,
    ConnectIn,
    DeflectionIn,
    PlugIn,
    ReadingsOut,
    TareIn,
)
from magsea.api.schemas.common import MAX_ID, Id, errors
from magsea.api.security import accept_websocket
from magsea.api.services import bench as service
from magsea.api.services.bench import calibration_out, connected_emulator
from magsea.api.streaming import pump, refuse
from magsea.bench.acquisition import reading_to_dict
from magsea.bench.calibration import (
    calibrate,
    tare,
)
from magsea.bench.source import PortIdentity
from magsea.db import bench_repo
from magsea.db.session import session_scope
from magsea.errors import ConflictError, InputError

router = APIRouter(tags=["bench"])


# --- ports and connection ----------------------------------------------------------------


@router.get("/bench/ports", summary="Serial ports with USB identity, plus the emulator")
def list_ports(acq: AcquisitionDep) -> list[dict[str, Any]]:
    """List the serial ports; ``allowed`` tells whether the allow-list lets one be opened."""
    return acq.ports()


@router.post(
    "/bench/connect",
    summary="Open a serial port (allow-listed path, 'emulator' or USB identity)",
    responses=errors(401, 409, 422, 503),
)
def connect(body: ConnectIn, acq: AcquisitionDep) -> dict[str, Any]:
    """Connect; the source keeps reconnecting with backoff until disconnected."""
    identity = None
    if body.vid is not None and body.pid is not None:
        identity = PortIdentity(body.vid, body.pid, body.serial_number)
    acq.connect(port=body.port, identity=identity, baud=body.baud, check_torque=body.check_torque)
    acq.wait_for_state("connected", timeout_s=1.0)
    return acq.status()


@router.post("/bench/disconnect", summary="Close the serial port")
def disconnect(acq: AcquisitionDep) -> dict[str, Any]:
    """Stop reading; everything received so far is stored."""
    acq.disconnect()
    return acq.status()


@router.get("/bench/status", summary="Connection state, counters, calibration and drift")
def status(acq: AcquisitionDep) -> dict[str, Any]:
    """State of the port (connected, reconnecting, error text), counters and zero drift."""
    return acq.status()


# --- readings ------------------------------------------------------------------------


@router.get(
    "/bench/readings",
    summary="Stored readings after an id (HTTP fallback of the websocket)",
    responses=errors(422),
)
def readings(
    db: DbDep,
    since: Annotated[
        int, Query(ge=0, le=MAX_ID, description="Return readings with id > since.")
    ] = 0,
    limit: Annotated[int, Query(ge=1, le=10_000)] = 1000,
    include_rejected: bool = True,
) -> ReadingsOut:
    """Readings in id order, each with counts, our torque and the firmware's torque."""
    rows = bench_repo.list_readings(
        db, since_id=since, limit=limit, include_rejected=include_rejected
    )
    out = [reading_to_dict(bench_repo.reading_row(r)) for r in rows]
    return ReadingsOut.model_validate({"readings": out, "last_id": out[-1]["id"] if out else since})


@router.websocket("/bench/stream")  # messages: see the module docstring
async def stream(websocket: WebSocket) -> None:
    """Live readings and status messages; a slow client loses its own oldest readings."""
    acq = service.running_acquisition(get_context(websocket))
    await accept_websocket(websocket)
    if acq is None:
        await refuse(websocket, "The bench service is not running.")
        return
    try:
        maxlen = int(websocket.query_params.get("queue", "0")) or None
    except ValueError:
        maxlen = None
    if maxlen is not None:
        maxlen = max(10, min(maxlen, 100_000))
    sub = acq.subscribe(asyncio.get_running_loop(), maxlen)

    def batch(items: str, dropped: int) -> str:
        return (f'{{"type":"readings","dropped":{dropped},"sent_at":{time.time()!r},'
                f'"readings":[{items}]}}')  # fmt: skip

    await pump(websocket, sub, acq.unsubscribe, batch)


# --- tare and calibrations ----------------------------------------------------------------


@router.post(
    "/bench/tare",
    summary="Zero the load cell with the element at rest",
    description="Median of the next (or the last) readings after a steadiness check, stored "
    "as a new calibration (the active one's slope, the new zero) and applied from now on.",
    responses=errors(401, 409, 422, 503),
)
async def tare_route(body: TareIn, acq: AcquisitionDep, context: ContextDep) -> dict[str, Any]:
    """Tare from the median of steady readings; stored as a new calibration and applied."""
    if body.use_recent:
        rows = acq.recent_counts(body.count)
        if len(rows) < body.count:
            raise InputError(
                f"Input count must not exceed the readings received so far ({len(rows)}); "
                f"instead received {body.count}.",
                field="count",
                value=body.count,
            )
    else:
        on_open = None
        if body.press_emulator:
            emu = connected_emulator(acq, button=True)

            def on_open() -> None:
                for _ in range(body.count):
                    emu.press()

        rows = await acq.collect(count=body.count, timeout_s=body.timeout_s, on_open=on_open)
    result = tare([r["counts"] for r in rows], max_spread_counts=body.max_spread_counts)
    parent_id = acq.active_calibration.calibration_id

    def store() -> dict[str, Any]:
        with session_scope(context.session_factory) as db:
            rec = service.store_tare(
                db, parent_id=parent_id, result=result, reading_ids=[r["id"] for r in rows]
            )
            service.activate_calibration(db, acq, rec)
            return {"tare": result.to_dict(), "calibration": calibration_out(rec)}

    return await run_in_threadpool(store)


@router.get("/bench/calibrations", summary="Stored calibrations with their runs")
def list_calibrations(db: DbDep) -> list[dict[str, Any]]:
    """Every calibration, oldest first."""
    return [calibration_out(r) for r in bench_repo.list_calibrations(db)]


@router.get(
    "/bench/calibrations/{calibration_id}",
    summary="One calibration with its runs",
    responses=errors(404),
)
def get_calibration(calibration_id: Id, db: DbDep) -> dict[str, Any]:
    """A calibration, its runs and its fit report."""
    return calibration_out(bench_repo.get_calibration(db, calibration_id=calibration_id))


@router.post(
    "/bench/calibrations",
    summary="Fit and store a linear calibration from reference runs",
    description="Each run is fitted and the lines are averaged; the report holds every run's "
    "fit, the spread between the runs at the ends of the range and the residuals.",
    status_code=201,
    responses=errors(401, 422),
)
def create_calibration(body: CalibrationIn, db: DbDep, context: ContextDep) -> dict[str, Any]:
    """Fit every run, average the lines, report the fits, the spread and the residuals."""
    runs = service.calibration_runs(body)
    result = calibrate(runs)
    rec = service.store_calibration(db, name=body.name, result=result, notes=body.notes)
    if body.activate:
        service.activate_calibration(db, service.running_acquisition(context), rec)
    return calibration_out(rec)


@router.delete(
    "/bench/calibrations/{calibration_id}",
    summary="Delete a calibration no session uses",
    status_code=204,
    responses=errors(401, 404, 409),
)
def delete_calibration(calibration_id: Id, db: DbDep, acq: AcquisitionDep) -> None:
    """Refused while a session uses it or it is the active calibration."""
    if acq.active_calibration.calibration_id == calibration_id:
        raise ConflictError(
            f"Calibration {calibration_id} is the active calibration; activate another first.",
            field="calibration_id",
            value=calibration_id,
        )
    bench_repo.delete_calibration(db, calibration_id=calibration_id)


@router.post(
    "/bench/calibration",
    summary="Choose the calibration applied to incoming readings",
    responses=errors(401, 404, 422),
)
def activate_calibration(
    body: ActiveCalibrationIn, db: DbDep, acq: AcquisitionDep
) -> dict[str, Any]:
    """null selects the firmware's own calibration; the choice is kept across restarts."""
    rec = None
    if body.calibration_id is not None:
        rec = bench_repo.get_calibration(db, calibration_id=body.calibration_id)
    service.activate_calibration(db, acq, rec)
    return acq.status()


# --- emulator ----------------------------------------------------------------------------


@router.post(
    "/bench/emulator/deflection",
    summary="Move the emulated pointer (emulator only)",
    responses=errors(401, 409, 422),
)
def emulator_deflection(body: DeflectionIn, acq: AcquisitionDep) -> dict[str, Any]:
    """Set the deflection in degrees at the edge; returns the model torque there."""
    emu = connected_emulator(acq)
    torque = emu.set_deflection(body.deflection_deg)
    return {"deflection_deg": emu.deflection_deg, "model_torque_nm": torque}


@router.post(
    "/bench/emulator/press",
    summary="Press the emulated board's button (button mode)",
    responses=errors(401, 409, 422),
)
def emulator_press(acq: AcquisitionDep) -> dict[str, Any]:
    """One reading follows after the firmware's averaging (10 x 100 ms, time-scaled)."""
    emu = connected_emulator(acq)
    if emu.config.mode != "button":
        raise ConflictError(
            "The emulator streams continuously; it has no button to press.", field="mode"
        )
    emu.press()
    return {"pressed": True, "deflection_deg": emu.deflection_deg}


@router.post(
    "/bench/emulator/plug",
    summary="Unplug or replug the emulated board (a new pty path, the same USB identity)",
    responses=errors(401, 409),
)
def emulator_plug(body: PlugIn, acq: AcquisitionDep) -> dict[str, Any]:
    """Try the reconnect: the source finds the board again by its USB identity."""
    emu = acq.emulator
    if emu is None:
        raise ConflictError("The emulator is not running.", field="port")
    if body.plugged:
        emu.replug()
    else:
        emu.unplug()
    return {"plugged": emu.plugged, "path": emu.path}
