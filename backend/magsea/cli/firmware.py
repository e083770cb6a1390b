"""``magsea export-controller``: the controller of a design as C sources or JSON."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the firmware export sub-command."""
    p = sub.add_parser(
        "export-controller",
        help="write a design's discrete controller as C99 (float, optional fixed point) or JSON",
        description="Write the discrete torque controller the simulator runs for a design: "
        "the gain schedule, the stiffness model it needs, the estimator and the limits, as "
        "a C99 header + source pair (magsea_controller.h/.c, float; --fixed-point adds "
        "magsea_controller_fixed.h/.c) or as magsea_controller.json.",
    )
    p.add_argument("--preset", help="built-in design (default: the one the assumptions model)")
    p.add_argument(
        "--controller", default="scheduled",
        help="scheduled[:fraction|table|exact] or lqr:K with K in Nm/rad (default scheduled)",
    )  # fmt: skip
    p.add_argument(
        "--assumptions", choices=("thesis", "hardware"), default="hardware",
        help="hardware (default): 10 kHz dlqr with one sample of delay, the drivetrain's "
        "current limits; thesis: Okken (2021)'s controller, sampled at --sample-rate-hz",
    )  # fmt: skip
    p.add_argument("--sample-rate-hz", type=float, help="loop rate in Hz (overrides the default)")
    p.add_argument(
        "--estimator", choices=("measured", "difference"),
        help="torque rate: measured (an input of the step; the default) or a filtered "
        "difference of the deflection",
    )  # fmt: skip
    p.add_argument("--encoder-counts", type=int, help="deflection counts per revolution")
    p.add_argument("--delay", type=int, help="computation delay in samples (hardware: 1)")
    p.add_argument(
        "--current-limit-a", type=float, help="command limit in A (and the drivetrain's)"
    )
    p.add_argument("--format", choices=("c", "json"), default="c", help="c (default) or json")
    p.add_argument(
        "--fixed-point", action="store_true", help="with --format c: also the fixed-point pair"
    )
    p.add_argument("--out", required=True, help="directory to write into (created)")
    p.set_defaults(func=cmd_export_controller)


def cmd_export_controller(args: argparse.Namespace) -> int:
    """Export the controller and print what was written."""
    from magsea.cli.args import output_dir
    from magsea.export.firmware import exported_for_design, write_controller

    out = output_dir(args.out)
    ex = exported_for_design(
        args.preset, controller=args.controller, assumptions=args.assumptions,
        sample_rate_hz=args.sample_rate_hz,
        options={"torque_rate_estimator": args.estimator, "delay_samples": args.delay,
                 "encoder_counts_per_rev": args.encoder_counts,
                 "current_limit_a": args.current_limit_a},
    )  # fmt: skip
    paths = write_controller(ex, out, fmt=args.format, fixed_point=args.fixed_point)
    info = ex.info
    peak = "none" if ex.peak_current_a is None else f"{ex.peak_current_a:g} A"
    print(
        f"{info['controller']['label']} for {info['design']} ({info['assumptions']} "
        f"assumptions): {ex.sample_rate_hz:g} Hz, delay {ex.delay_samples} sample(s), "
        f"{ex.gains.shape[0]} gain row(s) ({ex.schedule}), stiffness model "
        f"{ex.stiffness_model.coefficients.shape[0]} pieces, torque rate "
        f"{ex.torque_rate_estimator}, current limit {peak}"
    )
    for path in paths:
        print(f"  wrote {path} ({path.stat().st_size} bytes)")
    return 0
