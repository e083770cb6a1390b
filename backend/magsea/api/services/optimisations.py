"""Design optimisations as long background jobs: the spec a request describes, its work."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from fastapi import BackgroundTasks
from sqlalchemy.orm import Session

from magsea.api.jobs import JobContext, JobManager, Store, accepted
from magsea.api.schemas.common import Accepted
from magsea.api.schemas.optimisations import OptimisationCreate
from magsea.api.services.designs import build_design, requirement_set
from magsea.compute.engines import Compute, generation_chunk
from magsea.core.grades import GRADE_NAMES
from magsea.core.optimize import (
    DEFAULT_RANGES,
    OBJECTIVE_METRICS,
    RANGE_LIMITS,
    STANDARD_MAGNETS,
    OptimizeSpec,
    optimize,
    optimize_from_dict,
)
from magsea.core.presets import DEFAULT_PRESET
from magsea.core.requirements import METRIC_UNITS, REQUIREMENT_SETS
from magsea.db import repo
from magsea.errors import input_error

#: The request fields that are the core's spec fields as they are.
_SPEC_FIELDS = (
    "objectives", "ranges", "magnet_sizes", "magnets", "grades", "magnet_types",
    "force_model", "budget", "population", "seed", "check_3d",
)  # fmt: skip


def optimisation_spec(
    db: Session, body: OptimisationCreate, max_evaluations: int
) -> tuple[OptimizeSpec, dict[str, Any]]:
    """The optimisation a request describes, and what is stored of it (``base``, ``spec``)."""
    low = body.population
    if not low <= body.budget <= max_evaluations:
        allowed = f"[{low}, {max_evaluations}]"
        raise input_error(
            "budget", f"be an integer in {allowed} evaluations (at least one generation: the "
            f"population, {low}; at most MAGSEA_MAX_OPTIMISATION_EVALUATIONS)", body.budget,
            allowed=allowed,
        )  # fmt: skip
    if body.preset is None and body.design is None and body.magnet_id is None:
        body = body.model_copy(update={"preset": DEFAULT_PRESET})
    base = build_design(db, body)
    reqs = requirement_set(db, body.requirement_set_id, body.requirements)
    data = {k: getattr(body, k) for k in _SPEC_FIELDS if getattr(body, k) is not None}
    data["requirements"] = reqs.to_dict()
    spec = optimize_from_dict(base, data)
    return spec, {"base": base.to_dict(), "spec": spec.to_dict()}


def options(max_evaluations: int) -> dict[str, Any]:
    """What the Optimise page offers (constants of the core, not copies in JavaScript)."""
    return {
        "objective_metrics": [
            {"metric": m, "unit": METRIC_UNITS.get(m, "-")} for m in OBJECTIVE_METRICS
        ],
        "default_ranges": {k: list(v) for k, v in DEFAULT_RANGES.items()},
        "range_limits": {k: list(v) for k, v in RANGE_LIMITS.items()},
        "catalogue_variables": ["n_arms", "free_travel_rad", "inner_radius_m", "face_setback_m"],
        "magnets": [
            {"label": k, "size_m": list(v)} for k, v in STANDARD_MAGNETS.items()
        ],
        "grades": list(GRADE_NAMES),
        "magnet_types": ["box", "arc"],
        "requirement_sets": {k: v.to_dict() for k, v in REQUIREMENT_SETS.items()},
        "max_budget": max_evaluations,
        "defaults": {"budget": 2000, "population": 40, "seed": 0, "check_3d": 3,
                     "force_model": "physics", "magnet_sizes": "catalogue"},
    }  # fmt: skip


def _optimise_in_child(spec: OptimizeSpec, *, progress: Callable[[float], None]) -> dict:
    # Runs in a job process: cancel ends the process, so no cancel check is needed here.
    return optimize(spec, progress=progress).to_dict()


def _optimise_on_cluster(ctx: JobContext, spec: OptimizeSpec, compute: Compute) -> dict:
    # The job thread drives pymoo; the designs and the new magnet sizes of each generation
    # are evaluated on the cluster, cancel checked between chunks and generations.
    executor = compute.executor()
    assert executor is not None
    chunk = generation_chunk(spec.population, executor)
    result = optimize(
        spec, progress=ctx.progress, cancel=ctx.cancelled, executor=executor, chunk_size=chunk
    )
    return result.to_dict()


def optimisation_work(optimisation_id: int, spec: OptimizeSpec, compute: Compute) -> Any:
    """The job of a stored optimisation, on the engine of the settings."""

    def work(ctx: JobContext) -> Store:
        ctx.progress(0.0)
        if compute.name == "dask":
            result = _optimise_on_cluster(ctx, spec, compute)
        else:
            result = ctx.run_in_process(_optimise_in_child, spec)

        def store(db: Session) -> None:
            repo.set_optimisation_result(db, optimisation_id=optimisation_id, result=result)

        return store

    return work


def start_optimisation(
    body: OptimisationCreate,
    db: Session,
    jobs: JobManager,
    compute: Compute,
    max_evaluations: int,
    background: BackgroundTasks,
) -> Accepted:
    """Validate an optimisation, store it and queue it on the long lane."""
    spec, stored = optimisation_spec(db, body, max_evaluations)
    record = repo.create_optimisation(db, spec=stored, budget=spec.budget, name=body.name)
    work = optimisation_work(record.id, spec, compute)
    background.add_task(jobs.submit, "optimisation", record.id, work, "long")
    return accepted("optimisation", record.id)
