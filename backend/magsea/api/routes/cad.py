"""/api/cad: STEP, STL and DXF of a design's two hubs, and a mesh for the 3-D preview."""

from __future__ import annotations

from fastapi import APIRouter, Response

from magsea.api.deps import ContextDep
from magsea.api.responses import attachment
from magsea.api.schemas.cad import CadIn, CadPreviewIn, CadPreviewOut
from magsea.api.schemas.common import FastJSONResponse, errors
from magsea.api.services import cad as service
from magsea.db.session import session_scope

router = APIRouter(tags=["cad"])

_MISSING = {503: {"description": "The CAD extra magsea[cad] is not installed"}}


@router.post(
    "/cad",
    summary="STEP, STL and DXF of the two hubs of a design, with the checks, as a zip",
    response_class=Response,
    responses={200: {"content": {"application/zip": {}}, "description": "The zip"}}
    | errors(404, 422)
    | _MISSING,
)
def cad_files(body: CadIn, context: ContextDep) -> Response:
    """hub_motor.step, hub_output.step, the same as .stl, profile.dxf and checks.json."""
    if body.magnet_id is None:
        model = service.cad_model(None, body, body.geometry)
    else:
        with session_scope(context.session_factory) as db:
            model = service.cad_model(db, body, body.geometry)
    data = service.cad_zip(model, body.checks)
    return Response(data, media_type="application/zip", headers=attachment("magsea-cad.zip"))


@router.post(
    "/cad/preview",
    summary="Triangle meshes of both hubs and the magnets in their pockets",
    response_model=None,
    response_class=FastJSONResponse,
    responses={200: {"model": CadPreviewOut, "description": "The meshes"}}
    | errors(404, 422)
    | _MISSING,
)
def cad_preview(body: CadPreviewIn, context: ContextDep) -> FastJSONResponse:
    """Meshes (m) of hub_motor, hub_output and every magnet at rest, with volumes and masses."""
    if body.magnet_id is None:
        model = service.cad_model(None, body, body.geometry)
    else:
        with session_scope(context.session_factory) as db:
            model = service.cad_model(db, body, body.geometry)
    return FastJSONResponse(service.preview(model, body.tolerance_m))
