"""The dynamic bench at its full rate: frames sent vs stored, lost frames, CPU, wire format.

1. Wire format: bytes per frame of the binary protocol (COBS + CRC-32) and of the same
   fields as a text line (``printf``-style, :func:`~magsea.bench.dynamic.protocol.
   text_frame_line`) for the frames of a real emulator run, as bytes per second at 2 and
   5 kHz against the links' capacities (full-speed USB CDC bulk: at most 19 x 64 bytes
   per 1 ms frame = 1.216 MB/s; a UART bridge at 1 Mbaud: 100 kB/s, at 115200 baud:
   11.5 kB/s), and the host's decoding cost per frame, binary vs text.
2. Acquisition: the emulator at 2 kHz running a torque chirp for ``--duration`` s
   (default 60), stored by :class:`~magsea.bench.dynamic.acquisition.DynamicBench` into
   a fresh SQLite file (and moved to Parquet at the end). Prints frames the board played
   vs stored, lost, damaged packets, the emulator's lateness, and the CPU time of each
   thread (psutil) against the baseline: a bare pyserial loop that only reads the same
   byte stream from the same emulator for the same time (the floor of any host).

Usage: ``python benchmarks/dynamic_bench.py [--duration 60] [--rate-hz 2000]``
"""

from __future__ import annotations

import argparse
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import psutil
import serial

from magsea.bench.dynamic import protocol as P
from magsea.bench.dynamic.acquisition import DynamicBench, RunRequest, SafetyLimits
from magsea.bench.dynamic.emulator import DynamicBoardEmulator, DynamicEmulatorConfig
from magsea.core.excitation import Excitation
from magsea.db import dynamic_repo
from magsea.db.migrate import upgrade
from magsea.db.session import make_engine

MIGRATIONS = Path(__file__).resolve().parents[1] / "alembic"
USB_FS_CDC_BPS = 19 * 64 * 1000  # bytes/s, bulk transfers at full speed, protocol maximum
UART_1M_BPS = 100_000  # 1 Mbaud, 10 bits a byte
UART_115K_BPS = 11_520


def thread_cpu() -> dict[str, float]:
    """CPU seconds (user + system) of each live thread of this process, by name."""
    by_id = {t.native_id: t.name for t in threading.enumerate()}
    out: dict[str, float] = {}
    for t in psutil.Process().threads():
        name = by_id.get(t.id, f"native-{t.id}")
        out[name] = out.get(name, 0.0) + t.user_time + t.system_time
    return out


def wire_format(frames: list[P.Frame], rate_hz: int) -> None:
    binary = [P.encode(f) for f in frames]
    text = [P.text_frame_line(f) for f in frames]
    nb = np.mean([len(b) for b in binary])
    nt = np.mean([len(t) for t in text])
    print("\n== wire format (frames of a real emulator run)")
    print(
        f"binary: {nb:.1f} B/frame (fixed), text: {nt:.1f} B/frame mean, "
        f"{max(len(t) for t in text)} max"
    )
    for rate in (rate_hz, 5000):
        for name, size in (("binary", nb), ("text", nt)):
            bps = size * rate
            print(
                f"  {name:6s} at {rate} Hz: {bps / 1e3:7.1f} kB/s = "
                f"{bps / USB_FS_CDC_BPS:5.1%} of USB FS CDC, {bps / UART_1M_BPS:6.1%} of a "
                f"1 Mbaud UART, {bps / UART_115K_BPS:7.1%} of 115200 baud"
            )
    stream_b = b"".join(binary)
    stream_t = b"".join(text)
    t0 = time.perf_counter()
    got = P.PacketSplitter().feed(stream_b)
    tb = (time.perf_counter() - t0) / len(frames)
    t0 = time.perf_counter()
    parsed = [P.parse_text_frame(line) for line in stream_t.split(b"\r\n") if line]
    tt = (time.perf_counter() - t0) / len(frames)
    assert got == frames and len(parsed) == len(frames)
    print(
        f"host decoding: binary {tb * 1e6:.2f} us/frame (COBS + CRC + struct), text "
        f"{tt * 1e6:.2f} us/frame (split + int/float); "
        f"ratio binary/text {tb / tt:.2f}"
    )


def baseline_read(duration_s: float, rate_hz: int) -> tuple[float, int]:
    """CPU of a loop that only reads the emulator's stream (no decoding, no storage)."""
    emu = DynamicBoardEmulator(DynamicEmulatorConfig(rate_hz=rate_hz, seed=1))
    emu.start()
    n = 0
    cpu: dict[str, float] = {}

    def read() -> None:
        nonlocal n
        with serial.Serial(emu.path, timeout=0.05) as port:
            end = time.monotonic() + duration_s
            while time.monotonic() < end:
                n += len(port.read(max(1, port.in_waiting)))
        cpu.update(thread_cpu())

    t = threading.Thread(target=read, name="baseline-reader")
    t.start()
    t.join()
    emu.close()
    return cpu.get("baseline-reader", float("nan")), n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--rate-hz", type=int, default=2000)
    args = ap.parse_args()
    rate = args.rate_hz
    with tempfile.TemporaryDirectory() as tmp:
        engine = make_engine(f"sqlite:///{tmp}/magsea.db")
        upgrade(engine, MIGRATIONS)
        store = dynamic_repo.SqlFrameStore(engine)
        bench = DynamicBench(
            store, data_dir=Path(tmp), emulator_config=DynamicEmulatorConfig(rate_hz=rate, seed=1)
        )
        bench.start()
        bench.connect()
        sig = Excitation(
            "chirp",
            sample_rate_hz=rate,
            duration_s=args.duration,
            amplitude_nm=1.0,
            offset_nm=0.5,
            f0_hz=1.0,
            f1_hz=200.0,
        ).signal()
        emu = bench.emulator
        assert emu is not None
        before = thread_cpu()
        wall0, proc0 = time.perf_counter(), time.process_time()
        sent0 = emu.frames_sent
        run_id = bench.start_run(
            RunRequest(
                "torque",
                sig.setpoint_nm,
                sig.excitation.to_dict(),
                limits=SafetyLimits(max_lost_frames=0),
            )
        )
        seen: dict[str, float] = {}  # threads that end with the run keep their last figure
        deadline = time.monotonic() + args.duration + 60.0
        while not bench.wait_run(run_id, 0.5) and time.monotonic() < deadline:
            seen.update(thread_cpu())
        wall = time.perf_counter() - wall0
        proc = time.process_time() - proc0
        after = {**seen, **thread_cpu()}
        sent = emu.frames_sent - sent0
        lateness = emu.max_lateness_s
        from sqlalchemy.orm import Session

        with Session(engine) as db:
            run = dynamic_repo.run_out(dynamic_repo.get_run(db, run_id=run_id))
            t0 = time.perf_counter()
            cols = dynamic_repo.frame_columns(db, run_id=run_id, data_dir=Path(tmp))
            t_read = time.perf_counter() - t0
        frames = [
            P.Frame(
                int(cols["seq"][i]),
                int(cols["t_us"][i]) & 0xFFFFFFFF,
                int(cols["motor_counts"][i]),
                int(cols["output_counts"][i]),
                int(cols["load_counts"][i]),
                float(cols["setpoint"][i]),
                int(cols["current_cmd_ma"][i]),
                int(cols["current_ma"][i]),
                int(cols["flags"][i]),
            )
            for i in range(min(20000, cols["seq"].size))
        ]
        last_error = bench.last_error
        bench.stop()
        engine.dispose()
        print(f"== acquisition: torque chirp 1..200 Hz, {args.duration:g} s at {rate} Hz")
        print(
            f"run {run['status']}: samples {run['n_samples']}, frames the board sent during the "
            f"run {sent} (incl. idle frames around it), received {run['frames_received']}, "
            f"stored {run['frames_stored']}, lost {run['frames_lost']}, damaged packets "
            f"{run['bad_packets']}, set-point underruns {run['underruns']}, "
            f"Parquet file: {run['frames_file']}; trip: {run['trip_reason']} {run['message']}"
        )
        print(
            f"stored / played = {run['frames_stored'] / run['n_samples']:.6f}; emulator "
            f"lateness max {lateness * 1e3:.1f} ms; "
            f"reading the run back {t_read:.2f} s"
        )
        if last_error:
            print(f"bench error: {last_error}")
        print(f"wall {wall:.2f} s, process CPU {proc:.2f} s ({proc / wall:.1%} of one core)")
        per = {k: after.get(k, 0.0) - before.get(k, 0.0) for k in after}
        host = 0.0
        for name in sorted(per, key=lambda k: -per[k]):
            if per[name] > 0.01:
                print(f"  {name:24s} {per[name]:7.2f} s  {per[name] / wall:6.1%} of a core")
            if name.startswith(("magsea-dyn-link", "magsea-dyn-writer", "magsea-dyn-run")):
                host += per[name]
        base_cpu, base_bytes = baseline_read(args.duration, rate)
        print(
            f"baseline (pyserial read only, same stream, {args.duration:g} s): "
            f"{base_cpu:.2f} s CPU for {base_bytes / 1e6:.1f} MB"
        )
        print(
            f"host threads (link reader + writer + run) {host:.2f} s CPU = "
            f"{host / base_cpu:.1f} x the bare reader"
        )
        wire_format(frames, rate)


if __name__ == "__main__":
    main()
