"""``magsea element``, ``magsea magnet-force`` and ``magsea sweep``.

The numerical modules are imported inside the commands, so building the parser (and
``magsea --help``) does not import NumPy, SciPy or Magpylib.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
from typing import TYPE_CHECKING, Any

from magsea.cli.args import add_engine_arguments, name_value_pairs, number
from magsea.core.presets import DEFAULT_PRESET, PRESETS
from magsea.errors import InputError, input_error

if TYPE_CHECKING:
    from magsea.core.element import ElementDesign
    from magsea.core.magnets import ForceCurve

#: The sweep axes the ``--axis`` help names (``magsea.core.sweep.AXES``; a test checks
#: that they agree), stated here so the parser need not import the sweep module.
_AXIS_NAMES = (
    "n_arms", "free_travel_rad", "beta_rad", "outer_radius_m", "magnet_height_m",
    "remanence_t", "grade", "magnet_type",
)  # fmt: skip

# unit aliases accepted on the command line: name -> (SI name, factor)
_ALIASES = {
    "free_travel_deg": ("free_travel_rad", math.pi / 180.0),
    "beta_deg": ("beta_rad", math.pi / 180.0),
    "outer_radius_mm": ("outer_radius_m", 1e-3),
    "inner_radius_mm": ("inner_radius_m", 1e-3),
    "magnet_width_mm": ("magnet_width_m", 1e-3),
    "magnet_height_mm": ("magnet_height_m", 1e-3),
    "face_setback_mm": ("face_setback_m", 1e-3),
}


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the element-design sub-commands."""
    p = sub.add_parser("element", help="torque, stiffness, metrics and fit of a design")
    src = p.add_mutually_exclusive_group()
    src.add_argument(
        "--preset", default=DEFAULT_PRESET, choices=sorted(PRESETS),
        help=f"built-in design (default {DEFAULT_PRESET}: physics; okken2021-prototype is the "
        "thesis' own fit, K&J x 0.5)",
    )  # fmt: skip
    src.add_argument("--design", metavar="FILE", help="design JSON (ElementDesign.to_dict)")
    p.add_argument(
        "--set", action="append", default=[], metavar="NAME=VALUE",
        help="override a design field, e.g. outer_radius_m=0.065, free_travel_deg=12, "
        "face_setback_mm=1.84, magnet_grade=N42SH, structural_stiffness_nm_per_rad=none",
    )  # fmt: skip
    p.add_argument("--force-csv", metavar="FILE", help="use measured (gap, force) points")
    p.add_argument("--force-scale", type=float, help="scale factor of the force curve")
    p.add_argument("--method", choices=("default", "thesis"), default="default")
    p.add_argument("--points", type=int, default=401, help="deflection points (default 401)")
    p.add_argument("--fit-degree", type=int, default=11)
    p.add_argument("--full-fit", action="store_true", help="fit all powers, not odd only")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_element)

    p = sub.add_parser("magnet-force", help="repelling force of two box magnets (Magpylib)")
    p.add_argument("--box", required=True, metavar="LxWxH",
                   help="magnet size in mm: length x width (magnetisation) x height")  # fmt: skip
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--remanence-t", type=float)
    g.add_argument("--grade", help="N35 .. N52")
    p.add_argument(
        "--gaps-mm", metavar="G1,G2,...",
        help="gaps in mm (default: 0 to 25 mm, 26 points dense near contact, as the API)",
    )  # fmt: skip
    p.add_argument("--meshing", type=int, default=400)
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_magnet_force)

    p = sub.add_parser("sweep", help="sweep design parameters and write CSV")
    p.add_argument("--preset", default=DEFAULT_PRESET, choices=sorted(PRESETS))
    p.add_argument(
        "--axis", action="append", default=[], required=True, metavar="NAME=VALUES",
        help="grid: NAME=v1,v2,... or NAME=low:high:count; random: NAME=low:high. "
        f"Names: {', '.join(_AXIS_NAMES)} "
        "(also free_travel_deg, outer_radius_mm, magnet_height_mm)",
    )  # fmt: skip
    p.add_argument("--random", type=int, metavar="N", help="N random designs instead of a grid")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--points", type=int, default=201)
    p.add_argument("--sizing", choices=("eq2", "fixed"))
    p.add_argument("--force-model", choices=("scaled", "physics"), default="scaled")
    p.add_argument("--out", metavar="FILE", help="CSV file (default: standard output)")
    add_engine_arguments(p)
    p.set_defaults(func=cmd_sweep)


def _overrides(pairs: list[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name, value in name_value_pairs(pairs, "--set"):
        if name in _ALIASES:
            si, factor = _ALIASES[name]
            out[si] = number(name, value) * factor
        elif name in ("magnet_type", "magnet_grade", "motor_side_hub"):
            out[name] = value
        elif name == "structural_stiffness_nm_per_rad" and value.strip().lower() in (
            "none", "null", "rigid", "",
        ):  # fmt: skip
            out[name] = None
        elif name == "n_arms":
            out[name] = int(number(name, value))
        else:
            out[name] = number(name, value)
    return out


def load_design(args: argparse.Namespace) -> ElementDesign:
    """The design the arguments describe (preset or file, overrides, force source)."""
    from magsea.core.element import ElementDesign
    from magsea.core.magnets import force_curve_from_csv
    from magsea.core.presets import get_preset

    if getattr(args, "design", None):
        try:
            with open(args.design, encoding="utf-8") as fh:
                data = json.load(fh)
        except (OSError, json.JSONDecodeError) as exc:
            raise InputError(f"Input --design could not be read: {exc}.", field="design") from None
        design = ElementDesign.from_dict(data)
    else:
        design = get_preset(args.preset)
    changes = _overrides(getattr(args, "set", []))
    curve: ForceCurve | None = None
    if getattr(args, "force_csv", None):
        try:
            with open(args.force_csv, encoding="utf-8") as fh:
                curve = force_curve_from_csv(fh.read(), label=args.force_csv)
        except OSError as exc:
            raise InputError(
                f"Input --force-csv could not be read: {exc}.", field="force_csv"
            ) from None
    if getattr(args, "force_scale", None) is not None:
        curve = (curve or design.force_curve).with_scale(args.force_scale)
    if curve is not None:
        changes["force_curve"] = curve
    return design.replace(**changes) if changes else design


def cmd_element(args: argparse.Namespace) -> int:
    """Print the element's curve, metrics, fit and verdicts."""
    from magsea.core.report import element_report

    design = load_design(args)
    report = element_report(
        design, points=args.points, method=args.method, fit_degree=args.fit_degree,
        fit_odd=not args.full_fit,
    )  # fmt: skip
    if args.json:
        json.dump(report.to_dict(), sys.stdout)
        sys.stdout.write("\n")
        return 0
    m, fit = report.metrics, report.fit
    print(f"magsea element: {design.magnet_type} magnets, N = {design.n_arms}, "
          f"R1 = {design.inner_radius_m * 1e3:g} mm, R2 = {design.outer_radius_m * 1e3:g} mm, "
          f"free travel {math.degrees(design.free_travel_rad):.4g} deg, "
          f"beta {math.degrees(design.beta_rad):.4g} deg")  # fmt: skip
    print(f"force curve: {design.force_curve.label} (scale {design.force_curve.scale:g})")
    print(f"model: {design.model_basis_text}")
    print(f"method: {report.curve.method}, {args.points} points")
    rows = [
        ("torque range", f"+-{m.torque_range_nm:.3f} Nm"),
        ("base stiffness k(0)", f"{m.base_stiffness_nm_per_rad:.2f} Nm/rad"),
        ("max stiffness", f"{m.max_stiffness_nm_per_rad:.1f} Nm/rad"),
        ("dynamic range", f"{m.dynamic_range:.2f} x"),
        ("magnet volume", f"{m.magnet_volume_m3 * 1e9:.0f} mm^3 ({m.magnet_count} magnets)"),
        ("magnet mass", f"{m.magnet_mass_kg * 1e3:.1f} g"),
        ("hub mass (printed)", f"{m.hub_mass_kg * 1e3:.1f} g"),
        ("element mass", f"{m.element_mass_kg * 1e3:.1f} g"),
        ("outer diameter", f"{m.outer_diameter_m * 1e3:.1f} mm"),
        ("thickness", f"{m.thickness_m * 1e3:.1f} mm"),
    ]
    check = report.demagnetisation
    if check is not None:
        rows.append((
            "demagnetisation",
            f"{check.verdict}: worst reverse field {check.worst_field_a_per_m / 1e3:.0f} kA/m, "
            f"Hcj {check.coercivity_a_per_m / 1e3:.0f} kA/m ({check.grade} at "
            f"{check.temperature_c:g} C), margin {check.margin:+.2f}",
        ))  # fmt: skip
    for label, value in rows:
        print(f"  {label:<22} {value}")
    if check is not None and check.verdict != "ok":
        print(f"  {'':<22} at {check.where}; {check.suggestion}")
    kind = "odd" if fit.odd else "full"
    print(
        f"fit: {kind} polynomial of degree {fit.degree} in rad, torque RMSE "
        f"{fit.torque_rmse_nm:.3g} Nm (max {fit.torque_max_error_nm:.3g}), stiffness RMSE "
        f"{fit.stiffness_rmse_nm_per_rad:.3g} Nm/rad "
        f"(max {fit.stiffness_max_error_nm_per_rad:.3g})"
    )
    for power, c in zip(range(fit.degree, -1, -1), fit.coefficients, strict=True):
        if c != 0.0:
            print(f"  c{power:<2} = {c: .9e}")
    print(f"requirements ({report.requirement_set}):")
    for v in report.verdicts:
        mark = "pass" if v.passed else "FAIL"
        print(f"  [{mark}] {v.label:<28} {v.value:.5g} {v.unit}  (margin {v.margin:+.4g})")
    return 0


def cmd_magnet_force(args: argparse.Namespace) -> int:
    """Print the Magpylib force curve of two box magnets."""
    from magsea.core.magnets import box_pair_force_curve

    try:
        length, width, height = (float(v) * 1e-3 for v in args.box.lower().split("x"))
    except ValueError:
        raise input_error("--box", "look like LxWxH in mm (e.g. 30x12x12)", args.box) from None
    gaps = None
    if args.gaps_mm is not None:
        gaps = [number("--gaps-mm", g) * 1e-3 for g in args.gaps_mm.split(",") if g.strip()]
    curve = box_pair_force_curve(
        width_m=width, length_m=length, height_m=height, remanence_t=args.remanence_t,
        grade=args.grade, gaps_m=gaps, meshing=args.meshing,
    )  # fmt: skip
    if args.json:
        # The fields of POST /api/magnets/physics (ForceCurve.to_dict), plus the short names.
        out = {
            **curve.to_dict(),
            "gap_m": curve.gaps_m.tolist(),
            "force_n": curve.forces_n.tolist(),
        }
        json.dump(out, sys.stdout)
        sys.stdout.write("\n")
        return 0
    print(curve.label)
    print(f"{'gap [mm]':>10} {'force [N]':>12}")
    for g, f in zip(curve.gaps_m, curve.forces_n, strict=True):
        print(f"{g * 1e3:>10.3f} {f:>12.3f}")
    return 0


def _parse_axis(text: str, *, random: bool) -> tuple[str, list[Any]]:
    from magsea.core.sweep import AXES, iter_values

    [(name, spec)] = name_value_pairs([text], "--axis", form="NAME=VALUES")
    factor = 1.0
    if name in _ALIASES:
        name, factor = _ALIASES[name]
    if name not in AXES:
        raise input_error("--axis", f"name one of {', '.join(AXES)}", name)
    if isinstance(AXES[name][0], str):
        return name, [v.strip() for v in spec.split(",") if v.strip()]
    if ":" in spec:
        parts = spec.split(":")
        if random and len(parts) == 2:
            values = [number(name, parts[0]) * factor, number(name, parts[1]) * factor]
        elif not random and len(parts) == 3:
            count = int(number(name, parts[2]))
            values = iter_values(
                number(name, parts[0]) * factor, number(name, parts[1]) * factor, count
            )
        else:
            want = "low:high" if random else "low:high:count"
            raise input_error("--axis", f"give {want} for {name}", spec)
    else:
        values = [number(name, v) * factor for v in spec.split(",") if v.strip()]
    if name == "n_arms":
        values = [round(v) for v in values]
    return name, values


class _ProgressBar:
    def __init__(self, total: int) -> None:
        self.total = total

    def __call__(self, fraction: float) -> None:
        width = 40
        done = round(width * fraction)
        sys.stderr.write(
            f"\r[{'#' * done}{'.' * (width - done)}] {fraction * 100:5.1f}% of {self.total} designs"
        )
        if fraction >= 1.0:
            sys.stderr.write("\n")
        sys.stderr.flush()


def cmd_sweep(args: argparse.Namespace) -> int:
    """Run a sweep and write its rows as CSV, chunk by chunk as they arrive."""
    from magsea.compute.engines import engine_config, open_executor
    from magsea.core.presets import get_preset
    from magsea.core.sweep import SweepSpec, iter_sweep, warnings_for, write_csv

    random = args.random is not None
    axes = dict(_parse_axis(a, random=random) for a in args.axis)
    spec = SweepSpec(
        base=get_preset(args.preset),
        grid=None if random else axes,
        ranges=axes if random else None,
        samples=args.random or 0,
        seed=args.seed,
        points=args.points,
        sizing=args.sizing,
        force_model=args.force_model,
    )
    engine = engine_config(args.engine, workers=args.workers, scheduler=args.scheduler)
    progress = _ProgressBar(spec.size) if sys.stderr.isatty() else None
    # --out is written under a temporary name and renamed once complete: a failed or
    # interrupted sweep leaves no partial file behind.
    part = f"{args.out}.part" if args.out else None
    try:
        with contextlib.ExitStack() as stack:
            out = (
                stack.enter_context(open(part, "w", encoding="utf-8", newline=""))
                if part
                else sys.stdout
            )
            executor = stack.enter_context(open_executor(engine))
            tally = write_csv(out, spec, iter_sweep(spec, progress=progress, executor=executor))
        if part:
            os.replace(part, args.out)
    finally:
        if part and os.path.exists(part):
            os.remove(part)
    for warning in warnings_for(spec, flagged=tally.flagged, total=tally.rows):
        print(f"warning: {warning}", file=sys.stderr)
    if args.out:
        print(f"wrote {tally.rows} designs ({tally.feasible} feasible, {tally.passed} meet every "
              f"requirement) to {args.out}", file=sys.stderr)  # fmt: skip
    return 0
