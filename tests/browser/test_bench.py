"""Bench page in a real browser: live readings, tare, guided capture by mouse and keyboard,
and a websocket that reconnects by itself after the server went away."""

from __future__ import annotations

import pytest

pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("browser")]


def _set_deflection(page, degrees: str) -> None:
    with page.expect_response("**/api/bench/emulator/deflection"):
        page.fill("#emu-deflection", degrees)
        page.locator("#emu-deflection").dispatch_event("change")


def _wait_points(page, n: int, total: int) -> None:
    page.wait_for_selector(f"#session-title:text('· {n} of {total} positions')")


def test_live_reading_after_emulated_button_press(page, ui, server) -> None:
    page.goto("/bench.html")
    page.wait_for_selector("#status-text:text('connected to the emulator')")
    page.wait_for_selector("#stream-status:text('live stream: connected')")
    assert page.locator("#status-dot.connected").count() == 1
    assert "0d28:0204" in page.locator("#ports-table").inner_text()  # the board's USB identity
    _set_deflection(page, "5")
    before = ui.plot_points(page, "strip-plot")[0]
    page.click("#emu-press")
    page.wait_for_function(
        "(n) => document.getElementById('strip-plot').data[0].x.length > n", arg=before
    )
    model = server.api("GET", "/api/bench/status")["emulator_state"]["model_torque_nm"]
    assert float(page.inner_text("#last-torque")) == pytest.approx(model, abs=0.3)
    assert int(page.inner_text("#last-counts")) > 0
    assert page.inner_text("#rejected") == "0"


def test_guided_static_test_by_mouse_and_keyboard(page, ui, server) -> None:
    page.goto("/bench.html")
    page.wait_for_selector("#status-text:text('connected to the emulator')")
    page.click("#tare")
    page.wait_for_selector("#tare-status:text('zero at')")
    page.fill("#session-name", "browser static test")
    page.fill("#session-max", "3")
    page.click("#session-start")
    page.wait_for_selector("#next-position:text('0°')")
    # Protocol 0..3 then 0..-3 deg: 8 positions. The first by mouse, then the keyboard.
    page.click("#capture")
    _wait_points(page, 1, 8)
    page.evaluate("document.activeElement.blur()")
    page.keyboard.press("Space")
    _wait_points(page, 2, 8)
    page.keyboard.press("Enter")
    _wait_points(page, 3, 8)
    page.keyboard.press("Backspace")  # undo the 2 deg point
    _wait_points(page, 2, 8)
    assert page.inner_text("#next-position").startswith("2°")
    for n in range(3, 9):
        page.keyboard.press("Space")
        _wait_points(page, n, 8)
    assert page.inner_text("#next-position").startswith("done")
    assert page.locator("#capture").is_disabled()
    # Every captured point is in the plot (over the model curve) and in the database.
    names = ui.trace_names(page, "session-plot")
    assert names[0].startswith("model")
    # The return to 0 deg after +3 deg is an unloading point, shown apart.
    assert ui.plot_points(page, "session-plot")[1:] == [7, 1]
    session_id = int(page.inner_text("#session-title").split("#")[1].split(" ")[0])
    stored = server.api("GET", f"/api/sessions/{session_id}")
    assert [p["deflection_deg"] for p in stored["points"]] == [0, 1, 2, 3, 0, -1, -2, -3]
    torques = {p["deflection_deg"]: p["torque_nm"] for p in stored["points"]}
    assert torques[3] > 1.0 and torques[-3] < -1.0  # the spring pushes back
    plotted = page.evaluate(
        "document.getElementById('session-plot').data.slice(1).flatMap((t) => t.y)"
    )
    assert sorted(plotted) == pytest.approx(sorted(p["torque_nm"] for p in stored["points"]))
    ui.screenshot(page, "bench-1280")
    # Finish: on to the session's analysis.
    with page.expect_navigation():
        page.click("#finish")
    assert page.url.endswith(f"/sessions.html?id={session_id}")
    page.wait_for_selector("#a-points")
    assert page.inner_text("#a-points") == "7"  # the second 0 deg is dropped
    assert server.api("GET", f"/api/sessions/{session_id}")["status"] == "finished"


def test_calibration_wizard_stores_and_applies_a_calibration(page, server) -> None:
    page.goto("/bench.html")
    page.wait_for_selector("#status-text:text('connected to the emulator')")
    page.fill("#cal-lever", "150")
    page.fill("#cal-name", "three masses")
    page.click("#cal-start")
    # A mass that leaves the reading where it was (the pointer did not move) is flagged.
    _set_deflection(page, "0")
    for rows, grams in enumerate(("0", "500")):
        page.fill("#cal-mass", grams)
        page.click("#cal-capture")
        page.wait_for_function(
            "(n) => document.querySelectorAll('#cal-table tbody tr').length > n", arg=rows
        )
    assert "500 g more changed the reading by only" in page.inner_text("#cal-instruction")
    page.click("#cal-cancel")
    page.click("#cal-start")
    # The emulated pointer stands in for the hanging masses: each gives its own counts.
    for grams, degrees in (("0", "0"), ("500", "2"), ("1000", "4")):
        _set_deflection(page, degrees)
        page.fill("#cal-mass", grams)
        rows = page.locator("#cal-table tbody tr").count()
        page.click("#cal-capture")
        page.wait_for_function(
            "(n) => document.querySelectorAll('#cal-table tbody tr').length > n", arg=rows
        )
    cells = page.locator("#cal-table tbody tr").last.locator("td").all_inner_texts()
    assert cells[0] == "1000" and float(cells[1]) == pytest.approx(1.0 * 9.80665 * 0.15, abs=1e-3)
    page.click("#cal-finish")
    page.wait_for_selector("#cal-result:text('Stored calibration')")
    calibration_id = int(page.inner_text("#cal-result").split("#")[1].split(" ")[0])
    stored = server.api("GET", f"/api/bench/calibrations/{calibration_id}")
    assert stored["name"] == "three masses"
    assert server.api("GET", "/api/bench/status")["calibration_id"] == calibration_id
    page.wait_for_selector(f"#calibration-status:text('#{calibration_id} three masses')")
    # Back to the firmware's calibration for the tests that follow.
    server.api("POST", "/api/bench/calibration", {"calibration_id": None})


def test_lost_websocket_reconnects_and_says_so(browser, second_app, console) -> None:
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    # This server needs its API token for changes (the button press below).
    context.add_init_script("localStorage.setItem('magsea.api_token', 'lab-secret')")
    page = context.new_page()
    page.on("console", lambda m: console.errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: console.errors.append(str(e)))
    # While the server is down the browser logs its failed connection attempts.
    console.allow(r"WebSocket connection to .* failed|ERR_CONNECTION_REFUSED|Failed to load")
    try:
        page.goto(second_app.url + "/bench.html")
        page.wait_for_selector("#stream-status:text('live stream: connected')")
        second_app.stop()
        page.wait_for_selector("#stream-status:text('live stream: reconnecting')")
        second_app.start()
        page.wait_for_selector("#stream-status:text('reconnected')", timeout=20_000)
        assert page.get_attribute("#stream-status", "data-state") == "connected"
        # Readings flow again over the new connection.
        page.wait_for_selector("#status-text:text('connected to the emulator')")
        page.click("#emu-press")
        page.wait_for_function("() => document.getElementById('last-torque').textContent !== '–'")
    finally:
        context.close()
        if second_app.proc is None:  # leave it running for the other tests
            second_app.start()
    assert console.unexpected() == []
