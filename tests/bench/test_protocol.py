"""The firmware's protocol and arithmetic (Okken (2021), appendix B.8)."""

from __future__ import annotations

import doctest

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import magsea.bench.analysis
import magsea.bench.calibration
import magsea.bench.protocol
import magsea.bench.source
from magsea.bench.protocol import (
    COUNTS_MAX,
    COUNTS_MIN,
    HEADER_BYTES,
    FirmwareConstants,
    LineSplitter,
    c_average,
    counts_for_torque,
    firmware_millivolt,
    firmware_row,
    firmware_torque_nm,
    parse_line,
    to_raw24,
    to_twos_complement,
)
from magsea.errors import InputError


@pytest.mark.parametrize(
    "module",
    [
        magsea.bench.protocol,
        magsea.bench.calibration,
        magsea.bench.analysis,
        magsea.bench.source,
    ],
)
def test_docstring_examples_run(module: object) -> None:
    result = doctest.testmod(module, raise_on_error=False, verbose=False)  # type: ignore[arg-type]
    assert result.attempted > 0
    assert result.failed == 0


def firmware_twos_complement(number: int) -> int:
    """The C code of B.8 line by line, on 32-bit unsigned arithmetic."""
    if (number & 0x00800000) != 0:
        result = (~number & 0xFFFFFFFF) & 0x007FFFFF
        return -result - 1
    return number & 0x007FFFFF


@pytest.mark.parametrize(
    ("raw", "expected"),
    [
        (0x000000, 0),
        (0x000001, 1),
        (0x7FFFFF, 8_388_607),
        (0x800000, -8_388_608),
        (0x800001, -8_388_607),
        (0xFFFFFF, -1),
        (0xFFFFFE, -2),
    ],
)
def test_twos_complement_edge_cases(raw: int, expected: int) -> None:
    assert to_twos_complement(raw) == expected
    assert firmware_twos_complement(raw) == expected
    assert to_raw24(expected) == raw


@given(st.integers(min_value=0, max_value=0xFFFFFF))
def test_twos_complement_matches_the_firmware_and_round_trips(raw: int) -> None:
    value = to_twos_complement(raw)
    assert value == firmware_twos_complement(raw)
    assert COUNTS_MIN <= value <= COUNTS_MAX
    assert to_raw24(value) == raw


def test_raw24_refuses_out_of_range_counts() -> None:
    with pytest.raises(InputError, match="counts must be within"):
        to_raw24(COUNTS_MAX + 1)


def test_c_average_truncates_toward_zero_like_signed_long_division() -> None:
    assert c_average(-19) == -1  # Python's -19 // 10 would give -2
    assert c_average(19) == 1
    assert c_average(-20) == -2


def test_firmware_rows_match_hand_computed_printf_output() -> None:
    # mV = counts * 0.00238; torque = 4.7263 * mV / 1000 - 0.8488; printf %.4f, %.3f.
    assert firmware_row(0, 0) == b"0 , 0, 0.0000, -0.849 \r\n"
    assert firmware_row(0xFFFFFF, -1) == b"16777215 , -1, -0.0024, -0.849 \r\n"
    # 420,168 counts -> 999.99984 mV -> 4.7263 * 0.99999984 - 0.8488 = 3.87749924 Nm
    assert firmware_row(420168, 420168) == b"420168 , 420168, 999.9998, 3.877 \r\n"
    # The largest positive count: 8388607 * 0.00238 = 19964.88 mV (float precision).
    row = firmware_row(0x7FFFFF, 8_388_607)
    assert row.startswith(b"8388607 , 8388607, 19964.88")
    assert abs(float(row.split(b",")[3]) - (4.7263 * 19.96488466 - 0.8488)) < 1e-3


def test_firmware_millivolt_is_single_precision() -> None:
    exact = 8_388_607 * 0.00238
    mv = firmware_millivolt(8_388_607)
    assert mv == float(np.float32(exact))
    assert mv != exact


def test_counts_for_torque_inverts_the_firmware_calibration() -> None:
    for torque in (-11.0, -1.0, 0.0, 0.5, 10.0):
        c = round(counts_for_torque(torque))
        assert abs(firmware_torque_nm(firmware_millivolt(c)) - torque) < 2e-5


def test_header_is_byte_exact() -> None:
    assert HEADER_BYTES == (
        b"\r\n\r\nLogging starts , table format :\r\n"
        b"raw value , signed value , Voltage [mV], torque[Nm]\r\n"
    )


def test_header_lines_are_classified() -> None:
    splitter = LineSplitter()
    kinds = [parse_line(line).kind for line in splitter.feed(HEADER_BYTES)]
    assert kinds == ["blank", "blank", "header", "columns"]


@pytest.mark.parametrize(
    "line",
    [
        b"352147 , 352177, 838.1813, 3.113 \r",
        b"352147 , 352177, 838.1813, 3.113 ",
        b"352147,352177,838.1813,3.113",
        b"  352147 ,   352177 , 838.1813 ,3.113\t",
    ],
)
def test_readings_parse_with_any_spacing_and_line_ending(line: bytes) -> None:
    p = parse_line(line)
    assert p.kind == "reading", p.reason
    assert (p.raw, p.counts, p.millivolt, p.firmware_torque_nm) == (352147, 352177, 838.1813, 3.113)


@pytest.mark.parametrize(
    ("line", "reason"),
    [
        (b"HX711 ready", "expected 4 comma-separated fields"),
        (b"352147 , 3521", "expected 4 comma-separated fields"),
        (b"352147 , 352177, 838.1813, 3.113 352147 , 1, 2, 3", "expected 4"),
        (b"35214352147 , 352177, 838.1813, 3.113", "outside the 24-bit range"),
        (b"352147 , 352177, 838.18, 3.113", "does not match signed value"),
        (b"352147 , 35, 838.1813, 3.113", "does not match signed value"),
        (b"352147 , 352177, 838.1813, 9.113", "does not follow from"),
        (b"352147 , 3.5, 838.1813, 3.113", "is not an integer"),
        (b"abc , 352177, 838.1813, 3.113", "is not an integer"),
        (b"352147 , 352177, nan, 3.113", "is not a number"),
        (b"352147 , 352177, 838.1813, 3.1\xff3", "not ASCII text: byte 0xff at position 30"),
        (b"\x00\x01\x02", "control characters"),
    ],
)
def test_other_lines_are_rejected_with_a_reason(line: bytes, reason: str) -> None:
    p = parse_line(line)
    assert p.kind == "rejected"
    assert p.reason is not None and reason in p.reason
    assert p.raw_bytes == line


def test_another_calibration_is_accepted_when_the_torque_check_is_off() -> None:
    line = b"352147 , 352177, 838.1813, 9.113"
    assert parse_line(line, check_torque=False).kind == "reading"
    other = FirmwareConstants(slope_nm_per_v=4.7263, offset_nm=5.1512)
    assert parse_line(line, constants=other).kind == "reading"


@given(st.binary(max_size=400))
def test_no_bytes_crash_the_parser(data: bytes) -> None:
    splitter = LineSplitter()
    for line in splitter.feed(data):
        p = parse_line(line)
        assert p.kind in ("reading", "header", "columns", "blank", "rejected")
        assert len(line) <= splitter.max_line_bytes
    assert splitter.pending <= splitter.max_line_bytes


def test_splitter_keeps_half_lines_for_the_next_chunk_and_cuts_endless_lines() -> None:
    s = LineSplitter(max_line_bytes=16)
    assert s.feed(b"1 , 1, 0.00") == []
    assert s.feed(b"24, -0.848 \r\n2") == [b"1 , 1, 0.0024, -0.848 "]
    assert s.flush() == b"2"
    assert s.feed(b"x" * 40) == [b"x" * 16, b"x" * 16]
    assert s.pending == 8


def test_a_reset_in_the_middle_of_a_row_rejects_only_the_broken_row() -> None:
    stream = b"420168 , 420168, 999.9998, 3.877 \r\n4201" + HEADER_BYTES + firmware_row(0, 0)
    parsed = [parse_line(line) for line in LineSplitter().feed(stream)]
    assert [p.kind for p in parsed] == [
        "reading",
        "rejected",
        "blank",
        "header",
        "columns",
        "reading",
    ]
