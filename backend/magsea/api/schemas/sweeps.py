"""Schemas of /api/sweeps."""

from __future__ import annotations

import datetime as dt
import math
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from magsea.api.schemas.common import MAX_ID, JobError, JobStatus, StrictModel
from magsea.api.schemas.element import DesignSource, RequirementSetIn

Arms = Annotated[int, Field(ge=2, le=64)]
FreeTravel = Annotated[float, Field(gt=0, lt=math.pi)]
Wedge = Annotated[float, Field(ge=1e-4, le=math.pi)]
OuterRadius = Annotated[float, Field(ge=0.005, le=2.0)]
Height = Annotated[float, Field(ge=0.0005, le=0.5)]
Remanence = Annotated[float, Field(ge=0.1, le=1.6)]
#: A grade name of magsea.core.grades (N35..N52 and the M/H/SH/UH/EH series); the core
#: refuses unknown names, naming the axis and the known grades.
Grade = Annotated[str, Field(min_length=2, max_length=10)]
_MAX_VALUES = 100


class SweepGrid(StrictModel):
    """Grid mode: the values of each swept axis (the sweep is their product)."""

    n_arms: list[Arms] | None = Field(default=None, min_length=1, max_length=64)
    free_travel_rad: list[FreeTravel] | None = Field(
        default=None, min_length=1, max_length=_MAX_VALUES
    )
    beta_rad: list[Wedge] | None = Field(
        default=None,
        min_length=1,
        max_length=_MAX_VALUES,
        description="Wedge angle held while the free travel follows (instead of free_travel_rad).",
    )
    outer_radius_m: list[OuterRadius] | None = Field(
        default=None, min_length=1, max_length=_MAX_VALUES
    )
    magnet_height_m: list[Height] | None = Field(default=None, min_length=1, max_length=_MAX_VALUES)
    remanence_t: list[Remanence] | None = Field(default=None, min_length=1, max_length=_MAX_VALUES)
    grade: list[Grade] | None = Field(default=None, min_length=1, max_length=64)
    magnet_type: list[Literal["box", "arc"]] | None = Field(
        default=None, min_length=1, max_length=2
    )


class SweepRanges(StrictModel):
    """Random mode: ``[low, high]`` of numeric axes, choices of categorical axes."""

    n_arms: list[Arms] | None = Field(default=None, min_length=2, max_length=2)
    free_travel_rad: list[FreeTravel] | None = Field(default=None, min_length=2, max_length=2)
    beta_rad: list[Wedge] | None = Field(
        default=None, min_length=2, max_length=2, description="Instead of free_travel_rad."
    )
    outer_radius_m: list[OuterRadius] | None = Field(default=None, min_length=2, max_length=2)
    magnet_height_m: list[Height] | None = Field(default=None, min_length=2, max_length=2)
    remanence_t: list[Remanence] | None = Field(default=None, min_length=2, max_length=2)
    grade: list[Grade] | None = Field(default=None, min_length=1, max_length=64)
    magnet_type: list[Literal["box", "arc"]] | None = Field(
        default=None, min_length=1, max_length=2
    )


class SweepCreate(DesignSource):
    """A sweep around a base design (default: the okken2021-prototype-physics preset)."""

    name: str = Field(default="", max_length=200)
    grid: SweepGrid | None = None
    ranges: SweepRanges | None = None
    samples: int = Field(
        default=0, ge=0, description="Random designs, at most MAGSEA_MAX_SWEEP_DESIGNS."
    )
    seed: int = Field(default=0, ge=0, le=2**32 - 1)
    points: int = Field(default=201, ge=3, le=2001, description="Deflection points per curve.")
    sizing: Literal["eq2", "fixed"] | None = None
    force_model: Literal["scaled", "physics"] = "scaled"
    requirement_set_id: int | None = Field(default=None, ge=1, le=MAX_ID)
    requirements: RequirementSetIn | None = None

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "name": "arms and free travel",
                    "preset": "okken2021-prototype",
                    "grid": {
                        "n_arms": [2, 3, 4, 5],
                        "free_travel_rad": [round(math.radians(d), 6) for d in (5, 10, 15)],
                    },
                }
            ]
        }
    )


class SweepSummary(BaseModel):
    """A sweep's status without its rows."""

    id: int
    name: str
    status: JobStatus
    progress: float = Field(ge=0, le=1)
    n_designs: int
    n_rows: int
    n_feasible: int
    error: JobError | None
    created_at: dt.datetime
    started_at: dt.datetime | None
    finished_at: dt.datetime | None
    summary: dict[str, Any] | None = Field(
        default=None,
        description="Once done: engine (what ran it), storage (database or parquet), "
        "n_rows, n_feasible, n_passed, n_flagged and the sweep's warnings.",
    )


class SweepOut(SweepSummary):
    """A sweep with its inputs and, once done, a page of its rows."""

    spec: dict[str, Any] = Field(description="Inputs: base design and sweep definition.")
    offset: int
    limit: int
    rows: list[dict[str, Any]] = Field(
        description=(
            "Metrics, per-requirement pass_*, all_passed, feasible, reason per design, and "
            "force_model_note: empty, or why the scaled force model's stiffness is not to "
            "be trusted for that design (a magnet not similar to the base magnet)."
        )
    )


def sweep_summary(record: Any) -> dict[str, Any]:
    """The summary fields of a stored sweep."""
    return {
        "id": record.id,
        "name": record.name,
        "status": record.status,
        "progress": record.progress,
        "n_designs": record.n_designs,
        "n_rows": record.n_rows,
        "n_feasible": record.n_feasible,
        "error": record.error,
        "created_at": record.created_at,
        "started_at": record.started_at,
        "finished_at": record.finished_at,
        "summary": record.summary,
    }
