"""Data functions: keyword arguments and a database handle (``db``) in, ORM objects out.

They flush but never commit; the caller (a request's session dependency, a job
runner, the command line) owns the transaction. Missing rows raise
:class:`~magsea.errors.NotFoundError`, rule violations :class:`~magsea.errors.ConflictError`.
"""

from __future__ import annotations

import datetime as dt
from collections.abc import Iterable, Sequence
from typing import Any, TypeVar

from sqlalchemy import func, insert, select, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from magsea.db.base import Base, utcnow
from magsea.db.models import (
    FINAL_STATUSES,
    INTERRUPTED_ERROR,
    Design,
    MagnetDataset,
    Optimisation,
    RequirementSetRecord,
    SimulationRun,
    Sweep,
    SweepRow,
)
from magsea.errors import ConflictError, NotFoundError

_M = TypeVar("_M", bound=Base)


_MAX_ID = 2**63 - 1


def _get(db: Session, model: type[_M], object_id: int, what: str) -> _M:
    obj = db.get(model, object_id) if 1 <= object_id <= _MAX_ID else None
    if obj is None:
        msg = f"No {what} with id {object_id}."
        raise NotFoundError(msg, field="id", value=object_id)
    return obj


def _check_name_free(
    db: Session, model: type[Any], name: str, what: str, exclude_id: int | None = None
) -> None:
    query = select(model.id).where(model.name == name)
    if exclude_id is not None:
        query = query.where(model.id != exclude_id)
    if db.scalar(query) is not None:
        msg = f"Input name must be unique among {what}s; instead received {name!r}, which exists."
        raise ConflictError(msg, field="name", value=name)


def _flush(db: Session, what: str) -> None:
    try:
        db.flush()
    except IntegrityError as exc:
        db.rollback()
        msg = f"The {what} conflicts with stored data ({exc.orig.__class__.__name__})."
        raise ConflictError(msg) from exc


# --- magnet datasets -------------------------------------------------------------------


def list_magnet_datasets(db: Session) -> Sequence[MagnetDataset]:
    """Return every magnet dataset, oldest first."""
    return db.scalars(select(MagnetDataset).order_by(MagnetDataset.id)).all()


def get_magnet_dataset(db: Session, *, dataset_id: int) -> MagnetDataset:
    """Return the magnet dataset ``dataset_id``."""
    return _get(db, MagnetDataset, dataset_id, "magnet dataset")


def get_magnet_dataset_by_name(db: Session, *, name: str) -> MagnetDataset | None:
    """Return the magnet dataset called ``name``, or None."""
    return db.scalar(select(MagnetDataset).where(MagnetDataset.name == name))


def create_magnet_dataset(
    db: Session,
    *,
    name: str,
    source: str,
    gaps_m: Sequence[float],
    forces_n: Sequence[float],
    scale: float = 1.0,
    label: str = "",
    notes: str = "",
    parameters: dict[str, Any] | None = None,
    builtin: bool = False,
) -> MagnetDataset:
    """Store a force curve (gap [m] -> force [N]) under a unique ``name``."""
    _check_name_free(db, MagnetDataset, name, "magnet dataset")
    dataset = MagnetDataset(
        name=name,
        source=source,
        label=label or name,
        notes=notes,
        scale=float(scale),
        gaps_m=[float(x) for x in gaps_m],
        forces_n=[float(x) for x in forces_n],
        parameters=dict(parameters or {}),
        builtin=builtin,
    )
    db.add(dataset)
    _flush(db, "magnet dataset")
    return dataset


def count_designs_using_dataset(db: Session, *, dataset_id: int) -> int:
    """Return how many saved designs reference the dataset."""
    query = select(func.count()).select_from(Design).where(Design.magnet_dataset_id == dataset_id)
    return int(db.scalar(query) or 0)


def delete_magnet_dataset(db: Session, *, dataset_id: int) -> None:
    """Delete a dataset; refused while a design uses it or when it is built in."""
    dataset = get_magnet_dataset(db, dataset_id=dataset_id)
    if dataset.builtin:
        msg = f"Magnet dataset {dataset_id} ({dataset.name!r}) is built in and cannot be deleted."
        raise ConflictError(msg, field="id", value=dataset_id)
    used = count_designs_using_dataset(db, dataset_id=dataset_id)
    if used:
        msg = (
            f"Magnet dataset {dataset_id} ({dataset.name!r}) is used by {used} saved design(s); "
            "delete or change those designs first."
        )
        raise ConflictError(msg, field="id", value=dataset_id, details={"designs": used})
    db.delete(dataset)
    _flush(db, "magnet dataset")


# --- requirement sets ------------------------------------------------------------------


def list_requirement_sets(db: Session) -> Sequence[RequirementSetRecord]:
    """Return every requirement set, oldest first."""
    return db.scalars(select(RequirementSetRecord).order_by(RequirementSetRecord.id)).all()


def get_requirement_set(db: Session, *, requirement_set_id: int) -> RequirementSetRecord:
    """Return the requirement set ``requirement_set_id``."""
    return _get(db, RequirementSetRecord, requirement_set_id, "requirement set")


def create_requirement_set(
    db: Session,
    *,
    name: str,
    requirements: dict[str, Any],
    notes: str = "",
    builtin: bool = False,
) -> RequirementSetRecord:
    """Store a requirement set under a unique ``name``."""
    _check_name_free(db, RequirementSetRecord, name, "requirement set")
    record = RequirementSetRecord(
        name=name, requirements=dict(requirements), notes=notes, builtin=builtin
    )
    db.add(record)
    _flush(db, "requirement set")
    return record


def update_requirement_set(
    db: Session,
    *,
    requirement_set_id: int,
    name: str | None = None,
    requirements: dict[str, Any] | None = None,
    notes: str | None = None,
) -> RequirementSetRecord:
    """Change a stored requirement set; the built-in one is read-only."""
    record = get_requirement_set(db, requirement_set_id=requirement_set_id)
    if record.builtin:
        msg = f"Requirement set {requirement_set_id} ({record.name!r}) is built in; copy it first."
        raise ConflictError(msg, field="id", value=requirement_set_id)
    if name is not None:
        _check_name_free(db, RequirementSetRecord, name, "requirement set", record.id)
        record.name = name
    if requirements is not None:
        record.requirements = dict(requirements)
    if notes is not None:
        record.notes = notes
    _flush(db, "requirement set")
    return record


def delete_requirement_set(db: Session, *, requirement_set_id: int) -> None:
    """Delete a requirement set; refused while a design uses it or when it is built in."""
    record = get_requirement_set(db, requirement_set_id=requirement_set_id)
    if record.builtin:
        msg = f"Requirement set {requirement_set_id} ({record.name!r}) is built in."
        raise ConflictError(msg, field="id", value=requirement_set_id)
    query = select(func.count()).select_from(Design)
    used = int(db.scalar(query.where(Design.requirement_set_id == record.id)) or 0)
    if used:
        msg = f"Requirement set {requirement_set_id} is used by {used} saved design(s)."
        raise ConflictError(msg, field="id", value=requirement_set_id, details={"designs": used})
    db.delete(record)
    _flush(db, "requirement set")


# --- designs ---------------------------------------------------------------------------


def list_designs(db: Session) -> Sequence[Design]:
    """Return every saved design, oldest first."""
    return db.scalars(select(Design).order_by(Design.id)).all()


def get_design(db: Session, *, design_id: int) -> Design:
    """Return the saved design ``design_id``."""
    return _get(db, Design, design_id, "design")


def create_design(
    db: Session,
    *,
    name: str,
    design: dict[str, Any],
    notes: str = "",
    magnet_dataset_id: int | None = None,
    requirement_set_id: int | None = None,
) -> Design:
    """Store an element design (the core's ``ElementDesign.to_dict()``)."""
    _check_name_free(db, Design, name, "design")
    if magnet_dataset_id is not None:
        get_magnet_dataset(db, dataset_id=magnet_dataset_id)
    if requirement_set_id is not None:
        get_requirement_set(db, requirement_set_id=requirement_set_id)
    record = Design(
        name=name,
        notes=notes,
        design=dict(design),
        magnet_dataset_id=magnet_dataset_id,
        requirement_set_id=requirement_set_id,
    )
    db.add(record)
    _flush(db, "design")
    return record


_UNSET: Any = object()


def update_design(
    db: Session,
    *,
    design_id: int,
    name: str | None = None,
    notes: str | None = None,
    design: dict[str, Any] | None = None,
    magnet_dataset_id: int | None = _UNSET,
    requirement_set_id: int | None = _UNSET,
) -> Design:
    """Change fields of a saved design; pass None to clear a reference."""
    record = get_design(db, design_id=design_id)
    if name is not None:
        _check_name_free(db, Design, name, "design", record.id)
        record.name = name
    if notes is not None:
        record.notes = notes
    if design is not None:
        record.design = dict(design)
    if magnet_dataset_id is not _UNSET:
        if magnet_dataset_id is not None:
            get_magnet_dataset(db, dataset_id=magnet_dataset_id)
        record.magnet_dataset_id = magnet_dataset_id
    if requirement_set_id is not _UNSET:
        if requirement_set_id is not None:
            get_requirement_set(db, requirement_set_id=requirement_set_id)
        record.requirement_set_id = requirement_set_id
    record.updated_at = utcnow()
    _flush(db, "design")
    return record


def delete_design(db: Session, *, design_id: int) -> None:
    """Delete a saved design."""
    db.delete(get_design(db, design_id=design_id))
    _flush(db, "design")


# --- sweeps ----------------------------------------------------------------------------


def create_sweep(db: Session, *, spec: dict[str, Any], n_designs: int, name: str = "") -> Sweep:
    """Store a queued sweep."""
    sweep = Sweep(spec=dict(spec), n_designs=n_designs, name=name, created_at=utcnow())
    db.add(sweep)
    _flush(db, "sweep")
    return sweep


def get_sweep(db: Session, *, sweep_id: int) -> Sweep:
    """Return the sweep ``sweep_id``."""
    return _get(db, Sweep, sweep_id, "sweep")


def list_sweeps(db: Session) -> Sequence[Sweep]:
    """Return every sweep, newest first."""
    return db.scalars(select(Sweep).order_by(Sweep.id.desc())).all()


def set_sweep_status(
    db: Session,
    *,
    sweep_id: int,
    status: str,
    progress: float | None = None,
    error: dict[str, Any] | None = None,
) -> Sweep:
    """Set a sweep's status (and progress/error); stamps start and finish times."""
    sweep = get_sweep(db, sweep_id=sweep_id)
    _set_job_status(sweep, status, progress, error)
    _flush(db, "sweep")
    return sweep


def add_sweep_rows(db: Session, *, sweep_id: int, rows: Iterable[dict[str, Any]]) -> int:
    """Append result rows to a sweep; return the number of rows it has now."""
    sweep = get_sweep(db, sweep_id=sweep_id)
    start = sweep.n_rows
    values = [
        {"sweep_id": sweep_id, "position": start + offset, "data": dict(row)}
        for offset, row in enumerate(rows)
    ]
    for first in range(0, len(values), 5000):
        db.execute(insert(SweepRow), values[first : first + 5000])
    sweep.n_rows = start + len(values)
    sweep.n_feasible += sum(bool(v["data"].get("feasible")) for v in values)
    _flush(db, "sweep rows")
    return sweep.n_rows


def set_sweep_results(
    db: Session,
    *,
    sweep_id: int,
    summary: dict[str, Any],
    results_file: str | None = None,
    n_rows: int | None = None,
    n_feasible: int | None = None,
) -> Sweep:
    """Record a finished sweep's summary and, for rows kept in a file, the file (relative
    to the data directory) with its row counts."""
    sweep = get_sweep(db, sweep_id=sweep_id)
    sweep.summary = dict(summary)
    if results_file is not None:
        sweep.results_file = results_file
    if n_rows is not None:
        sweep.n_rows = n_rows
    if n_feasible is not None:
        sweep.n_feasible = n_feasible
    _flush(db, "sweep")
    return sweep


def list_sweep_rows(
    db: Session, *, sweep_id: int, offset: int = 0, limit: int | None = 100
) -> Sequence[SweepRow]:
    """Return a page of a sweep's rows in evaluation order (``limit=None``: all)."""
    query = (
        select(SweepRow)
        .where(SweepRow.sweep_id == sweep_id)
        .order_by(SweepRow.position)
        .offset(offset)
        .limit(limit)
    )
    return db.scalars(query).all()


def delete_sweep(db: Session, *, sweep_id: int) -> None:
    """Delete a finished sweep with its rows."""
    db.delete(get_sweep(db, sweep_id=sweep_id))
    _flush(db, "sweep")


# --- simulation runs -------------------------------------------------------------------


def create_simulation_run(
    db: Session, *, inputs: dict[str, Any], kind: str = "simulation"
) -> SimulationRun:
    """Store a queued simulation run with its inputs."""
    run = SimulationRun(inputs=dict(inputs), kind=kind, created_at=utcnow())
    db.add(run)
    _flush(db, "simulation run")
    return run


def get_simulation_run(db: Session, *, run_id: int) -> SimulationRun:
    """Return the simulation run ``run_id``."""
    return _get(db, SimulationRun, run_id, "simulation run")


def list_simulation_runs(db: Session, *, kind: str | None = None) -> Sequence[SimulationRun]:
    """Return simulation runs, newest first, optionally of one kind."""
    query = select(SimulationRun).order_by(SimulationRun.id.desc())
    if kind is not None:
        query = query.where(SimulationRun.kind == kind)
    return db.scalars(query).all()


def set_simulation_status(
    db: Session,
    *,
    run_id: int,
    status: str,
    progress: float | None = None,
    result: dict[str, Any] | None = None,
    error: dict[str, Any] | None = None,
) -> SimulationRun:
    """Set a run's status (and progress, result or error)."""
    run = get_simulation_run(db, run_id=run_id)
    _set_job_status(run, status, progress, error)
    if result is not None:
        run.result = result
    _flush(db, "simulation run")
    return run


def delete_simulation_run(db: Session, *, run_id: int) -> None:
    """Delete a finished simulation run."""
    db.delete(get_simulation_run(db, run_id=run_id))
    _flush(db, "simulation run")


# --- optimisations ----------------------------------------------------------------------


def create_optimisation(
    db: Session, *, spec: dict[str, Any], budget: int, name: str = ""
) -> Optimisation:
    """Store a queued optimisation with its inputs."""
    record = Optimisation(spec=dict(spec), budget=budget, name=name, created_at=utcnow())
    db.add(record)
    _flush(db, "optimisation")
    return record


def get_optimisation(db: Session, *, optimisation_id: int) -> Optimisation:
    """Return the optimisation ``optimisation_id``."""
    return _get(db, Optimisation, optimisation_id, "optimisation")


def list_optimisations(db: Session) -> Sequence[Optimisation]:
    """Return every optimisation, newest first."""
    return db.scalars(select(Optimisation).order_by(Optimisation.id.desc())).all()


def set_optimisation_result(
    db: Session, *, optimisation_id: int, result: dict[str, Any]
) -> Optimisation:
    """Store a finished optimisation's result (``OptimizeResult.to_dict``)."""
    record = get_optimisation(db, optimisation_id=optimisation_id)
    record.result = result
    record.n_evaluations = int(result.get("evaluations") or 0)
    record.n_front = len(result.get("front") or [])
    _flush(db, "optimisation")
    return record


# --- jobs ------------------------------------------------------------------------------

#: The job tables by kind: ``"sweep"`` (sweeps) and ``"simulation"`` (simulations, paper runs).
JOB_MODELS: dict[str, type[Sweep] | type[SimulationRun] | type[Optimisation]] = {
    "sweep": Sweep,
    "simulation": SimulationRun,
    "optimisation": Optimisation,
}
_JOB_NAMES = {"sweep": "sweep", "simulation": "simulation run", "optimisation": "optimisation"}


def get_job(db: Session, *, kind: str, job_id: int) -> Sweep | SimulationRun | Optimisation:
    """The job ``job_id`` of ``kind`` (a key of :data:`JOB_MODELS`)."""
    return _get(db, JOB_MODELS[kind], job_id, _JOB_NAMES[kind])


def set_job_status(
    db: Session,
    *,
    kind: str,
    job_id: int,
    status: str,
    progress: float | None = None,
    error: dict[str, Any] | None = None,
) -> Sweep | SimulationRun | Optimisation:
    """Set a job's status (and progress/error); stamps start and finish times."""
    job = get_job(db, kind=kind, job_id=job_id)
    _set_job_status(job, status, progress, error)
    _flush(db, _JOB_NAMES[kind])
    return job


def delete_job(db: Session, *, kind: str, job_id: int) -> None:
    """Delete a finished job (a sweep with its rows)."""
    db.delete(get_job(db, kind=kind, job_id=job_id))
    _flush(db, _JOB_NAMES[kind])


def _set_job_status(
    job: Sweep | SimulationRun | Optimisation,
    status: str,
    progress: float | None,
    error: dict[str, Any] | None,
) -> None:
    now = utcnow()
    if status == "running" and job.started_at is None:
        job.started_at = now
    if status in FINAL_STATUSES:
        job.finished_at = now
    job.status = status
    if progress is not None:
        job.progress = min(max(float(progress), 0.0), 1.0)
    if error is not None:
        job.error = error


def mark_unfinished_jobs_interrupted(db: Session) -> int:
    """Mark queued or running sweeps and simulations as interrupted (after a restart).

    Returns the number of jobs marked.
    """
    now: dt.datetime = utcnow()
    marked = 0
    for model in JOB_MODELS.values():
        result = db.execute(
            update(model)
            .where(model.status.in_(("queued", "running")))
            .values(status="interrupted", finished_at=now, error=dict(INTERRUPTED_ERROR))
        )
        marked += int(getattr(result, "rowcount", 0) or 0)
    db.flush()
    return marked
