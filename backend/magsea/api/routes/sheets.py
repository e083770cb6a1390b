"""Bills of materials and datasheets: of a stored design and of a preset."""

from __future__ import annotations

from typing import Any, Literal

from fastapi import APIRouter, Path, Query, Response

from magsea.api.deps import ContextDep
from magsea.api.responses import attachment
from magsea.api.schemas.common import Id, errors
from magsea.api.schemas.designs import DraftSheetIn
from magsea.api.services.sheets import (
    SheetSource,
    bom_of,
    datasheet_html,
    datasheet_pdf,
    draft_source,
    preset_source,
    stored_source,
)
from magsea.db.session import session_scope

router = APIRouter(tags=["designs"])

Assumptions = Query(
    default="hardware",
    description="Plant and controller of the simulated step and tracking: hardware (hub "
    "inertia, drivetrain limits, stop, 10 kHz discrete LQR) or thesis (Okken (2021) as printed).",
)
PresetName = Path(max_length=100, description="Built-in design, e.g. okken2021-prototype-physics.")
_CSV = {200: {"content": {"text/csv": {}}, "description": "CSV"}}
_HTML = {200: {"content": {"text/html": {}}, "description": "Self-contained HTML"}}
_PDF = {200: {"content": {"application/pdf": {}}, "description": "PDF"}}


def _csv(source: SheetSource) -> Response:
    return Response(
        bom_of(source).to_csv(), media_type="text/csv", headers=attachment(f"{source.stem}-bom.csv")
    )


def _html(source: SheetSource, assumptions: str) -> Response:
    return Response(
        datasheet_html(source, assumptions), media_type="text/html",
        headers=attachment(f"{source.stem}-datasheet-{assumptions}.html"),
    )  # fmt: skip


def _pdf(source: SheetSource, assumptions: str) -> Response:
    return Response(
        datasheet_pdf(source, assumptions), media_type="application/pdf",
        headers=attachment(f"{source.stem}-datasheet-{assumptions}.pdf"),
    )  # fmt: skip


@router.get("/designs/{design_id}/bom.json", summary="Bill of materials of a stored design",
            responses=errors(404, 422))  # fmt: skip
def design_bom_json(design_id: Id, context: ContextDep) -> dict[str, Any]:
    """Magnets (with the pole of every pocket), printed hubs and fasteners, with assumptions."""
    return bom_of(_stored(context, design_id)).to_dict()


@router.get("/designs/{design_id}/bom.csv", summary="Bill of materials of a stored design (CSV)",
            response_class=Response, responses=_CSV | errors(404, 422))  # fmt: skip
def design_bom_csv(design_id: Id, context: ContextDep) -> Response:
    """The bill of materials as CSV; the assumptions follow as ``#`` lines."""
    return _csv(_stored(context, design_id))


@router.get("/designs/{design_id}/datasheet.html", summary="Datasheet of a stored design (HTML)",
            response_class=Response, responses=_HTML | errors(404, 422))  # fmt: skip
def design_datasheet_html(
    design_id: Id, context: ContextDep, assumptions: Literal["hardware", "thesis"] = Assumptions
) -> Response:
    """One self-contained HTML datasheet (takes a few seconds: it simulates)."""
    return _html(_stored(context, design_id), assumptions)


@router.get("/designs/{design_id}/datasheet.pdf", summary="Datasheet of a stored design (PDF)",
            response_class=Response, responses=_PDF | errors(404, 422, 503))  # fmt: skip
def design_datasheet_pdf(
    design_id: Id, context: ContextDep, assumptions: Literal["hardware", "thesis"] = Assumptions
) -> Response:
    """The datasheet printed by headless Chromium (503 when Chromium is not installed)."""
    return _pdf(_stored(context, design_id), assumptions)


@router.post("/designs/draft/bom.csv", summary="Bill of materials of an edited, unsaved design",
             response_class=Response, responses=_CSV | errors(404, 422))  # fmt: skip
def draft_bom_csv(body: DraftSheetIn, context: ContextDep) -> Response:
    """The bill of materials of the design as sent (a preset or stored curve and edits)."""
    return _csv(_draft(context, body))


@router.post("/designs/draft/datasheet.html", summary="Datasheet of an edited, unsaved design",
             response_class=Response, responses=_HTML | errors(404, 422))  # fmt: skip
def draft_datasheet_html(
    body: DraftSheetIn, context: ContextDep,
    assumptions: Literal["hardware", "thesis"] = Assumptions,
) -> Response:  # fmt: skip
    """The datasheet of the design as sent; it says it is edited and not saved."""
    return _html(_draft(context, body), assumptions)


@router.post("/designs/draft/datasheet.pdf", summary="Datasheet of an edited design (PDF)",
             response_class=Response, responses=_PDF | errors(404, 422, 503))  # fmt: skip
def draft_datasheet_pdf(
    body: DraftSheetIn, context: ContextDep,
    assumptions: Literal["hardware", "thesis"] = Assumptions,
) -> Response:  # fmt: skip
    """The datasheet of the design as sent, printed by headless Chromium."""
    return _pdf(_draft(context, body), assumptions)


def _draft(context: Any, body: DraftSheetIn) -> SheetSource:
    with session_scope(context.session_factory) as db:
        return draft_source(db, body)


def _stored(context: Any, design_id: int) -> SheetSource:
    # the session ends before the sheet is computed: no transaction spans the simulation
    with session_scope(context.session_factory) as db:
        return stored_source(db, design_id)


def _preset(context: Any, preset: str) -> SheetSource:
    with session_scope(context.session_factory) as db:
        return preset_source(db, preset)


@router.get("/element/presets/{preset}/bom.json", summary="Bill of materials of a preset",
            responses=errors(404))  # fmt: skip
def preset_bom_json(preset: str = PresetName) -> dict[str, Any]:
    """Magnets (with the pole of every pocket), printed hubs and fasteners, with assumptions."""
    return bom_of(preset_source(None, preset)).to_dict()


@router.get("/element/presets/{preset}/bom.csv", summary="Bill of materials of a preset (CSV)",
            response_class=Response, responses=_CSV | errors(404))  # fmt: skip
def preset_bom_csv(preset: str = PresetName) -> Response:
    """The bill of materials as CSV; the assumptions follow as ``#`` lines."""
    return _csv(preset_source(None, preset))


@router.get("/element/presets/{preset}/datasheet.html", summary="Datasheet of a preset (HTML)",
            response_class=Response, responses=_HTML | errors(404, 422))  # fmt: skip
def preset_datasheet_html(
    context: ContextDep, preset: str = PresetName,
    assumptions: Literal["hardware", "thesis"] = Assumptions,
) -> Response:  # fmt: skip
    """One self-contained HTML datasheet (takes a few seconds: it simulates)."""
    return _html(_preset(context, preset), assumptions)


@router.get("/element/presets/{preset}/datasheet.pdf", summary="Datasheet of a preset (PDF)",
            response_class=Response, responses=_PDF | errors(404, 422, 503))  # fmt: skip
def preset_datasheet_pdf(
    context: ContextDep, preset: str = PresetName,
    assumptions: Literal["hardware", "thesis"] = Assumptions,
) -> Response:  # fmt: skip
    """The datasheet printed by headless Chromium (503 when Chromium is not installed)."""
    return _pdf(_preset(context, preset), assumptions)
