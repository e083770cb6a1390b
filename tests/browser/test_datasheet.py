"""The datasheet in a real browser: it opens offline with its figures drawn, and the Design
page's Datasheet and BOM (CSV) buttons download them."""

from __future__ import annotations

from pathlib import Path

import pytest
from tests.export.sheets import prototype_sheet

from magsea.core.tables import csv_rows

pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("browser"), pytest.mark.slow]

PHYSICS = "okken2021-prototype-physics"

#: For every Plotly figure: drawn traces in its SVG (paths of scatter lines and fills).
_DRAWN = """() => [...document.querySelectorAll('.figure')].map((el) => ({
    id: el.id,
    plotly: el.classList.contains('js-plotly-plot'),
    svg: el.querySelectorAll('svg.main-svg').length,
    paths: el.querySelectorAll('svg.main-svg g.trace path').length,
}))"""


def _open_offline(browser: object, path: Path) -> tuple[object, object, list[str]]:
    """A page in a context with the network switched off and every request not for the
    file itself refused (and recorded)."""
    context = browser.new_context(offline=True, viewport={"width": 1100, "height": 900})
    refused: list[str] = []
    own = path.resolve().as_uri()

    def route(r: object) -> None:
        if r.request.url == own:
            r.continue_()
        else:
            refused.append(r.request.url)
            r.abort()

    context.route("**/*", route)
    page = context.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.goto(own)
    page.wait_for_selector("html[data-figures-drawn]", timeout=30_000)
    return context, page, refused + errors


def test_the_datasheet_opens_offline_with_its_figures_drawn(browser, ui, tmp_path: Path) -> None:
    _, text = prototype_sheet()
    path = tmp_path / "datasheet.html"
    path.write_text(text, encoding="utf-8")
    context, page, problems = _open_offline(browser, path)
    try:
        assert problems == [], "the sheet requested something or failed"
        figures = page.evaluate(_DRAWN)
        assert [f["id"] for f in figures] == [
            "fig-geometry", "fig-torque", "fig-stiffness", "fig-schedule", "fig-step",
            "fig-tracking",
        ]  # fmt: skip
        for f in figures:
            assert f["plotly"] and f["svg"] >= 1 and f["paths"] >= 2, f
        # the torque figure holds the model and the fit, 401 points each, as Plotly drew them
        counts = page.evaluate(
            "() => document.getElementById('fig-torque')._fullData.map((t) => t._length)"
        )
        assert counts == [401, 401]
        assert page.locator("h1").inner_text() == "Okken (2021) prototype"
        assert ui.serious_violations(page) == []  # axe-core, injected from its local copy
    finally:
        context.close()


def test_design_page_downloads_the_bom_and_the_datasheet(page, server) -> None:
    page.goto(f"/design.html?preset={PHYSICS}")
    page.wait_for_selector("#curve-status:text('401 points')")
    with page.expect_download() as info:
        page.click("#bom-csv")
    assert info.value.suggested_filename == f"{PHYSICS}-bom.csv"
    rows = csv_rows(Path(info.value.path()).read_text(encoding="utf-8"), comments=True)
    assert rows[1][1][:4] == ["magnet", "magnet", rows[1][1][2], "12"]
    page.select_option("#sheet-assumptions", "thesis")
    with page.expect_download(timeout=60_000) as info:
        page.click("#datasheet")
    assert info.value.suggested_filename == f"{PHYSICS}-datasheet-thesis.html"
    text = Path(info.value.path()).read_text(encoding="utf-8")
    assert "<td>assumptions</td><td>set</td><td>thesis</td>" in text
    page.wait_for_selector("#sheet-status:text('Datasheet downloaded')")
    # an edit, not saved: the sheets are of the design as shown (they waited for a save)
    page.fill("input[name=outer_radius]", "61")
    page.wait_for_selector("#sheet-status:text('Edited, not saved')")
    with page.expect_download() as info:
        page.click("#bom-csv")
    assert info.value.suggested_filename == "edited-design-bom.csv"
    rows = csv_rows(Path(info.value.path()).read_text(encoding="utf-8"), comments=True)
    assert "12 x 31 x 12 mm" in rows[1][1][2]  # b = R2 - R1 = 61 - 30 mm
    with page.expect_download(timeout=60_000) as info:
        page.click("#datasheet")
    assert info.value.suggested_filename == "edited-design-datasheet-thesis.html"
    path = Path(info.value.path()).with_suffix(".html")
    path.write_bytes(Path(info.value.path()).read_bytes())
    text = path.read_text(encoding="utf-8")
    assert f"source: edited design, not saved (based on preset {PHYSICS})" in text
    assert "R2 = 61 mm" in text
    context, sheet, problems = _open_offline(page.context.browser, path)
    try:
        assert problems == [] and len(sheet.evaluate(_DRAWN)) == 6
        assert all(f["paths"] >= 2 for f in sheet.evaluate(_DRAWN))
    finally:
        context.close()
