"""Bills of materials and datasheets of stored designs and presets (the work behind the
``bom`` and ``datasheet`` routes).

A datasheet simulates a step and a tracking sweep (a few seconds): the routes are plain
``def`` functions, which FastAPI runs in its thread pool, off the event loop; the
integrator releases the GIL (numba ``nogil``). At most :data:`MAX_CONCURRENT_SHEETS`
sheets are built at once, so a burst of requests queues instead of starving the jobs.
"""

from __future__ import annotations

import json
import tempfile
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sqlalchemy.orm import Session

from magsea.api.schemas.designs import DraftSheetIn
from magsea.api.services.designs import build_design, requirement_set
from magsea.api.services.verify import VERIFY_KIND
from magsea.core.element import ElementDesign
from magsea.core.encoding import plain
from magsea.core.presets import get_preset
from magsea.core.requirements import THESIS_TABLE_2_2, RequirementSet
from magsea.db import repo
from magsea.errors import MissingExtraError
from magsea.export.bom import BillOfMaterials, build_bom
from magsea.export.datasheet import (
    DatasheetOptions,
    chromium_path,
    datasheet_data,
    print_pdf,
    render_html,
)

#: Datasheets built at the same time (each simulates for a few seconds on one core).
MAX_CONCURRENT_SHEETS = 2
_SHEETS = threading.BoundedSemaphore(MAX_CONCURRENT_SHEETS)


@dataclass(frozen=True)
class SheetSource:
    """A design to document: itself, its name, where it came from and what it must meet."""

    design: ElementDesign
    name: str
    stem: str
    preset: str | None
    source: str
    requirements: RequirementSet
    verification: dict[str, Any] | None = None


def _same_design(a: dict[str, Any], b: dict[str, Any]) -> bool:
    return json.dumps(plain(a), sort_keys=True) == json.dumps(plain(b), sort_keys=True)


def stored_verification(db: Session, design: ElementDesign) -> dict[str, Any] | None:
    """The newest finished 3-D check of exactly this design, or None."""
    wanted = design.to_dict()
    for run in repo.list_simulation_runs(db, kind=VERIFY_KIND):
        result = run.result or {}
        if run.status == "done" and result.get("design") and _same_design(result["design"], wanted):
            return {k: v for k, v in result.items() if k != "design"}
    return None


def stored_source(db: Session, design_id: int) -> SheetSource:
    """A stored design with its requirement set and its 3-D check, if one was run."""
    record = repo.get_design(db, design_id=design_id)
    design = ElementDesign.from_dict(record.design)
    reqs = THESIS_TABLE_2_2
    if record.requirement_set is not None:
        reqs = RequirementSet.from_dict(record.requirement_set.requirements)
    return SheetSource(
        design=design, name=record.name, stem=f"design-{record.id}", preset=None,
        source=f"stored design #{record.id}", requirements=reqs,
        verification=stored_verification(db, design),
    )  # fmt: skip


def preset_source(db: Session | None, preset: str) -> SheetSource:
    """A built-in design (its 3-D check too, when one of it is stored)."""
    design = get_preset(preset)
    return SheetSource(
        design=design, name=preset, stem=preset, preset=preset, source=f"preset {preset}",
        requirements=THESIS_TABLE_2_2,
        verification=None if db is None else stored_verification(db, design),
    )  # fmt: skip


def draft_source(db: Session, body: DraftSheetIn) -> SheetSource:
    """A design as edited on the Design page and not saved: the sheet says so, with what
    the edit started from; its Inputs section lists the parameters as edited."""
    design = build_design(db if body.magnet_id is not None else None, body)
    reqs = requirement_set(db, body.requirement_set_id, None)
    based = body.based_on or (f"preset {body.preset}" if body.preset else "inline fields")
    return SheetSource(
        design=design, name=body.name, stem="edited-design", preset=None,
        source=f"edited design, not saved (based on {based}); parameters as listed under "
        "Inputs", requirements=reqs, verification=stored_verification(db, design),
    )  # fmt: skip


def bom_of(source: SheetSource) -> BillOfMaterials:
    """The bill of materials of a design (default shaft interface and spare policy)."""
    return build_bom(source.design)


def datasheet_html(source: SheetSource, assumptions: str) -> str:
    """The datasheet of a design as one self-contained HTML page."""
    with _SHEETS:
        data = datasheet_data(
            source.design, name=source.name, preset=source.preset,
            options=DatasheetOptions(assumptions=assumptions), requirements=source.requirements,
            verification=source.verification, source=source.source,
        )  # fmt: skip
        return render_html(data)


#: What the PDF routes answer (503) when no Chromium is installed.
PDF_MISSING = (
    "No PDF: headless Chromium is not installed on the server (install chromium or set "
    "MAGSEA_CHROMIUM); the HTML datasheet is complete without it."
)


def pdf_available() -> bool:
    """Whether a headless Chromium is there to print PDFs."""
    return chromium_path() is not None


def datasheet_pdf(source: SheetSource, assumptions: str) -> bytes:
    """The datasheet printed to PDF by headless Chromium.

    Raises :class:`~magsea.errors.MissingExtraError` (a 503 naming Chromium) before any
    work when no Chromium is installed.
    """
    if not pdf_available():
        raise MissingExtraError(PDF_MISSING, field="pdf", value="chromium")
    text = datasheet_html(source, assumptions)
    with tempfile.TemporaryDirectory(prefix="magsea-sheet-") as tmp:
        html_path = Path(tmp) / "datasheet.html"
        html_path.write_text(text, encoding="utf-8")
        with _SHEETS:
            return print_pdf(html_path, Path(tmp) / "datasheet.pdf").read_bytes()
