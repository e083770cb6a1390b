"""POST /api/element/curve and GET /api/element/presets."""

from __future__ import annotations

from fastapi import APIRouter, Body
from pydantic import BaseModel

from magsea.api.deps import SessionDep
from magsea.api.evaluate import evaluate_request
from magsea.api.schemas.common import errors
from magsea.api.schemas.element import PRESET_EXAMPLE, ElementCurveIn, ElementCurveOut
from magsea.core.presets import PRESET_DESCRIPTIONS, get_preset

router = APIRouter(tags=["element"])


@router.post(
    "/element/curve",
    summary="Evaluate a design: torque/stiffness curve, metrics, fit, requirement verdicts",
    response_model=ElementCurveOut,
    responses=errors(404, 422),
)
def element_curve_route(
    session: SessionDep,
    body: ElementCurveIn = Body(openapi_examples={"preset": {"value": PRESET_EXAMPLE}}),
) -> dict[str, object]:
    """Evaluate an inline design, or a preset with optional overrides."""
    return evaluate_request(session, body)


class Preset(BaseModel):
    """A built-in design."""

    name: str
    description: str
    design: dict[str, object]


@router.get("/element/presets", summary="List the built-in designs")
def list_presets() -> list[Preset]:
    """List the built-in designs with their parameters."""
    return [
        Preset(name=name, description=text, design=get_preset(name).to_dict())
        for name, text in PRESET_DESCRIPTIONS.items()
    ]
