"""Schemas of /api/optimisations."""

from __future__ import annotations

import datetime as dt
import math
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from magsea.api.schemas.common import MAX_ID, JobError, JobStatus
from magsea.api.schemas.element import DesignSource, RequirementSetIn
from magsea.core.optimize import INT_LIMITS


class OptimisationCreate(DesignSource):
    """A design optimisation around a base design (default: okken2021-prototype-physics).

    The core (magsea.core.optimize) checks every value: an error names the field, the
    value and the allowed range.
    """

    name: str = Field(default="", max_length=200)
    objectives: list[str] = Field(
        min_length=1, max_length=3, examples=[["min:element_mass_kg", "max:torque_range_nm"]],
        description="One to three of min:METRIC / max:METRIC (GET /api/meta/optimisation).",
    )  # fmt: skip
    requirement_set_id: int | None = Field(default=None, ge=1, le=MAX_ID)
    requirements: RequirementSetIn | None = Field(
        default=None, description="Inline constraints (default Okken (2021) Table 2.2)."
    )
    ranges: dict[str, list[float]] | None = Field(
        default=None, max_length=10,
        description="[low, high] per variable in SI units (n_arms, free_travel_rad, "
        "inner_radius_m, face_setback_m; with magnet_sizes 'free' also outer_radius_m, "
        "magnet_width_m, magnet_height_m).",
    )  # fmt: skip
    magnet_sizes: Literal["catalogue", "free"] = "catalogue"
    magnets: list[str] | None = Field(default=None, min_length=1, max_length=200)
    grades: list[str] | None = Field(default=None, min_length=1, max_length=64)
    magnet_types: list[Literal["box", "arc"]] = Field(default=["box"], min_length=1, max_length=2)
    force_model: Literal["physics", "scaled"] = "physics"
    budget: int = Field(default=2000, description="Evaluations, from "
                        "the population to MAGSEA_MAX_OPTIMISATION_EVALUATIONS (checked with "
                        "the population, the error names both).")  # fmt: skip
    population: int = Field(default=40, ge=4, le=1000)
    seed: int = Field(default=0, ge=0, le=2**32 - 1)
    check_3d: int = Field(default=3, ge=0, le=20)

    @field_validator("budget", "population", "seed", "check_3d", mode="before")
    @classmethod
    def _whole_in_range(cls, value: Any, info: Any) -> Any:
        # pydantic's own messages give one bound ("greater than or equal to 0") or none
        # ("unable to parse string as an integer"): name the range
        name = info.field_name
        lo, hi = _INT_RANGES.get(name, (None, None))
        allowed = (
            f"in [{lo}, {hi}]" if lo is not None
            else "from the population to the server's max_budget (GET /api/optimisations/options)"
        )  # fmt: skip
        number: float | None = None
        if isinstance(value, bool):
            number = math.nan  # true is not 1 evaluation
        elif isinstance(value, int | float):
            number = float(value)
        elif isinstance(value, str):
            try:
                number = float(value)
            except ValueError:
                number = math.nan
        whole = number is None or (math.isfinite(number) and number.is_integer())
        if not whole or (number is not None and abs(number) > 2**53):
            raise ValueError(f"Input {name} must be an integer {allowed}; instead received "
                             f"{value!r}.")  # fmt: skip
        if number is not None and lo is not None and not lo <= number <= hi:
            raise ValueError(f"Input {name} must be an integer {allowed}; instead received "
                             f"{value!r}.")  # fmt: skip
        return value

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "name": "lighter than the prototype",
                    "objectives": ["min:element_mass_kg", "max:torque_range_nm"],
                    "budget": 2000,
                    "seed": 0,
                }
            ]
        }
    )


#: The ranges of the integer fields (the budget's is checked with the population and the
#: server's limit); check_3d at most 20 here (each is a 3-D evaluation on the server).
_INT_RANGES = {"population": INT_LIMITS["population"], "seed": INT_LIMITS["seed"],
               "check_3d": (0, 20)}  # fmt: skip


class OptimisationSummary(BaseModel):
    """An optimisation's status without its result."""

    id: int
    name: str
    status: JobStatus
    progress: float = Field(ge=0, le=1)
    budget: int
    n_evaluations: int
    n_front: int
    error: JobError | None
    created_at: dt.datetime
    started_at: dt.datetime | None
    finished_at: dt.datetime | None


class OptimisationOut(OptimisationSummary):
    """An optimisation with its inputs and, once done, its result."""

    spec: dict[str, Any] = Field(description="Inputs: base design and optimisation spec.")
    result: dict[str, Any] | None = Field(
        description=(
            "front (row: parameters, metrics, verdicts; objectives; design: the design to "
            "open; check_3d), best (objective -> front index), closest (when nothing "
            "passes), evaluations, generations, first_passing_evaluation, history, warnings, "
            "assumptions."
        )
    )


def optimisation_summary(record: Any) -> dict[str, Any]:
    """The summary fields of a stored optimisation."""
    return {
        "id": record.id,
        "name": record.name,
        "status": record.status,
        "progress": record.progress,
        "budget": record.budget,
        "n_evaluations": record.n_evaluations,
        "n_front": record.n_front,
        "error": record.error,
        "created_at": record.created_at,
        "started_at": record.started_at,
        "finished_at": record.finished_at,
    }
