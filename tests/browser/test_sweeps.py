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
    # Eq 2 sizing changes the magnets' shape: the scaled model's rows say so, and the page.
    flagged = sum(bool(r["force_model_note"]) for r in stored["rows"])
    assert 0 < flagged <= stored["n_feasible"]
    note = page.locator("#force-model-note")
    assert note.is_visible() and note.inner_text().startswith(f"{flagged} of 45 designs")
    # Scatter of two metrics coloured by a third; the legend counts each group.
    ui.wait_traces(page, "sweep-plot")
    counts = ui.plot_points(page, "sweep-plot")
    # Drawn infeasible first, passing last: the passing designs lie on top (issue 12 defect 10).
    assert counts[:3] == [0, failing, passed]
    assert f"meets every requirement ({passed})" in ui.trace_names(page, "sweep-plot")[2]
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
        _click_point(page, "sweep-plot", 2, 0)  # the first passing design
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
    sweep_id = server.api("GET", "/api/sweeps")[0]["id"]
    # Issue 12 defect 2 (page side): the running sweep is listed without a reload.
    listed = page.locator(f'#sweep-list tr[data-id="{sweep_id}"] td[data-status]')
    listed.wait_for()
    assert listed.inner_text() in ("queued", "running")
    page.click("#cancel")
    assert page.inner_text("#cancel") == "Cancelling…"
    assert page.locator("#cancel").is_disabled()
    page.wait_for_selector("#progress-text:text('cancelled')")
    page.wait_for_function(
        "(id) => document.querySelector(`#sweep-list tr[data-id='${id}'] td[data-status]`)"
        ".textContent === 'cancelled'",
        arg=sweep_id,
    )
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
    assert "“Arms N” must be whole numbers" in arms_error.inner_text()
    assert "'x'" in arms_error.inner_text()
    # The API's error for one value of a range lands at the range, with the unit typed.
    page.fill("input[name=n_arms]", "2, 3")
    page.fill('[data-range="free_travel_rad"][data-part="start"]', "-5")
    page.click("#start")
    travel_error = page.locator('[data-range="free_travel_rad"][data-part="start"] ~ .field-error')
    travel_error.wait_for()
    assert "must be greater than 0" in travel_error.inner_text()
    assert "instead received -5 deg" in travel_error.inner_text()
    assert page.inner_text("#progress-text") == "not started"
    assert len(server.api("GET", "/api/sweeps")) == before


def test_the_limit_and_the_design_count_show_before_start(page, server) -> None:
    # Issue 12 defect 9: the page shows the server's limit with the count, before Start.
    limit = server.api("GET", "/api/meta")["limits"]["max_sweep_designs"]
    page.goto("/sweeps.html")
    count = page.locator("#design-count")
    page.wait_for_selector(f"#design-count:text('at most {limit} per sweep')")
    assert count.inner_text().startswith("75 designs (")
    assert page.locator("#start").is_enabled()
    page.fill("input[name=n_arms]", "2, 3, 4, 5, 6, 7, 8, 9")
    _set_range(page, "free_travel_rad", "4", "13.8", "50")
    _set_range(page, "outer_radius_m", "40", "79.2", "51")
    assert count.inner_text().startswith("20400 designs (")
    assert "reduce the steps" in count.inner_text()
    assert page.locator("#start").is_disabled()
    _set_range(page, "outer_radius_m", "40", "79.2", "50")
    assert page.locator("#start").is_enabled()


def _pareto(rows: list[dict], a: str, b: str) -> set[int]:
    """Designs no other feasible design beats in a (larger) and b (smaller), by brute force."""
    rows = [r for r in rows if r["feasible"] and r[a] is not None and r[b] is not None]
    front = set()
    for r in rows:
        beaten = any((q[a] >= r[a] and q[b] <= r[b]) and (q[a] > r[a] or q[b] < r[b]) for q in rows)
        if not beaten:
            front.add(r["index"])
    return front


def test_results_table_sorts_filters_marks_the_pareto_front_and_exports(page, server, ui) -> None:
    # Issue 12 defect 10: a table of every design, sortable and filterable, a Pareto front
    # of two chosen objectives, CSV of the rows shown, honest captions.
    page.goto("/sweeps.html")
    page.fill("input[name=n_arms]", "2, 3, 4")
    _set_range(page, "free_travel_rad", "6", "14", "5")
    _set_range(page, "outer_radius_m", "50", "70", "3")
    page.wait_for_selector("#design-count:text('45 designs')")
    page.click("#start")
    page.wait_for_selector("#result-summary:text('45 designs')")
    sweep_id = int(page.inner_text("#result-summary").split("#")[1].split(":")[0])
    assert f"sweep={sweep_id}" in page.url  # a reload brings the sweep back
    rows = server.api("GET", f"/api/sweeps/{sweep_id}?limit=1000")["rows"]
    table = page.locator("#results-table tbody tr")
    assert table.count() == 45
    # Sort by torque range: ascending, then descending; designs without a value last.
    header = page.locator('#results-table th[data-column="torque_range_nm"] button')
    header.click()
    shown = [
        int(t.strip("#"))
        for t in page.locator("#results-table tbody tr td:first-child").all_inner_texts()
    ]
    valued = sorted(
        (r for r in rows if r["torque_range_nm"] is not None),
        key=lambda r: (r["torque_range_nm"], r["index"]),
    )
    assert shown[: len(valued)] == [r["index"] for r in valued]
    page.locator('#results-table th[data-column="torque_range_nm"] button').click()
    shown = [
        int(t.strip("#"))
        for t in page.locator("#results-table tbody tr td:first-child").all_inner_texts()
    ]
    assert shown[0] == max(valued, key=lambda r: r["torque_range_nm"])["index"]
    # Passing only, and a range of R2 in mm.
    page.check("#filter-passing")
    passing = [r for r in rows if r["feasible"] and r["all_passed"]]
    page.wait_for_function(
        f"() => document.querySelectorAll('#results-table tbody tr').length === {len(passing)}"
    )
    page.select_option("#range-1-column", "outer_radius_m")
    page.fill("#range-1-from", "55")
    page.fill("#range-1-to", "65")
    inside = [r for r in passing if 0.055 - 1e-12 <= r["outer_radius_m"] <= 0.065 + 1e-12]
    page.wait_for_function(
        f"() => document.querySelectorAll('#results-table tbody tr').length === {len(inside)}"
    )
    assert sum(ui.plot_points(page, "sweep-plot")[:3]) == len(inside)
    # The CSV export holds exactly the rows shown, in the table's order.
    with page.expect_download() as info:
        page.click("#export-shown")
    lines = info.value.path().read_text().strip().splitlines()
    assert lines[0].split(",")[0] == "index" and "torque_range_nm" in lines[0].split(",")
    exported = [int(line.split(",")[0]) for line in lines[1:]]
    shown = [
        int(t.strip("#"))
        for t in page.locator("#results-table tbody tr td:first-child").all_inner_texts()
    ]
    assert exported == shown and len(exported) == len(inside)
    # Pareto front of torque range (largest) and element mass (smallest), all designs.
    page.uncheck("#filter-passing")
    page.select_option("#range-1-column", "")
    page.select_option("#pareto-a", "torque_range_nm")
    page.select_option("#pareto-a-dir", "max")
    page.select_option("#pareto-b", "element_mass_kg")
    page.select_option("#pareto-b-dir", "min")
    expected = _pareto(rows, "torque_range_nm", "element_mass_kg")
    page.wait_for_function(
        f"() => document.querySelectorAll('#results-table tr.pareto').length === {len(expected)}"
    )
    marked = {
        int(t.strip("#"))
        for t in page.locator("#results-table tr.pareto td:first-child").all_inner_texts()
    }
    assert marked == expected
    assert any(
        n.startswith("Pareto front") and f"({len(expected)})" in n
        for n in ui.trace_names(page, "sweep-plot")
    )
    # N x alpha: several R2 share each spot, and the caption says so.
    page.select_option("#metric-x", "n_arms")
    page.select_option("#metric-y", "free_travel_rad")
    assert "share a spot" in page.inner_text("#plot-caption")
    # The heatmap says what a cell holds (the largest of its designs, and how many).
    page.select_option("#view", "heatmap")
    page.select_option("#metric-c", "torque_range_nm")
    caption = page.inner_text("#plot-caption")
    assert "largest" in caption and "up to 3 designs" in caption and "circle" not in caption
    ui.screenshot(page, "sweeps-results-table-1280")
    # A reload brings the same sweep back from the address.
    page.reload()
    page.wait_for_selector(f"#result-summary:text('sweep #{sweep_id}: 45 designs')")


def test_a_sweep_larger_than_the_block_is_paged_by_blocks(page, server) -> None:
    """The page holds ?block= rows at a time; its counts are the whole sweep's."""
    grid = {"n_arms": [2, 3, 4, 5, 6], "free_travel_rad": [0.04 + 0.004 * i for i in range(50)]}
    created = server.api("POST", "/api/sweeps", {"grid": grid})
    url = f"/api/sweeps/{created['id']}?limit=1"
    for _ in range(300):
        stored = server.api("GET", url)
        if stored["status"] == "done":
            break
        page.wait_for_timeout(100)
    assert stored["status"] == "done" and stored["n_rows"] == 250
    page.goto(f"/sweeps.html?sweep={created['id']}&block=100")
    page.wait_for_selector("#block-text:text('designs 1–100 of 250')")
    summary = page.inner_text("#result-summary")
    assert "250 designs" in summary and "ran on local" in summary
    assert page.locator("#block-previous").is_disabled()
    page.click("#block-next")
    page.wait_for_selector("#block-text:text('designs 101–200 of 250')")
    page.click("#block-next")
    page.wait_for_selector("#block-text:text('designs 201–250 of 250')")
    assert page.locator("#block-next").is_disabled()
    first = page.locator("#results-table tbody tr").first.inner_text()
    assert first.split()[0].lstrip("#") in {str(i) for i in range(200, 250)}
    page.click("#block-previous")
    page.wait_for_selector("#block-text:text('designs 101–200 of 250')")
