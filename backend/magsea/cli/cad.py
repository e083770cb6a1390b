"""``magsea cad``: STEP, STL and DXF of the two hubs of a design, with the checks.

build123d (the ``magsea[cad]`` extra) is imported by the command, not by the parser.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

from magsea.cli.args import name_value_pairs, number, output_dir
from magsea.core.presets import DEFAULT_PRESET, PRESETS
from magsea.errors import input_error

#: Fields of ``magsea.core.hub_geometry.HubGeometry`` that are not lengths.
_TEXT_FIELDS = ("motor_interface", "output_interface")
_INT_FIELDS = ("flange_hole_count",)


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``magsea cad``."""
    p = sub.add_parser(
        "cad", help="STEP/STL/DXF of the two printed hubs, with the geometry checks",
        description="Write hub_motor.step, hub_output.step, the same as .stl, profile.dxf "
        "and checks.json; print each part's volume and mass and the checks (exit 1 when "
        "one fails). Needs the optional extra magsea[cad].",
    )  # fmt: skip
    src = p.add_mutually_exclusive_group()
    src.add_argument("--preset", default=DEFAULT_PRESET, choices=sorted(PRESETS),
                     help=f"built-in design (default {DEFAULT_PRESET})")  # fmt: skip
    src.add_argument("--design", metavar="FILE", help="design JSON (ElementDesign.to_dict)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="override a design field, as for `magsea element`")  # fmt: skip
    p.add_argument(
        "--geometry", action="append", default=[], metavar="NAME=VALUE",
        help="hub geometry: pocket_clearance_mm=0.15, running_clearance_mm, "
        "axial_clearance_mm, pocket_wall_mm, motor_interface=bore_key|flange, "
        "output_interface, bore_diameter_mm, key_width_mm, key_depth_mm, "
        "flange_hole_count, flange_hole_diameter_mm, flange_circle_radius_mm, "
        "pilot_diameter_mm, min_wall_mm (the thinnest wall the printer makes, 0.4) "
        "(or the same in m: pocket_clearance_m=...)",
    )  # fmt: skip
    p.add_argument("--out", required=True, metavar="DIR", help="directory to write into")
    p.add_argument("--no-check", action="store_true", help="write the files only")
    p.add_argument("--json", action="store_true", help="print the files and checks as JSON")
    p.set_defaults(func=cmd_cad)


def parse_geometry(items: list[str]) -> dict[str, Any]:
    """``NAME=VALUE`` items as HubGeometry fields (``*_mm`` converted to m).

    Examples
    --------
    >>> parse_geometry(["pocket_clearance_mm=0.15", "flange_hole_count=6"])
    {'pocket_clearance_m': 0.00015, 'flange_hole_count': 6}
    """
    out: dict[str, Any] = {}
    for name, value in name_value_pairs(items, "--geometry"):
        if name in _TEXT_FIELDS:
            out[name] = value
        elif name in _INT_FIELDS:
            try:
                out[name] = int(value)
            except ValueError:
                raise input_error(name, "be a whole number", value) from None
        elif name.endswith("_mm"):
            out[name[:-3] + "_m"] = number(name, value) * 1e-3
        else:
            out[name] = number(name, value)
    return out


def cmd_cad(args: argparse.Namespace) -> int:
    """Build, write and check the hubs."""
    from magsea.cli.element import load_design
    from magsea.core.hub_geometry import HubGeometry
    from magsea.export import cad

    design = load_design(args)
    geometry = HubGeometry.from_dict(parse_geometry(args.geometry))
    out = output_dir(args.out)
    model = cad.build_model(design, geometry)
    files = cad.write_files(model, out)
    report = None if args.no_check else cad.run_checks(model, out)
    if report is not None:
        (out / "checks.json").write_text(json.dumps(report.to_dict(), indent=2) + "\n")
    if args.json:
        print(json.dumps({
            "out": str(out), "files": [f.to_dict() for f in files],
            "geometry": geometry.to_dict(), "checks": None if report is None else report.to_dict(),
        }, indent=2))  # fmt: skip
        return 0 if report is None or report.passed else 1
    material = f"{design.hub_density_kg_per_m3:g} kg/m^3 x fill {design.hub_fill_fraction:g}"
    for f in files:
        line = f"wrote {out / f.name}"
        if f.volume_m3 is not None and f.mass_kg is not None:
            line += (f"  {f.part}: volume {f.volume_m3 * 1e6:.3f} cm^3, mass "
                     f"{f.mass_kg * 1e3:.1f} g ({material})")  # fmt: skip
        print(line)
    magnets = cad.part_figures(model)["magnets"]
    print(f"magnets: {int(magnets['count'])} x {design.magnet_grade}, "
          f"{magnets['volume_m3'] * 1e6:.3f} cm^3, {magnets['mass_kg'] * 1e3:.1f} g")  # fmt: skip
    if report is None:
        return 0
    for check in report.checks:
        print(f"check {'PASS' if check.passed else 'FAIL'} {check.name}: {check.detail}")
    print(f"wrote {out / 'checks.json'}")
    return 0 if report.passed else 1
