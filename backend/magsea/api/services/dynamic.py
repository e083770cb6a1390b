"""The dynamic bench as an app service, and what its routes need.

The bench (:class:`magsea.bench.dynamic.acquisition.DynamicBench`) starts with the app
(its writer thread) but opens no port until asked: a run connects to the built-in
emulator when nothing is connected, so a 2 kHz emulator does not run in every server.
A test may put its own :class:`DynamicOptions` in ``context.services["dynamic_options"]``
before the app starts.
"""

from __future__ import annotations

import io
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from sqlalchemy.orm import Session
from starlette.concurrency import run_in_threadpool

from magsea.api.schemas.dynamic import DynamicRunIn
from magsea.bench.dynamic.acquisition import DynamicBench, RunRequest, SafetyLimits, si_columns
from magsea.bench.dynamic.emulator import DynamicEmulatorConfig
from magsea.core.excitation import parse_excitation
from magsea.db import dynamic_repo
from magsea.errors import ConflictError, input_error

if TYPE_CHECKING:
    from magsea.api.deps import AppContext

SERVICE_NAME = "dynamic"
#: SI columns of the frames endpoints, in order.
FRAME_FIELDS = (
    "sample", "time_s", "setpoint", "torque_nm", "deflection_rad", "motor_angle_rad",
    "output_angle_rad", "current_cmd_a", "current_a", "flags",
)  # fmt: skip


@dataclass
class DynamicOptions:
    """How the dynamic-bench service runs."""

    emulator: DynamicEmulatorConfig = field(default_factory=DynamicEmulatorConfig)
    display_rate_hz: float = 100.0
    parquet_after_frames: int = 20_000
    subscriber_queue: int = 2000


@asynccontextmanager
async def lifespan(context: AppContext) -> AsyncIterator[DynamicBench]:
    """Start the dynamic bench's writer; at the end motor off, port closed."""
    options = context.services.get("dynamic_options") or DynamicOptions()
    settings = context.settings
    allow = list(settings.serial_allow_list)
    bench = DynamicBench(
        dynamic_repo.SqlFrameStore(context.engine),
        data_dir=Path(settings.data_dir),
        allow_list=allow,
        emulator_config=options.emulator,
        display_rate_hz=options.display_rate_hz,
        subscriber_queue=options.subscriber_queue,
        parquet_after_frames=options.parquet_after_frames,
    )
    await run_in_threadpool(bench.start)
    context.services[SERVICE_NAME] = bench
    try:
        yield bench
    finally:
        await run_in_threadpool(bench.stop)
        context.services.pop(SERVICE_NAME, None)


def running_bench(context: AppContext) -> DynamicBench:
    """The dynamic bench (ConflictError when the service is not running)."""
    bench = context.services.get(SERVICE_NAME)
    if bench is None:
        raise ConflictError("The dynamic-bench service is not running.", field="service")
    return bench  # type: ignore[no-any-return]


def run_request(body: DynamicRunIn, rate_hz: int) -> RunRequest:
    """The bench's request for a run: the excitation sampled at the board's rate."""
    if body.excitation is not None:
        given = body.excitation.get("sample_rate_hz")
        if given is not None and given != rate_hz:
            raise input_error(
                "excitation.sample_rate_hz",
                f"be the board's rate {rate_hz} Hz, or be left out (the board's is used)",
                given,
            )
        exc = parse_excitation(body.excitation, sample_rate_hz=float(rate_hz))
        setpoints = exc.signal().setpoint_nm
        excitation = exc.to_dict()
    else:
        setpoints = np.asarray(body.setpoints, dtype=float)
        excitation = {"kind": "samples", "n_samples": int(setpoints.size)}
    limits = SafetyLimits(**body.limits.model_dump())
    return RunRequest(
        mode=body.mode, setpoints=setpoints, excitation=excitation, limits=limits,
        name=body.name, gains=body.controller,
        output=(
            body.output.model_dump(exclude_none=True)
            if body.output.kind == "driven"
            else {"kind": "locked"}
        ),
    )  # fmt: skip


def start_run(bench: DynamicBench, body: DynamicRunIn) -> int:
    """Connect to the emulator if nothing is connected, then start the run."""
    if not bench.connected:
        bench.connect()
    board = bench.board()
    assert board is not None
    return bench.start_run(run_request(body, int(board["rate_hz"])))


def frames_si(
    db: Session, *, run_id: int, data_dir: Path, offset: int = 0, limit: int | None = None
) -> dict[str, np.ndarray]:
    """A run's frames (a page of samples) as SI columns."""
    run = dynamic_repo.get_run(db, run_id=run_id)
    cols = dynamic_repo.frame_columns(
        db, run_id=run_id, data_dir=data_dir, offset=offset, limit=limit
    )
    si = si_columns(cols, run.board)
    if offset and cols["t_us"].size:  # times from the run's first frame, not the page's
        first = dynamic_repo.frame_columns(db, run_id=run_id, data_dir=data_dir, limit=1)
        if first["t_us"].size:
            si["time_s"] = (cols["t_us"] - first["t_us"][0]) * 1e-6
    return si


def frames_page(
    db: Session, *, run_id: int, data_dir: Path, offset: int, limit: int
) -> dict[str, Any]:
    """One page of frames as JSON columns, with the run's totals."""
    run = dynamic_repo.get_run(db, run_id=run_id)
    si = frames_si(db, run_id=run_id, data_dir=data_dir, offset=offset, limit=limit)
    n = int(si["sample"].size)
    return {
        "run_id": run_id,
        "offset": offset,
        "count": n,
        "total": run.frames_stored if run.status != "running" else None,
        "next_offset": offset + limit if n == limit else None,
        "columns": {k: si[k].tolist() for k in FRAME_FIELDS},
    }


def frames_csv(db: Session, *, run_id: int, data_dir: Path) -> str:
    """Every frame of a run as CSV (SI columns; flags as the raw bit field)."""
    si = frames_si(db, run_id=run_id, data_dir=data_dir)
    buf = io.StringIO()
    buf.write(",".join(FRAME_FIELDS) + "\n")
    cols = [si[k] for k in FRAME_FIELDS]
    for row in zip(*cols, strict=True):
        buf.write(",".join(repr(float(v)) if isinstance(v, float | np.floating) else str(v)
                           for v in row) + "\n")  # fmt: skip
    return buf.getvalue()
