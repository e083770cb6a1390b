"""A virtual dynamic-bench board on a pseudo-terminal, running the hardware plant in real time.

:class:`DynamicBoardEmulator` opens a pty and speaks :mod:`.protocol`: it sends its
:class:`~.protocol.Hello` at boot and on request, one :class:`~.protocol.Frame` per
sample at its rate (2 kHz by default), and answers every command with an
:class:`~.protocol.Ack`. Behind the frames is the non-linear plant of the simulator's
``hardware`` assumptions (:class:`magsea.core.simulate.realtime.RealtimePlant`: the
element's spring, motor and gearbox inertia, damping, the drivetrain's supply-voltage,
peak/continuous current limits and the mechanical stop), locked at the output, advanced
one sample per frame by the hardware loop's Runge-Kutta integrator and paced by a
monotonic clock: frames are computed in small batches when they are due (every
``wake_interval_s``), so the board clock in the frames is exact even when the host
machine is busy (no frame is skipped; a late batch is only late).

Modes: ``current`` (the set-point is the motor current, the driver's loop assumed
ideal), ``torque`` (the on-board controller: :class:`magsea.core.controller_step.
ControllerStep` running the uploaded JSON, at the controller's own rate, an integer
multiple of the frame rate) and ``open_loop`` (the set-point is the terminal voltage;
the current follows from the winding resistance and the back-EMF). Sensors: the
motor and output encoders quantise the angles, the load cell (a 24-bit ADC, counts per
Nm and zero stated in the Hello) adds Gaussian noise, the current sensor too.
The board trips by itself (motor off, an :class:`~.protocol.Event` says why) beyond its
:class:`~.protocol.Limits`: measured current, deflection, host silence.

:meth:`DynamicBoardEmulator.true_parameters` states the plant it runs, for
identification tests. :meth:`~DynamicBoardEmulator.drop_frames` and
:meth:`~DynamicBoardEmulator.pause` make frames go missing (a saturated or unplugged
link) while the board keeps running.
"""

from __future__ import annotations

import contextlib
import copy
import functools
import json
import math
import os
import select
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from magsea.bench.dynamic import protocol as P
from magsea.bench.pty_board import PtyBoard
from magsea.bench.source import PortIdentity, PortInfo
from magsea.errors import input_error

#: The USB identity the emulator reports (a FRDM-K64F's native USB CDC port).
DYNAMIC_EMULATOR_IDENTITY = PortIdentity(
    vid=0x1FC9, pid=0x0094, serial_number="MAGSEA-DYN-EMULATOR"
)
FIRMWARE_VERSION = (1, 0, 0)
BOARD_NAME = "magsea-dynbench-emulator"


@dataclass
class DynamicEmulatorConfig:
    """How the virtual board behaves (sensor scales are stated in its Hello).

    ``preset`` names the element design (default: the hardware assumptions' design);
    noise figures are standard deviations of one sample.
    """

    rate_hz: int = 2000
    preset: str | None = None
    motor_counts_per_rev: int = 4096
    output_counts_per_rev: int = 16384
    load_counts_per_nm: float = 100_000.0
    load_zero_counts: int = 1234
    load_noise_nm: float = 0.005
    current_noise_a: float = 0.005
    current_lsb_a: float = 0.001
    setpoint_buffer: int = 8192
    seed: int | None = None
    wake_interval_s: float = 0.002
    #: The board's transmit buffer in RAM: packets wait there while the host does not
    #: read; a packet that does not fit is dropped whole (64 kB: 0.9 s of frames at
    #: 2 kHz, a quarter of a K64F's SRAM; the pty itself holds about 20 kB more).
    tx_buffer_bytes: int = 65536
    identity: PortIdentity = DYNAMIC_EMULATOR_IDENTITY
    #: Default board limits (current in A, deflection in rad; None: from the plant).
    current_limit_a: float | None = None
    #: The bench has an output motor that can drive the output (a Drive command).
    output_drive: bool = True
    deflection_limit_rad: float | None = None

    def validate(self) -> None:
        lo, hi = P.RATE_RANGE_HZ
        if not isinstance(self.rate_hz, int) or not lo <= self.rate_hz <= hi:
            raise input_error("rate_hz", f"be an integer within [{lo}, {hi}] Hz", self.rate_hz)
        for name in ("motor_counts_per_rev", "output_counts_per_rev"):
            v = getattr(self, name)
            if not isinstance(v, int) or not 4 <= v <= 1 << 24:
                raise input_error(name, f"be an integer within [4, {1 << 24}]", v)
        for name in ("load_noise_nm", "current_noise_a"):
            v = getattr(self, name)
            if not (math.isfinite(v) and 0.0 <= v <= 10.0):
                raise input_error(name, "be within [0, 10]", v)
        if not (math.isfinite(self.load_counts_per_nm) and 10.0 <= self.load_counts_per_nm <= 1e6):
            raise input_error("load_counts_per_nm", "be within [10, 1e6]", self.load_counts_per_nm)
        if not 0.0002 <= self.wake_interval_s <= 0.05:
            raise input_error("wake_interval_s", "be within [0.0002, 0.05] s", self.wake_interval_s)
        if not 1024 <= self.tx_buffer_bytes <= 1 << 24:
            raise input_error("tx_buffer_bytes", "be within [1024, 16777216]", self.tx_buffer_bytes)
        if not 16 <= self.setpoint_buffer <= 1 << 20:
            raise input_error("setpoint_buffer", "be within [16, 1048576]", self.setpoint_buffer)


@functools.lru_cache(maxsize=4)
def emulator_plant(preset: str | None = None) -> Any:
    """The plant the emulator runs: ``hardware`` assumptions, non-linear, with its spring."""
    from magsea.core.assumptions import assumption_set
    from magsea.core.presets import get_preset

    if preset is None:
        hw = assumption_set("hardware")
    else:
        hw = assumption_set("hardware", design=get_preset(preset), design_name=preset)
    return hw, hw.plant("nonlinear", hw.spring())


def default_controller_json(preset: str | None, rate_hz: float) -> dict[str, Any]:
    """The board's controller at boot: the hardware assumptions' scheduled dlqr at the
    board's rate with the difference estimator of the torque rate (a board measures
    no torque rate), exported (``core.controller_step``)."""
    return copy.deepcopy(_default_controller_json(preset, float(rate_hz)))


@functools.lru_cache(maxsize=4)
def _default_controller_json(preset: str | None, rate_hz: float) -> dict[str, Any]:
    from magsea.core.controller_step import export_controller

    assumptions, plant = emulator_plant(preset)
    ctl = assumptions.controller(
        "scheduled",
        spring=plant.spring,
        sample_rate_hz=float(rate_hz),
        torque_rate_estimator="difference",
    )
    exported = export_controller(
        ctl, plant.params, plant.spring, drivetrain=plant.drivetrain, stop=plant.stop
    )
    return exported.to_dict()


@dataclass
class _Experiment:
    run_id: int = 0
    n_samples: int = 0
    index: int = 0  # next sample to play
    next_expected: int = 0  # next set-point index the host may send
    pending: deque[float] = field(default_factory=deque)
    started: bool = False  # set-points may arrive before Start (a pre-fill)


class DynamicBoardEmulator(PtyBoard):
    """The dynamic-bench board on a pty (see the module docstring).

    Use as a context manager or call :meth:`start` and :meth:`close`.
    """

    def __init__(self, config: DynamicEmulatorConfig | None = None) -> None:
        from magsea.core.simulate.realtime import RealtimePlant

        self.config = config or DynamicEmulatorConfig()
        self.config.validate()
        cfg = self.config
        self.assumptions, self.plant = emulator_plant(cfg.preset)
        self._rng = np.random.default_rng(cfg.seed)
        self._rt = RealtimePlant(self.plant, sample_rate_hz=float(cfg.rate_hz))
        self._rt.step(0.0)  # compile (or load) the integrator before the board runs
        p = self.plant.params
        self._g, self._n, self._r = (
            p.torque_constant_nm_per_a,
            p.gear_ratio,
            p.winding_resistance_ohm,
        )
        travel = self.plant.stop.travel_rad if self.plant.stop is not None else math.radians(20)
        peak = self.plant.drivetrain.peak_current_a if self.plant.drivetrain else 15.0
        self.default_limits = P.Limits(
            float(cfg.current_limit_a if cfg.current_limit_a is not None else 1.1 * peak),
            float(cfg.deflection_limit_rad if cfg.deflection_limit_rad is not None else travel),
            0,
        )
        self._lock = threading.RLock()
        self._write_lock = threading.Lock()
        self._init_pty_board("magsea-dyn-emulator")
        self._splitter = P.PacketSplitter()
        self._controller: Any = None
        self._controller_json: dict[str, Any] | None = None
        self._ctrl_every = 1
        self._gains_buffer = bytearray()
        self._reset_state()
        self.load_gains(default_controller_json(cfg.preset, cfg.rate_hz))
        self.frames_sent = 0
        self.frames_dropped = 0
        self.packets_dropped = 0
        self.tx_overflows = 0  # frames dropped because the transmit buffer was full
        self._tx = bytearray()
        self.max_lateness_s = 0.0
        self.commands_received = 0
        self._drop_next = 0
        self._paused = threading.Event()

    def _reset_state(self) -> None:
        self._seq = 0
        self._sample = 0  # board samples since boot (the clock: sample / rate)
        self._mode = P.MODE_OFF
        self._tripped = False
        self._setpoint = 0.0
        self._experiment: _Experiment | None = None
        self._drive: P.Drive | None = None
        self._limits = self.default_limits
        self._last_host_sample = 0  # board sample at which the host last sent a command
        self._rt.reset(0.0)
        if self._controller is not None:
            self._controller.reset(0.0)

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def port_info(self) -> PortInfo | None:
        if self._path is None:
            return None
        ident = self.config.identity
        return PortInfo(
            path=self._path, vid=ident.vid, pid=ident.pid, serial_number=ident.serial_number,
            description="magsea dynamic-bench emulator", manufacturer="magsea", emulator=True,
        )  # fmt: skip

    def _on_open(self) -> None:
        self._send(self.hello())

    def _on_close(self) -> None:
        with self._write_lock:
            self._tx.clear()

    # ------------------------------------------------------------------ what it is

    def hello(self) -> P.Hello:
        cfg = self.config
        return P.Hello(
            P.PROTOCOL_VERSION, *FIRMWARE_VERSION, cfg.rate_hz, cfg.motor_counts_per_rev,
            cfg.output_counts_per_rev, cfg.load_counts_per_nm, cfg.load_zero_counts,
            cfg.current_lsb_a, cfg.setpoint_buffer, name=BOARD_NAME,
        )  # fmt: skip

    def true_parameters(self) -> dict[str, Any]:
        """The plant the board runs, SI units (what identification should find).

        ``reflected_inertia_kg_m2`` is the motor-side inertia seen at the output,
        ``Im / n^2`` (``n`` = output/motor angle); the spring as its stiffness at
        deflections, with the stop and the sensors' resolution and noise.
        """
        p = self.plant.params
        n = p.gear_ratio
        spring = self.plant.spring
        lo, hi = spring.deflection_range_rad
        defl = np.linspace(lo, hi, 41)
        cfg = self.config
        return {
            "design": self.assumptions.design_name,
            "assumptions": "hardware",
            "params": p.to_dict(),
            "reflected_inertia_kg_m2": p.motor_side_inertia_kg_m2 / (n * n),
            "reflected_motor_damping_nms_per_rad": p.motor_damping_nms_per_rad / (n * n),
            "output_damping_nms_per_rad": p.output_damping_nms_per_rad,
            "coulomb_friction_nm_at_motor": (
                self.plant.drivetrain.coulomb_friction_nm if self.plant.drivetrain else 0.0
            ),
            "spring": {
                "deflection_rad": defl.tolist(),
                "torque_nm": np.asarray(spring.torque_nm(defl)).tolist(),
                "stiffness_nm_per_rad": np.asarray(spring.stiffness_nm_per_rad(defl)).tolist(),
                "stiffness_at_zero_nm_per_rad": float(
                    spring.stiffness_nm_per_rad(np.array([0.0]))[0]
                ),
            },
            "drivetrain": None
            if self.plant.drivetrain is None
            else self.plant.drivetrain.to_dict(),
            "stop": None if self.plant.stop is None else self.plant.stop.to_dict(),
            "sensors": {
                "motor_counts_per_rev": cfg.motor_counts_per_rev,
                "output_counts_per_rev": cfg.output_counts_per_rev,
                "load_counts_per_nm": cfg.load_counts_per_nm,
                "load_zero_counts": cfg.load_zero_counts,
                "load_noise_nm": cfg.load_noise_nm,
                "current_noise_a": cfg.current_noise_a,
            },
            "rate_hz": cfg.rate_hz,
            "controller": self._controller_json,
            "plant_substeps_per_sample": self._rt.substeps,
        }

    @property
    def mode(self) -> int:
        return self._mode

    @property
    def tripped(self) -> bool:
        return self._tripped

    # ------------------------------------------------------------- test controls

    def drop_frames(self, n: int) -> None:
        """Compute but do not send the next ``n`` frames (their sequence numbers are used)."""
        with self._lock:
            self._drop_next += int(n)

    def pause(self) -> None:
        """Stop sending frames (the board keeps running, sequence numbers advance)."""
        self._paused.set()

    def resume(self) -> None:
        self._paused.clear()

    def inject(self, data: bytes) -> None:
        """Write arbitrary bytes on the line (noise, broken packets)."""
        self._write(data)

    def load_gains(self, data: dict[str, Any]) -> None:
        """Load a controller (the JSON of ``core.controller_step``); errors raise."""
        from magsea.core.controller_step import ExportedController

        exported = ExportedController.from_dict(data)
        ratio = exported.sample_rate_hz / self.config.rate_hz
        every = round(ratio)
        if every < 1 or abs(ratio - every) > 1e-9 * ratio:
            raise input_error(
                "gains.sample_rate_hz",
                f"be an integer multiple of the board's rate {self.config.rate_hz} Hz",
                exported.sample_rate_hz,
            )
        with self._lock:
            self._controller = exported.runner(0.0)
            self._controller_json = exported.to_dict()
            self._ctrl_every = every
            self._rt.set_sample_rate(self.config.rate_hz * every)

    # --------------------------------------------------------------------- loop

    def _run(self) -> None:
        cfg = self.config
        period = 1.0 / cfg.rate_hz
        t0 = time.monotonic()
        done = 0  # frames computed since t0
        while not self._stop.is_set():
            self._read_commands()
            self._flush_tx()
            now = time.monotonic()
            due = int((now - t0) / period) + 1 - done
            if due <= 0:
                self._stop.wait(min(cfg.wake_interval_s, t0 + done * period - now + 1e-4))
                continue
            self.max_lateness_s = max(self.max_lateness_s, now - (t0 + (done + 0.0) * period))
            due = min(due, max(1, int(0.05 * cfg.rate_hz)))
            with self._lock:
                for _ in range(due):
                    frame, events = self._sample_once()
                    if self._drop_next > 0 or self._paused.is_set():
                        self._drop_next = max(self._drop_next - 1, 0)
                        self.frames_dropped += 1
                    elif self._queue_tx(P.encode(frame)):
                        self.frames_sent += 1
                    else:
                        self.frames_dropped += 1
                        self.tx_overflows += 1
                    for ev in events:
                        self._queue_tx(P.encode(ev))
            done += due
            self._flush_tx()
            sleep = t0 + (done + cfg.wake_interval_s * cfg.rate_hz) * period - time.monotonic()
            if sleep > 0:
                self._stop.wait(min(sleep, cfg.wake_interval_s))

    def _sample_once(self) -> tuple[P.Frame, list[P.Event]]:
        """One board sample: set-point, controller, plant, sensors, limits; its frame."""
        cfg = self.config
        events: list[P.Event] = []
        flags = 0
        exp = self._experiment
        last = False
        if exp is not None and exp.started:
            if exp.pending:
                self._setpoint = exp.pending.popleft()
            else:
                flags |= P.FLAG_UNDERRUN
            exp.index += 1
            flags |= P.FLAG_RUNNING
            if exp.n_samples and exp.index >= exp.n_samples:
                last = True
                flags |= P.FLAG_LAST
        enabled = self._mode != P.MODE_OFF and not self._tripped
        sp = self._setpoint
        rt = self._rt
        out = None
        clamped = held = False
        for _ in range(self._ctrl_every):
            if not enabled:
                u = 0.0
            elif self._mode == P.MODE_CURRENT:
                u = sp
            elif self._mode == P.MODE_OPEN_LOOP:
                w = 0.0 if out is None else out.motor_speed_rad_per_s
                u = (sp - self._g * w) / self._r
            else:
                ctl = self._controller
                tau_m, d_m = self._measure_torque_deflection()
                u = ctl.step(sp, tau_m, d_m, thermal_limited=rt.winding_temperature_rise_k
                             >= self._max_rise())  # fmt: skip
                clamped = clamped or bool(ctl.clamped)
                held = held or bool(ctl.held)
            out = rt.step(u)
        assert out is not None
        self._last_out = out
        motor_counts = self._quantise(rt.motor_angle_rad, cfg.motor_counts_per_rev)
        output_counts = self._quantise(rt.load_angle_rad, cfg.output_counts_per_rev)
        tau_noisy = out.torque_nm + (
            float(self._rng.normal(0.0, cfg.load_noise_nm)) if cfg.load_noise_nm else 0.0
        )
        load = round(tau_noisy * cfg.load_counts_per_nm) + cfg.load_zero_counts
        load = min(max(load, P_COUNTS_MIN), P_COUNTS_MAX)
        i_meas = out.current_a + (
            float(self._rng.normal(0.0, cfg.current_noise_a)) if cfg.current_noise_a else 0.0
        )
        i_cmd_ma = _clamp16(round(out.command_a / cfg.current_lsb_a))
        i_ma = _clamp16(round(i_meas / cfg.current_lsb_a))
        if enabled:
            flags |= P.FLAG_ENABLED
        if out.current_limited or clamped:
            flags |= P.FLAG_CURRENT_LIMITED
        if out.voltage_limited:
            flags |= P.FLAG_VOLTAGE_LIMITED
        if out.contact_torque_nm > 0.0:
            flags |= P.FLAG_STOP_CONTACT
        if held:
            flags |= P.FLAG_SCHEDULE_CLAMPED
        if self._controller is not None:
            flags |= P.FLAG_GAINS_LOADED
        if rt.output_driven:
            flags |= P.FLAG_OUTPUT_DRIVEN
        flags |= P.mode_flags(self._mode)
        # the board's own safety, on what it measures
        lim = self._limits
        defl_m = self._n * motor_counts * 2 * math.pi / cfg.motor_counts_per_rev - (
            output_counts * 2 * math.pi / cfg.output_counts_per_rev
        )
        if enabled:
            trip: tuple[int, float, str] | None = None
            if abs(i_meas) > lim.current_a:
                trip = (
                    P.EV_OVER_CURRENT,
                    i_meas,
                    f"current {i_meas:.3f} A beyond {lim.current_a:g} A",
                )
            elif abs(defl_m) > lim.deflection_rad:
                msg = f"deflection {defl_m:.4f} rad beyond {lim.deflection_rad:.4f} rad"
                trip = (P.EV_DEFLECTION, defl_m, msg)
            elif (
                lim.watchdog_ms
                and (silent := (self._sample - self._last_host_sample) * 1e3 / cfg.rate_hz)
                > lim.watchdog_ms
            ):
                trip = (P.EV_HOST_WATCHDOG, silent, f"no command from the host for {silent:.0f} ms")
            if trip is not None:
                self._tripped = True
                flags |= P.FLAG_TRIPPED
                flags &= ~P.FLAG_ENABLED
                events.append(P.Event(trip[0], self._seq, float(trip[1]), trip[2]))
                if exp is not None:
                    self._end_experiment()
        elif self._tripped:
            flags |= P.FLAG_TRIPPED
        frame = P.Frame(
            self._seq, (self._sample * 1_000_000 // cfg.rate_hz) & 0xFFFFFFFF, motor_counts,
            output_counts, load, float(np.float32(sp)), i_cmd_ma, i_ma, flags,
        )  # fmt: skip
        if last and self._experiment is not None:
            events.append(P.Event(P.EV_DONE, self._seq, float(exp.index if exp else 0), "done"))
            self._end_experiment()
        self._seq = (self._seq + 1) & 0xFFFFFFFF
        self._sample += 1
        return frame, events

    def _max_rise(self) -> float:
        d = self.plant.drivetrain
        return d.max_winding_temperature_rise_k if d is not None else math.inf

    def _measure_torque_deflection(self) -> tuple[float, float]:
        """What the on-board controller reads: load cell (noisy, in Nm) and encoders."""
        cfg = self.config
        rt = self._rt
        out = getattr(self, "_last_out", None)
        tau = 0.0 if out is None else out.torque_nm
        if cfg.load_noise_nm:
            tau += float(self._rng.normal(0.0, cfg.load_noise_nm))
        tau = round(tau * cfg.load_counts_per_nm) / cfg.load_counts_per_nm
        m = self._quantise(rt.motor_angle_rad, cfg.motor_counts_per_rev)
        o = self._quantise(rt.load_angle_rad, cfg.output_counts_per_rev)
        d = self._n * m * 2 * math.pi / cfg.motor_counts_per_rev - o * 2 * math.pi / (
            cfg.output_counts_per_rev
        )
        return tau, d

    @staticmethod
    def _quantise(angle_rad: float, counts_per_rev: int) -> int:
        c = math.floor(angle_rad / (2 * math.pi) * counts_per_rev + 0.5)
        return int(min(max(c, -(1 << 31)), (1 << 31) - 1))

    # ----------------------------------------------------------------- commands

    def _read_commands(self) -> None:
        master = self._master
        if master is None:
            return
        data = bytearray()
        with contextlib.suppress(OSError):
            while select.select([master], [], [], 0)[0]:
                chunk = os.read(master, 65536)
                if not chunk:
                    break
                data += chunk
        if not data:
            return
        for msg in self._splitter.feed(bytes(data)):
            self.commands_received += 1
            with self._lock:
                self._last_host_sample = self._sample
                reply = self._handle(msg)
            if reply is not None:
                self._send(reply)

    def _handle(self, msg: P.Message) -> P.Message | None:
        t = msg.TYPE
        if isinstance(msg, P.HelloRequest):
            return self.hello()
        if isinstance(msg, P.Heartbeat):
            return P.Ack(t, P.ACK_OK, msg.counter)
        if isinstance(msg, P.SetMode):
            if msg.mode not in P.MODE_NAMES:
                return P.Ack(t, P.ACK_BAD_VALUE, msg.mode)
            if msg.mode == P.MODE_OFF:
                self._mode = P.MODE_OFF
                self._tripped = False
                self._end_experiment()
                self._setpoint = 0.0
                return P.Ack(t, P.ACK_OK, 0)
            if self._tripped:
                return P.Ack(t, P.ACK_NOT_NOW, 1)  # re-arm with MODE_OFF first
            if msg.mode == P.MODE_TORQUE and self._controller is None:
                return P.Ack(t, P.ACK_NOT_NOW, 2)
            if msg.mode != self._mode:
                self._setpoint = 0.0
                if self._controller is not None:
                    self._controller.reset(self._last_current())
            self._mode = msg.mode
            return P.Ack(t, P.ACK_OK, msg.mode)
        if isinstance(msg, P.Limits):
            if not all(math.isfinite(v) and v > 0 for v in (msg.current_a, msg.deflection_rad)):
                return P.Ack(t, P.ACK_BAD_VALUE, 0)
            self._limits = msg
            return P.Ack(t, P.ACK_OK, 0)
        if isinstance(msg, P.Gains):
            if self._experiment is not None and self._experiment.started:
                return P.Ack(t, P.ACK_NOT_NOW, 0)
            if msg.offset == 0:
                self._gains_buffer = bytearray()
            buf = self._gains_buffer
            if msg.offset != len(buf) or msg.total > 1 << 20:
                return P.Ack(t, P.ACK_BAD_VALUE, len(buf))
            buf += msg.data
            if len(buf) < msg.total:
                return P.Ack(t, P.ACK_OK, len(buf))
            try:
                self.load_gains(json.loads(bytes(buf).decode("utf-8")))
            except (ValueError, TypeError, KeyError):
                return P.Ack(t, P.ACK_BAD_GAINS, len(buf))
            finally:
                self._gains_buffer = bytearray()
            return P.Ack(t, P.ACK_OK, len(buf))
        if isinstance(msg, P.Start):
            if self._tripped or self._mode == P.MODE_OFF:
                return P.Ack(t, P.ACK_NOT_NOW, 0)
            exp = self._experiment
            if exp is not None and exp.started:
                return P.Ack(t, P.ACK_NOT_NOW, exp.run_id)
            if exp is None:
                exp = _Experiment()
            exp.run_id, exp.n_samples, exp.started = msg.run_id, msg.n_samples, True
            self._experiment = exp
            if self._drive is not None:
                self._start_drive(self._drive)
            return P.Ack(t, P.ACK_OK, msg.run_id)
        if isinstance(msg, P.Setpoints):
            exp = self._experiment
            if exp is None:  # a pre-fill before Start
                exp = self._experiment = _Experiment()
            if msg.first != exp.next_expected:
                return P.Ack(t, P.ACK_BAD_VALUE, exp.next_expected)
            if len(exp.pending) + len(msg.values_) > self.config.setpoint_buffer:
                return P.Ack(t, P.ACK_BUFFER_FULL, exp.next_expected)
            exp.pending.extend(msg.values_)
            exp.next_expected += len(msg.values_)
            return P.Ack(t, P.ACK_OK, exp.next_expected)
        if isinstance(msg, P.Drive):
            return self._handle_drive(msg)
        if isinstance(msg, P.Stop):
            was = self._experiment is not None
            self._end_experiment()
            self._mode = P.MODE_OFF
            self._setpoint = 0.0
            return P.Ack(t, P.ACK_OK, 1 if was else 0)
        return P.Ack(t, P.ACK_UNKNOWN, 0)

    def _handle_drive(self, msg: P.Drive) -> P.Ack:
        t = msg.TYPE
        if self._experiment is not None and self._experiment.started:
            return P.Ack(t, P.ACK_NOT_NOW, 0)
        if msg.kind == P.DRIVE_LOCKED:
            self._drive = None
            return P.Ack(t, P.ACK_OK, 0)
        if msg.kind != P.DRIVE_CHIRP:
            return P.Ack(t, P.ACK_BAD_VALUE, msg.kind)
        if not self.config.output_drive:
            return P.Ack(t, P.ACK_NOT_NOW, 1)  # no output motor on this bench
        try:
            self._start_drive(msg)  # checks the values
        except ValueError:
            return P.Ack(t, P.ACK_BAD_VALUE, 0)
        finally:
            self._rt.lock_output()
        self._drive = msg
        return P.Ack(t, P.ACK_OK, 1)

    def _start_drive(self, msg: P.Drive) -> None:
        self._rt.drive_output(
            velocity_amplitude_rad_per_s=msg.velocity_amplitude_rad_per_s,
            f0_hz=msg.f0_hz,
            f1_hz=msg.f1_hz,
            duration_s=msg.duration_s,
            sweep="log" if msg.log_sweep else "linear",
        )

    def _end_experiment(self) -> None:
        """The experiment is over: set-points dropped, the output held where it is."""
        self._experiment = None
        self._drive = None
        self._rt.lock_output()

    def _last_current(self) -> float:
        out = getattr(self, "_last_out", None)
        return 0.0 if out is None else out.current_a

    # -------------------------------------------------------------------- writes

    def _send(self, msg: P.Message) -> None:
        self._write(P.encode(msg))

    def _write(self, data: bytes) -> bool:
        """Queue whole packets for the line and send what the line takes now."""
        ok = self._queue_tx(data)
        self._flush_tx()
        return ok

    def _queue_tx(self, data: bytes) -> bool:
        with self._write_lock:
            if self._master is None or len(self._tx) + len(data) > self.config.tx_buffer_bytes:
                self.packets_dropped += 1
                return False
            self._tx += data
            return True

    def _flush_tx(self) -> None:
        with self._write_lock:
            master = self._master
            if master is None or not self._tx:
                return
            try:
                n = os.write(master, self._tx)
            except BlockingIOError:
                return
            except OSError:
                self._tx.clear()
                return
            del self._tx[:n]


P_COUNTS_MIN = -(1 << 23)
P_COUNTS_MAX = (1 << 23) - 1


def _clamp16(v: int) -> int:
    return int(min(max(v, -32768), 32767))
