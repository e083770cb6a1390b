"""A virtual load-cell board on a pseudo-terminal.

:class:`BoardEmulator` opens a pty and speaks the protocol of the firmware of
Okken (2021), appendix B.8, byte for byte: the start banner, then in ``"button"`` mode
one row per (emulated) button press after ten HX711 samples 100 ms apart, or in
``"stream"`` mode one row per sample at a fixed rate. Its readings come from the element
model: the torque at the set deflection is turned into the bending moment at the load
cell (arm geometry) and then into HX711 counts with the inverse of the firmware's
calibration, so the firmware's formula gives the torque back; HX711-like noise, a
drifting zero and occasional spikes are added from a seeded generator.

Any program that opens the pty path (pyserial, ``screen``, ``cat``) sees a board.
:meth:`BoardEmulator.unplug` closes the pty (the reader gets an I/O error, as when the
USB cable is pulled) and :meth:`BoardEmulator.replug` opens a new one, with a new path
and the same USB identity.
"""

from __future__ import annotations

import contextlib
import math
import os
import queue
import select
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from magsea.bench.calibration import ArmGeometry
from magsea.bench.protocol import (
    AVERAGING_LOOPS,
    COUNTS_MAX,
    COUNTS_MIN,
    FIRMWARE,
    HEADER_BYTES,
    SAMPLE_INTERVAL_S,
    FirmwareConstants,
    c_average,
    counts_for_torque,
    firmware_row,
    to_raw24,
)
from magsea.bench.pty_board import PtyBoard
from magsea.bench.source import PortIdentity, PortInfo
from magsea.errors import InputError, input_error

EmulatorMode = Literal["button", "stream"]

#: The USB identity the emulator reports (the FRDM-K64F's OpenSDA VID:PID).
EMULATOR_IDENTITY = PortIdentity(vid=0x0D28, pid=0x0204, serial_number="MAGSEA-EMULATOR")

TorqueFunction = Callable[[float], float]


def element_torque_function(preset: str | None = None) -> tuple[TorqueFunction, float]:
    """Torque of a preset design as a function of deflection [rad], and its free travel.

    The default preset is the physics model of the prototype (``DEFAULT_PRESET``).
    """
    from magsea.core.presets import DEFAULT_PRESET, get_preset

    design = get_preset(preset or DEFAULT_PRESET)
    return design_torque_function(design), float(design.free_travel_rad)


def design_torque_function(design: Any) -> TorqueFunction:
    """Wrap ``element_torque(design, deflection_rad)`` as a scalar torque function."""
    from magsea.core.element import element_torque

    def torque(deflection_rad: float) -> float:
        tau, _k = element_torque(design, np.asarray([deflection_rad], dtype=float))
        return float(np.asarray(tau).reshape(-1)[0])

    return torque


@dataclass
class EmulatorConfig:
    """How the virtual board behaves.

    ``time_scale`` multiplies the firmware's delays (0.01 makes a button reading take
    10 ms instead of 1 s); ``rate_hz`` is the streaming rate (the HX711 gives 10 or
    80 samples/s; higher rates exercise the software). Noise is the rms of one
    sample; the zero drifts as a random walk plus a constant rate; a spike adds a
    large value to one sample with the given probability.
    """

    mode: EmulatorMode = "button"
    rate_hz: float = 10.0
    time_scale: float = 1.0
    noise_counts: float = 40.0
    drift_counts_per_s: float = 0.0
    drift_walk_counts_per_sqrt_s: float = 5.0
    spike_probability: float = 0.002
    spike_counts: float = 150_000.0
    zero_error_nm: float = 0.0
    seed: int | None = None
    geometry: ArmGeometry = field(default_factory=ArmGeometry)
    constants: FirmwareConstants = FIRMWARE
    identity: PortIdentity = EMULATOR_IDENTITY
    write_timeout_s: float = 0.05

    def validate(self) -> None:
        if self.mode not in ("button", "stream"):
            raise input_error("mode", "be 'button' or 'stream'", self.mode)
        if not (math.isfinite(self.rate_hz) and 0.1 <= self.rate_hz <= 5000.0):
            raise input_error("rate_hz", "be within [0.1, 5000] Hz", self.rate_hz)
        if not (math.isfinite(self.time_scale) and 0.0 < self.time_scale <= 100.0):
            raise input_error("time_scale", "be within (0, 100]", self.time_scale)
        for name in ("noise_counts", "spike_counts", "drift_walk_counts_per_sqrt_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise input_error(name, "be a finite number >= 0", v)
        if not 0.0 <= self.spike_probability <= 1.0:
            raise input_error("spike_probability", "be within [0, 1]", self.spike_probability)
        self.geometry.validate()


class BoardEmulator(PtyBoard):
    """The FRDM-K64F + HX711 + TAL220 board of Okken (2021) on a pseudo-terminal.

    Parameters
    ----------
    config : EmulatorConfig, optional
    torque_function : callable, optional
        Element torque [Nm] at a deflection [rad]; the default is the element model of
        the default preset (``okken2021-prototype-physics``).
    max_deflection_rad : float, optional
        Largest settable deflection (the free travel for the default model).

    Use as a context manager or call :meth:`start` and :meth:`close`.
    """

    def __init__(
        self,
        config: EmulatorConfig | None = None,
        *,
        torque_function: TorqueFunction | None = None,
        max_deflection_rad: float | None = None,
    ) -> None:
        self.config = config or EmulatorConfig()
        self.config.validate()
        if torque_function is None:
            torque_function, free = element_torque_function()
            if max_deflection_rad is None:
                max_deflection_rad = free
        self._torque_function = torque_function
        self.max_deflection_rad = (
            float(max_deflection_rad) if max_deflection_rad is not None else math.radians(20)
        )
        self._rng = np.random.default_rng(self.config.seed)
        self._lock = threading.Lock()
        self._write_lock = threading.Lock()
        self._deflection_rad = 0.0
        self._torque_nm = float(self._torque_function(0.0))
        self._presses: queue.Queue[int] = queue.Queue()
        self._paused = threading.Event()
        self._init_pty_board("magsea-emulator")
        self._t0 = time.monotonic()
        self._walk = 0.0
        self._last_sample_t = self._t0
        self.lines_written = 0
        self.lines_dropped = 0
        self.readings_written = 0
        self.plug_count = 0

    @property
    def plugged(self) -> bool:
        return self._master is not None

    def port_info(self) -> PortInfo | None:
        """The port as a port listing would show it, None while unplugged."""
        if self._path is None:
            return None
        ident = self.config.identity
        return PortInfo(
            path=self._path,
            vid=ident.vid,
            pid=ident.pid,
            serial_number=ident.serial_number,
            description="magsea load-cell emulator",
            manufacturer="magsea",
            emulator=True,
        )

    def unplug(self) -> None:
        """Close the pty, as if the USB cable were pulled."""
        self._close_pty()

    def replug(self) -> str:
        """Open a new pty (new path, same identity); the board boots and prints its banner."""
        if self._master is None:
            self._open_pty()
        return self._path or ""

    def _on_open(self) -> None:
        with self._lock:
            self.plug_count += 1
        self._write(HEADER_BYTES)

    def _on_stop(self) -> None:
        self._presses.put(0)  # the loop may wait for a button press

    # ------------------------------------------------------------------ controls

    def set_deflection(self, deflection_deg: float) -> float:
        """Move the pointer to ``deflection_deg`` (at the edge); return the model torque."""
        if not isinstance(deflection_deg, int | float) or not math.isfinite(deflection_deg):
            raise input_error("deflection_deg", "be a finite number", deflection_deg)
        limit = math.degrees(self.max_deflection_rad)
        if abs(deflection_deg) > limit:
            raise input_error(
                "deflection_deg",
                f"be within [-{limit:.3f}, {limit:.3f}] deg (the free travel)",
                deflection_deg,
            )
        rad = math.radians(deflection_deg)
        torque = float(self._torque_function(rad))
        with self._lock:
            self._deflection_rad = rad
            self._torque_nm = torque
        return torque

    @property
    def deflection_deg(self) -> float:
        return math.degrees(self._deflection_rad)

    @property
    def model_torque_nm(self) -> float:
        """The element torque at the set deflection (what a perfect sensor reads)."""
        return self._torque_nm

    def press(self) -> None:
        """Press the board's button (button mode): one reading follows."""
        if self.config.mode != "button":
            raise InputError(
                "Input press needs the emulator in button mode; instead it is streaming.",
                field="mode",
                value=self.config.mode,
            )
        self._presses.put(1)

    def pause(self) -> None:
        """Stop streaming rows (the pty stays open); :meth:`resume` continues."""
        self._paused.set()

    def resume(self) -> None:
        self._paused.clear()

    def reset_board(self) -> None:
        """Reset the board: it prints its banner again, possibly in the middle of a line."""
        self._write(HEADER_BYTES)

    def inject(self, data: bytes) -> None:
        """Write arbitrary bytes on the line (garbage, half lines, other firmware)."""
        self._write(data)

    # ------------------------------------------------------------------- physics

    def sample_counts(self) -> int:
        """One HX711 sample at the current deflection: model + zero drift + noise + spike."""
        cfg = self.config
        now = time.monotonic()
        with self._lock:
            dt = max(now - self._last_sample_t, 0.0)
            self._last_sample_t = now
            if cfg.drift_walk_counts_per_sqrt_s > 0 and dt > 0:
                self._walk += float(self._rng.normal(0.0, cfg.drift_walk_counts_per_sqrt_s)) * (
                    math.sqrt(dt)
                )
            moment = cfg.geometry.moment_from_torque(self._torque_nm + cfg.zero_error_nm)
            value = counts_for_torque(moment, cfg.constants)
            value += self._walk + cfg.drift_counts_per_s * (now - self._t0)
            if cfg.noise_counts > 0:
                value += float(self._rng.normal(0.0, cfg.noise_counts))
            if cfg.spike_probability > 0 and self._rng.random() < cfg.spike_probability:
                value += cfg.spike_counts * (1.0 if self._rng.random() < 0.5 else -1.0)
        return int(min(max(round(value), COUNTS_MIN), COUNTS_MAX))

    # --------------------------------------------------------------------- loop

    def _run(self) -> None:
        if self.config.mode == "button":
            self._run_button()
        else:
            self._run_stream()

    def _run_button(self) -> None:
        interval = SAMPLE_INTERVAL_S * self.config.time_scale
        while not self._stop.is_set():
            try:
                token = self._presses.get(timeout=0.1)
            except queue.Empty:
                continue
            if token == 0 or self._stop.is_set():
                break
            total = 0
            raw = 0
            for _ in range(AVERAGING_LOOPS):
                counts = self.sample_counts()
                raw = to_raw24(counts)
                total += counts
                if self._stop.wait(interval):
                    return
            self._emit_row(raw, c_average(total))

    def _run_stream(self) -> None:
        period = 1.0 / self.config.rate_hz
        next_t = time.monotonic()
        while not self._stop.is_set():
            now = time.monotonic()
            if now < next_t:
                self._stop.wait(next_t - now)
                continue
            if not self._paused.is_set():
                counts = self.sample_counts()
                self._emit_row(to_raw24(counts), counts)
            next_t += period
            if time.monotonic() - next_t > 1.0:  # fell far behind (machine paused): resync
                next_t = time.monotonic()

    def _emit_row(self, raw: int, counts: int) -> None:
        row = firmware_row(raw, counts, self.config.constants)
        if self._write(row):
            self.readings_written += 1

    def _write(self, data: bytes) -> bool:
        """Write all of ``data`` to the pty, waiting up to the write timeout for room.

        Data for an unplugged board or a reader that stops reading is dropped and
        counted, as a USB serial bridge does.
        """
        with self._write_lock:  # rows from the board loop and injected bytes never interleave
            return self._write_locked(data)

    def _write_locked(self, data: bytes) -> bool:
        deadline = time.monotonic() + self.config.write_timeout_s
        view = memoryview(data)
        while view:
            master = self._master
            if master is None:
                self.lines_dropped += 1
                return False
            try:
                n = os.write(master, view)
                view = view[n:]
            except BlockingIOError:
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    self.lines_dropped += 1
                    return False
                with contextlib.suppress(OSError, ValueError):
                    select.select([], [master], [], min(remaining, 0.01))
            except OSError:
                self.lines_dropped += 1
                return False
            self._drain_input(master)
        self.lines_written += 1
        return True

    @staticmethod
    def _drain_input(master: int) -> None:
        # The firmware ignores what the host sends; read it away so it never fills up.
        with contextlib.suppress(OSError):
            while select.select([master], [], [], 0)[0]:
                if not os.read(master, 4096):
                    break
