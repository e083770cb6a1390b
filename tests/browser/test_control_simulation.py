"""Control and Simulation pages in a real browser: gains, fit, poles, steps, grid, Bode."""

from __future__ import annotations

import pytest

pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("browser")]


def test_control_gains_fraction_fit_poles_and_steps(page, ui, console) -> None:
    console.allow(r"status of 422")
    # The reference values are of Okken (2021) as printed: the thesis assumptions.
    page.goto("/control.html?assumptions=thesis")
    page.wait_for_selector("#control-status:text('28 grid points')")
    assert page.input_value("#assumptions") == "thesis"
    low = page.locator('#gains-table tr[data-k="30"] td')
    high = page.locator('#gains-table tr[data-k="300"] td')
    # SPEC reference values: N1 = 8.73682, N2(30) = 7.3854e-3, N2(300) = 3.3238e-3.
    assert low.nth(1).inner_text() == "8.73682"
    assert low.nth(2).inner_text() == "0.0073854"
    assert high.nth(2).inner_text() == "0.0033238"
    assert "-1099 + 1154j" in low.nth(4).inner_text()
    # Eq 15 fraction fit within a few percent of Okken (2021): a = 2.482e-3, c = 28.26.
    assert float(page.inner_text("#fit-a")) == pytest.approx(2.482e-3, rel=0.03)
    assert float(page.inner_text("#fit-c")) == pytest.approx(28.26, rel=0.05)
    assert page.inner_text("#all-stable") == "yes"
    assert ui.plot_points(page, "gains-plot") == [28, 28, 28]
    assert ui.plot_points(page, "poles-plot") == [28, 28]
    # Six step responses: two linear plants times three controllers.
    # six simulations; in a fresh clone the simulator's first call compiles it (numba)
    page.wait_for_selector("#step-note:text('1 Nm step')", timeout=60_000)
    assert len(ui.plot_points(page, "step-plot")) == 6
    final = page.evaluate(
        "document.getElementById('step-plot').data.map((t) => t.y[t.y.length - 1])"
    )
    assert final == pytest.approx([1.0] * 6, abs=0.02)
    ui.screenshot(page, "control-1280")
    # A bad weight: the API's words next to the R field.
    page.fill('[data-field="r"]', "0")
    page.click("#compute")
    error = page.locator('[data-field="r"] ~ .field-error')
    error.wait_for()
    assert error.inner_text() == (
        "Input r must be greater than or equal to 0.000000001; instead received 0."
    )
    assert page.get_attribute('[data-field="r"]', "aria-invalid") == "true"
    # The plots still shown are of the last valid weights, and the page says so.
    assert page.inner_text("#control-status") == (
        "not computed: results are of the last valid inputs"
    )
    opacity = "getComputedStyle(document.getElementById('gains-plot')).opacity"
    assert float(page.evaluate(opacity)) < 1


def test_simulation_grid_traces_bode_and_metrics(page, ui) -> None:
    # The grid of Okken (2021) Fig. 22-25 under the thesis assumptions.
    page.goto("/simulation.html?assumptions=thesis")
    page.click("#run")
    page.wait_for_selector("#sim-status:text('9 simulations done')")
    assert len(ui.plot_points(page, "torque-plot")) == 9
    assert len(ui.plot_points(page, "current-plot")) == 9
    assert page.locator("#metrics-table tbody tr").count() == 9
    overshoot = page.locator('#metrics-table td[data-metric="overshoot_pct"]')
    assert overshoot.count() == 9
    # The linear plant at 30 Nm/rad with the LQR tuned for it overshoots about 5 %.
    first = page.locator("#metrics-table tbody tr").first
    assert "linear k=30 · LQR k=30" in first.inner_text()
    assert float(first.locator('td[data-metric="overshoot_pct"]').inner_text()) == pytest.approx(
        5.0, abs=0.5
    )
    # Torque tracking over the 3 x 3 grid: Bode magnitude and phase for each cell.
    page.select_option("#scenario", "tracking")
    page.fill('[data-field="scenario.duration_s"]', "2")
    page.click("#run")
    page.wait_for_selector("#sim-status:text('running')")
    page.wait_for_selector("#sim-status:text('9 simulations done')", timeout=90_000)
    assert len(ui.plot_points(page, "bode-mag")) == 9
    assert len(ui.plot_points(page, "bode-phase")) == 9
    # Nine overlaid swept sines are drawn as envelopes (upper and lower edge of each run).
    assert page.locator("#trace-pick option").first.inner_text() == "all runs (envelopes)"
    envelopes = ui.plot_points(page, "torque-plot")
    assert len(envelopes) == 18 and max(envelopes) <= 300
    assert "band between its lowest and highest value" in page.inner_text("#trace-note")
    # One picked run is drawn in full, with its reference.
    page.select_option("#trace-pick", "0")
    full = ui.plot_points(page, "torque-plot")
    assert len(full) == 2 and full[0] > max(envelopes)
    assert page.inner_text("#trace-note") == ""
    bandwidths = page.locator('#metrics-table td[data-metric="bandwidth_hz"]').all_inner_texts()
    assert len(bandwidths) == 9 and all(float(b) > 50 for b in bandwidths)
    ui.screenshot(page, "simulation-1280")


def test_thesis_comparison_table(page, ui, server) -> None:
    page.goto("/simulation.html")
    page.fill("#paper-duration", "0.5")  # short sweeps; the thesis uses 100 s
    page.click("#paper")
    page.wait_for_selector("#sim-status:text('thesis comparison done')", timeout=90_000)
    # 3 plants x 3 controllers for each of 5 steps, 2 tracking and 2 transparency cases.
    assert page.locator('#paper-tables table[data-scenario="steps"] tbody tr').count() == 45
    assert page.locator('#paper-tables table[data-scenario="tracking"] tbody tr').count() == 18
    assert page.locator('#paper-tables table[data-scenario="transparency"] tbody tr').count() == 18
    # Gain scheduling settles faster than either fixed LQR on the non-linear plant.
    for key in ("settling_scheduled_vs_low_pct", "settling_scheduled_vs_high_pct"):
        assert float(page.inner_text(f'[data-comparison="{key}"] .value')) < 0
    label = page.inner_text('[data-comparison="settling_scheduled_vs_low_pct"] .label')
    assert label == "settling 4.5→5.5 Nm, gain-scheduled vs low-stiffness LQR [%]"
    # The table names controllers by the API's labels (GET /api/meta), not by their codes.
    cells = '#paper-tables table[data-scenario="steps"] tbody td:nth-child(3)'
    labels = {c["label"] for c in server.api("GET", "/api/meta")["study"]["controllers"]}
    assert set(page.locator(cells).all_inner_texts()) == labels
    assert "LQR k=30 Nm/rad" in labels
    assert len(ui.plot_points(page, "bode-mag")) == 9
    run = server.api("GET", "/api/simulations")[0]
    assert run["kind"] == "paper" and run["status"] == "done"
    ui.screenshot(page, "simulation-thesis-comparison-1280")
