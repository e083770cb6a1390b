"""Sweeps page in a real browser: progress to 100 %, result plots, open a design, cancel."""

from __future__ import annotations

import pytest

pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("browser")]


def _set_range(page, axis: str, start: str, stop: str, num: str) -> None:
    for part, value in (("start", start), ("stop", stop), ("num", num)):
        page.fill(f'[data-range="{axis}"][data-part="{part}"]', value)


def _click_point(page, plot_id: str, curve: int, index: int) -> None:
    """A real mouse click on one marker of a Plotly scatter."""
    box = page.locator(f"#{plot_id}").bounding_box()
    x, y = page.evaluate(
        """([id, c, i]) => {
            const gd = document.getElementById(id);
            const xa = gd._fullLayout.xaxis, ya = gd._fullLayout.yaxis, t = gd.data[c];
            return [xa._offset + xa.l2p(t.x[i]), ya._offset + ya.l2p(t.y[i])];
        }""",
        [plot_id, curve, index],
    )
    page.mouse.move(box["x"] + x, box["y"] + y)
    page.mouse.click(box["x"] + x, box["y"] + y)


def test_sweep_progress_results_and_open_design(page, ui, server) -> None:
    page.goto("/sweeps.html")
    page.fill("input[name=n_arms]", "2, 3, 4")
    _set_range(page, "free_travel_rad", "6", "14", "5")
    _set_range(page, "outer_radius_m", "50", "70", "3")
    page.wait_for_selector("#design-count:text('45 designs')")
    page.click("#start")
    page.wait_for_selector("#progress-text:text('done: 100 %')")
    assert page.locator("#progress").get_attribute("value") == "100"
    page.wait_for_selector("#result-summary:text('45 designs')")
    sweep_id = int(page.inner_text("#result-summary").split("#")[1].split(":")[0])
    stored = server.api("GET", f"/api/sweeps/{sweep_id}?limit=1000")
    assert stored["status"] == "done" and stored["n_rows"] == 45
    passed = sum(r["all_passed"] for r in stored["rows"])
    failing = sum(r["feasible"] and not r["all_passed"] for r in stored["rows"])
    # Scatter of two metrics coloured by a third; the legend counts each group.
    ui.wait_traces(page, "sweep-plot")
    counts = ui.plot_points(page, "sweep-plot")
    assert counts[:2] == [passed, failing]
    assert f"meets every requirement ({passed})" in ui.trace_names(page, "sweep-plot")[0]
    # Infeasible designs (N=4 at 14 deg leaves no room for the magnets) are listed.
    infeasible = sum(not r["feasible"] for r in stored["rows"])
    assert page.locator("#infeasible-table tbody tr").count() == min(infeasible, 50)
    # Two design parameters as axes show every design, infeasible ones as crosses.
    page.select_option("#metric-x", "free_travel_rad")
    page.select_option("#metric-y", "outer_radius_m")
    assert sum(ui.plot_points(page, "sweep-plot")) == 45
    page.select_option("#view", "heatmap")
    ui.wait_traces(page, "sweep-plot")
    assert page.evaluate("document.getElementById('sweep-plot').data[0].type") == "heatmap"
    ui.screenshot(page, "sweeps-1280")
    # Back to the metrics scatter; a click on a passing design opens it on the Design page.
    page.select_option("#view", "scatter")
    page.select_option("#metric-x", "min_stiffness_nm_per_rad")
    page.select_option("#metric-y", "torque_range_nm")
    ui.wait_traces(page, "sweep-plot")
    with page.expect_navigation():
        _click_point(page, "sweep-plot", 0, 0)
    assert "/design.html?sweep=" in page.url
    page.wait_for_selector("#curve-status:text('401 points')")
    index = int(page.url.split("row=")[1])
    row = next(r for r in stored["rows"] if r["index"] == index)
    assert page.input_value("input[name=n_arms]") == str(row["n_arms"])
    # The Design page evaluates the same design: its torque range matches the sweep's.
    cell = page.locator('#requirements-table tr[data-requirement="torque_range_nm"] td').nth(1)
    assert float(cell.inner_text()) == pytest.approx(row["torque_range_nm"], rel=0.01)
    assert page.locator("#requirements-table tbody tr.fail").count() == 0


def test_sweep_cancel(page, server) -> None:
    page.goto("/sweeps.html")
    # 20,000 designs (the server's limit) take a couple of seconds: cancel while it runs.
    page.fill("input[name=n_arms]", "2, 3, 4, 5, 6, 7, 8, 9")
    _set_range(page, "free_travel_rad", "4", "13.8", "50")
    _set_range(page, "outer_radius_m", "40", "79.2", "50")
    page.wait_for_selector("#design-count:text('20000 designs')")
    page.click("#start")
    page.wait_for_selector("#cancel:not([disabled])")
    page.click("#cancel")
    page.wait_for_selector("#progress-text:text('cancelled')")
    sweeps = server.api("GET", "/api/sweeps")
    assert sweeps[0]["status"] == "cancelled"
    assert sweeps[0]["n_rows"] == 0  # rows of a cancelled sweep are dropped
    assert page.locator("#start").is_enabled()


def test_sweep_bad_inputs_are_named_next_to_their_fields(page, server, console) -> None:
    console.allow(r"status of 422")  # the API's answer to the bad range, logged by Chromium
    page.goto("/sweeps.html")
    before = len(server.api("GET", "/api/sweeps"))
    # A word among the arms is caught before anything is sent.
    page.fill("input[name=n_arms]", "2, x")
    page.click("#start")
    arms_error = page.locator("input[name=n_arms] ~ .field-error")
    arms_error.wait_for()
    assert "n_arms must be whole numbers" in arms_error.inner_text()
    assert "'x'" in arms_error.inner_text()
    # The API's error for one value of a range lands at the range, with the unit typed.
    page.fill("input[name=n_arms]", "2, 3")
    page.fill('[data-range="free_travel_rad"][data-part="start"]', "-5")
    page.click("#start")
    travel_error = page.locator('[data-range="free_travel_rad"][data-part="start"] ~ .field-error')
    travel_error.wait_for()
    assert "must be greater than 0" in travel_error.inner_text()
    assert "entered here as -5 deg" in travel_error.inner_text()
    assert page.inner_text("#progress-text") == "not started"
    assert len(server.api("GET", "/api/sweeps")) == before
