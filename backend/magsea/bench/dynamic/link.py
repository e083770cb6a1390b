"""The host's end of the dynamic-bench protocol over a serial port (pyserial).

:class:`BoardLink` opens the port, runs one reader thread that cuts the byte stream into
packets (:class:`~.protocol.PacketSplitter`) and hands frames to a callback in batches
(one per read), events to another, and answers to :meth:`BoardLink.command`, which
sends one command and waits for its :class:`~.protocol.Ack`. :meth:`handshake` asks for
the board's :class:`~.protocol.Hello` and checks its protocol version and rate.
"""

from __future__ import annotations

import contextlib
import queue
import threading
import time
from collections.abc import Callable, Sequence

import serial

from magsea.bench.dynamic import protocol as P
from magsea.errors import DeviceError

FramesCallback = Callable[[Sequence[P.Frame], float], None]
EventCallback = Callable[[P.Event, float], None]


class BoardLink:
    """A dynamic-bench board on a serial port (the emulator's pty or a USB CDC device).

    Parameters
    ----------
    path : str
        The port.
    on_frames : callable, optional
        ``on_frames(frames, receive_time)`` from the reader thread, once per read.
    on_event : callable, optional
        ``on_event(event, receive_time)`` from the reader thread.
    """

    def __init__(
        self,
        path: str,
        *,
        on_frames: FramesCallback | None = None,
        on_event: EventCallback | None = None,
        baudrate: int = 12_000_000,
    ) -> None:
        self.path = path
        self.on_frames = on_frames
        self.on_event = on_event
        self.baudrate = baudrate
        self.hello: P.Hello | None = None
        self.splitter = P.PacketSplitter()
        self.bytes_received = 0
        self.frames_received = 0
        self.events: list[P.Event] = []
        self.error: str | None = None
        self._port: serial.Serial | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._acks: queue.Queue[P.Ack] = queue.Queue()
        self._hello_event = threading.Event()
        self._command_lock = threading.Lock()
        self._write_lock = threading.Lock()
        self.last_frame_time = 0.0

    def __enter__(self) -> BoardLink:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def open(self) -> None:
        """Open the port and start reading."""
        try:
            self._port = serial.Serial(self.path, self.baudrate, timeout=0.05, write_timeout=1.0)
        except (serial.SerialException, OSError) as exc:
            raise DeviceError(
                f"Could not open the dynamic-bench port {self.path}: {exc}",
                field="port",
                value=self.path,
            ) from exc
        self._stop.clear()
        self._thread = threading.Thread(target=self._read_loop, name="magsea-dyn-link", daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Stop reading and close the port."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None
        if self._port is not None:
            with contextlib.suppress(Exception):
                self._port.close()
            self._port = None

    @property
    def is_open(self) -> bool:
        return self._port is not None and self._thread is not None and self._thread.is_alive()

    def _read_loop(self) -> None:
        port = self._port
        assert port is not None
        while not self._stop.is_set():
            try:
                data = port.read(max(1, min(port.in_waiting, 1 << 16)))
            except (serial.SerialException, OSError, TypeError) as exc:
                self.error = f"read failed: {exc}"
                return
            if not data:
                continue
            now = time.monotonic()
            self.bytes_received += len(data)
            frames: list[P.Frame] = []
            for msg in self.splitter.feed(data):
                if isinstance(msg, P.Frame):
                    frames.append(msg)
                elif isinstance(msg, P.Ack):
                    self._acks.put(msg)
                elif isinstance(msg, P.Hello):
                    self.hello = msg
                    self._hello_event.set()
                elif isinstance(msg, P.Event):
                    self._deliver_frames(frames, now)
                    frames = []
                    self.events.append(msg)
                    if self.on_event is not None:
                        self.on_event(msg, now)
            self._deliver_frames(frames, now)

    def _deliver_frames(self, frames: list[P.Frame], now: float) -> None:
        if not frames:
            return
        self.frames_received += len(frames)
        self.last_frame_time = now
        if self.on_frames is not None:
            self.on_frames(frames, now)

    def send(self, msg: P.Message) -> None:
        """Write one message (no answer awaited)."""
        port = self._port
        if port is None:
            raise DeviceError("The dynamic-bench port is closed", field="port", value=self.path)
        try:
            with self._write_lock:
                port.write(P.encode(msg))
        except (serial.SerialException, OSError) as exc:
            raise DeviceError(
                f"Could not write to {self.path}: {exc}", field="port", value=self.path
            ) from exc

    def command(self, msg: P.Message, timeout_s: float = 1.0) -> P.Ack:
        """Send a command and return the board's Ack of it (DeviceError on timeout)."""
        with self._command_lock:
            while not self._acks.empty():
                self._acks.get_nowait()
            self.send(msg)
            deadline = time.monotonic() + timeout_s
            while True:
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise DeviceError(
                        f"The board did not answer {type(msg).__name__} within {timeout_s:g} s",
                        field="port",
                        value=self.path,
                    )
                try:
                    ack = self._acks.get(timeout=remaining)
                except queue.Empty:
                    continue
                if ack.command == msg.TYPE:
                    return ack

    def handshake(self, timeout_s: float = 2.0) -> P.Hello:
        """Ask for the Hello; check the protocol version and the rate."""
        self._hello_event.clear()
        self.send(P.HelloRequest())
        if not self._hello_event.wait(timeout_s):
            raise DeviceError(
                f"No dynamic-bench handshake from {self.path} within {timeout_s:g} s "
                "(is it a dynamic-bench firmware?)",
                field="port",
                value=self.path,
            )
        hello = self.hello
        assert hello is not None
        if hello.protocol_version != P.PROTOCOL_VERSION:
            raise DeviceError(
                f"The board speaks protocol version {hello.protocol_version}; magsea speaks "
                f"{P.PROTOCOL_VERSION}",
                field="protocol_version",
                value=hello.protocol_version,
            )
        lo, hi = P.RATE_RANGE_HZ
        if not lo <= hello.rate_hz <= hi:
            raise DeviceError(
                f"The board's rate {hello.rate_hz} Hz is outside [{lo}, {hi}] Hz",
                field="rate_hz",
                value=hello.rate_hz,
            )
        return hello
