"""``magsea emulator`` (a virtual load-cell board on a pty) and ``magsea bench ports``."""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading

from magsea.errors import InputError


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the bench's sub-commands."""
    emu = subparsers.add_parser(
        "emulator",
        help="run the load-cell board emulator on a pseudo-terminal and print its path",
        description=(
            "Run a virtual FRDM-K64F + HX711 board that speaks the firmware's serial "
            "protocol on a pseudo-terminal. Open the printed path with any serial tool. "
            "On stdin: a number sets the deflection in degrees, an empty line presses the "
            "button (button mode), 'r' resets the board, 'q' quits."
        ),
    )
    emu.add_argument("--mode", choices=("button", "stream"), default="button")
    emu.add_argument("--rate-hz", type=float, default=10.0, help="streaming rate (10 or 80)")
    emu.add_argument("--deflection-deg", type=float, default=0.0)
    emu.add_argument("--time-scale", type=float, default=1.0, help="multiplies the delays")
    emu.add_argument("--noise-counts", type=float, default=40.0)
    emu.add_argument("--spike-probability", type=float, default=0.002)
    emu.add_argument("--seed", type=int, default=None)
    emu.add_argument(
        "--no-stdin", action="store_true", help="ignore stdin; run until interrupted or killed"
    )
    emu.set_defaults(func=_emulator)

    bench = subparsers.add_parser("bench", help="test-bench utilities")
    bsub = bench.add_subparsers(dest="bench_command", metavar="COMMAND")
    bsub.required = True
    ports = bsub.add_parser("ports", help="list serial ports with their USB identity")
    ports.add_argument("--json", action="store_true")
    ports.set_defaults(func=_ports)


def _emulator(args: argparse.Namespace) -> int:
    from magsea.bench.emulator import BoardEmulator, EmulatorConfig

    cfg = EmulatorConfig(
        mode=args.mode,
        rate_hz=args.rate_hz,
        time_scale=args.time_scale,
        noise_counts=args.noise_counts,
        spike_probability=args.spike_probability,
        seed=args.seed,
    )
    with BoardEmulator(cfg) as emu:
        emu.set_deflection(args.deflection_deg)
        print(emu.path, flush=True)
        print(
            f"magsea emulator: {cfg.mode} mode at {args.deflection_deg:g} deg "
            f"({emu.model_torque_nm:.3f} Nm); Ctrl-D or 'q' to quit",
            file=sys.stderr,
            flush=True,
        )
        signal.signal(signal.SIGTERM, _raise_interrupt)
        try:
            if args.no_stdin:
                threading.Event().wait()
            for line in sys.stdin:
                cmd = line.strip()
                if cmd == "q":
                    break
                if cmd == "r":
                    emu.reset_board()
                elif cmd == "":
                    if cfg.mode == "button":
                        emu.press()
                else:
                    try:
                        value = float(cmd)
                    except ValueError:
                        print(f"unknown command {cmd!r}", file=sys.stderr, flush=True)
                        continue
                    try:
                        torque = emu.set_deflection(value)
                    except InputError as exc:
                        print(exc.message, file=sys.stderr, flush=True)
                        continue
                    print(f"{value:g} deg: {torque:.3f} Nm", file=sys.stderr, flush=True)
        except KeyboardInterrupt:
            pass
    return 0


def _raise_interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def _ports(args: argparse.Namespace) -> int:
    from magsea.bench.source import system_ports

    ports = system_ports()
    if args.json:
        print(json.dumps([p.to_dict() for p in ports], indent=1))
        return 0
    if not ports:
        print("no serial ports")
    for p in ports:
        ident = f"{p.vid:04x}:{p.pid:04x} {p.serial_number or ''}" if p.vid is not None else "-"
        print(f"{p.path}\t{ident}\t{p.description or ''}")
    return 0
