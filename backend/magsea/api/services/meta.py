"""The constants the pages need, gathered from where each is defined."""

from __future__ import annotations

from magsea import __version__
from magsea.api.schemas.meta import (
    Calibration,
    ComputeEngine,
    Datasheet,
    Extras,
    Labelled,
    Limits,
    Meta,
    Study,
)
from magsea.api.services.sheets import PDF_MISSING, pdf_available
from magsea.bench.calibration import MIN_SPAN_COUNTS, STANDARD_GRAVITY_M_PER_S2
from magsea.bench.capture import CAPTURE_MODES, WINDOW_RANGE_S
from magsea.compute.engines import Compute
from magsea.config import Settings
from magsea.core.paper import PaperConfig
from magsea.db.models import FINAL_STATUSES, JOB_STATUSES
from magsea.export.cad import CAD_MISSING_MESSAGE, cad_available


def study_labels(low_k: float, high_k: float) -> tuple[list[Labelled], list[Labelled]]:
    """The study's plant and controller codes (as in its tables) with their labels."""
    plants = [Labelled(id=f"linear:{k:g}", label=f"linear k={k:g} Nm/rad") for k in (low_k, high_k)]
    plants.append(Labelled(id="nonlinear", label="non-linear"))
    controllers = [Labelled(id=f"lqr:{k:g}", label=f"LQR k={k:g} Nm/rad") for k in (low_k, high_k)]
    controllers.append(
        Labelled(id="scheduled", label=f"gain-scheduled LQR ({low_k:g}..{high_k:g} Nm/rad)")
    )
    return plants, controllers


def meta(settings: Settings, compute: Compute) -> Meta:
    """The /api/meta document for ``settings`` and the engine."""
    cfg = PaperConfig()
    plants, controllers = study_labels(cfg.low_k_nm_per_rad, cfg.high_k_nm_per_rad)
    return Meta(
        version=__version__,
        limits=Limits(
            max_simulation_steps=settings.max_simulation_steps,
            simulation_background_steps=settings.simulation_background_steps,
            max_sweep_designs=settings.max_sweep_designs,
            max_request_bytes=settings.max_request_bytes,
            max_upload_bytes=settings.max_upload_bytes,
            page_size_max=settings.page_size_max,
        ),
        job_statuses=list(JOB_STATUSES),
        final_job_statuses=list(FINAL_STATUSES),
        study=Study(
            low_k_nm_per_rad=cfg.low_k_nm_per_rad,
            high_k_nm_per_rad=cfg.high_k_nm_per_rad,
            plants=plants,
            controllers=controllers,
            runs_per_case=len(plants) * len(controllers),
        ),
        calibration=Calibration(
            min_span_counts=MIN_SPAN_COUNTS,
            gravity_m_per_s2=STANDARD_GRAVITY_M_PER_S2,
            capture_modes=list(CAPTURE_MODES),
            capture_window_range_s=WINDOW_RANGE_S,
        ),
        compute=ComputeEngine(**compute.describe()),
        extras=Extras(
            cad=cad_available(), cad_message=None if cad_available() else CAD_MISSING_MESSAGE
        ),
        datasheet=Datasheet(
            pdf=pdf_available(), pdf_message=None if pdf_available() else PDF_MISSING
        ),
    )
