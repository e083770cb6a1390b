"""``magsea bom`` and ``magsea datasheet``: what to buy and print, and the design's datasheet.

The numerical and plotting modules are imported inside the commands, so building the
parser does not import NumPy or Plotly.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from magsea.cli.cad import parse_geometry
from magsea.cli.element import load_design
from magsea.core.presets import DEFAULT_PRESET, PRESETS


def _source(p: argparse.ArgumentParser) -> None:
    src = p.add_mutually_exclusive_group()
    src.add_argument(
        "--preset", default=DEFAULT_PRESET, choices=sorted(PRESETS),
        help=f"built-in design (default {DEFAULT_PRESET})",
    )  # fmt: skip
    src.add_argument("--design", metavar="FILE", help="design JSON (ElementDesign.to_dict)")
    p.add_argument(
        "--set", action="append", default=[], metavar="NAME=VALUE",
        help="override a design field, e.g. outer_radius_m=0.065 or free_travel_deg=12",
    )  # fmt: skip
    p.add_argument(
        "--geometry", action="append", default=[], metavar="NAME=VALUE",
        help="hub geometry, as for `magsea cad` (the fasteners follow its shaft interfaces): "
        "motor_interface=bore_key|flange, output_interface, bore_diameter_mm, "
        "key_width_mm, flange_hole_count, flange_hole_diameter_mm, flange_circle_radius_mm, "
        "pilot_diameter_mm, pocket_clearance_mm, ...",
    )  # fmt: skip
    p.add_argument(
        "--flange-thickness-mm", type=float, default=5.0,
        help="motor or load flange the flange screws pass through (default 5)",
    )  # fmt: skip
    p.add_argument(
        "--clamp-screw", default="M5",
        help="thread of the central clamp screw when the centre is free (default M5)",
    )  # fmt: skip
    p.add_argument("--spare-fraction", type=float, default=0.10,
                   help="spare magnets as a fraction of the count (default 0.1)")  # fmt: skip
    p.add_argument("--spare-minimum", type=int, default=2,
                   help="at least this many spare magnets (default 2)")  # fmt: skip


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``bom`` and ``datasheet`` sub-commands."""
    p = sub.add_parser("bom", help="bill of materials: magnets, printed parts, fasteners")
    _source(p)
    fmt = p.add_mutually_exclusive_group()
    fmt.add_argument("--csv", action="store_true", help="print CSV (units in the column names)")
    fmt.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", metavar="FILE", help="write to FILE instead of standard output")
    p.set_defaults(func=cmd_bom)

    p = sub.add_parser("datasheet", help="one self-contained HTML datasheet (and PDF) of a design")
    _source(p)
    p.add_argument(
        "--assumptions", choices=("thesis", "hardware"), default="hardware",
        help="plant and controller of the simulated step and tracking (default hardware)",
    )  # fmt: skip
    p.add_argument("--out", metavar="DIR", required=True, help="directory to write into")
    p.add_argument("--pdf", action="store_true", help="also print a PDF with headless Chromium")
    p.add_argument(
        "--verify-3d",
        action="store_true",
        help="run the 3-D check (every magnet, Magpylib; seconds) for the sheet",
    )
    p.add_argument("--step", type=float, metavar="NM",
                   help="simulated step 0 -> NM (default half the torque range)")  # fmt: skip
    p.add_argument("--tracking-f1", type=float, default=500.0, metavar="HZ",
                   help="end of the tracking sweep (default 500 Hz)")  # fmt: skip
    p.set_defaults(func=cmd_datasheet)


def _bom_inputs(args: argparse.Namespace) -> dict[str, Any]:
    """``geometry``, ``fasteners`` and ``spares`` of :func:`magsea.export.bom.build_bom`."""
    from magsea.core.hub_geometry import HubGeometry
    from magsea.export.bom import Fasteners, SparePolicy

    return {
        "geometry": HubGeometry.from_dict(parse_geometry(args.geometry)),
        "fasteners": Fasteners(
            mating_flange_thickness_m=args.flange_thickness_mm * 1e-3, clamp_screw=args.clamp_screw
        ),
        "spares": SparePolicy(fraction=args.spare_fraction, minimum=args.spare_minimum),
    }


def _name(args: argparse.Namespace) -> tuple[str, str | None]:
    """The sheet's name and the preset (None for a design file or overrides)."""
    if args.design:
        return Path(args.design).stem, None
    if args.set:
        return f"{args.preset} (modified)", None
    return args.preset, args.preset


def _write(text: str, out: str | None) -> None:
    if out:
        Path(out).write_text(text, encoding="utf-8")
        print(f"wrote {out}", file=sys.stderr)
    else:
        sys.stdout.write(text)


def cmd_bom(args: argparse.Namespace) -> int:
    """Print the bill of materials."""
    from magsea.export.bom import build_bom

    bom = build_bom(load_design(args), **_bom_inputs(args))
    if args.csv:
        _write(bom.to_csv(), args.out)
        return 0
    if args.json:
        _write(json.dumps(bom.to_dict(), allow_nan=False) + "\n", args.out)
        return 0
    lines = [f"{'item':<12} {'qty':>4} {'order':>5}  {'mass [g]':>9}  description"]
    for r in bom.rows:
        mass = "" if r.mass_kg is None else f"{r.mass_kg * 1e3:.1f}"
        lines.append(
            f"{r.item:<12} {r.quantity:>4} {r.order_quantity:>5}  {mass:>9}  {r.description}"
        )
    lines.append(
        f"element mass {bom.element_mass_kg * 1e3:.1f} g = magnets {bom.magnet_mass_kg * 1e3:.1f}"
        f" + printed {bom.printed_mass_kg * 1e3:.1f} + hardware (design) "
        f"{bom.hardware_mass_kg * 1e3:.1f} g; fasteners and bearing estimated at "
        f"{bom.fastener_mass_estimate_kg * 1e3:.1f} g"
    )
    lines.append("magnet pockets (at rest):")
    for pocket in bom.pockets:
        lines.append(
            f"  {pocket['pocket']:<12} M at {pocket['magnetisation_angle_deg']:7.1f} deg, "
            f"north face {pocket['north_face']}"
        )
    lines += [f"note: {text}" for text in bom.assumptions]
    _write("\n".join(lines) + "\n", args.out)
    return 0


def cmd_datasheet(args: argparse.Namespace) -> int:
    """Write the datasheet (HTML, optionally PDF) and the BOM CSV into a directory."""
    import math

    from magsea.export.datasheet import DatasheetOptions, datasheet_data, write_datasheet

    design = load_design(args)
    name, preset = _name(args)
    verification = None
    if args.verify_3d:
        from magsea.core.element3d import verify_element

        alpha = design.free_travel_rad
        deflections = [f * alpha for f in (0.2, 0.5, 0.8, 0.95)]
        print(f"3-D check at {', '.join(f'{math.degrees(d):.3g}' for d in deflections)} deg ...",
              file=sys.stderr)  # fmt: skip
        verification = verify_element(design, deflections).to_dict()
    options = DatasheetOptions(
        assumptions=args.assumptions, step_nm=args.step, tracking_f1_hz=args.tracking_f1
    )
    source = f"design file {Path(args.design).name}" if args.design else f"preset {args.preset}"
    if args.set:
        source += " with " + ", ".join(args.set)
    data = datasheet_data(
        design, name=name, preset=preset, options=options, verification=verification,
        source=source, **_bom_inputs(args),
    )  # fmt: skip
    files = write_datasheet(data, Path(args.out), pdf=args.pdf)
    print(f"wrote {files.html} ({files.html.stat().st_size / 1e6:.1f} MB, self-contained)")
    print(f"wrote {files.bom_csv}")
    if files.pdf is not None:
        print(f"wrote {files.pdf}")
    elif args.pdf:
        print(f"PDF {files.pdf_note}")
    m = data["report"]["metrics"]
    step = data["simulations"]["step"]["metrics"]
    bw = data["simulations"]["tracking"]["metrics"].get("bandwidth_hz")
    print(
        f"{name}: torque range {m['torque_range_nm']:.3g} Nm, stiffness "
        f"{m['base_stiffness_nm_per_rad']:.4g}..{m['max_stiffness_nm_per_rad']:.4g} Nm/rad, "
        f"element mass {m['element_mass_kg'] * 1e3:.1f} g; requirements "
        f"{'all pass' if data['report']['all_requirements_passed'] else 'NOT all pass'}; "
        f"demagnetisation {(m.get('demagnetisation') or {}).get('verdict', 'not checked')}; "
        f"{args.assumptions} step settling "
        f"{_ms(step.get('settling_time_s'))} ms, tracking bandwidth "
        f"{'-' if bw is None else f'{bw:.4g}'} Hz"
    )
    return 0


def _ms(value: float | None) -> str:
    return "-" if value is None else f"{value * 1e3:.3g}"
