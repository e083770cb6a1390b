"""Acquisition of the dynamic bench: the one owner of the board's port, its runs and safety.

Data flow, one way::

    BoardLink reader thread --frames--> sequence check, host safety --queue--> writer
        writer: INSERT a batch of the run's frames, COMMIT, then hand every k-th stored
        frame (decimated to ``display_rate_hz``) to each websocket subscriber
    run thread: gains, limits, mode, set-points streamed ahead of the board, heartbeat,
        frame-timeout watchdog; at the end motor off, all frames stored, run finished
        (a long run's frames moved to a Parquet file)

Every frame of a run is in the database before any client sees it; frames outside a run
(the board idling) are only shown, flagged ``stored: false``. Lost frames are counted
from the board's sequence numbers (``frames_lost``), damaged packets from the CRC.

Safety, before a run (:meth:`DynamicBench.check_run`): the set-points must stay within
the current limit (torque mode: ``n |tau| / g``), the element's torque at the deflection
limit, the supply voltage (open loop). During a run, on every frame: measured current,
deflection from the encoders, lost frames beyond ``max_lost_frames``, no frame for
``frame_timeout_s``; the board checks current, deflection and host silence itself
(:class:`~.protocol.Limits`). A trip sends ``Stop`` at once (motor off, from the reader
thread, without waiting) and the run ends ``tripped`` with the reason.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import math
import queue
import threading
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from magsea.bench.acquisition import Subscriber, wake_all
from magsea.bench.dynamic import protocol as P
from magsea.bench.dynamic.emulator import (
    DynamicBoardEmulator,
    DynamicEmulatorConfig,
    emulator_plant,
)
from magsea.bench.dynamic.link import BoardLink
from magsea.bench.source import port_allowed, port_path_problem
from magsea.errors import ConflictError, DeviceError, InputError, input_error

log = logging.getLogger("magsea.dynamic")

#: The port name that selects the built-in emulator.
EMULATOR_PORT = "emulator"
#: Longest run, s.
MAX_RUN_S = 600.0


class FrameStore(Protocol):
    """Where the acquisition keeps runs and their frames (e.g. the database)."""

    def create_run(self, **fields: Any) -> int: ...

    def insert(self, run_id: int, rows: Sequence[dict[str, Any]]) -> int: ...

    def finish_run(self, run_id: int, **fields: Any) -> None: ...

    def count(self, run_id: int) -> int: ...

    def move_to_parquet(self, run_id: int, data_dir: Path) -> str: ...

    def close(self) -> None: ...


#: How far above the drive's peak current (its clamp) the default over-current trip sits.
CLAMP_MARGIN = 0.05


def drive_peak_current_a(plant: Any) -> float:
    """The current the drive delivers at most (its clamp), A."""
    return float(plant.drivetrain.peak_current_a) if plant.drivetrain is not None else 15.0


@dataclass
class SafetyLimits:
    """Limits of a run (host and board). ``None``: from the plant (see ``resolved``)."""

    current_a: float | None = None
    deflection_rad: float | None = None
    max_lost_frames: int = 0
    frame_timeout_s: float = 1.0
    board_watchdog_ms: int = 1000

    def resolved(self, plant: Any) -> SafetyLimits:
        """Defaults: :data:`CLAMP_MARGIN` above the drivetrain's peak current (where the
        drive clamps: a loop that saturates measures the clamp plus noise, no fault), 95 %
        of the free travel."""
        peak = drive_peak_current_a(plant)
        travel = plant.stop.travel_rad if plant.stop is not None else math.radians(20.0)
        out = SafetyLimits(
            self.current_a if self.current_a is not None else (1.0 + CLAMP_MARGIN) * peak,
            self.deflection_rad if self.deflection_rad is not None else 0.95 * float(travel),
            self.max_lost_frames,
            self.frame_timeout_s,
            self.board_watchdog_ms,
        )
        out.validate(travel_rad=float(travel))
        return out

    def validate(self, travel_rad: float | None = None) -> None:
        if self.current_a is not None and not (
            math.isfinite(self.current_a) and 0.0 < self.current_a <= 100.0
        ):
            raise input_error("limits.current_a", "be within (0, 100] A", self.current_a)
        if self.deflection_rad is not None:
            hi = travel_rad if travel_rad is not None else math.pi
            if not (math.isfinite(self.deflection_rad) and 0.0 < self.deflection_rad <= hi):
                raise input_error(
                    "limits.deflection_rad", f"be within (0, {hi:.4f}] rad (the free travel)",
                    self.deflection_rad,
                )  # fmt: skip
        if not 0 <= self.max_lost_frames <= 1_000_000:
            raise input_error(
                "limits.max_lost_frames", "be within [0, 1000000]", self.max_lost_frames
            )
        if not (math.isfinite(self.frame_timeout_s) and 0.01 <= self.frame_timeout_s <= 10.0):
            raise input_error(
                "limits.frame_timeout_s", "be within [0.01, 10] s", self.frame_timeout_s
            )
        if not 0 <= self.board_watchdog_ms <= 10_000:
            raise input_error(
                "limits.board_watchdog_ms", "be within [0, 10000] ms", self.board_watchdog_ms
            )

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass
class RunRequest:
    """An experiment: the mode, its set-points at the board's rate, limits, controller."""

    mode: str
    setpoints: Any  # array-like, shape (n,): A, Nm or V by mode
    excitation: dict[str, Any] = field(default_factory=dict)
    limits: SafetyLimits = field(default_factory=SafetyLimits)
    name: str = ""
    gains: dict[str, Any] | None = None
    #: ``{"kind": "locked"}`` (default) or ``{"kind": "driven",
    #: "velocity_amplitude_rad_per_s": A, "f0_hz": .., "f1_hz": .., "sweep": "log"}``: the
    #: output motor drives the output at ``A sin(chirp phase)`` over the run.
    output: dict[str, Any] = field(default_factory=lambda: {"kind": "locked"})


@dataclass
class _Run:
    id: int
    request: RunRequest
    limits: SafetyLimits
    setpoints: np.ndarray
    first_seq: int | None = None
    received: int = 0
    stored: int = 0
    lost: int = 0
    underruns: int = 0
    played: int = 0
    sent: int = 0
    last_sample: int = -1
    trip_reason: str | None = None
    trip_message: str = ""
    outcome: str | None = None  # done | stopped | tripped | failed
    end: threading.Event = field(default_factory=threading.Event)
    finished: threading.Event = field(default_factory=threading.Event)


def check_output(output: Any, rate_hz: int) -> None:
    """An output request: locked, or a driven one with its velocity chirp in range."""
    if not isinstance(output, dict) or output.get("kind", "locked") not in ("locked", "driven"):
        kind = output.get("kind") if isinstance(output, dict) else output
        raise input_error("output.kind", "be 'locked' or 'driven'", kind)
    if output.get("kind", "locked") == "locked":
        return
    nyquist = rate_hz / 2.0
    known = {"kind", "velocity_amplitude_rad_per_s", "f0_hz", "f1_hz", "sweep"}
    for key in sorted(set(output) - known):
        raise input_error(f"output.{key}", f"be one of {sorted(known)}", output[key])
    ranges = {
        "velocity_amplitude_rad_per_s": (0.0, 100.0),
        "f0_hz": (1e-3, nyquist),
        "f1_hz": (1e-3, nyquist),
    }
    for key, (lo, hi) in ranges.items():
        v = output.get(key)
        if not isinstance(v, int | float) or not math.isfinite(v) or not lo < v <= hi:
            raise input_error(f"output.{key}", f"be within ({lo:g}, {hi:g}]", v)
    if output.get("sweep", "log") not in ("log", "linear"):
        raise input_error("output.sweep", "be 'log' or 'linear'", output.get("sweep"))
    if output.get("sweep", "log") == "log" and output["f0_hz"] == output["f1_hz"]:
        raise input_error("output.f1_hz", "differ from f0_hz for a log sweep", output["f1_hz"])


def _digits(v: float, places: int = 3) -> str:
    """``v`` with ``places`` decimals, or 3 significant digits when that would show 0."""
    return f"{v:.{places}f}" if abs(v) >= 10.0**-places * 10 else f"{v:.3g}"


#: Largest controller upload the board takes (bytes of its JSON).
MAX_GAINS_BYTES = 1 << 20


def check_gains(gains: Any, rate_hz: int) -> None:
    """A controller to upload, checked as the board checks it (an export of
    ``core.controller_step`` at an integer multiple of the board's rate, at most
    :data:`MAX_GAINS_BYTES`), so a bad one is refused before a run starts; errors name
    ``controller.<field>``."""
    from magsea.core.controller_step import ExportedController

    if not isinstance(gains, dict):
        raise input_error("controller", "be a JSON object (an exported controller)", gains)
    try:
        size = len(json.dumps(gains, allow_nan=False).encode("utf-8"))
    except (TypeError, ValueError):
        raise input_error("controller", "be JSON with finite numbers", "not JSON") from None
    if size > MAX_GAINS_BYTES:
        raise input_error("controller", f"be at most {MAX_GAINS_BYTES} bytes of JSON", size)
    try:
        exported = ExportedController.from_dict(gains)
    except InputError as exc:
        field = f"controller.{exc.field}" if exc.field else "controller"
        message = exc.message.replace(f"Input {exc.field} ", f"Input {field} ", 1)
        raise InputError(message, field=field, value=exc.value) from None
    ratio = exported.sample_rate_hz / rate_hz
    if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9 * ratio:
        raise input_error(
            "controller.sample_rate_hz",
            f"be an integer multiple of the board's rate {rate_hz} Hz",
            exported.sample_rate_hz,
        )


def _frame_row(f: P.Frame, sample: int, t_us: int, received_at: float) -> dict[str, Any]:
    return {
        "sample": sample,
        "seq": f.seq,
        "t_us": t_us,
        "motor_counts": f.motor_counts,
        "output_counts": f.output_counts,
        "load_counts": f.load_counts,
        "setpoint": f.setpoint,
        "current_cmd_ma": f.current_cmd_ma,
        "current_ma": f.current_ma,
        "flags": f.flags,
        "received_at_s": received_at,
    }


def si_columns(cols: dict[str, np.ndarray], board: dict[str, Any]) -> dict[str, np.ndarray]:
    """SI signals of frames (raw columns) with the run's board scales.

    ``time_s`` from the first frame's board clock, ``torque_nm`` from the load cell,
    motor and output angles from the encoders, ``deflection_rad = n phi - q`` with the
    gear ratio ``n`` (output / motor angle), currents in A.
    """
    t = np.asarray(cols["t_us"], dtype=float)
    n = float(board["gear_ratio"])
    motor = np.asarray(cols["motor_counts"], dtype=float) * (
        2 * math.pi / board["motor_counts_per_rev"]
    )
    output = np.asarray(cols["output_counts"], dtype=float) * (
        2 * math.pi / board["output_counts_per_rev"]
    )
    lsb = float(board["current_lsb_a"])
    return {
        "sample": np.asarray(cols["sample"]),
        "time_s": (t - (t[0] if t.size else 0.0)) * 1e-6,
        "setpoint": np.asarray(cols["setpoint"], dtype=float),
        "torque_nm": (np.asarray(cols["load_counts"], dtype=float) - board["load_zero_counts"])
        / board["load_counts_per_nm"],
        "motor_angle_rad": motor,
        "output_angle_rad": output,
        "deflection_rad": n * motor - output,
        "current_cmd_a": np.asarray(cols["current_cmd_ma"], dtype=float) * lsb,
        "current_a": np.asarray(cols["current_ma"], dtype=float) * lsb,
        "flags": np.asarray(cols["flags"]),
    }


class DynamicBench:
    """The dynamic bench: connect (emulator by default), run experiments, stream frames.

    Parameters
    ----------
    store : FrameStore
        Runs and frames (the database); written from this object's threads only.
    data_dir : Path
        Where long runs' Parquet files go.
    allow_list : sequence of str
        Port patterns a real board may be opened at.
    emulator_config : DynamicEmulatorConfig, optional
        The built-in board.
    preset : str, optional
        The element design the host checks set-points against (default: the hardware
        assumptions' design, as the emulator).
    display_rate_hz : float
        Frames per second each websocket client gets (every k-th stored frame).
    parquet_after_frames : int
        Runs with at least this many frames are moved to a Parquet file when they end.
    """

    def __init__(
        self,
        store: FrameStore,
        *,
        data_dir: Path,
        allow_list: Sequence[str] = (),
        emulator_config: DynamicEmulatorConfig | None = None,
        preset: str | None = None,
        display_rate_hz: float = 100.0,
        subscriber_queue: int = 2000,
        parquet_after_frames: int = 20_000,
        batch_s: float = 0.02,
    ) -> None:
        self.store = store
        self.data_dir = Path(data_dir)
        self.allow_list = list(allow_list)
        self.emulator_config = emulator_config or DynamicEmulatorConfig()
        self.assumptions, self.plant = emulator_plant(preset)
        self.display_rate_hz = float(display_rate_hz)
        self.parquet_after_frames = int(parquet_after_frames)
        self.batch_s = float(batch_s)
        self._subscriber_queue = subscriber_queue
        self._lock = threading.RLock()
        self._subscribers: set[Subscriber] = set()
        self._link: BoardLink | None = None
        self._emulator: DynamicBoardEmulator | None = None
        self._port: str | None = None
        self._run: _Run | None = None
        self._runs: dict[int, _Run] = {}  # recent runs by id, until finished and replaced
        self._queue: queue.Queue[tuple[_Run | None, dict[str, Any]] | None] = queue.Queue()
        self._writer: threading.Thread | None = None
        self._stop = threading.Event()
        self._last_seq: int | None = None
        self._t_high = 0  # unwrapping of the board clock
        self._last_t32: int | None = None
        self.frames_received = 0
        self.frames_lost = 0
        self.store_errors = 0
        self._display_every = 1
        self._display_count = 0
        self.last_error: str | None = None
        self.last_run: dict[str, Any] | None = None

    # ----------------------------------------------------------------- lifecycle

    def start(self) -> None:
        """Start the writer thread."""
        if self._writer is None:
            self._stop.clear()
            self._writer = threading.Thread(
                target=self._write_loop, name="magsea-dyn-writer", daemon=True
            )
            self._writer.start()

    def stop(self) -> None:
        """Stop any run (motor off), close the port and the emulator, stop the writer."""
        self.disconnect()
        self._stop.set()
        self._queue.put(None)
        if self._writer is not None:
            self._writer.join(timeout=10.0)
            self._writer = None
        self.store.close()

    # ---------------------------------------------------------------- connection

    @property
    def connected(self) -> bool:
        return self._link is not None and self._link.is_open

    @property
    def emulator(self) -> DynamicBoardEmulator | None:
        return self._emulator

    def connect(self, port: str = EMULATOR_PORT) -> dict[str, Any]:
        """Open the board (``"emulator"``: start the built-in one) and shake hands."""
        with self._lock:
            if self._run is not None:
                raise ConflictError(
                    "A dynamic run is in progress; stop it first.", field="port", value=port
                )
            self._disconnect_locked()
            if port == EMULATOR_PORT:
                emu = DynamicBoardEmulator(self.emulator_config)
                path = emu.start()
                self._emulator = emu
            else:
                if not port_allowed(port, self.allow_list):
                    problem = port_path_problem(port)
                    why = f" and {problem}" if problem else ""
                    raise InputError(
                        f"Input port must name a device of the serial allow-list "
                        f"({', '.join(self.allow_list)}){why}, or be '{EMULATOR_PORT}'; "
                        f"instead received {port!r}.",
                        field="port",
                        value=port,
                    )
                path = port
            link = BoardLink(path, on_frames=self._on_frames, on_event=self._on_event)
            try:
                link.open()
                hello = link.handshake(timeout_s=3.0)
                link.command(P.SetMode(P.MODE_OFF))
            except Exception:
                link.close()
                self._close_emulator()
                raise
            self._link = link
            self._port = port
            self._last_seq = None
            self._last_t32 = None
            self._display_every = max(1, round(hello.rate_hz / self.display_rate_hz))
        self._broadcast_status()
        return self.status()

    def disconnect(self) -> None:
        """Stop a run (motor off), close the port (and the emulator)."""
        run = self._run
        if run is not None:
            self.stop_run("disconnected")
            run.finished.wait(10.0)
        with self._lock:
            self._disconnect_locked()
        self._broadcast_status()

    def _disconnect_locked(self) -> None:
        link, self._link = self._link, None
        if link is not None:
            with contextlib.suppress(Exception):
                link.send(P.SetMode(P.MODE_OFF))
            link.close()
        self._close_emulator()
        self._port = None

    def _close_emulator(self) -> None:
        emu, self._emulator = self._emulator, None
        if emu is not None:
            emu.close()

    def board(self) -> dict[str, Any] | None:
        """The board's handshake and the host's gear ratio (what frames need to be read)."""
        link = self._link
        if link is None or link.hello is None:
            return None
        return {
            **link.hello.to_dict(),
            "gear_ratio": self.plant.params.gear_ratio,
            "emulator": self._emulator is not None,
        }

    def status(self) -> dict[str, Any]:
        link = self._link
        run = self._run
        return {
            "connected": self.connected,
            "port": self._port,
            "emulator": self._emulator is not None,
            "board": self.board(),
            "frames_received": self.frames_received,
            "frames_lost": self.frames_lost,
            "bad_packets": link.splitter.bad_packets if link is not None else 0,
            "store_errors": self.store_errors,
            "run": None if run is None else self._run_status(run),
            "last_run": self.last_run,
            "error": self.last_error or (link.error if link is not None else None),
        }

    @staticmethod
    def _run_status(run: _Run) -> dict[str, Any]:
        return {
            "id": run.id,
            "n_samples": int(run.setpoints.size),
            "played": run.played,
            "received": run.received,
            "stored": run.stored,
            "lost": run.lost,
            "underruns": run.underruns,
            "trip_reason": run.trip_reason,
            "outcome": run.outcome,
        }

    # ---------------------------------------------------------------------- runs

    def check_run(self, request: RunRequest, rate_hz: int) -> tuple[np.ndarray, SafetyLimits]:
        """The set-points as an array and the resolved limits; InputError if outside."""
        if request.mode not in ("current", "torque", "open_loop"):
            raise input_error("mode", "be one of ['current', 'open_loop', 'torque']", request.mode)
        sp = np.asarray(request.setpoints, dtype=float).reshape(-1)
        n_max = int(MAX_RUN_S * rate_hz)
        if not 1 <= sp.size <= n_max:
            raise input_error("setpoints", f"have 1..{n_max} samples ({MAX_RUN_S:g} s)", sp.size)
        if not np.all(np.isfinite(sp)):
            raise input_error(
                "setpoints", "be finite numbers", int(np.count_nonzero(~np.isfinite(sp)))
            )
        limits = request.limits.resolved(self.plant)
        p = self.plant.params
        peak = float(np.max(np.abs(sp)))
        assert limits.current_a is not None and limits.deflection_rad is not None
        # what the set-points may ask: the run's limit or the drive's clamp, the lower
        drive = drive_peak_current_a(self.plant)
        if limits.current_a < drive:
            i_cap, which = limits.current_a, "limits.current_a"
        else:
            i_cap, which = drive, "the drive's peak current"
        if request.mode == "current":
            if peak > i_cap:
                raise input_error("setpoints", f"stay within +-{i_cap:g} A ({which})", peak)
            torque_a = peak * p.torque_constant_nm_per_a / p.gear_ratio
        elif request.mode == "torque":
            i_needed = peak * p.gear_ratio / p.torque_constant_nm_per_a
            if i_needed > i_cap:
                cap = i_cap * p.torque_constant_nm_per_a / p.gear_ratio
                raise input_error(
                    "setpoints",
                    f"stay within +-{_digits(cap)} Nm (n tau / g within {which} {i_cap:g} A)",
                    peak,
                )
            torque_a = peak
        else:
            supply = self.plant.drivetrain.supply_voltage_v if self.plant.drivetrain else 48.0
            if peak > supply:
                raise input_error("setpoints", f"stay within +-{supply:g} V (the supply)", peak)
            torque_a = 0.0
        spring = self.plant.spring
        cap_nm = float(
            min(
                abs(float(np.asarray(spring.torque_nm(np.array([s * limits.deflection_rad])))[0]))
                for s in (-1.0, 1.0)
            )
        )
        if request.mode != "open_loop" and torque_a > cap_nm:
            raise input_error(
                "setpoints",
                f"ask at most {_digits(cap_nm)} Nm (the element's torque at the deflection "
                f"limit {_digits(limits.deflection_rad, 4)} rad)",
                round(torque_a, 4),
            )
        check_output(request.output, rate_hz)
        if request.gains is not None:
            check_gains(request.gains, rate_hz)
        return sp, limits

    def start_run(self, request: RunRequest) -> int:
        """Check the request, store the run, start it on the board; return its id."""
        with self._lock:
            if self._run is not None:
                raise ConflictError(
                    f"Dynamic run {self._run.id} is in progress.", field="run", value=self._run.id
                )
            if not self.connected:
                self.connect(EMULATOR_PORT)
            board = self.board()
            assert board is not None and self._link is not None
            sp, limits = self.check_run(request, int(board["rate_hz"]))
            truth = self._emulator.true_parameters() if self._emulator is not None else None
            if truth is not None:
                truth.pop("controller", None)
            run_id = self.store.create_run(
                name=request.name, status="running", mode=request.mode, port=self._port or "",
                board=board, excitation=request.excitation, rate_hz=int(board["rate_hz"]),
                n_samples=int(sp.size), limits=limits.to_dict(), controller=request.gains,
                truth=truth, output=dict(request.output),
            )  # fmt: skip
            run = _Run(run_id, request, limits, sp)
            self._run = run
            self._runs[run_id] = run
            for old_id in list(self._runs)[:-8]:  # keep the last few for wait_run
                if self._runs[old_id].finished.is_set():
                    del self._runs[old_id]
        threading.Thread(
            target=self._run_loop, args=(run,), name="magsea-dyn-run", daemon=True
        ).start()
        return run_id

    def stop_run(self, reason: str = "stopped by the user") -> int | None:
        """Stop the running experiment (motor off); return its id (None: none runs)."""
        run = self._run
        if run is None:
            return None
        link = self._link
        if link is not None:
            with contextlib.suppress(Exception):
                link.send(P.Stop(0))
        if run.outcome is None:
            run.outcome = "stopped"
            run.trip_message = reason
        run.end.set()
        return run.id

    def wait_run(self, run_id: int, timeout_s: float) -> bool:
        """Wait until the run has finished (every frame stored, its status written)."""
        with self._lock:
            run = self._runs.get(run_id)
        return True if run is None else run.finished.wait(timeout_s)

    def _trip(self, run: _Run, reason: str, message: str) -> None:
        """Motor off now (no waiting), and end the run as tripped."""
        if run.outcome is not None and run.outcome != "done":
            return
        run.outcome = "tripped"
        run.trip_reason = reason
        run.trip_message = message
        link = self._link
        if link is not None:
            with contextlib.suppress(Exception):
                link.send(P.Stop(0))
        run.end.set()

    def _run_loop(self, run: _Run) -> None:
        link = self._link
        try:
            assert link is not None and link.hello is not None
            self._prepare_board(link, run)
            self._stream(link, run, link.hello)
        except Exception as exc:  # the link broke or the board refused
            log.warning("dynamic run %s failed: %s", run.id, exc)
            if run.outcome is None:
                run.outcome = "failed"
                run.trip_message = str(exc)
        finally:
            self._finish(run)

    def _prepare_board(self, link: BoardLink, run: _Run) -> None:
        def ok(ack: P.Ack, what: str) -> None:
            if not ack.ok:
                raise DeviceError(
                    f"The board refused {what}: {ack.status_name} ({ack.detail})",
                    field="board",
                    value=what,
                )

        lim = run.limits
        assert lim.current_a is not None and lim.deflection_rad is not None
        ok(link.command(P.SetMode(P.MODE_OFF)), "motor off")
        board_current = lim.current_a * 1.1  # the host trips first; the board is the backstop
        board_defl = lim.deflection_rad + 0.5 * (
            (self.plant.stop.travel_rad if self.plant.stop else lim.deflection_rad)
            - lim.deflection_rad
        )
        ok(link.command(P.Limits(board_current, board_defl, lim.board_watchdog_ms)), "limits")
        if run.request.gains is not None:
            for chunk in P.Gains.chunks(run.request.gains):
                ok(link.command(chunk, timeout_s=3.0), "the gains")
        out = run.request.output
        if out.get("kind", "locked") == "driven":
            drive = P.Drive(
                P.DRIVE_CHIRP, float(out["velocity_amplitude_rad_per_s"]), float(out["f0_hz"]),
                float(out["f1_hz"]), run.setpoints.size / link.hello.rate_hz,
                1 if out.get("sweep", "log") == "log" else 0,
            )  # fmt: skip
        else:
            drive = P.Drive(P.DRIVE_LOCKED)
        ok(link.command(drive), "the output drive")
        ok(link.command(P.SetMode(P.MODES[run.request.mode])), f"mode {run.request.mode}")
        assert link.hello is not None
        first = min(run.setpoints.size, max(link.hello.setpoint_buffer // 2, 1))
        self._send_setpoints(link, run, first)
        ok(link.command(P.Start(run.id & 0xFFFFFFFF, int(run.setpoints.size))), "start")

    def _send_setpoints(self, link: BoardLink, run: _Run, upto: int) -> None:
        while run.sent < upto:
            n = min(P.Setpoints.MAX_VALUES, upto - run.sent)
            chunk = tuple(float(x) for x in run.setpoints[run.sent : run.sent + n])
            ack = link.command(P.Setpoints(run.sent, chunk))
            if ack.status == P.ACK_BUFFER_FULL:
                return
            if not ack.ok:
                raise DeviceError(
                    f"The board refused set-points from {run.sent}: {ack.status_name}",
                    field="board",
                    value=run.sent,
                )
            run.sent += n

    def _stream(self, link: BoardLink, run: _Run, hello: P.Hello) -> None:
        buffer = hello.setpoint_buffer
        beat_every = max(run.limits.board_watchdog_ms / 4000.0, 0.01)
        last_beat = time.monotonic()
        start = time.monotonic()
        while not run.end.wait(0.02):  # set-points are sent seconds ahead; 20 ms is plenty
            now = time.monotonic()
            if run.sent < run.setpoints.size and run.sent - run.played < buffer // 2:
                self._send_setpoints(link, run, min(run.setpoints.size, run.played + buffer - 64))
                last_beat = now
            elif now - last_beat > beat_every:
                link.command(P.Heartbeat(int(now * 1000) & 0xFFFFFFFF))
                last_beat = now
            ref = max(link.last_frame_time, start)
            if now - ref > run.limits.frame_timeout_s:
                self._trip(run, "frame_timeout", f"no frame from the board for {now - ref:.3f} s")
            if link.error is not None:
                raise DeviceError(
                    f"The board's link failed: {link.error}", field="port", value=link.path
                )

    def _finish(self, run: _Run) -> None:
        link = self._link
        if link is not None:
            with contextlib.suppress(Exception):
                link.command(P.Stop(0))
            with contextlib.suppress(Exception):
                link.command(P.SetMode(P.MODE_OFF))  # confirmed motor off; clears a board trip
        with self._lock:
            if self._run is run:
                self._run = None  # later frames are the board idling
        # every frame received for the run is stored before it is declared finished
        deadline = time.monotonic() + 10.0
        stable_since = time.monotonic()
        seen = (run.received, run.stored)
        while time.monotonic() < deadline:
            now = (run.received, run.stored)
            if now != seen:
                seen, stable_since = now, time.monotonic()
            elif run.stored >= run.received and time.monotonic() - stable_since > 0.02:
                break
            time.sleep(0.005)
        outcome = run.outcome or "failed"
        message = run.trip_message
        if outcome == "done" and run.lost:
            message = f"{run.lost} frame(s) lost"
        fields: dict[str, Any] = {
            "status": outcome,
            "frames_received": run.received,
            "frames_lost": run.lost,
            "frames_stored": run.stored,
            "bad_packets": link.splitter.bad_packets if link is not None else 0,
            "underruns": run.underruns,
            "trip_reason": run.trip_reason,
            "message": message,
        }
        try:
            self.store.finish_run(run.id, **fields)
            if run.stored >= self.parquet_after_frames:
                self.store.move_to_parquet(run.id, self.data_dir)
        except Exception as exc:
            log.exception("could not finish dynamic run %s", run.id)
            self.last_error = f"run {run.id}: {exc}"
        self.last_run = {**self._run_status(run), "status": outcome, "message": message}
        run.finished.set()
        self._broadcast_status()

    # ------------------------------------------------------------ frames in

    def _on_frames(self, frames: Sequence[P.Frame], received_at: float) -> None:
        run = self._run
        wall = time.time()
        for f in frames:
            self.frames_received += 1
            if self._last_seq is not None:
                gap = P.seq_gap(self._last_seq, f.seq)
                if gap:
                    self.frames_lost += gap
                    if run is not None and run.first_seq is not None and run.outcome is None:
                        run.lost += gap
            self._last_seq = f.seq
            if self._last_t32 is not None and f.t_us < self._last_t32:
                self._t_high += 1 << 32
            self._last_t32 = f.t_us
            t_us = self._t_high + f.t_us
            if run is not None and f.flags & P.FLAG_RUNNING:
                if run.first_seq is None:
                    run.first_seq = f.seq
                sample = (f.seq - run.first_seq) & 0xFFFFFFFF
                if sample >= run.setpoints.size:
                    continue
                run.received += 1
                run.played = sample + 1
                run.last_sample = sample
                if f.flags & P.FLAG_UNDERRUN:
                    run.underruns += 1
                self._queue.put((run, _frame_row(f, sample, t_us, wall)))
                self._check_frame(run, f)
            elif self._subscribers:  # the idle board: shown, not stored
                self._queue.put((None, _frame_row(f, -1, t_us, wall)))

    def _check_frame(self, run: _Run, f: P.Frame) -> None:
        if run.outcome is not None:
            return
        hello = self._link.hello if self._link is not None else None
        lim = run.limits
        assert lim.current_a is not None and lim.deflection_rad is not None
        lsb = hello.current_lsb_a if hello is not None else 0.001
        current = f.current_ma * lsb
        if abs(current) > lim.current_a:
            self._trip(
                run, "over_current", f"measured current {current:.3f} A beyond {lim.current_a:g} A"
            )
            return
        if hello is not None:
            n = self.plant.params.gear_ratio
            d = n * f.motor_counts * 2 * math.pi / hello.motor_counts_per_rev - (
                f.output_counts * 2 * math.pi / hello.output_counts_per_rev
            )
            if abs(d) > lim.deflection_rad:
                self._trip(
                    run, "deflection_limit",
                    f"deflection {d:.4f} rad beyond {lim.deflection_rad:.4f} rad (near the stop)",
                )  # fmt: skip
                return
        if run.lost > lim.max_lost_frames:
            self._trip(
                run, "lost_frames",
                f"{run.lost} frame(s) lost (at most {lim.max_lost_frames} allowed)",
            )  # fmt: skip

    def _on_event(self, event: P.Event, received_at: float) -> None:
        run = self._run
        if run is None:
            return
        if event.code == P.EV_DONE:
            if run.outcome is None:
                run.outcome = "done"
            run.end.set()
        elif event.is_trip:
            self._trip(run, event.name, f"the board tripped: {event.text}")

    # --------------------------------------------------------------- writer

    def _write_loop(self) -> None:
        pending: list[tuple[_Run | None, dict[str, Any]]] = []
        while not self._stop.is_set():
            try:
                item = self._queue.get(timeout=self.batch_s if pending else 1.0)  # idle: rarely
            except queue.Empty:
                item = None
            else:
                if item is None:
                    break
                pending.append(item)
                deadline = time.monotonic() + self.batch_s
                while len(pending) < 5000:
                    remaining = deadline - time.monotonic()
                    if remaining <= 0:
                        break
                    try:
                        nxt = self._queue.get(timeout=remaining)
                    except queue.Empty:
                        break
                    if nxt is None:
                        self._stop.set()
                        break
                    pending.append(nxt)
            if pending:
                pending = self._store_batch(pending)

    def _store_batch(
        self, batch: list[tuple[_Run | None, dict[str, Any]]]
    ) -> list[tuple[_Run | None, dict[str, Any]]]:
        by_run: dict[int, tuple[_Run, list[dict[str, Any]]]] = {}
        for run, row in batch:
            if run is not None:
                by_run.setdefault(run.id, (run, []))[1].append(row)
        try:
            for run, rows in by_run.values():
                self.store.insert(run.id, rows)
        except Exception as exc:  # keep the batch, retry on the next round
            self.store_errors += 1
            self.last_error = f"storing frames failed: {exc}"
            log.warning("storing dynamic frames failed (will retry): %s", exc)
            time.sleep(0.1)
            return batch
        for run, rows in by_run.values():
            run.stored += len(rows)
        self._display(batch)
        return []

    def _display(self, batch: list[tuple[_Run | None, dict[str, Any]]]) -> None:
        board = self.board()
        if board is None or not self._subscribers:
            return
        items = []
        for run, row in batch:
            self._display_count += 1
            if self._display_count % self._display_every:
                continue
            items.append(json.dumps(self._display_row(row, board, stored=run is not None)))
        if items:
            with self._lock:
                subs = list(self._subscribers)
            wake = [s for s in subs if s.push(items, notify=False)]
            wake_all(wake)

    @staticmethod
    def _display_row(row: dict[str, Any], board: dict[str, Any], *, stored: bool) -> dict[str, Any]:
        n = float(board["gear_ratio"])
        motor = row["motor_counts"] * 2 * math.pi / board["motor_counts_per_rev"]
        output = row["output_counts"] * 2 * math.pi / board["output_counts_per_rev"]
        return {
            "sample": row["sample"],
            "seq": row["seq"],
            "t_s": row["t_us"] * 1e-6,
            "setpoint": row["setpoint"],
            "torque_nm": (row["load_counts"] - board["load_zero_counts"])
            / board["load_counts_per_nm"],
            "deflection_rad": n * motor - output,
            "current_a": row["current_ma"] * board["current_lsb_a"],
            "flags": P.flag_names(row["flags"]),
            "stored": stored,
        }

    # ----------------------------------------------------------- subscribers

    def subscribe(self, loop: asyncio.AbstractEventLoop, maxlen: int | None = None) -> Subscriber:
        sub = Subscriber(loop, maxlen or self._subscriber_queue)
        sub.push_status(json.dumps({"type": "status", "status": self.status()}, default=str))
        with self._lock:
            self._subscribers.add(sub)
        return sub

    def unsubscribe(self, sub: Subscriber) -> None:
        with self._lock:
            self._subscribers.discard(sub)

    def _broadcast_status(self) -> None:
        text = json.dumps({"type": "status", "status": self.status()}, default=str)
        with self._lock:
            subs = list(self._subscribers)
        for s in subs:
            s.push_status(text)
