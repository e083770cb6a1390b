"""The dynamic-bench protocol: COBS and CRC-32 framing, every message's round trip."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from magsea.bench.dynamic import protocol as P

u32 = st.integers(0, 2**32 - 1)
i32 = st.integers(-(2**31), 2**31 - 1)
i16 = st.integers(-(2**15), 2**15 - 1)
f32 = st.floats(width=32, allow_nan=False, allow_infinity=False)

frames = st.builds(
    P.Frame, u32, u32, i32, i32, st.integers(-(2**23), 2**23 - 1), f32, i16, i16,
    st.integers(0, 2**16 - 1),
)  # fmt: skip


@given(st.binary(max_size=2000))
def test_cobs_round_trip_and_no_zero(data: bytes) -> None:
    enc = P.cobs_encode(data)
    assert 0 not in enc
    assert len(enc) <= len(data) + len(data) // 254 + 1
    assert P.cobs_decode(enc) == data


@given(frames)
def test_frame_round_trip_on_the_wire(frame: P.Frame) -> None:
    wire = P.encode(frame)
    assert len(wire) == P.FRAME_WIRE_BYTES
    assert wire[-1] == 0 and 0 not in wire[:-1]
    assert P.PacketSplitter().feed(wire) == [frame]


@given(frames, st.data())
def test_a_flipped_bit_is_caught_and_the_next_packet_still_decodes(
    frame: P.Frame, data: st.DataObject
) -> None:
    wire = bytearray(P.encode(frame))
    pos = data.draw(st.integers(0, len(wire) - 2))
    wire[pos] ^= 1 << data.draw(st.integers(0, 7))
    sp = P.PacketSplitter()
    got = sp.feed(bytes(wire) + P.encode(frame))
    assert got == [frame]  # the damaged one dropped, the good one kept
    assert sp.bad_packets >= 1


@given(st.lists(frames, min_size=1, max_size=20), st.integers(1, 40))
def test_splitter_reassembles_any_chunking(fs: list[P.Frame], chunk: int) -> None:
    stream = b"".join(P.encode(f) for f in fs)
    sp = P.PacketSplitter()
    out: list[P.Message] = []
    for i in range(0, len(stream), chunk):
        out += sp.feed(stream[i : i + chunk])
    assert out == fs and sp.bad_packets == 0


@pytest.mark.parametrize(
    "msg",
    [
        P.Hello(1, 1, 2, 3, 2000, 4096, 16384, 1e5, -7, 2.0**-10, 8192, name="board"),
        P.Ack(P.T_START, P.ACK_NOT_NOW, 12),
        P.Event(P.EV_OVER_CURRENT, 99, 16.5, "current 16.5 A"),
        P.HelloRequest(),
        P.SetMode(P.MODE_TORQUE),
        P.Setpoints(1024, (0.5, -1.25, 3.0)),
        P.Start(7, 120_000),
        P.Stop(P.EV_HOST_WATCHDOG),
        P.Gains(4096, 9000, b'{"format":"magsea-controller"}'),
        P.Limits(12.5, 0.125, 100),
        P.Heartbeat(5),
        P.Drive(P.DRIVE_CHIRP, 0.5, 1.0, 64.0, 8.0, 1),
    ],
)
def test_every_message_round_trips(msg: P.Message) -> None:
    assert P.PacketSplitter().feed(P.encode(msg)) == [msg]


def test_bad_packets_are_counted_not_raised() -> None:
    sp = P.PacketSplitter()
    good = P.encode(P.Heartbeat(1))
    bad_type = P.encode_packet(b"\x7f\x00")
    short = P.encode_packet(bytes([P.T_FRAME, 1, 2]))
    assert sp.feed(b"\x05garbage\x00" + bad_type + short + good) == [P.Heartbeat(1)]
    assert sp.bad_packets == 3
    assert "needs 30 bytes" in (sp.last_error or "")


def test_text_frames_would_be_larger_than_binary() -> None:
    worst = P.Frame(2**32 - 1, 2**32 - 1, -(2**31), -(2**31), -(2**23), -1.2345e-12, -32768,
                    -32768, 65535)  # fmt: skip
    assert len(P.text_frame_line(worst)) > 2 * P.FRAME_WIRE_BYTES
    assert P.parse_text_frame(P.text_frame_line(worst)[:-2]).seq == worst.seq


def test_sequence_gaps_wrap() -> None:
    assert P.seq_gap(10, 11) == 0
    assert P.seq_gap(10, 20) == 9
    assert P.seq_gap(2**32 - 2, 1) == 2
