"""Design-synthesis benchmark: evaluations to a design that meets Table 2.2 and is lighter
than the prototype, NSGA-II and GA against random search of the same budget.

The target is Okken (2021) Table 2.2 with the element-mass bound lowered to the mass the
same model gives the prototype (the ``okken2021-prototype-physics`` preset): a design
counts once it passes every requirement AND weighs less than the prototype. Each method
gets the same budget, variables (catalogue magnets, grades, N, free travel, R1,
set-back), repair (R1 raised until the magnet fits) and physics force model; the named
baseline is random search (:func:`magsea.core.optimize.random_search`: the budget drawn
uniformly from the same variables). Printed per seed: the evaluation at which the first
qualifying design appeared (``-`` when none did within the budget) and the lightest
qualifying design at the end; then medians and the ratio of evaluations (random search
over each optimiser; a seed where random search found nothing counts as the budget,
so the ratio is a lower bound).

Run: ``PYTHONPATH=backend .venv/bin/python benchmarks/optimize.py [--budget 2000]
[--seeds 5]``
"""

from __future__ import annotations

import argparse
import statistics
import time

from magsea.core.element import element_metrics
from magsea.core.optimize import Objective, OptimizeSpec, optimize, random_search
from magsea.core.presets import get_preset
from magsea.core.requirements import THESIS_TABLE_2_2, Requirement, RequirementSet


def lighter_than(mass_kg: float) -> RequirementSet:
    """Table 2.2 with the element mass bounded by ``mass_kg``."""
    reqs = tuple(
        Requirement(r.metric, r.label, r.minimum, mass_kg) if r.metric == "element_mass_kg" else r
        for r in THESIS_TABLE_2_2.requirements
    )
    return RequirementSet(f"Table 2.2, element mass < {mass_kg:.4f} kg", reqs)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=int, default=2000)
    parser.add_argument("--seeds", type=int, default=5)
    args = parser.parse_args()
    base = get_preset("okken2021-prototype-physics")
    prototype = element_metrics(base).element_mass_kg
    reqs = lighter_than(prototype)
    mass, torque = Objective.parse("min:element_mass_kg"), Objective.parse("max:torque_range_nm")
    methods = {
        "NSGA-II (min mass, max torque)": (optimize, (mass, torque)),
        "GA (min mass)": (optimize, (mass,)),
        "random search": (random_search, (mass,)),
    }
    print(f"prototype (model): {prototype:.4f} kg; target: {reqs.name}; budget {args.budget}, "
          "population 40, force model physics, catalogue magnets")  # fmt: skip
    found: dict[str, list[int]] = {name: [] for name in methods}
    lightest: dict[str, list[float]] = {name: [] for name in methods}
    seconds: dict[str, float] = dict.fromkeys(methods, 0.0)
    for seed in range(args.seeds):
        cells = []
        for name, (run, objectives) in methods.items():
            spec = OptimizeSpec(
                base=base, objectives=objectives, requirements=reqs, budget=args.budget,
                seed=seed, check_3d=0,
            )  # fmt: skip
            t0 = time.perf_counter()
            result = run(spec)
            seconds[name] += time.perf_counter() - t0
            first = result.first_passing_evaluation
            found[name].append(first if first is not None else args.budget)
            best = result.history[-1]["best"].get("min:element_mass_kg")
            lightest[name].append(best if best is not None else float("nan"))
            cells.append(f"{name}: {first if first is not None else '-':>5} "
                         f"({'-' if best is None else f'{best:.3f} kg'})")  # fmt: skip
        print(f"seed {seed}: " + "; ".join(cells))
    print()
    base_median = statistics.median(found["random search"])
    for name in methods:
        med = statistics.median(found[name])
        hits = sum(1 for v in found[name] if v < args.budget)
        masses = [m for m in lightest[name] if m == m]
        best = f"{statistics.median(masses):.3f} kg" if masses else "none"
        ratio = (
            "" if name == "random search" else f", random search / this >= {base_median / med:.1f}"
        )
        print(f"{name}: found in {hits}/{args.seeds} seeds, median first evaluation {med:g}"
              f"{ratio}; median lightest at the budget {best}; "
              f"{seconds[name] / args.seeds:.2f} s per run")  # fmt: skip


if __name__ == "__main__":
    main()
