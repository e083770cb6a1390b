"""ORM models of the design studio: magnet datasets, designs, requirement sets,
sweeps with their rows, optimisations, and simulation runs.

Numbers live in JSON columns in the same shape as the core's ``to_dict()`` output,
so a stored object turns back into a core object with ``from_dict``.
"""

from __future__ import annotations

import datetime as dt
from typing import Any

from sqlalchemy import Boolean, Float, ForeignKey, Integer, String, Text, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column, relationship

from magsea.db.base import Base, JSONType, TimestampMixin, UTCDateTime

#: Status values of background jobs (sweeps, simulation runs).
JOB_STATUSES = ("queued", "running", "done", "failed", "cancelled", "interrupted")
#: Statuses after which a job never changes again.
FINAL_STATUSES = ("done", "failed", "cancelled", "interrupted")


def job_error(code: str, message: str, field: str | None = None) -> dict[str, Any]:
    """The ``error`` a failed or stopped job keeps: a code, one sentence, the field."""
    return {"code": code, "message": message, "field": field}


#: The error of a job the server stopped (shut down or restarted) while it ran.
INTERRUPTED_ERROR = job_error(
    "interrupted", "The server stopped while this job was running; start it again."
)


class JobMixin:
    """Status, progress, error and times of a background job (sweeps, simulation runs)."""

    status: Mapped[str] = mapped_column(String(20), default="queued", index=True)
    progress: Mapped[float] = mapped_column(Float, default=0.0)
    error: Mapped[dict[str, Any] | None] = mapped_column(JSONType, default=None)
    created_at: Mapped[dt.datetime] = mapped_column(UTCDateTime())
    started_at: Mapped[dt.datetime | None] = mapped_column(UTCDateTime(), default=None)
    finished_at: Mapped[dt.datetime | None] = mapped_column(UTCDateTime(), default=None)


class MagnetDataset(TimestampMixin, Base):
    """A force curve of one pair of repelling magnets: gap [m] -> force [N]."""

    __tablename__ = "magnet_datasets"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(200), unique=True)
    source: Mapped[str] = mapped_column(String(20))
    label: Mapped[str] = mapped_column(String(200), default="")
    notes: Mapped[str] = mapped_column(Text, default="")
    scale: Mapped[float] = mapped_column(Float, default=1.0)
    gaps_m: Mapped[list[Any]] = mapped_column(JSONType)
    forces_n: Mapped[list[Any]] = mapped_column(JSONType)
    parameters: Mapped[dict[str, Any]] = mapped_column(JSONType, default=dict)
    builtin: Mapped[bool] = mapped_column(Boolean, default=False)

    designs: Mapped[list[Design]] = relationship(back_populates="magnet_dataset")


class RequirementSetRecord(TimestampMixin, Base):
    """A named requirement set (the thesis' Table 2.2 is built in)."""

    __tablename__ = "requirement_sets"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(200), unique=True)
    notes: Mapped[str] = mapped_column(Text, default="")
    requirements: Mapped[dict[str, Any]] = mapped_column(JSONType)
    builtin: Mapped[bool] = mapped_column(Boolean, default=False)


class Design(TimestampMixin, Base):
    """A saved element design with its force-curve reference and requirement set."""

    __tablename__ = "designs"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(200), unique=True)
    notes: Mapped[str] = mapped_column(Text, default="")
    design: Mapped[dict[str, Any]] = mapped_column(JSONType)
    magnet_dataset_id: Mapped[int | None] = mapped_column(
        ForeignKey("magnet_datasets.id", ondelete="RESTRICT"), index=True, default=None
    )
    requirement_set_id: Mapped[int | None] = mapped_column(
        ForeignKey("requirement_sets.id", ondelete="RESTRICT"), index=True, default=None
    )

    magnet_dataset: Mapped[MagnetDataset | None] = relationship(back_populates="designs")
    requirement_set: Mapped[RequirementSetRecord | None] = relationship()


class Sweep(JobMixin, Base):
    """A design sweep run as a background job."""

    __tablename__ = "sweeps"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(200), default="")
    spec: Mapped[dict[str, Any]] = mapped_column(JSONType)
    n_designs: Mapped[int] = mapped_column(Integer, default=0)
    n_rows: Mapped[int] = mapped_column(Integer, default=0)
    n_feasible: Mapped[int] = mapped_column(Integer, default=0)
    #: Where the rows are when they are not in sweep_rows: a Parquet file, relative to
    #: the data directory (large sweeps, magsea.compute.results).
    results_file: Mapped[str | None] = mapped_column(String(500), default=None)
    #: What the finished sweep came to: engine, storage, counts, warnings.
    summary: Mapped[dict[str, Any] | None] = mapped_column(JSONType, default=None)

    rows: Mapped[list[SweepRow]] = relationship(
        back_populates="sweep", cascade="all, delete-orphan", passive_deletes=True
    )


class SweepRow(Base):
    """One evaluated design of a sweep: metrics, verdicts, ``feasible`` and ``reason``."""

    __tablename__ = "sweep_rows"
    __table_args__ = (UniqueConstraint("sweep_id", "position"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    sweep_id: Mapped[int] = mapped_column(ForeignKey("sweeps.id", ondelete="CASCADE"), index=True)
    position: Mapped[int] = mapped_column(Integer)
    data: Mapped[dict[str, Any]] = mapped_column(JSONType)

    sweep: Mapped[Sweep] = relationship(back_populates="rows")


class SimulationRun(JobMixin, Base):
    """A simulation (or the thesis comparison) stored with its inputs so it can be repeated."""

    __tablename__ = "simulation_runs"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    kind: Mapped[str] = mapped_column(String(20), default="simulation")
    inputs: Mapped[dict[str, Any]] = mapped_column(JSONType)
    result: Mapped[dict[str, Any] | None] = mapped_column(JSONType, default=None)


class Optimisation(JobMixin, Base):
    """A design optimisation (magsea.core.optimize) run as a background job: its inputs
    (base design and spec) and, once done, its result (front, best designs, history)."""

    __tablename__ = "optimisations"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(200), default="")
    spec: Mapped[dict[str, Any]] = mapped_column(JSONType)
    budget: Mapped[int] = mapped_column(Integer, default=0)
    n_evaluations: Mapped[int] = mapped_column(Integer, default=0)
    n_front: Mapped[int] = mapped_column(Integer, default=0)
    result: Mapped[dict[str, Any] | None] = mapped_column(JSONType, default=None)


class SavedController(TimestampMixin, Base):
    """A named controller: kind, LQR weights, schedule range, sample rate, current limit.

    ``settings`` has the shape of a simulation request's ``controller`` field, so a stored
    controller is sent to ``POST /api/simulations`` as it is.
    """

    __tablename__ = "controllers"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(200), unique=True)
    notes: Mapped[str] = mapped_column(Text, default="")
    settings: Mapped[dict[str, Any]] = mapped_column(JSONType)


class PlantParameterSet(TimestampMixin, Base):
    """A named set of actuator (plant) parameters: motor, gearbox, damping, winding.

    ``params`` has the shape of a simulation request's ``params`` field.
    """

    __tablename__ = "plant_parameter_sets"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(200), unique=True)
    notes: Mapped[str] = mapped_column(Text, default="")
    params: Mapped[dict[str, Any]] = mapped_column(JSONType)
