"""The bench as an app service: started and stopped by the app's lifespan.

``magsea serve`` without a device uses the built-in emulator, through the same serial
code path as a real board. The emulator's behaviour comes from the settings
(``emulator_mode``, ``emulator_rate_hz``, ``emulator_time_scale``, ``emulator_seed``,
i.e. ``MAGSEA_EMULATOR_MODE`` ... in the environment) through :class:`BenchOptions`; a
test may put its own ``BenchOptions`` in ``context.services["bench_options"]`` before the
app starts.
"""

from __future__ import annotations

import sys
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from dataclasses import dataclass, field
from typing import Any

from starlette.concurrency import run_in_threadpool

from magsea.bench.acquisition import EMULATOR_PORT, Acquisition
from magsea.bench.emulator import EmulatorConfig
from magsea.bench.source import Backoff, PortLister, system_ports
from magsea.db import bench_repo
from magsea.db.session import session_scope

SERVICE_NAME = "bench"

#: Interpreter thread switch interval while the bench runs. The line path crosses three
#: threads (serial reader, database writer, event loop); with CPython's default 5 ms a
#: hand-over can wait that long behind a busy thread, 1 ms keeps the read-to-send
#: latency of a reading in the low milliseconds.
SWITCH_INTERVAL_S = 0.001


@dataclass
class BenchOptions:
    """How the bench service runs (beyond ``Settings``)."""

    emulator: EmulatorConfig = field(default_factory=EmulatorConfig)
    lister: PortLister = system_ports
    backoff: Backoff = field(default_factory=Backoff)
    subscriber_queue: int = 2000
    autoconnect: bool = True

    @classmethod
    def from_settings(cls, settings: Any) -> BenchOptions:
        """Options from :class:`magsea.config.Settings` (unset values keep the defaults)."""
        cfg = EmulatorConfig()
        cfg.mode = settings.emulator_mode
        if settings.emulator_rate_hz is not None:
            cfg.rate_hz = settings.emulator_rate_hz
        if settings.emulator_time_scale is not None:
            cfg.time_scale = settings.emulator_time_scale
        if settings.emulator_seed is not None:
            cfg.seed = settings.emulator_seed
        cfg.validate()
        return cls(emulator=cfg)


def build_acquisition(context: Any, options: BenchOptions) -> Acquisition:
    settings = context.settings
    allow = list(settings.serial_allow_list)
    if settings.serial_device and settings.serial_device not in allow:
        allow.append(settings.serial_device)  # the operator named it explicitly
    return Acquisition(
        context.session_factory,
        allow_list=allow,
        baud=settings.serial_baud,
        emulator_config=options.emulator,
        lister=options.lister,
        backoff=options.backoff,
        subscriber_queue=options.subscriber_queue,
    )


def _restore_calibration(context: Any, acq: Acquisition) -> None:
    """Apply the calibration that was active when the app last stopped."""
    with session_scope(context.session_factory) as session:
        rec = bench_repo.get_active_calibration(session)
        if rec is not None:
            acq.set_calibration(bench_repo.calibration_of(rec), rec.id)


@asynccontextmanager
async def lifespan(app: Any, context: Any) -> AsyncIterator[Acquisition]:
    """Start the acquisition (and connect to the emulator or the configured device)."""
    options = context.services.get("bench_options") or BenchOptions.from_settings(context.settings)
    acq = build_acquisition(context, options)
    previous_interval = sys.getswitchinterval()
    sys.setswitchinterval(min(previous_interval, SWITCH_INTERVAL_S))
    await run_in_threadpool(acq.start)
    await run_in_threadpool(_restore_calibration, context, acq)
    context.services[SERVICE_NAME] = acq
    try:
        if options.autoconnect:
            settings = context.settings
            if settings.use_emulator:
                await run_in_threadpool(acq.connect, port=EMULATOR_PORT)
            elif settings.serial_device:
                await run_in_threadpool(acq.connect, port=settings.serial_device)
        yield acq
    finally:
        await run_in_threadpool(acq.stop)
        context.services.pop(SERVICE_NAME, None)
        sys.setswitchinterval(previous_interval)
