"""``magsea optimize``: a Pareto front of designs for a requirement set and objectives.

The numerical modules (and pymoo) are imported inside the command, so building the
parser does not import them.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from magsea.cli.args import add_engine_arguments, integer, name_value_pairs, number
from magsea.core.presets import DEFAULT_PRESET, PRESETS
from magsea.core.requirements import REQUIREMENT_SETS
from magsea.errors import InputError, input_error


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``magsea optimize``."""
    p = sub.add_parser(
        "optimize", help="multi-objective design synthesis (pymoo NSGA-II) under requirements"
    )
    p.add_argument("--preset", default=DEFAULT_PRESET, choices=sorted(PRESETS),
                   help="base design: every field that is not a variable")  # fmt: skip
    p.add_argument(
        "--requirements", default="okken2021-table-2.2", metavar="NAME|FILE",
        help=f"requirement set: {', '.join(REQUIREMENT_SETS)} (default okken2021-table-2.2), "
        "or a JSON file (RequirementSet.to_dict)",
    )  # fmt: skip
    p.add_argument(
        "--objective", action="append", default=[], metavar="min:METRIC|max:METRIC",
        help="one to three, e.g. --objective min:element_mass_kg --objective "
        "max:torque_range_nm (default: min:element_mass_kg)",
    )  # fmt: skip
    p.add_argument("--force-model", choices=("physics", "scaled"), default="physics",
                   help="physics (default): a Magpylib curve per magnet size; scaled: fast, "
                   "off by tens of percent for magnets unlike the base magnet")  # fmt: skip
    p.add_argument("--budget", default="2000",
                   help="evaluations, from the population to 200000 (default 2000)")  # fmt: skip
    p.add_argument("--population", default="40", help="designs per generation, 4 to 1000")
    p.add_argument("--seed", default="0", help="0 to 4294967295 (default 0)")
    p.add_argument("--magnet-sizes", choices=("catalogue", "free"), default="catalogue",
                   help="standard blocks (default) or free width, height and R2")  # fmt: skip
    p.add_argument(
        "--range", action="append", default=[], metavar="NAME=LOW,HIGH",
        help="variable range in SI units, e.g. n_arms=2,6 inner_radius_m=0.02,0.05",
    )  # fmt: skip
    p.add_argument("--grades", metavar="LIST", help="comma-separated grades (default all)")
    p.add_argument("--magnet-types", metavar="LIST", default="box", help="box, arc or box,arc")
    p.add_argument("--check-3d", default="3", metavar="N",
                   help="front designs checked with the 3-D model, 0-50 (default 3)")  # fmt: skip
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_engine_arguments(p)
    p.set_defaults(func=cmd_optimize)


def _ranges(items: list[str]) -> dict[str, list[float]]:
    out = {}
    for name, value in name_value_pairs(items, "--range", form="NAME=LOW,HIGH"):
        parts = [v.strip() for v in value.split(",")]
        if len(parts) != 2:
            raise input_error(f"ranges.{name}", "be LOW,HIGH", value)
        out[name] = [number(f"ranges.{name}", v) for v in parts]
    return out


def _requirements(text: str) -> Any:
    if text in REQUIREMENT_SETS or not text.endswith(".json"):
        return text
    try:
        with open(text, encoding="utf-8") as fh:
            data = json.load(fh)
    except (OSError, json.JSONDecodeError) as exc:
        names = ", ".join(REQUIREMENT_SETS)
        raise InputError(
            f"Input --requirements could not be read: {exc}. Give one of {names}, or a "
            "JSON file (RequirementSet.to_dict).", field="requirements", value=text,
            allowed=f"{names}, or a JSON file",
        ) from None  # fmt: skip
    if not isinstance(data, dict):
        raise input_error("requirements", "be a JSON object (RequirementSet.to_dict)", text)
    return data


def _progress(fraction: float) -> None:
    width = 40
    done = round(width * fraction)
    sys.stderr.write(f"\r[{'#' * done}{'.' * (width - done)}] {fraction * 100:5.1f}%")
    if fraction >= 1.0:
        sys.stderr.write("\n")
    sys.stderr.flush()


def cmd_optimize(args: argparse.Namespace) -> int:
    """Run an optimisation and print its front (a table, or JSON with ``--json``)."""
    from magsea.compute.engines import engine_config, generation_chunk, open_executor
    from magsea.core.optimize import INT_LIMITS, MAX_BUDGET, optimize, optimize_from_dict
    from magsea.core.presets import get_preset

    def whole(name: str, text: str, low: int | str, high: int) -> int:
        return integer(name, text, f"[{low}, {high}]")

    population = whole("population", args.population, *INT_LIMITS["population"])
    data: dict[str, Any] = {
        "objectives": args.objective or ["min:element_mass_kg"],
        "requirements": _requirements(args.requirements),
        "force_model": args.force_model,
        "budget": whole("budget", args.budget, population, MAX_BUDGET),
        "population": population,
        "seed": whole("seed", args.seed, *INT_LIMITS["seed"]),
        "magnet_sizes": args.magnet_sizes,
        "ranges": _ranges(args.range),
        "magnet_types": [t.strip() for t in args.magnet_types.split(",")],
        "check_3d": whole("check_3d", args.check_3d, *INT_LIMITS["check_3d"]),
    }
    if args.grades:
        data["grades"] = [g.strip() for g in args.grades.split(",")]
    spec = optimize_from_dict(get_preset(args.preset), data)
    progress = _progress if sys.stderr.isatty() and not args.json else None
    engine = engine_config(args.engine, workers=args.workers, scheduler=args.scheduler)
    with open_executor(engine) as executor:
        if executor is None:
            result = optimize(spec, progress=progress)
        else:  # a generation in chunks enough to keep every worker busy
            chunk = generation_chunk(spec.population, executor)
            result = optimize(spec, progress=progress, executor=executor, chunk_size=chunk)
    for warning in result.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    if args.json:
        print(json.dumps(result.to_dict()))
        return 0
    _print(result)
    return 0


def _print(result: Any) -> None:
    spec = result.spec
    print(f"{spec.algorithm_name}, seed {spec.seed}: {result.evaluations} evaluations in "
          f"{result.generations} generations, force model {spec.force_model}, requirements "
          f"'{spec.requirements.name}'")  # fmt: skip
    first = result.first_passing_evaluation
    print(f"first design passing every requirement: evaluation {first or 'none'}; "
          f"Pareto front: {len(result.front)} designs")  # fmt: skip
    names = [o.metric for o in spec.objectives]
    head = ["#", "N", "magnet", "grade", "alpha_deg", "R1_mm", "R2_mm", "setback_mm", *names, "3-D"]
    print("  ".join(head))
    for i, entry in enumerate(result.front):
        r = entry["row"]
        check = entry["check_3d"]
        cells = [
            str(i), str(r["n_arms"]), r.get("magnet") or
            f"{r['magnet_width_m'] * 1e3:.2f}x{r['magnet_length_m'] * 1e3:.2f}x"
            f"{r['magnet_height_m'] * 1e3:.2f}", r["grade"],
            f"{r['free_travel_rad'] * 57.29577951308232:.2f}", f"{r['inner_radius_m'] * 1e3:.2f}",
            f"{r['outer_radius_m'] * 1e3:.2f}", f"{r['face_setback_m'] * 1e3:.2f}",
            *(f"{r[n]:.4g}" for n in names),
            "-" if check is None else ("pass" if check["passed"] else "FAIL"),
        ]  # fmt: skip
        print("  ".join(cells))
    for text, index in result.best.items():
        print(f"best for {text}: #{index}")
    if result.closest is not None:
        print("closest (no design passes): " + json.dumps(result.closest["row"]))
