"""Dynamic page in a real browser (issue 16's acceptance): a chirp chosen on the page runs
on the emulator, plots live, and its measured frequency response is drawn with the
simulator's; the bandwidths agree within 5 %, the identified reflected inertia and
stiffness are within 5 % of the emulator's truth, and the plant is saved as a set."""

from __future__ import annotations

import pytest

pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("browser"), pytest.mark.slow]


def _number(page, selector: str) -> float:
    return float(page.inner_text(selector).replace("−", "-"))


def test_chirp_from_the_page_is_measured_simulated_and_identified(page, ui, server) -> None:
    page.goto("/dynamic.html")
    page.wait_for_selector("#health:text('server: ok')")
    page.select_option("#kind", "chirp")
    assert page.is_hidden("#lines") and page.is_visible("#f1")
    page.fill("#amplitude", "1")
    page.fill("#offset", "2")
    page.fill("#duration", "3")
    page.fill("#f0", "2")
    page.fill("#f1", "300")
    page.click("#run")
    page.wait_for_selector("#status-text:text('connected to the emulator')")
    # live: the set-point and the torque arrive over the websocket while the chirp runs
    page.wait_for_function(
        "() => { const d = document.getElementById('live-plot').data;"
        " return d && d.length === 2 && d[1].x.length > 50; }"
    )
    page.wait_for_selector(
        "#run-status:text-matches('run \\\\d+ (done|stopped|tripped|failed)')", timeout=60_000
    )
    assert " done: " in page.inner_text("#run-status"), page.inner_text("#run-status")
    # every frame of the 3 s at 2 kHz is stored, none lost (the page says so)
    assert "6000 frames stored, 0 lost" in page.inner_text("#run-status")
    page.wait_for_selector("#analysis-status:text-matches('run \\\\d+ analysed')", timeout=120_000)
    # measured and simulated on the same Bode axes
    names = page.evaluate("() => document.getElementById('bode-plot').data.map((t) => t.name)")
    assert {"measured", "simulated", "coherence"} <= set(names)
    measured = _number(page, "#bw-measured")
    simulated = _number(page, "#bw-simulated")
    assert measured == pytest.approx(simulated, rel=0.05)
    assert abs(_number(page, "#bw-error")) < 5
    # identification against the emulator's truth (rows: J at the motor, J / n^2, ...)
    cells = page.locator("#identification-table tbody tr").first.locator("td")
    j_fit, j_true = float(cells.nth(1).inner_text()), float(cells.nth(3).inner_text())
    assert j_fit == pytest.approx(j_true, rel=0.05)
    run_id = server.api("GET", "/api/dynamic/runs")[0]["id"]
    truth = server.api("GET", f"/api/dynamic/runs/{run_id}")["truth"]
    assert j_true == pytest.approx(truth["params"]["motor_side_inertia_kg_m2"], rel=1e-3)
    summary = page.inner_text("#identification-summary")
    assert "Against the emulator's truth" in summary
    stiffness_error = float(summary.split("stiffness at most ")[1].split(" %")[0])
    assert stiffness_error < 5
    ui.screenshot(page, "dynamic-1280")
    # save as a plant parameter set: the Simulation page's list has it
    page.fill("#plant-name", "emulator chirp (browser)")
    page.click("#save-plant")
    page.wait_for_selector("#save-status:text('saved as plant parameter set')")
    saved = {p["name"]: p for p in server.api("GET", "/api/plant-parameter-sets")}
    assert "emulator chirp (browser)" in saved
    plant = saved["emulator chirp (browser)"]
    run = server.api("GET", f"/api/dynamic/runs/{run_id}")
    assert run["frames_stored"] == run["n_samples"] == 6000 and run["frames_lost"] == 0
    # the Simulation page lists it, and picking it fills the plant parameters
    page.goto("/simulation.html")
    option = page.locator("#saved-plant option", has_text="emulator chirp (browser)")
    option.wait_for(state="attached")
    page.select_option("#saved-plant", option.get_attribute("value"))
    inertia = page.locator("#plant-fields [data-field='params.motor_inertia_kg_m2']")
    assert float(inertia.input_value()) == pytest.approx(
        plant["params"]["motor_inertia_kg_m2"], rel=1e-6
    )
    # and so does the Control page, whose gains are then computed for it
    page.goto("/control.html")
    option = page.locator("#saved-plant option", has_text="emulator chirp (browser)")
    option.wait_for(state="attached")
    page.wait_for_selector("#control-status:text-matches('grid points')")
    page.select_option("#saved-plant", option.get_attribute("value"))
    inertia = page.locator("#control-form [data-field='params.motor_inertia_kg_m2']")
    assert float(inertia.input_value()) == pytest.approx(
        plant["params"]["motor_inertia_kg_m2"], rel=1e-6
    )
    damping = page.locator("#control-form [data-field='params.motor_damping_nms_per_rad']")
    assert float(damping.input_value()) == pytest.approx(
        plant["params"]["motor_damping_nms_per_rad"], rel=1e-6
    )
    page.wait_for_selector("#control-status:text-matches('grid points')")


def test_a_driven_output_runs_from_the_page_and_its_analysis_says_so(
    page, ui, server, console
) -> None:
    """The output motor drives the output (transparency) from the page: the run stores its
    output, the analysis runs and says that its prediction holds the output locked, and
    the interaction torque is shown."""
    page.goto("/dynamic.html")
    page.wait_for_selector("#health:text('server: ok')")
    assert page.is_hidden("#drive-amplitude")
    page.select_option("#output", "driven")
    assert page.is_visible("#drive-amplitude") and page.is_visible("#output-hint")
    page.fill("#amplitude", "0.5")
    page.fill("#offset", "1")
    page.fill("#duration", "1.5")
    page.fill("#f0", "5")
    page.fill("#f1", "200")
    page.fill("#drive-amplitude", "2")
    page.fill("#drive-f0", "0.5")
    page.fill("#drive-f1", "5")
    page.click("#run")
    page.wait_for_selector(
        "#run-status:text-matches('run \\\\d+ (done|stopped|tripped|failed)')", timeout=60_000
    )
    assert " done: " in page.inner_text("#run-status"), page.inner_text("#run-status")
    run = server.api("GET", "/api/dynamic/runs")[0]
    assert run["output"] == {
        "kind": "driven", "velocity_amplitude_rad_per_s": 2.0, "f0_hz": 0.5, "f1_hz": 5.0,
        "sweep": "log",
    }  # fmt: skip
    page.wait_for_selector("#analysis-status:text-matches('run \\\\d+ analysed')", timeout=120_000)
    notes = page.inner_text("#analysis-notes")
    assert "the output was driven" in notes and "holds the output locked" in notes
    text = page.inner_text("#transparency")
    assert "interaction torque" in text and "Nm rms" in text
    ui.screenshot(page, "dynamic-driven-1280")
    # a bad output field is named on the form, no run starts
    console.allow("422")
    page.fill("#drive-f1", "5000")
    page.click("#run")
    page.wait_for_function(
        "() => document.body.innerText.includes('output.f1_hz must be within (0.001, 1000]')"
    )
    assert server.api("GET", "/api/dynamic/runs")[0]["id"] == run["id"]


def test_a_run_that_trips_says_why_on_the_page(page, server) -> None:
    """A 9 Nm step from rest overshoots to the deflection limit near the stop: the run
    trips, the motor goes off, and the page says which limit and the measured value; its
    analysis (a step) has no identification and says why."""
    page.goto("/dynamic.html")
    page.wait_for_selector("#health:text('server: ok')")
    page.select_option("#kind", "step")
    page.fill("#amplitude", "9")
    page.fill("#offset", "0")
    page.fill("#duration", "0.5")
    page.fill("#step-time", "0.1")
    page.click("#run")
    page.wait_for_selector(
        "#run-status:text-matches('run \\\\d+ (done|stopped|tripped|failed)')", timeout=60_000
    )
    words = page.inner_text("#run-status")
    assert " tripped: " in words and "tripped (deflection_limit)" in words, words
    assert "near the stop" in words
    run = server.api("GET", "/api/dynamic/runs")[0]
    assert run["status"] == "tripped" and 64 < run["frames_stored"] < run["n_samples"], run
    assert server.api("GET", "/api/dynamic/status")["run"] is None
    # 200 samples before the step: the run has enough frames to be analysed
    page.wait_for_selector("#analysis-status:text-matches('run \\\\d+ analysed')", timeout=120_000)
    assert "No identification" in page.inner_text("#identification-summary")
    notes = page.inner_text("#analysis-notes")
    assert "the run ended tripped" in notes and "a step excites no band" in notes, notes
    assert page.is_disabled("#save-plant")
