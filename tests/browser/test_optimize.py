"""Optimise page in a real browser: progress over the websocket to 100 %, the front as a
scatter and a table, one click to the Design page, which evaluates the same design."""

from __future__ import annotations

import pytest

pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("browser")]


def test_optimise_progress_front_and_open_in_design(page, ui, server) -> None:
    page.goto("/optimize.html")
    page.wait_for_selector('[data-range="n_arms"][data-part="low"]')
    # catalogue mode: the four ranged variables, shown in the page's units
    assert page.input_value('[data-range="free_travel_rad"][data-part="high"]') == "20.0535"
    assert page.input_value('[data-range="inner_radius_m"][data-part="low"]') == "10"
    page.fill("#budget", "600")
    page.fill("#seed", "1")
    page.fill("#check-3d", "1")
    page.click("#start")
    page.wait_for_selector("#progress-text:text('done: 100 %')", timeout=120_000)
    assert page.locator("#progress").get_attribute("value") == "100"
    page.wait_for_selector("#result-summary:text('600 evaluations')")
    opt_id = int(page.inner_text("#result-summary").split("#")[1].split(":")[0])
    stored = server.api("GET", f"/api/optimisations/{opt_id}")
    front = stored["result"]["front"]
    assert stored["status"] == "done" and front
    assert stored["result"]["spec"]["seed"] == 1
    # the front as a scatter (every front design) and a table (one row each)
    ui.wait_traces(page, "front-plot")
    assert ui.plot_points(page, "front-plot") == [len(front)]
    assert page.locator("#front-table tbody tr").count() == len(front)
    first = page.locator("#front-table tbody tr").first
    assert first.locator("td").nth(8).inner_text() != ""
    assert first.locator("td").nth(10).inner_text() == (
        "passes" if front[0]["check_3d"]["passed"] else "fails"
    )
    ui.wait_traces(page, "history-plot")
    ui.screenshot(page, "optimize-1280")
    # "Open in Design" opens the lightest front design on the Design page
    with page.expect_navigation():
        first.locator("a.open-design").click()
    assert f"/design.html?optimisation={opt_id}&design=0" in page.url
    page.wait_for_selector("#curve-status:text('401 points')")
    row = front[0]["row"]
    assert page.input_value("input[name=n_arms]") == str(row["n_arms"])
    cell = page.locator('#requirements-table tr[data-requirement="torque_range_nm"] td').nth(1)
    assert float(cell.inner_text()) == pytest.approx(row["torque_range_nm"], rel=0.01)
    # the design the optimiser found passes every requirement on the Design page too
    assert page.locator("#requirements-table tbody tr.fail").count() == 0
