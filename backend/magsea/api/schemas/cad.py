"""Schemas of the CAD export of a design's hubs (/api/cad)."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from magsea.api.schemas.common import StrictModel
from magsea.api.schemas.element import DesignSource


class HubGeometryIn(StrictModel):
    """Clearances and shaft interfaces of the printed hubs (``HubGeometry``); each may be
    left out to keep its default."""

    pocket_clearance_m: float | None = Field(
        default=None, ge=0, le=0.002, description="Magnet to pocket wall, per side (0.1 mm)."
    )
    running_clearance_m: float | None = Field(
        default=None, gt=0, le=0.005, description="Radial gap between the hubs (0.3 mm)."
    )
    axial_clearance_m: float | None = Field(
        default=None, gt=0, le=0.005, description="Axial gap between the hubs (0.3 mm)."
    )
    pocket_wall_m: float | None = Field(
        default=None, gt=0, le=0.02, description="Wall beyond the magnets' ends (1 mm)."
    )
    motor_interface: Literal["bore_key", "flange"] | None = None
    output_interface: Literal["bore_key", "flange"] | None = None
    bore_diameter_m: float | None = Field(default=None, gt=0, le=0.5)
    key_width_m: float | None = Field(default=None, ge=0, le=0.5)
    key_depth_m: float | None = Field(default=None, ge=0, le=0.5)
    flange_hole_count: int | None = Field(default=None, ge=2, le=24)
    flange_hole_diameter_m: float | None = Field(default=None, gt=0, le=0.5)
    flange_circle_radius_m: float | None = Field(default=None, gt=0, le=0.5)
    pilot_diameter_m: float | None = Field(default=None, ge=0, le=0.5)
    min_wall_m: float | None = Field(
        default=None, gt=0, le=0.01,
        description="Thinnest wall, hole or key the printer makes (0.4 mm); thinner is refused.",
    )  # fmt: skip


class CadIn(DesignSource):
    """Build the two hubs of a design; the zip holds STEP, STL, DXF and the checks."""

    geometry: HubGeometryIn | None = Field(default=None, description="Hub geometry overrides.")
    checks: bool = Field(default=True, description="Run the checks and add checks.json.")

    model_config = ConfigDict(json_schema_extra={"examples": [{"preset": "okken2021-prototype"}]})


class CadPreviewIn(DesignSource):
    """Triangle meshes of both hubs and the magnets, for the 3-D preview."""

    geometry: HubGeometryIn | None = Field(default=None, description="Hub geometry overrides.")
    tolerance_m: float = Field(
        default=2e-4, ge=2e-5, le=2e-3, description="Largest distance of the mesh from the surface."
    )

    model_config = ConfigDict(json_schema_extra={"examples": [{"preset": "okken2021-prototype"}]})


class HubMesh(BaseModel):
    """One printed hub as triangles (indices into ``vertices_m``)."""

    name: str = Field(description="hub_motor or hub_output.")
    hub: Literal["inner", "outer"]
    vertices_m: list[list[float]]
    faces: list[list[int]]


class MagnetMesh(BaseModel):
    """One magnet in its pocket, at rest."""

    hub: Literal["inner", "outer"]
    arm: int
    edge: int = Field(description="Box: +1 on the wedge's ccw edge, -1 cw; arc: 0.")
    polarity: int = Field(description="+1 magnetised counter-clockwise, -1 clockwise.")
    vertices_m: list[list[float]]
    faces: list[list[int]]


class CadPreviewOut(BaseModel):
    """Meshes, each part's volume and mass, and the geometry used."""

    hubs: list[HubMesh]
    magnets: list[MagnetMesh]
    free_travel_rad: float
    parts: dict[str, dict[str, float]] = Field(
        description="hub_motor, hub_output: volume_m3, mass_kg, geometry_volume_m3; magnets: "
        "volume_m3, mass_kg, count."
    )
    geometry: dict[str, Any]
