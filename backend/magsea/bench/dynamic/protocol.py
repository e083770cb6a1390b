"""The dynamic-bench board's binary protocol, version 1 (pure: no I/O).

Every message is one *packet*: a payload (message type byte, then little-endian fields),
its CRC-32 (IEEE 802.3, ``zlib.crc32``, 4 bytes little-endian) appended, the whole
COBS-encoded (Consistent Overhead Byte Stuffing: no zero byte inside) and terminated by
one ``0x00``. A receiver cuts the stream at zeros, so it resynchronises at the next
packet after any corruption, and drops a packet whose CRC does not match (counted).

Board to host: :class:`Hello` (the handshake: protocol and firmware version, frame rate,
sensor scales), :class:`Frame` (one per board sample), :class:`Ack` (of a command) and
:class:`Event` (a trip or the end of an experiment, with its reason). Host to board:
:class:`HelloRequest`, :class:`SetMode`, :class:`Setpoints` (a chunk of the set-point
stream, indexed by sample), :class:`Start`, :class:`Stop`, :class:`Gains` (the JSON of
the exported controller), :class:`Limits` (the board's own safety limits),
:class:`Heartbeat` and :class:`Drive` (the output: locked, or driven by the output
motor). The README's "Dynamic bench protocol" section is the specification.

Why binary (figures from ``benchmarks/dynamic_bench.py`` on the frames of an emulator
run): a frame is 31 payload bytes, 37 on the wire (:data:`FRAME_WIRE_BYTES`), 74 kB/s at
2 kHz; the same fields as a text line are 48 bytes on average (56 at most), 96 kB/s.
Both fit full-speed USB CDC (at most 1.216 MB/s: 6 % and 8 % at 2 kHz, 15 % and 20 % at
5 kHz), so text *would* hold 2 kHz over the board's native USB port. Over a 1 Mbaud UART
bridge (a debug probe's virtual COM port) text needs 96 % at 2 kHz (no margin), binary
74 %. Binary is chosen for the CRC (a text line has no integrity check), the fixed frame
size, and no number formatting in the board's control interrupt. On the host, Python
decodes a binary frame in 8-12 us, a text line in 2.5-5 us: 2 % of a core at 2 kHz.

Examples
--------
>>> f = Frame(seq=7, t_us=3500, motor_counts=-12, output_counts=3, load_counts=4096,
...           setpoint=1.5, current_cmd_ma=-200, current_ma=-190, flags=FLAG_ENABLED)
>>> wire = encode_packet(f.pack())
>>> len(wire) == FRAME_WIRE_BYTES and wire[-1] == 0 and 0 not in wire[:-1]
True
>>> splitter = PacketSplitter()
>>> splitter.feed(wire) == [f]
True
"""

from __future__ import annotations

import json
import math
import struct
import zlib
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field, fields
from typing import Any, ClassVar

from magsea.errors import InputError, input_error

PROTOCOL_VERSION = 1
#: Largest payload of one packet (a gains upload is the largest message).
MAX_PAYLOAD_BYTES = 16384
CRC_BYTES = 4
#: Frame rates a board may state in its handshake.
RATE_RANGE_HZ = (1000, 5000)

# Message types: board to host 0x01..0x0F, host to board 0x20..0x2F.
T_HELLO = 0x01
T_FRAME = 0x02
T_ACK = 0x03
T_EVENT = 0x04
T_HELLO_REQUEST = 0x20
T_SET_MODE = 0x21
T_SETPOINTS = 0x22
T_START = 0x23
T_STOP = 0x24
T_GAINS = 0x25
T_LIMITS = 0x26
T_HEARTBEAT = 0x27
T_DRIVE = 0x28

# Modes (SetMode.mode and frame flag bits 2-3).
MODE_OFF = 0
MODE_CURRENT = 1  # set-point: motor current in A (the driver's current loop)
MODE_TORQUE = 2  # set-point: torque in Nm, the on-board controller closes the loop
MODE_OPEN_LOOP = 3  # set-point: motor terminal voltage in V
MODES = {
    "off": MODE_OFF,
    "current": MODE_CURRENT,
    "torque": MODE_TORQUE,
    "open_loop": MODE_OPEN_LOOP,
}
MODE_NAMES = {v: k for k, v in MODES.items()}
SETPOINT_UNITS = {MODE_OFF: "", MODE_CURRENT: "A", MODE_TORQUE: "Nm", MODE_OPEN_LOOP: "V"}

# Frame flag bits.
FLAG_ENABLED = 1 << 0  # the driver's output stage is on
FLAG_RUNNING = 1 << 1  # an experiment is running (its set-points are being played)
FLAG_MODE_SHIFT = 2  # two bits: the mode
FLAG_CURRENT_LIMITED = 1 << 4  # the command was clamped to the current limit
FLAG_VOLTAGE_LIMITED = 1 << 5  # the supply voltage bounded the current
FLAG_STOP_CONTACT = 1 << 6  # the element's arms touch the mechanical stop
FLAG_TRIPPED = 1 << 7  # the board tripped (see its Event); motor off until re-armed
FLAG_UNDERRUN = 1 << 8  # no set-point for this sample: the last one was held
FLAG_GAINS_LOADED = 1 << 9  # a controller is loaded (torque mode possible)
FLAG_SCHEDULE_CLAMPED = 1 << 10  # the gain schedule held its nearest gain
FLAG_LAST = 1 << 11  # the experiment's last sample
FLAG_OUTPUT_DRIVEN = 1 << 12  # the output drive moves the output
FLAG_NAMES = {
    "enabled": FLAG_ENABLED,
    "running": FLAG_RUNNING,
    "current_limited": FLAG_CURRENT_LIMITED,
    "voltage_limited": FLAG_VOLTAGE_LIMITED,
    "stop_contact": FLAG_STOP_CONTACT,
    "tripped": FLAG_TRIPPED,
    "underrun": FLAG_UNDERRUN,
    "gains_loaded": FLAG_GAINS_LOADED,
    "schedule_clamped": FLAG_SCHEDULE_CLAMPED,
    "last": FLAG_LAST,
    "output_driven": FLAG_OUTPUT_DRIVEN,
}

# Ack status codes.
ACK_OK = 0
ACK_BAD_LENGTH = 1
ACK_BAD_VALUE = 2
ACK_NOT_NOW = 3  # not allowed in the board's state (e.g. torque mode without gains)
ACK_BAD_GAINS = 4
ACK_BUFFER_FULL = 5
ACK_UNKNOWN = 6
ACK_NAMES = {
    ACK_OK: "ok",
    ACK_BAD_LENGTH: "bad length",
    ACK_BAD_VALUE: "bad value",
    ACK_NOT_NOW: "not allowed now",
    ACK_BAD_GAINS: "gains rejected",
    ACK_BUFFER_FULL: "set-point buffer full",
    ACK_UNKNOWN: "unknown command",
}

# Event codes (trips and ends).
EV_DONE = 1  # the experiment played all its samples
EV_STOPPED = 2  # the host sent Stop
EV_OVER_CURRENT = 3  # measured current above the board's limit
EV_DEFLECTION = 4  # deflection beyond the board's limit (near the stop)
EV_HOST_WATCHDOG = 5  # no command/heartbeat from the host within the watchdog time
EV_RESET = 6  # the board (re)booted
EVENT_NAMES = {
    EV_DONE: "done",
    EV_STOPPED: "stopped",
    EV_OVER_CURRENT: "over_current",
    EV_DEFLECTION: "deflection_limit",
    EV_HOST_WATCHDOG: "host_watchdog",
    EV_RESET: "reset",
}

FRAME_PAYLOAD_BYTES = 31
#: Bytes of one frame on the wire: payload + CRC, one COBS overhead byte, the delimiter.
FRAME_WIRE_BYTES = FRAME_PAYLOAD_BYTES + CRC_BYTES + 2


class ProtocolError(InputError):
    """A packet that is not a valid message (bad COBS, CRC, type or length)."""


# ------------------------------------------------------------------------ COBS + CRC


def cobs_encode(data: bytes) -> bytes:
    """COBS-encode ``data`` (Cheshire & Baker 1999): the result holds no zero byte.

    Each zero-delimited run becomes blocks of at most 254 bytes led by a code byte
    (``len + 1``; ``0xFF``: a full block, no zero follows it).

    Examples
    --------
    >>> cobs_encode(b"\\x00").hex(), cobs_encode(b"\\x11\\x22\\x00\\x33").hex()
    ('0101', '0311220233')
    """
    out = bytearray()
    for run in bytes(data).split(b"\x00"):
        while len(run) >= 254:
            out.append(0xFF)
            out += run[:254]
            run = run[254:]
        out.append(len(run) + 1)
        out += run
    return bytes(out)


def cobs_decode(data: bytes) -> bytes:
    """Invert :func:`cobs_encode`; raise :class:`ProtocolError` on a malformed block.

    Examples
    --------
    >>> cobs_decode(cobs_encode(b"\\x00a\\x00\\x00b"))
    b'\\x00a\\x00\\x00b'
    """
    out = bytearray()
    i = 0
    n = len(data)
    while i < n:
        code = data[i]
        if code == 0:
            raise ProtocolError("COBS data holds a zero byte", field="packet", value=i)
        end = i + code
        if end > n:
            raise ProtocolError("COBS block runs past the packet", field="packet", value=i)
        block = data[i + 1 : end]
        if 0 in block:
            raise ProtocolError("COBS data holds a zero byte", field="packet", value=i)
        out += block
        i = end
        if code < 0xFF and i < n:
            out.append(0)
    return bytes(out)


def crc32(data: bytes) -> int:
    """CRC-32 (IEEE 802.3, reflected, as ``zlib.crc32``), what the board's CRC unit gives.

    >>> hex(crc32(b"123456789"))
    '0xcbf43926'
    """
    return zlib.crc32(data) & 0xFFFFFFFF


def encode_packet(payload: bytes) -> bytes:
    """A payload on the wire: ``COBS(payload + CRC-32 LE) + 0x00``."""
    if not payload or len(payload) > MAX_PAYLOAD_BYTES:
        raise input_error("payload", f"have 1..{MAX_PAYLOAD_BYTES} bytes", len(payload))
    return cobs_encode(payload + struct.pack("<I", crc32(payload))) + b"\x00"


def decode_packet(packet: bytes) -> bytes:
    """The payload of one packet (without its delimiter); ProtocolError if damaged."""
    raw = cobs_decode(packet)
    if len(raw) < CRC_BYTES + 1:
        raise ProtocolError("packet too short", field="packet", value=len(raw))
    payload, (crc,) = raw[:-CRC_BYTES], struct.unpack("<I", raw[-CRC_BYTES:])
    if crc32(payload) != crc:
        raise ProtocolError("CRC mismatch", field="packet", value=f"0x{crc:08x}")
    return payload


# ------------------------------------------------------------------------- messages


@dataclass(frozen=True)
class Message:
    """A message: ``TYPE`` byte, then the fields packed with ``FORMAT`` (little-endian)."""

    TYPE: ClassVar[int] = 0
    FORMAT: ClassVar[str] = ""

    def values(self) -> tuple[Any, ...]:
        return tuple(getattr(self, f.name) for f in fields(self))

    def pack(self) -> bytes:
        """The payload (type byte + fields)."""
        try:
            return struct.pack("<B" + self.FORMAT, self.TYPE, *self.values())
        except struct.error as exc:
            raise input_error(type(self).__name__, f"have packable fields ({exc})", self) from None

    @classmethod
    def unpack(cls, body: bytes) -> Message:
        """Fields from the payload after the type byte."""
        size = struct.calcsize("<" + cls.FORMAT)
        if len(body) != size:
            raise ProtocolError(
                f"{cls.__name__} needs {size} bytes after its type, got {len(body)}",
                field="packet",
                value=len(body),
            )
        return cls(*struct.unpack("<" + cls.FORMAT, body))

    def to_dict(self) -> dict[str, Any]:
        return {"type": type(self).__name__, **asdict(self)}


@dataclass(frozen=True)
class Frame(Message):
    """One board sample (31 payload bytes).

    ``t_us`` is the board clock in microseconds (wraps at 2^32, about 71.6 min; the host
    unwraps it); ``seq`` counts frames since boot (wraps at 2^32), so the host counts
    every frame it did not receive. Encoders in counts (motor shaft and output), load
    cell in raw ADC counts (scale and zero in the :class:`Hello`), ``setpoint`` the
    sample's set-point in the mode's unit, currents in mA (commanded after the board's
    clamp, and measured), ``flags`` the FLAG_* bits.
    """

    TYPE: ClassVar[int] = T_FRAME
    FORMAT: ClassVar[str] = "IIiiifhhH"
    seq: int
    t_us: int
    motor_counts: int
    output_counts: int
    load_counts: int
    setpoint: float
    current_cmd_ma: int
    current_ma: int
    flags: int

    @property
    def mode(self) -> int:
        return (self.flags >> FLAG_MODE_SHIFT) & 0x3


@dataclass(frozen=True)
class Hello(Message):
    """The handshake: protocol and firmware version, frame rate and sensor scales.

    ``name`` (the rest of the payload, UTF-8) names the board.
    """

    TYPE: ClassVar[int] = T_HELLO
    FORMAT: ClassVar[str] = "BBBBIIIfifH"
    protocol_version: int
    fw_major: int
    fw_minor: int
    fw_patch: int
    rate_hz: int
    motor_counts_per_rev: int
    output_counts_per_rev: int
    load_counts_per_nm: float
    load_zero_counts: int
    current_lsb_a: float
    setpoint_buffer: int
    name: str = ""

    def values(self) -> tuple[Any, ...]:
        return tuple(getattr(self, f.name) for f in fields(self) if f.name != "name")

    def pack(self) -> bytes:
        return super().pack() + self.name.encode("utf-8")

    @classmethod
    def unpack(cls, body: bytes) -> Hello:
        size = struct.calcsize("<" + cls.FORMAT)
        if len(body) < size:
            raise ProtocolError(
                f"Hello needs at least {size} bytes, got {len(body)}",
                field="packet",
                value=len(body),
            )
        fields = [
            float(f"{v:.7g}") if isinstance(v, float) else v  # float32: its 7 digits
            for v in struct.unpack("<" + cls.FORMAT, body[:size])
        ]
        return cls(*fields, name=body[size:].decode("utf-8", errors="replace"))

    @property
    def firmware_version(self) -> str:
        return f"{self.fw_major}.{self.fw_minor}.{self.fw_patch}"

    def to_dict(self) -> dict[str, Any]:
        return {**super().to_dict(), "firmware_version": self.firmware_version}


@dataclass(frozen=True)
class Ack(Message):
    """The board's answer to a command: its type, a status (ACK_*) and a detail word."""

    TYPE: ClassVar[int] = T_ACK
    FORMAT: ClassVar[str] = "BBI"
    command: int
    status: int
    detail: int = 0

    @property
    def ok(self) -> bool:
        return self.status == ACK_OK

    @property
    def status_name(self) -> str:
        return ACK_NAMES.get(self.status, f"status {self.status}")


@dataclass(frozen=True)
class Event(Message):
    """Something the board did on its own: a trip (motor off) or an experiment's end.

    ``seq`` is the frame at which it happened, ``value`` the measured value that tripped
    (A for over-current, rad for deflection, ms for the watchdog), ``text`` the rest.
    """

    TYPE: ClassVar[int] = T_EVENT
    FORMAT: ClassVar[str] = "BIf"
    code: int
    seq: int
    value: float
    text: str = ""

    def values(self) -> tuple[Any, ...]:
        return (self.code, self.seq, self.value)

    def pack(self) -> bytes:
        return super().pack() + self.text.encode("utf-8")

    @classmethod
    def unpack(cls, body: bytes) -> Event:
        size = struct.calcsize("<" + cls.FORMAT)
        if len(body) < size:
            raise ProtocolError("Event too short", field="packet", value=len(body))
        code, seq, value = struct.unpack("<" + cls.FORMAT, body[:size])
        return cls(code, seq, value, body[size:].decode("utf-8", errors="replace"))

    @property
    def name(self) -> str:
        return EVENT_NAMES.get(self.code, f"event {self.code}")

    @property
    def is_trip(self) -> bool:
        return self.code in (EV_OVER_CURRENT, EV_DEFLECTION, EV_HOST_WATCHDOG)


@dataclass(frozen=True)
class HelloRequest(Message):
    """Ask the board for its :class:`Hello` again."""

    TYPE: ClassVar[int] = T_HELLO_REQUEST
    FORMAT: ClassVar[str] = ""


@dataclass(frozen=True)
class SetMode(Message):
    """Select the mode (MODE_*); MODE_OFF turns the motor off and clears a trip."""

    TYPE: ClassVar[int] = T_SET_MODE
    FORMAT: ClassVar[str] = "B"
    mode: int


@dataclass(frozen=True)
class Setpoints(Message):
    """A chunk of the set-point stream: ``values[i]`` is for sample ``first + i``."""

    TYPE: ClassVar[int] = T_SETPOINTS
    FORMAT: ClassVar[str] = "IH"
    first: int
    values_: tuple[float, ...] = field(default=())

    #: Most set-points in one chunk (4 + 2 + 4 n bytes).
    MAX_VALUES: ClassVar[int] = 1024

    def pack(self) -> bytes:
        n = len(self.values_)
        if n > self.MAX_VALUES:
            raise input_error("setpoints", f"have at most {self.MAX_VALUES} values a chunk", n)
        return struct.pack(f"<BIH{n}f", self.TYPE, self.first, n, *self.values_)

    @classmethod
    def unpack(cls, body: bytes) -> Setpoints:
        if len(body) < 6:
            raise ProtocolError("Setpoints too short", field="packet", value=len(body))
        first, n = struct.unpack("<IH", body[:6])
        if len(body) != 6 + 4 * n:
            raise ProtocolError(
                f"Setpoints of {n} values needs {6 + 4 * n} bytes, got {len(body)}",
                field="packet",
                value=len(body),
            )
        return cls(first, struct.unpack(f"<{n}f", body[6:]))


@dataclass(frozen=True)
class Start(Message):
    """Start an experiment: play ``n_samples`` set-points (0: until Stop) from sample 0."""

    TYPE: ClassVar[int] = T_START
    FORMAT: ClassVar[str] = "II"
    run_id: int
    n_samples: int


@dataclass(frozen=True)
class Stop(Message):
    """End the experiment and turn the motor off (``reason``: an EV_* code, or 0)."""

    TYPE: ClassVar[int] = T_STOP
    FORMAT: ClassVar[str] = "B"
    reason: int = 0


@dataclass(frozen=True)
class Gains(Message):
    """One chunk of the on-board controller's upload: bytes ``offset..`` of ``total`` of
    the JSON of ``core.controller_step``'s export (UTF-8). The board loads the
    controller when the last chunk arrives; chunks go in order."""

    TYPE: ClassVar[int] = T_GAINS
    FORMAT: ClassVar[str] = "II"
    offset: int
    total: int
    data: bytes = b""

    #: Bytes of JSON in one chunk.
    CHUNK: ClassVar[int] = 4096

    def values(self) -> tuple[Any, ...]:
        return (self.offset, self.total)

    def pack(self) -> bytes:
        return super().pack() + self.data

    @classmethod
    def unpack(cls, body: bytes) -> Gains:
        if len(body) < 8:
            raise ProtocolError("Gains too short", field="packet", value=len(body))
        offset, total = struct.unpack("<II", body[:8])
        return cls(offset, total, bytes(body[8:]))

    @classmethod
    def chunks(cls, data: dict[str, Any] | str) -> list[Gains]:
        """The upload of a controller (its dict or JSON text) as chunks.

        >>> [len(c.data) for c in Gains.chunks("x" * 9000)]
        [4096, 4096, 808]
        """
        text = data if isinstance(data, str) else json.dumps(data, separators=(",", ":"))
        raw = text.encode("utf-8")
        return [cls(i, len(raw), raw[i : i + cls.CHUNK]) for i in range(0, len(raw), cls.CHUNK)]


@dataclass(frozen=True)
class Limits(Message):
    """The board's own safety limits: it trips (motor off) by itself beyond them.

    ``current_a`` on the measured current, ``deflection_rad`` on the encoders'
    deflection, ``watchdog_ms`` without any command from the host (0: off).
    """

    TYPE: ClassVar[int] = T_LIMITS
    FORMAT: ClassVar[str] = "ffH"
    current_a: float
    deflection_rad: float
    watchdog_ms: int


@dataclass(frozen=True)
class Heartbeat(Message):
    """Keeps the board's host watchdog fed (any command does)."""

    TYPE: ClassVar[int] = T_HEARTBEAT
    FORMAT: ClassVar[str] = "I"
    counter: int = 0


DRIVE_LOCKED = 0
DRIVE_CHIRP = 1


@dataclass(frozen=True)
class Drive(Message):
    """The output for the next experiment: locked (``kind`` 0), or driven by the output
    motor (``kind`` 1) at velocity ``A sin(phase)`` of a chirp ``f0_hz .. f1_hz`` over
    ``duration_s`` (``log_sweep`` 1: logarithmic), from Start on. A board without an
    output motor refuses kind 1 (ACK_NOT_NOW)."""

    TYPE: ClassVar[int] = T_DRIVE
    FORMAT: ClassVar[str] = "BffffB"
    kind: int
    velocity_amplitude_rad_per_s: float = 0.0
    f0_hz: float = 1.0
    f1_hz: float = 1.0
    duration_s: float = 0.0
    log_sweep: int = 1


MESSAGES: dict[int, type[Message]] = {
    m.TYPE: m
    for m in (
        Frame,
        Hello,
        Ack,
        Event,
        HelloRequest,
        SetMode,
        Setpoints,
        Start,
        Stop,
        Gains,
        Limits,
        Heartbeat,
        Drive,
    )
}


def decode_message(payload: bytes) -> Message:
    """The message of a payload; ProtocolError for an unknown type or a bad length."""
    cls = MESSAGES.get(payload[0]) if payload else None
    if cls is None:
        raise ProtocolError(
            "unknown message type", field="packet", value=payload[:1].hex() or "empty"
        )
    return cls.unpack(payload[1:])


def encode(message: Message) -> bytes:
    """A message on the wire."""
    return encode_packet(message.pack())


@dataclass
class PacketSplitter:
    """Cut a byte stream at zero bytes and decode each packet into a :class:`Message`.

    Damaged packets (COBS, CRC, type or length) are counted in ``bad_packets`` with the
    last reason, never raised; a packet longer than the largest payload is cut.
    """

    bad_packets: int = 0
    last_error: str | None = None
    _buffer: bytearray = field(default_factory=bytearray)
    _limit: int = MAX_PAYLOAD_BYTES + CRC_BYTES + MAX_PAYLOAD_BYTES // 254 + 4

    def feed(self, chunk: bytes) -> list[Message]:
        """Add received bytes; return the complete messages, in order."""
        buf = self._buffer
        buf += chunk
        out: list[Message] = []
        start = 0
        while True:
            end = buf.find(b"\x00", start)
            if end < 0:
                break
            packet = bytes(buf[start:end])
            start = end + 1
            if not packet:
                continue
            try:
                out.append(decode_message(decode_packet(packet)))
            except ProtocolError as exc:
                self.bad_packets += 1
                self.last_error = str(exc)
        del buf[:start]
        if len(buf) > self._limit:
            self.bad_packets += 1
            self.last_error = "packet longer than the largest message"
            buf.clear()
        return out


def flag_names(flags: int) -> list[str]:
    """The names of the set FLAG_* bits.

    >>> flag_names(FLAG_ENABLED | FLAG_TRIPPED)
    ['enabled', 'tripped']
    """
    return [name for name, bit in FLAG_NAMES.items() if flags & bit]


def mode_flags(mode: int) -> int:
    """The mode's bits in a frame's flags."""
    return (mode & 0x3) << FLAG_MODE_SHIFT


def check_mode(mode: str) -> int:
    """A mode name (``current``, ``torque``, ``open_loop``, ``off``) as its code."""
    if mode not in MODES:
        raise input_error("mode", f"be one of {sorted(MODES)}", mode)
    return MODES[mode]


def text_frame_line(frame: Frame) -> bytes:
    """The same frame as a text line (what a ``printf`` firmware would send; for the
    protocol's bandwidth comparison only)."""
    return b"%d,%d,%d,%d,%d,%.5g,%d,%d,%d\r\n" % (
        frame.seq, frame.t_us, frame.motor_counts, frame.output_counts, frame.load_counts,
        frame.setpoint, frame.current_cmd_ma, frame.current_ma, frame.flags,
    )  # fmt: skip


def parse_text_frame(line: bytes) -> Frame:
    """Parse :func:`text_frame_line` (comparison only)."""
    p = line.split(b",")
    if len(p) != 9:
        raise ProtocolError("expected 9 fields", field="line", value=len(p))
    return Frame(int(p[0]), int(p[1]), int(p[2]), int(p[3]), int(p[4]), float(p[5]),
                 int(p[6]), int(p[7]), int(p[8]))  # fmt: skip


def seq_gap(previous: int, current: int) -> int:
    """Frames missing between two received sequence numbers (mod 2^32).

    >>> seq_gap(4, 5), seq_gap(4, 8), seq_gap(0xFFFFFFFF, 0)
    (0, 3, 0)
    """
    return (current - previous - 1) & 0xFFFFFFFF


def finite_setpoints(values: Iterable[float], field_name: str = "setpoints") -> list[float]:
    """Set-points as float32-representable finite numbers (the board's type)."""
    out = []
    for i, v in enumerate(values):
        x = float(v)
        if not math.isfinite(x) or abs(x) > 3.4e38:
            raise input_error(f"{field_name}[{i}]", "be a finite number", v)
        out.append(x)
    return out
