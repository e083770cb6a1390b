"""The dynamic-bench emulator through pyserial on its pty: handshake, experiments in
every mode, the board's own trips, lost frames, its stated true parameters."""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np
import pytest
import serial
from tests.conftest import wait_until

from magsea.bench.dynamic import protocol as P
from magsea.bench.dynamic.emulator import DynamicBoardEmulator, default_controller_json
from magsea.bench.dynamic.link import BoardLink

from .conftest import Received

MakeBoard = Callable[..., DynamicBoardEmulator]
Connect = Callable[[DynamicBoardEmulator], tuple[BoardLink, Received]]


def torque_of(frames: list[P.Frame], hello: P.Hello) -> np.ndarray:
    counts = np.array([f.load_counts for f in frames], dtype=float)
    return (counts - hello.load_zero_counts) / hello.load_counts_per_nm


def play(link: BoardLink, mode: int, values: list[float], run_id: int = 1) -> None:
    assert link.command(P.SetMode(mode)).ok
    for i in range(0, len(values), P.Setpoints.MAX_VALUES):
        ack = link.command(P.Setpoints(i, tuple(values[i : i + P.Setpoints.MAX_VALUES])))
        assert ack.ok, ack
    assert link.command(P.Start(run_id, len(values))).ok


def test_handshake_over_plain_pyserial(make_board: MakeBoard) -> None:
    emu = make_board()
    with serial.Serial(emu.path, timeout=0.1) as port:
        port.write(P.encode(P.HelloRequest()))
        sp = P.PacketSplitter()
        deadline = time.monotonic() + 3.0
        hello = None
        while hello is None and time.monotonic() < deadline:
            hello = next((m for m in sp.feed(port.read(4096)) if isinstance(m, P.Hello)), None)
    assert hello is not None
    assert hello.protocol_version == P.PROTOCOL_VERSION == 1
    assert hello.firmware_version == "1.0.0" and hello.rate_hz == 2000
    assert hello.name == "magsea-dynbench-emulator"
    assert hello.load_counts_per_nm == emu.config.load_counts_per_nm


def test_link_handshake_rejects_another_protocol_version(
    make_board: MakeBoard, connect: Connect, monkeypatch: pytest.MonkeyPatch
) -> None:
    emu = make_board()
    link, _ = connect(emu)
    assert link.handshake().rate_hz == 2000
    wrong = P.Hello(2, 9, 0, 0, 2000, 4096, 4096, 1.0, 0, 0.001, 16)
    monkeypatch.setattr(emu, "hello", lambda: wrong)
    with pytest.raises(Exception, match="protocol version 2; magsea speaks 1"):
        link.handshake()


def test_current_mode_plays_every_sample_and_the_plant_holds_g_i_over_n(
    make_board: MakeBoard, connect: Connect
) -> None:
    emu = make_board()
    link, rec = connect(emu)
    hello = link.handshake()
    n = 1000  # 0.5 s: a ramp to 2 A, then hold
    values = list(np.minimum(np.arange(n) / 600, 1.0) * 2.0)
    play(link, P.MODE_CURRENT, values)
    assert wait_until(lambda: any(e.code == P.EV_DONE for e in rec.events), 15.0)
    frames = rec.snapshot()
    seqs = np.array([f.seq for f in frames])
    assert np.all(np.diff(seqs) == 1)  # nothing lost on the pty
    assert np.all(np.diff([f.t_us for f in frames]) == 500)  # the board clock at 2 kHz
    run = [f for f in frames if f.flags & P.FLAG_RUNNING]
    assert len(run) == n and run[-1].flags & P.FLAG_LAST
    np.testing.assert_allclose([f.setpoint for f in run], np.float32(values), rtol=0, atol=0)
    p = emu.plant.params
    expected = p.torque_constant_nm_per_a * 2.0 / p.gear_ratio  # static: g I = n tau
    hold = torque_of(run[-300:], hello)
    assert hold.mean() == pytest.approx(expected, rel=0.02)
    assert np.mean([f.current_ma for f in run[-300:]]) == pytest.approx(2000, abs=5)


def test_torque_mode_on_board_controller_tracks_a_step(
    make_board: MakeBoard, connect: Connect
) -> None:
    emu = make_board()
    link, rec = connect(emu)
    hello = link.handshake()
    values = [0.0] * 100 + [1.5] * 900
    play(link, P.MODE_TORQUE, values)
    assert wait_until(lambda: any(e.code == P.EV_DONE for e in rec.events), 15.0)
    run = [f for f in rec.snapshot() if f.flags & P.FLAG_RUNNING]
    assert all(f.flags & P.FLAG_GAINS_LOADED and f.mode == P.MODE_TORQUE for f in run)
    tau = torque_of(run, hello)
    assert abs(tau[:100].mean()) < 0.01
    assert tau[-500:].mean() == pytest.approx(1.5, abs=0.01)  # the loop removes the error
    assert tau[-500:].std() < 0.02


def test_board_trips_on_over_current_and_stays_off_until_rearmed(
    make_board: MakeBoard, connect: Connect
) -> None:
    emu = make_board()
    link, rec = connect(emu)
    link.handshake()
    assert link.command(P.Limits(1.0, 0.17, 0)).ok
    play(link, P.MODE_CURRENT, [0.5] * 200 + [2.0] * 400)
    assert wait_until(lambda: any(e.is_trip for e in rec.events), 5.0)
    trip = next(e for e in rec.events if e.is_trip)
    assert trip.name == "over_current" and trip.value > 1.0
    assert "beyond 1 A" in trip.text
    time.sleep(0.05)
    after = [f for f in rec.snapshot() if f.seq > trip.seq]
    assert after and all(f.flags & P.FLAG_TRIPPED and not f.flags & P.FLAG_ENABLED for f in after)
    assert abs(after[-1].current_ma) < 50  # the motor is off
    assert link.command(P.SetMode(P.MODE_CURRENT)).status == P.ACK_NOT_NOW
    assert link.command(P.SetMode(P.MODE_OFF)).ok
    assert link.command(P.SetMode(P.MODE_CURRENT)).ok


def test_board_trips_when_the_host_falls_silent(make_board: MakeBoard, connect: Connect) -> None:
    emu = make_board()
    link, rec = connect(emu)
    link.handshake()
    assert link.command(P.Limits(10.0, 0.17, 60)).ok
    t0 = time.monotonic()
    assert link.command(P.SetMode(P.MODE_CURRENT)).ok
    assert wait_until(lambda: any(e.is_trip for e in rec.events), 3.0)
    trip = next(e for e in rec.events if e.is_trip)
    assert trip.name == "host_watchdog" and trip.value >= 60
    assert time.monotonic() - t0 < 1.0


def test_dropped_frames_leave_a_sequence_gap(make_board: MakeBoard, connect: Connect) -> None:
    emu = make_board()
    link, rec = connect(emu)
    link.handshake()
    assert wait_until(lambda: len(rec.frames) > 50, 3.0)
    emu.drop_frames(37)
    assert wait_until(lambda: len(rec.frames) > 400, 3.0)
    seqs = np.array([f.seq for f in rec.snapshot()])
    gaps = np.diff(seqs) - 1
    assert gaps.sum() == 37 and np.count_nonzero(gaps) == 1


@pytest.mark.slow  # designs a 4 kHz controller (several seconds on a loaded machine)
def test_gains_upload_checks_the_rate_and_runs_a_faster_controller(
    make_board: MakeBoard, connect: Connect
) -> None:
    emu = make_board()
    link, rec = connect(emu)
    hello = link.handshake()

    def upload(data: dict | str) -> P.Ack:
        acks = [link.command(chunk) for chunk in P.Gains.chunks(data)]
        assert all(a.ok for a in acks[:-1])
        return acks[-1]

    assert upload("not json").status == P.ACK_BAD_GAINS
    at_3k = {**default_controller_json(None, 2000.0), "sample_rate_hz": 3000.0}
    assert upload(at_3k).status == P.ACK_BAD_GAINS  # not a multiple of the board's 2 kHz
    assert upload(default_controller_json(None, 4000.0)).ok
    assert emu.true_parameters()["controller"]["sample_rate_hz"] == 4000.0
    play(link, P.MODE_TORQUE, [1.0] * 600)
    assert wait_until(lambda: any(e.code == P.EV_DONE for e in rec.events), 15.0)
    run = [f for f in rec.snapshot() if f.flags & P.FLAG_RUNNING]
    assert torque_of(run[-200:], hello).mean() == pytest.approx(1.0, abs=0.01)


def test_true_parameters_are_the_plant_it_runs(make_board: MakeBoard) -> None:
    emu = make_board()
    truth = emu.true_parameters()
    p = emu.plant.params
    n = p.gear_ratio
    assert truth["reflected_inertia_kg_m2"] == pytest.approx(p.motor_side_inertia_kg_m2 / n**2)
    k = np.array(truth["spring"]["stiffness_nm_per_rad"])
    d = np.array(truth["spring"]["deflection_rad"])
    tau = np.array(truth["spring"]["torque_nm"])
    np.testing.assert_allclose(np.gradient(tau, d)[5:-5], k[5:-5], rtol=0.02)
    assert truth["stop"]["travel_rad"] == pytest.approx(math.radians(10.0), rel=0.5)


@pytest.mark.parametrize(("tx_buffer", "lost"), [(65536, False), (2048, True)])
def test_a_host_that_pauses_loses_frames_only_beyond_the_boards_buffer(
    make_board: MakeBoard, tx_buffer: int, lost: bool
) -> None:
    emu = make_board(tx_buffer_bytes=tx_buffer)
    sp = P.PacketSplitter()
    frames: list[P.Frame] = []
    with serial.Serial(emu.path, timeout=0.05) as port:
        end = time.monotonic() + 0.2
        while time.monotonic() < end:
            frames += [m for m in sp.feed(port.read(4096)) if isinstance(m, P.Frame)]
        time.sleep(0.6)  # 1200 frames, 44 kB: beyond the pty's 20 kB, within 64 kB
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            frames += [m for m in sp.feed(port.read(65536)) if isinstance(m, P.Frame)]
    gaps = np.diff([f.seq for f in frames]) - 1
    assert sp.bad_packets == 0  # whole packets are dropped, never halves
    assert (gaps.sum() > 0) == lost
    assert (emu.tx_overflows > 0) == lost and emu.tx_overflows == gaps.sum()


def test_output_drive_moves_the_output_and_a_bench_without_one_refuses(
    make_board: MakeBoard, connect: Connect
) -> None:
    emu = make_board()
    link, rec = connect(emu)
    link.handshake()
    assert link.command(P.Drive(P.DRIVE_CHIRP, 0.5, 2.0, 10.0, 0.3, 0)).ok
    assert link.command(P.Drive(P.DRIVE_CHIRP, float("nan"), 2.0, 10.0, 0.3, 0)).status == (
        P.ACK_BAD_VALUE
    )
    assert link.command(P.Drive(P.DRIVE_CHIRP, 0.5, 2.0, 10.0, 0.3, 0)).ok
    play(link, P.MODE_CURRENT, [0.0] * 800)
    assert wait_until(lambda: any(e.code == P.EV_DONE for e in rec.events), 15.0)
    run = [f for f in rec.snapshot() if f.flags & P.FLAG_RUNNING]
    driven = [f for f in run if f.flags & P.FLAG_OUTPUT_DRIVEN]
    assert 590 <= len(driven) <= 601  # 0.3 s of the 0.4 s run
    out = np.array([f.output_counts for f in run])
    assert np.ptp(out[:600]) > 20 and np.ptp(out[620:]) == 0  # moved, then held
    other = make_board(output_drive=False)
    link2, _ = connect(other)
    link2.handshake()
    assert link2.command(P.Drive(P.DRIVE_CHIRP, 0.5, 2.0, 10.0, 0.3, 0)).status == P.ACK_NOT_NOW
    assert link2.command(P.Drive(P.DRIVE_LOCKED)).ok
