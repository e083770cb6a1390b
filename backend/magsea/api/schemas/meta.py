"""Schemas of GET /api/meta: the constants the pages need, stated once on the server."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, Field


class Labelled(BaseModel):
    """A code the API uses (e.g. ``lqr:30``) and the words a page shows for it."""

    id: str
    label: str


class Limits(BaseModel):
    """Request limits the server enforces (from Settings, i.e. ``MAGSEA_*``)."""

    max_simulation_steps: int = Field(description="Integrator steps of one run at the most.")
    simulation_background_steps: int = Field(description="Runs longer than this become jobs.")
    max_sweep_designs: int = Field(description="Designs of one sweep at the most.")
    max_request_bytes: int
    max_upload_bytes: int
    page_size_max: int


class Study(BaseModel):
    """The thesis' simulation study (POST /api/paper) with its default stiffnesses."""

    low_k_nm_per_rad: float
    high_k_nm_per_rad: float
    plants: list[Labelled]
    controllers: list[Labelled]
    runs_per_case: int = Field(description="Plants x controllers simulated per case.")


class Calibration(BaseModel):
    """Bench calibration rules."""

    min_span_counts: float = Field(
        description="A calibration run must move the reading by at least this many counts."
    )
    gravity_m_per_s2: float = Field(description="Standard gravity for reference masses.")
    capture_modes: list[str]
    capture_window_range_s: tuple[float, float]


class ComputeEngine(BaseModel):
    """Where sweeps and optimisations run (MAGSEA_ENGINE, MAGSEA_DASK_SCHEDULER,
    MAGSEA_DASK_WORKERS)."""

    engine: Literal["local", "dask"]
    cluster: Literal["embedded", "external"] | None = Field(
        description="dask: embedded (a LocalCluster started by the server) or external."
    )
    workers: int | None = Field(
        description="Worker processes (local: cores; dask: the cluster's, once started)."
    )
    scheduler: str | None = Field(description="dask, external: the scheduler's address.")


class Extras(BaseModel):
    """Optional parts of magsea (pip extras) and whether this server has them."""

    cad: bool = Field(description="magsea[cad] (build123d): /api/cad and the 3-D preview.")
    cad_message: str | None = Field(description="Why CAD is unavailable, when it is not.")


class Datasheet(BaseModel):
    """What the datasheet routes can give on this server."""

    pdf: bool = Field(description="Headless Chromium is installed: the datasheets' PDF.")
    pdf_message: str | None = Field(description="Why there is no PDF, when there is none.")


class Meta(BaseModel):
    """What the pages read instead of keeping their own copies."""

    version: str
    limits: Limits
    job_statuses: list[str]
    final_job_statuses: list[str]
    study: Study
    calibration: Calibration
    compute: ComputeEngine
    extras: Extras
    datasheet: Datasheet
