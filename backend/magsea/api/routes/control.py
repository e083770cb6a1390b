"""/api/control: LQR design and gain schedules (pure computations)."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter
from fastapi.responses import JSONResponse, Response

from magsea.api.responses import attachment
from magsea.api.schemas.common import errors
from magsea.api.schemas.control import FirmwareIn, LqrIn, LqrOut, ScheduleIn, ScheduleOut
from magsea.api.services.control import firmware_export, lqr_design, schedule_design

router = APIRouter(tags=["control"])


@router.post(
    "/control/lqr",
    summary="LQR gains and closed-loop analysis at one stiffness",
    response_model=LqrOut,
    responses=errors(422),
)
def control_lqr(body: LqrIn) -> dict[str, Any]:
    """Design an LQR torque controller for the linear plant at a stiffness."""
    return lqr_design(body)


@router.post(
    "/control/schedule",
    summary="Gain schedule: LQR gains over a stiffness range and the N2(k) fraction fit",
    response_model=ScheduleOut,
    responses=errors(422),
)
def control_schedule(body: ScheduleIn) -> dict[str, Any]:
    """Compute LQR gains over a stiffness grid, the fraction fit and its stability."""
    return schedule_design(body)


@router.post(
    "/control/firmware",
    summary="The controller of a design as firmware: C99 sources (float, fixed point) and JSON",
    responses={
        200: {
            "content": {"application/zip": {}, "application/json": {}},
            "description": "zip of magsea_controller.h/.c, the fixed-point pair and the JSON; "
            "or the JSON form (format=json)",
        }
    }
    | errors(404, 422),
)
def control_firmware(body: FirmwareIn) -> Response:
    """Export the discrete controller the simulator runs for a design."""
    ex, data = firmware_export(body)
    name = f"magsea-controller-{ex.info.get('design', 'design')}"
    if data is None:
        return JSONResponse(ex.to_dict(), headers=attachment(f"{name}.json"))
    return Response(data, media_type="application/zip", headers=attachment(f"{name}.zip"))
