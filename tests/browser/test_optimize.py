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


def _click_point(page, plot_id: str, index: int) -> None:
    """A real mouse click on one marker of the front's scatter."""
    page.locator(f"#{plot_id}").scroll_into_view_if_needed()
    box = page.locator(f"#{plot_id}").bounding_box()
    x, y = page.evaluate(
        """([id, i]) => {
            const gd = document.getElementById(id);
            const xa = gd._fullLayout.xaxis, ya = gd._fullLayout.yaxis, t = gd.data[0];
            return [xa._offset + xa.l2p(t.x[i]), ya._offset + ya.l2p(t.y[i])];
        }""",
        [plot_id, index],
    )
    page.mouse.move(box["x"] + x, box["y"] + y)
    page.mouse.click(box["x"] + x, box["y"] + y)


def _run(page, budget: str, seed: str, population: str = "40") -> int:
    page.fill("#budget", budget)
    page.fill("#population", population)
    page.fill("#seed", seed)
    page.fill("#check-3d", "0")
    page.click("#start")
    page.wait_for_selector("#progress-text:text('done: 100 %')", timeout=120_000)
    page.wait_for_selector(f"#result-summary:text('{budget} evaluations')")
    return int(page.inner_text("#result-summary").split("#")[1].split(":")[0])


def test_three_objectives_draw_parallel_coordinates_and_a_marker_opens_its_design(
    page, ui, server
) -> None:
    page.goto("/optimize.html")
    page.wait_for_selector('[data-range="n_arms"][data-part="low"]')
    page.select_option('[data-objective="2"][data-part="sense"]', "max")
    assert page.input_value('[data-objective="2"][data-part="metric"]') == "dynamic_range"
    opt_id = _run(page, "600", "1")
    stored = server.api("GET", f"/api/optimisations/{opt_id}")
    front = stored["result"]["front"]
    assert [o["metric"] for o in stored["result"]["objectives"]] == [
        "element_mass_kg", "torque_range_nm", "dynamic_range",
    ]  # fmt: skip
    assert len(front) >= 2
    # parallel coordinates: one line per front design over the three objectives, in the
    # page's units (by default mass in g, torque in N·m, dynamic range without unit)
    assert page.locator("#parallel-plot").is_visible()
    dims = page.evaluate(
        "() => document.getElementById('parallel-plot').data[0].dimensions"
        ".map((d) => [d.label, d.values])"
    )
    factors = {"element_mass_kg": ("[g]", 1e3), "torque_range_nm": ("[N", 1.0),
               "dynamic_range": ("dynamic range", 1.0)}  # fmt: skip
    assert len(dims) == 3
    for (name, values), (metric, (unit, factor)) in zip(dims, factors.items(), strict=True):
        assert unit in name
        expected = [e["row"][metric] * factor for e in front]
        assert values == pytest.approx(expected, rel=1e-9), name
    ui.screenshot(page, "optimize-three-objectives-1280")
    # one click on the last marker of the scatter opens that design on the Design page
    last = len(front) - 1
    with page.expect_navigation():
        _click_point(page, "front-plot", last)
    assert f"/design.html?optimisation={opt_id}&design={last}" in page.url
    page.wait_for_selector("#curve-status:text('401 points')")
    row = front[last]["row"]
    assert page.input_value("input[name=n_arms]") == str(row["n_arms"])
    cell = page.locator('#requirements-table tr[data-requirement="dynamic_range"] td').nth(1)
    assert float(cell.inner_text()) == pytest.approx(row["dynamic_range"], rel=0.01)
    # back on the page: a click anywhere on a table row opens its design too
    page.goto(f"/optimize.html?optimisation={opt_id}")
    page.wait_for_selector(f"#front-table tbody tr[data-index='{last}']")
    with page.expect_navigation():
        page.locator(f"#front-table tbody tr[data-index='{last}'] td").nth(2).click()
    assert f"/design.html?optimisation={opt_id}&design={last}" in page.url


def test_cancel_stops_a_running_optimisation(page, server) -> None:
    page.goto("/optimize.html")
    page.wait_for_selector('[data-range="n_arms"][data-part="low"]')
    page.fill("#budget", "20000")
    page.fill("#population", "100")
    page.fill("#check-3d", "0")
    page.click("#start")
    # the bar moves while it runs (websocket progress), then the cancel ends it
    page.wait_for_function("() => Number(document.getElementById('progress').value) > 0",
                           timeout=60_000)  # fmt: skip
    assert page.inner_text("#progress-text").startswith("running")
    assert page.is_enabled("#cancel") and page.is_disabled("#start")
    page.click("#cancel")
    page.wait_for_selector("#progress-text:text('cancelled')", timeout=60_000)
    assert page.is_disabled("#cancel") and page.is_enabled("#start")
    listed = server.api("GET", "/api/optimisations")
    newest = max(listed, key=lambda o: o["id"])
    assert newest["status"] == "cancelled" and newest["budget"] == 20000
    assert newest["n_evaluations"] < 20000
    assert server.api("GET", f"/api/optimisations/{newest['id']}")["result"] is None


def test_no_passing_design_shows_the_closest_one_and_opens_it(page, server) -> None:
    page.goto("/optimize.html")
    page.wait_for_selector('[data-range="n_arms"][data-part="low"]')
    page.select_option("#requirements", "okken2021-table-2.2-demagnetisation")
    opt_id = _run(page, "40", "1", population="20")
    result = server.api("GET", f"/api/optimisations/{opt_id}")["result"]
    assert result["front"] == [] and result["closest"]["design"]
    row = result["closest"]["row"]
    failed = [r["label"] for r in result["spec"]["requirements"]["requirements"]
              if row[f"pass_{r['metric']}"] is False]  # fmt: skip
    assert failed and row["pass_demagnetisation_margin"] is None
    note = page.locator("#front-table tbody tr").first.inner_text()
    assert note.startswith("No design passes; the closest one (fails ")
    assert all(label in note for label in failed)
    # the demagnetisation check did not run for it: said so, not reported as failed
    assert "not checked: Demagnetisation" in note
    closest = page.locator("#front-table tbody tr.closest")
    assert closest.locator("td").nth(1).inner_text() == str(row["n_arms"])
    assert not page.locator("#parallel-plot").is_visible()
    with page.expect_navigation():
        closest.locator("a.open-design").click()
    assert f"/design.html?optimisation={opt_id}&design=closest" in page.url
    page.wait_for_selector("#curve-status:text('401 points')")
    assert page.input_value("input[name=n_arms]") == str(row["n_arms"])
    assert page.locator("#requirements-table tbody tr.fail").count() >= 1
