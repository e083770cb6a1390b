"""Schemas of /api/designs and /api/requirement-sets."""

from __future__ import annotations

import datetime as dt
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from magsea.api.schemas.common import MAX_ID, StrictModel
from magsea.api.schemas.element import DesignSource, RequirementIn


class DesignCreate(DesignSource):
    """A design to store: a name, notes, the design and its references."""

    name: str = Field(min_length=1, max_length=200)
    notes: str = Field(default="", max_length=10000)
    requirement_set_id: int | None = Field(
        default=None, ge=1, le=MAX_ID, description="Requirement set to use."
    )

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "name": "prototype, R2 65 mm",
                    "preset": "okken2021-prototype",
                    "design": {"outer_radius_m": 0.065},
                    "notes": "Larger outer radius.",
                }
            ]
        }
    )


class DesignOut(BaseModel):
    """A stored design."""

    id: int
    name: str
    notes: str
    design: dict[str, Any] = Field(description="ElementDesign.to_dict(), force curve included.")
    magnet_dataset_id: int | None = Field(description="The force curve's dataset, if stored.")
    requirement_set_id: int | None
    created_at: dt.datetime
    updated_at: dt.datetime


class RequirementSetCreate(StrictModel):
    """A named requirement set."""

    name: str = Field(min_length=1, max_length=200)
    notes: str = Field(default="", max_length=10000)
    requirements: list[RequirementIn] = Field(min_length=1, max_length=50)

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "name": "compact",
                    "requirements": [
                        {"metric": "torque_range_nm", "label": "Torque range", "minimum": 8},
                        {"metric": "outer_diameter_m", "label": "Diameter", "maximum": 0.1},
                    ],
                }
            ]
        }
    )


class RequirementOut(BaseModel):
    """A bound on one metric, with its unit."""

    metric: str
    label: str
    minimum: float | None
    maximum: float | None
    unit: str


class RequirementSetOut(BaseModel):
    """A stored requirement set."""

    id: int
    name: str
    notes: str
    builtin: bool
    requirements: list[RequirementOut]
    created_at: dt.datetime
    updated_at: dt.datetime


def design_out(record: Any) -> DesignOut:
    """Response of a stored design."""
    return DesignOut(
        id=record.id,
        name=record.name,
        notes=record.notes,
        design=record.design,
        magnet_dataset_id=record.magnet_dataset_id,
        requirement_set_id=record.requirement_set_id,
        created_at=record.created_at,
        updated_at=record.updated_at,
    )


def requirement_set_out(record: Any) -> RequirementSetOut:
    """Response of a stored requirement set."""
    return RequirementSetOut(
        id=record.id,
        name=record.name,
        notes=record.notes,
        builtin=record.builtin,
        requirements=record.requirements["requirements"],
        created_at=record.created_at,
        updated_at=record.updated_at,
    )


class DraftSheetIn(DesignSource):
    """A design as edited and not saved, for its datasheet or bill of materials."""

    name: str = Field(default="edited design", min_length=1, max_length=200)
    based_on: str | None = Field(
        default=None, max_length=200,
        description="What the edit started from, in words (e.g. 'stored design #3'); the "
        "sheet states it beside 'edited, not saved'.",
    )  # fmt: skip
    requirement_set_id: int | None = Field(
        default=None, ge=1, le=MAX_ID, description="Requirement set (default Table 2.2)."
    )

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {"preset": "okken2021-prototype-physics", "design": {"outer_radius_m": 0.061}}
            ]
        }
    )
