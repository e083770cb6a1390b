"""``magsea dynamic``: the dynamic bench from the command line.

``magsea dynamic emulator`` runs the board emulator on a pty (print its path);
``magsea dynamic run`` runs one experiment (on the emulator unless ``--port`` names an
allow-listed board) into the database of the settings, as the API does;
``magsea dynamic runs`` lists the stored runs; ``magsea dynamic frames RUN`` writes a
run's frames as CSV.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import signal
import sys
import threading
from typing import Any

from magsea.cli.args import name_value_pairs, number
from magsea.errors import input_error


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``magsea dynamic``."""
    dyn = subparsers.add_parser(
        "dynamic",
        help="the dynamic bench: emulator, experiments, stored runs",
        description="Run experiments on the dynamic bench (torque, current or open-loop "
        "set-points at the board's rate); without a board, on the built-in emulator.",
    )
    sub = dyn.add_subparsers(dest="dynamic_command", metavar="COMMAND")
    sub.required = True

    emu = sub.add_parser("emulator", help="run the dynamic-bench board emulator on a pty")
    emu.add_argument("--rate-hz", type=int, default=2000)
    emu.add_argument("--seed", type=int, default=None)
    emu.add_argument("--preset", default=None, help="element design (default: hardware's)")
    emu.add_argument("--truth", action="store_true", help="print the true plant as JSON")
    emu.set_defaults(func=_emulator)

    run = sub.add_parser("run", help="run one experiment and store it with every frame")
    run.add_argument("--port", default="emulator", help="'emulator' or an allow-listed path")
    run.add_argument("--mode", choices=("torque", "current", "open_loop"), default="torque")
    run.add_argument(
        "--excitation", choices=("step", "chirp", "multisine", "prbs"), default="chirp"
    )
    run.add_argument(
        "-p", "--param", action="append", default=[], metavar="NAME=VALUE",
        help="an excitation field, e.g. -p amplitude_nm=1 -p f1_hz=100 -p duration_s=5",
    )  # fmt: skip
    run.add_argument(
        "--drive", default=None, metavar="VEL,F0,F1",
        help="drive the output with the output motor: velocity amplitude rad/s and a log "
        "chirp F0..F1 Hz over the run (default: output locked)",
    )  # fmt: skip
    run.add_argument("--current-limit-a", type=float, default=None)
    run.add_argument("--deflection-limit-rad", type=float, default=None)
    run.add_argument("--max-lost-frames", type=int, default=0)
    run.add_argument("--name", default="")
    run.add_argument("--csv", default=None, metavar="FILE", help="also write the frames here")
    run.add_argument("--json", action="store_true", help="print the stored run as JSON")
    run.set_defaults(func=_run)

    runs = sub.add_parser("runs", help="list the stored runs")
    runs.add_argument("--limit", type=int, default=20)
    runs.add_argument("--json", action="store_true")
    runs.set_defaults(func=_runs)

    frames = sub.add_parser("frames", help="write a stored run's frames as CSV")
    frames.add_argument("run_id", type=int)
    frames.add_argument("--out", default="-", help="file (default: standard output)")
    frames.set_defaults(func=_frames)


def _emulator(args: argparse.Namespace) -> int:
    from magsea.bench.dynamic.emulator import DynamicBoardEmulator, DynamicEmulatorConfig

    cfg = DynamicEmulatorConfig(rate_hz=args.rate_hz, seed=args.seed, preset=args.preset)
    with DynamicBoardEmulator(cfg) as emu:
        print(emu.path, flush=True)
        if args.truth:
            truth = emu.true_parameters()
            truth.pop("controller", None)
            print(json.dumps(truth), flush=True)
        print(
            f"magsea dynamic emulator: {cfg.rate_hz} Hz, protocol 1; Ctrl-C to quit",
            file=sys.stderr,
            flush=True,
        )
        signal.signal(signal.SIGTERM, _raise_interrupt)
        with contextlib.suppress(KeyboardInterrupt):
            threading.Event().wait()
    return 0


def _raise_interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def _value(text: str) -> Any:
    try:
        return json.loads(text)
    except ValueError:
        return text


def _open(settings: Any) -> Any:
    from magsea.db.migrate import upgrade
    from magsea.db.session import make_engine

    engine = make_engine(settings.resolved_database_url)
    upgrade(engine, settings.resolved_migrations_dir)
    return engine


def _run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from sqlalchemy.orm import Session

    from magsea.api.services.dynamic import frames_csv
    from magsea.bench.dynamic.acquisition import DynamicBench, RunRequest, SafetyLimits
    from magsea.config import Settings
    from magsea.core.excitation import parse_excitation
    from magsea.db import dynamic_repo

    settings = Settings()
    params = {k: _value(v) for k, v in name_value_pairs(args.param, "--param")}
    engine = _open(settings)
    bench = DynamicBench(
        dynamic_repo.SqlFrameStore(engine),
        data_dir=Path(settings.data_dir),
        allow_list=settings.serial_allow_list,
    )
    bench.start()
    try:
        bench.connect(args.port)
        board = bench.board()
        assert board is not None
        exc = parse_excitation(
            {"kind": args.excitation, **params}, sample_rate_hz=float(board["rate_hz"])
        )
        limits = SafetyLimits(
            current_a=args.current_limit_a,
            deflection_rad=args.deflection_limit_rad,
            max_lost_frames=args.max_lost_frames,
        )
        output: dict[str, Any] = {"kind": "locked"}
        if args.drive:
            parts = [p.strip() for p in args.drive.split(",")]
            if len(parts) != 3:
                raise input_error("--drive", "look like VEL,F0,F1", args.drive)
            vel, f0, f1 = (number("--drive", p) for p in parts)
            output = {"kind": "driven", "velocity_amplitude_rad_per_s": vel, "f0_hz": f0,
                      "f1_hz": f1, "sweep": "log"}  # fmt: skip
        request = RunRequest(
            args.mode,
            exc.signal().setpoint_nm,
            exc.to_dict(),
            limits=limits,
            name=args.name,
            output=output,
        )
        run_id = bench.start_run(request)
        print(
            f"run {run_id}: {args.excitation} {exc.duration_s:g} s at {board['rate_hz']} Hz, "
            f"{args.mode} mode on {args.port}",
            file=sys.stderr,
            flush=True,
        )
        try:
            while not bench.wait_run(run_id, 1.0):
                st = bench.status()["run"] or {}
                print(
                    f"  {st.get('stored', 0)} / {st.get('n_samples', 0)} frames stored",
                    file=sys.stderr,
                    flush=True,
                )
        except KeyboardInterrupt:
            bench.stop_run("interrupted")
            bench.wait_run(run_id, 10.0)
    finally:
        bench.stop()
    with Session(engine) as db:
        out = dynamic_repo.run_out(dynamic_repo.get_run(db, run_id=run_id))
        if args.csv:
            Path(args.csv).write_text(
                frames_csv(db, run_id=run_id, data_dir=Path(settings.data_dir))
            )
    engine.dispose()
    if args.json:
        print(json.dumps(out, indent=1))
    else:
        why = f" ({out['trip_reason']}: {out['message']})" if out["trip_reason"] else ""
        print(
            f"run {run_id} {out['status']}{why}: {out['frames_stored']} frames stored, "
            f"{out['frames_lost']} lost, {out['bad_packets']} damaged packets"
        )
    return 0 if out["status"] == "done" else 1


def _runs(args: argparse.Namespace) -> int:
    from sqlalchemy.orm import Session

    from magsea.config import Settings
    from magsea.db import dynamic_repo

    engine = _open(Settings())
    with Session(engine) as db:
        runs = [dynamic_repo.run_out(r) for r in dynamic_repo.list_runs(db, limit=args.limit)]
    engine.dispose()
    if args.json:
        print(json.dumps(runs, indent=1))
        return 0
    if not runs:
        print("no dynamic runs")
    for r in runs:
        kind = r["excitation"].get("kind", "?")
        print(
            f"{r['id']}\t{r['status']}\t{r['mode']}\t{kind}\t{r['n_samples']} samples\t"
            f"{r['frames_stored']} stored\t{r['frames_lost']} lost\t{r['trip_reason'] or ''}"
        )
    return 0


def _frames(args: argparse.Namespace) -> int:
    from pathlib import Path

    from sqlalchemy.orm import Session

    from magsea.api.services.dynamic import frames_csv
    from magsea.config import Settings

    settings = Settings()
    engine = _open(settings)
    with Session(engine) as db:
        text = frames_csv(db, run_id=args.run_id, data_dir=Path(settings.data_dir))
    engine.dispose()
    if args.out == "-":
        sys.stdout.write(text)
    else:
        Path(args.out).write_text(text)
    return 0
