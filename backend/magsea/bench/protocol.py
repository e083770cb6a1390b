"""The load-cell board's serial protocol and the HX711 arithmetic (pure, no I/O).

The board of Okken (2021), appendix B.8, prints a header when it starts::

    \\r\\n\\r\\nLogging starts , table format :\\r\\n
    raw value , signed value , Voltage [mV], torque[Nm]\\r\\n

and then one row per reading, ``printf("%lu , %ld, %.4f, %.3f \\r\\n", raw, signed, mV,
torque)``: ``raw`` is the last 24-bit sample, ``signed`` the average of ten two's
complement samples, ``mV = signed * 0.00238`` and ``torque = 4.7263 * mV / 1000 - 0.8488``.
A streaming firmware prints the same four fields once per HX711 sample.

:class:`LineSplitter` cuts a byte stream into lines (CRLF or LF, with a length limit) and
:func:`parse_line` classifies one line; a line that is not a reading is returned as a
rejected line with its reason, never raised.
"""

from __future__ import annotations

import math
import re
from dataclasses import asdict, dataclass, field
from typing import Literal

import numpy as np

from magsea.errors import input_error

# The firmware's constants (appendix B.8, Main.cpp).
MV_PER_COUNT = 0.00238
FIRMWARE_SLOPE_NM_PER_V = 4.7263
FIRMWARE_OFFSET_NM = -0.8488
FIRMWARE_ARM_RADIUS_M = 0.15
AVERAGING_LOOPS = 10
SAMPLE_INTERVAL_S = 0.1

COUNTS_MIN = -(1 << 23)
COUNTS_MAX = (1 << 23) - 1
RAW_MAX = (1 << 24) - 1

HEADER_TITLE = "Logging starts , table format :"
HEADER_COLUMNS = "raw value , signed value , Voltage [mV], torque[Nm]"
HEADER_BYTES = f"\r\n\r\n{HEADER_TITLE}\r\n{HEADER_COLUMNS}\r\n".encode("ascii")

MAX_LINE_BYTES = 256

LineKind = Literal["reading", "header", "columns", "blank", "rejected"]


def to_twos_complement(raw: int) -> int:
    """Convert a 24-bit HX711 sample to a signed count, exactly like the firmware.

    Parameters
    ----------
    raw : int
        The 24-bit unsigned sample, 0 .. 0xFFFFFF.

    Returns
    -------
    int
        The signed count, -8388608 .. 8388607.

    Examples
    --------
    >>> to_twos_complement(0x7FFFFF), to_twos_complement(0x800000), to_twos_complement(0xFFFFFF)
    (8388607, -8388608, -1)
    """
    if raw & 0x800000:
        return -((~raw) & 0x7FFFFF) - 1
    return raw & 0x7FFFFF


def to_raw24(counts: int) -> int:
    """Encode a signed count as the 24-bit sample the HX711 would shift out.

    Examples
    --------
    >>> hex(to_raw24(-1)), hex(to_raw24(-8388608)), hex(to_raw24(8388607))
    ('0xffffff', '0x800000', '0x7fffff')
    """
    if not COUNTS_MIN <= counts <= COUNTS_MAX:
        raise input_error("counts", f"be within [{COUNTS_MIN}, {COUNTS_MAX}]", counts)
    return counts & RAW_MAX


def c_average(total: int, n: int = AVERAGING_LOOPS) -> int:
    """Divide like C's ``signed long`` division: truncate toward zero.

    Examples
    --------
    >>> c_average(-15, 10), c_average(15, 10)
    (-1, 1)
    """
    q = abs(total) // n
    return q if total >= 0 else -q


@dataclass(frozen=True)
class FirmwareConstants:
    """The conversion constants a board firmware uses (defaults: Okken (2021), B.8)."""

    mv_per_count: float = MV_PER_COUNT
    slope_nm_per_v: float = FIRMWARE_SLOPE_NM_PER_V
    offset_nm: float = FIRMWARE_OFFSET_NM

    @property
    def slope_nm_per_count(self) -> float:
        """Torque per count of the firmware's calibration, in Nm."""
        return self.slope_nm_per_v * self.mv_per_count / 1000.0

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


FIRMWARE = FirmwareConstants()


def firmware_millivolt(counts: int, constants: FirmwareConstants = FIRMWARE) -> float:
    """The firmware's ``bitsToMV``: ``counts * 0.00238`` in double, returned as a float.

    Examples
    --------
    >>> round(firmware_millivolt(1000), 4)
    2.38
    """
    return float(np.float32(counts * constants.mv_per_count))


def firmware_torque_nm(millivolt: float, constants: FirmwareConstants = FIRMWARE) -> float:
    """The firmware's ``mVToTorque`` with its single-precision steps.

    ``mv / 1000`` is a float division, the affine map is done in double and the result
    is returned as a float, as the C code does.

    Examples
    --------
    >>> round(firmware_torque_nm(0.0), 4)
    -0.8488
    """
    volt = np.float32(np.float32(millivolt) / np.float32(1000.0))
    return float(np.float32(constants.slope_nm_per_v * float(volt) + constants.offset_nm))


def firmware_row(raw: int, counts: int, constants: FirmwareConstants = FIRMWARE) -> bytes:
    """Format one reading exactly like the firmware's ``printf``.

    Examples
    --------
    >>> firmware_row(0x000064, 100)
    b'100 , 100, 0.2380, -0.848 \\r\\n'
    """
    mv = firmware_millivolt(counts, constants)
    torque = firmware_torque_nm(mv, constants)
    return b"%d , %d, %.4f, %.3f \r\n" % (raw, counts, mv, torque)


def counts_for_torque(torque_nm: float, constants: FirmwareConstants = FIRMWARE) -> float:
    """Inverse of the firmware's calibration: the (fractional) count giving ``torque_nm``.

    Examples
    --------
    >>> c = counts_for_torque(5.0)
    >>> abs(firmware_torque_nm(firmware_millivolt(round(c))) - 5.0) < 1e-3
    True
    """
    return (torque_nm - constants.offset_nm) / constants.slope_nm_per_count


@dataclass(frozen=True)
class ParsedLine:
    """One received line, classified.

    ``kind`` is ``"reading"`` (the four fields are set), ``"header"`` / ``"columns"``
    (the firmware's start banner: the board was reset), ``"blank"`` or ``"rejected"``
    (``reason`` says why).
    """

    kind: LineKind
    raw_bytes: bytes
    text: str | None = None
    raw: int | None = None
    counts: int | None = None
    millivolt: float | None = None
    firmware_torque_nm: float | None = None
    reason: str | None = None

    @property
    def is_reading(self) -> bool:
        return self.kind == "reading"

    def to_dict(self) -> dict[str, object]:
        d = asdict(self)
        d["raw_bytes"] = self.raw_bytes.decode("latin-1")
        return d


_INT_RE = re.compile(r"^[+-]?\d+$")
_FLOAT_RE = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")


def _reject(raw_bytes: bytes, text: str | None, reason: str) -> ParsedLine:
    return ParsedLine(kind="rejected", raw_bytes=raw_bytes, text=text, reason=reason)


def parse_line(
    line: bytes,
    *,
    constants: FirmwareConstants = FIRMWARE,
    check_torque: bool = True,
) -> ParsedLine:
    """Classify one line (without its line ending) of the board's output.

    Parameters
    ----------
    line : bytes
        The line as received; a trailing ``\\r`` and spaces are ignored.
    constants : FirmwareConstants, optional
        The firmware's conversion constants, used to check that a row is consistent.
    check_torque : bool, optional
        Reject rows whose torque does not follow from their mV with ``constants``
        (turn off for a firmware with another calibration).

    Returns
    -------
    ParsedLine

    Examples
    --------
    >>> p = parse_line(b"16777215 , -1, -0.0024, -0.849 \\r")
    >>> p.kind, p.raw, p.counts, p.firmware_torque_nm
    ('reading', 16777215, -1, -0.849)
    >>> parse_line(b"ready").reason
    'expected 4 comma-separated fields (raw, signed, mV, torque), got 1'
    """
    try:
        text = line.decode("ascii")
    except UnicodeDecodeError as exc:
        bad = line[exc.start]
        return _reject(
            line,
            line.decode("ascii", errors="replace"),
            f"not ASCII text: byte 0x{bad:02x} at position {exc.start}",
        )
    stripped = text.strip()
    if not stripped:
        return ParsedLine(kind="blank", raw_bytes=line, text=text)
    if any(ord(c) < 32 and c not in "\t\r" for c in stripped):
        return _reject(line, text, "control characters in line")
    if stripped == HEADER_TITLE:
        return ParsedLine(kind="header", raw_bytes=line, text=text)
    if stripped == HEADER_COLUMNS:
        return ParsedLine(kind="columns", raw_bytes=line, text=text)
    fields = [f.strip() for f in stripped.split(",")]
    if len(fields) != 4:
        return _reject(
            line,
            text,
            f"expected 4 comma-separated fields (raw, signed, mV, torque), got {len(fields)}",
        )
    raw_s, counts_s, mv_s, torque_s = fields
    if not _INT_RE.match(raw_s):
        return _reject(line, text, f"raw value {raw_s!r} is not an integer")
    if not _INT_RE.match(counts_s):
        return _reject(line, text, f"signed value {counts_s!r} is not an integer")
    if not _FLOAT_RE.match(mv_s):
        return _reject(line, text, f"voltage {mv_s!r} is not a number")
    if not _FLOAT_RE.match(torque_s):
        return _reject(line, text, f"torque {torque_s!r} is not a number")
    raw, counts = int(raw_s), int(counts_s)
    mv, torque = float(mv_s), float(torque_s)
    if not 0 <= raw <= RAW_MAX:
        return _reject(line, text, f"raw value {raw} is outside the 24-bit range [0, {RAW_MAX}]")
    if not COUNTS_MIN <= counts <= COUNTS_MAX:
        return _reject(line, text, f"signed value {counts} is outside [{COUNTS_MIN}, {COUNTS_MAX}]")
    expected_mv = firmware_millivolt(counts, constants)
    if not math.isclose(mv, expected_mv, rel_tol=1e-6, abs_tol=6e-5):
        return _reject(
            line,
            text,
            f"voltage {mv_s} mV does not match signed value {counts} "
            f"(expected {expected_mv:.4f} mV): a spliced or corrupted line",
        )
    if check_torque:
        expected_t = firmware_torque_nm(mv, constants)
        if not math.isclose(torque, expected_t, rel_tol=1e-6, abs_tol=6e-4):
            return _reject(
                line,
                text,
                f"torque {torque_s} Nm does not follow from {mv_s} mV "
                f"(expected {expected_t:.3f} Nm): a spliced line or another calibration",
            )
    return ParsedLine(
        kind="reading",
        raw_bytes=line,
        text=text,
        raw=raw,
        counts=counts,
        millivolt=mv,
        firmware_torque_nm=torque,
    )


@dataclass
class LineSplitter:
    """Cut a byte stream into lines at ``\\n``; keep a partial line for the next chunk.

    A line longer than ``max_line_bytes`` without a newline is cut and returned as is
    (it will be rejected by :func:`parse_line`), so a stream with no newlines cannot
    grow the buffer without bound.

    Examples
    --------
    >>> s = LineSplitter()
    >>> s.feed(b"1 , 1, 0.0024, -0.848 \\r\\n2 ,")
    [b'1 , 1, 0.0024, -0.848 ']
    >>> s.feed(b" 2, 0.0048, -0.848 \\r\\n")
    [b'2 , 2, 0.0048, -0.848 ']
    """

    max_line_bytes: int = MAX_LINE_BYTES
    _buffer: bytearray = field(default_factory=bytearray)

    def feed(self, chunk: bytes) -> list[bytes]:
        """Add received bytes; return the complete lines, without their line endings."""
        self._buffer.extend(chunk)
        lines: list[bytes] = []
        while True:
            idx = self._buffer.find(b"\n")
            if idx < 0:
                break
            line = bytes(self._buffer[:idx])
            del self._buffer[: idx + 1]
            lines.append(line.rstrip(b"\r"))
        while len(self._buffer) > self.max_line_bytes:
            lines.append(bytes(self._buffer[: self.max_line_bytes]))
            del self._buffer[: self.max_line_bytes]
        return lines

    def flush(self) -> bytes | None:
        """Return and clear a pending partial line (e.g. when the port closes)."""
        if not self._buffer:
            return None
        line = bytes(self._buffer)
        self._buffer.clear()
        return line

    @property
    def pending(self) -> int:
        """Bytes of an unfinished line held in the buffer."""
        return len(self._buffer)
