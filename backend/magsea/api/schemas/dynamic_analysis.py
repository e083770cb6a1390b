"""Request schemas of the dynamic bench's analysis and identification endpoints."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from magsea.api.schemas.common import StrictModel


class IdentifyOptions(StrictModel):
    """How the plant is identified from a run (output locked)."""

    spring_degree: int = Field(
        default=5, ge=1, le=9, description="Degree of the spring polynomial tau(delta)."
    )
    odd_spring: bool = Field(default=True, description="Only odd powers (a symmetric element).")
    current: Literal["measured", "commanded"] = Field(
        default="measured", description="The current signal the motor equation is driven by."
    )
    coulomb: bool = Field(default=True, description="Fit the Coulomb friction at the motor.")


class AnalysisIn(IdentifyOptions):
    """Analyse a stored run: frequency response or step metrics, the simulator's
    prediction of the same experiment, and the identification."""

    settle_s: float = Field(
        default=0.0, ge=0.0, le=600.0, description="Leading time left out of the FRF."
    )
    segment_samples: int | None = Field(
        default=None, ge=16, le=2**22, description="Welch segment (default: from the signal)."
    )
    predict: bool = Field(default=True, description="Simulate the same experiment.")


class IdentifyIn(IdentifyOptions):
    """Identify the plant from a stored run; with a ``name`` it is saved as a plant
    parameter set (``/api/plant-parameter-sets``)."""

    name: str | None = Field(default=None, min_length=1, max_length=200)
    notes: str = Field(default="", max_length=10_000)
