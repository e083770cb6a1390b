"""Magnets page in a real browser: datasets, CSV upload with row errors, Magpylib."""

from __future__ import annotations

import pytest

pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("browser")]

GOOD_CSV = "gap_mm,force_n\n0,120\n1,95\n2,76\n4,50\n8,22\n"
BAD_CSV = "gap_mm,force_n\n0,120\n1,95\n2,-76\n4,50\n8,22\n"


def test_datasets_upload_with_row_errors_and_physics(page, ui, server, console) -> None:
    console.allow(r"status of 422")
    page.goto("/magnets.html")
    page.wait_for_selector("#datasets-table tbody tr")
    assert page.locator("#datasets-table tbody tr").count() >= 2
    ui.wait_traces(page, "force-plot")
    # the K&J table and the curve the model evaluates through it, sampled by the server
    assert ui.plot_points(page, "force-plot") == [17, 121]
    # A CSV whose third data row has a negative force: the preview marks that row.
    page.fill("input[name=name]", "bench pair")
    page.fill("#csv-text", BAD_CSV)
    assert page.locator("#preview-table tbody tr").count() == 5
    page.click("#upload")
    bad_row = page.locator("#preview-table tbody tr.row-error")
    bad_row.wait_for()
    assert bad_row.get_attribute("data-row") == "3"
    assert "Row 3 force must be at least 0" in bad_row.inner_text()
    assert "Row 3" in page.locator("#csv-text ~ .field-error").inner_text()
    assert all(d["name"] != "bench pair" for d in server.api("GET", "/api/magnets"))
    # Fixed, it is stored and plotted.
    page.fill("#csv-text", GOOD_CSV)
    page.click("#upload")
    page.wait_for_selector("#upload-status:text('Stored dataset')")
    stored = [d for d in server.api("GET", "/api/magnets") if d["name"] == "bench pair"]
    assert len(stored) == 1
    assert stored[0]["forces_n"] == [120, 95, 76, 50, 22]
    assert page.locator(f'#datasets-table tr[data-id="{stored[0]["id"]}"]').count() == 1
    assert page.locator("#preview-table tbody tr.row-error").count() == 0
    ui.wait_traces(page, "force-plot")
    assert 5 in ui.plot_points(page, "force-plot")
    # The Magpylib calculator for two 30x12x12 mm N52 blocks, 26 gaps.
    page.click("#compute")
    page.wait_for_selector("#physics-status:text('done')")
    contact = float(page.locator("#physics-readouts .readout .value").first.inner_text())
    assert 150 < contact < 260  # SPEC: about 204 N at contact
    names = ui.trace_names(page, "force-plot")
    magpylib = [i for i, n in enumerate(names) if n.startswith("Magpylib")]
    assert len(magpylib) == 1
    assert ui.plot_points(page, "force-plot")[magpylib[0]] == 26
    ui.screenshot(page, "magnets-1280")
