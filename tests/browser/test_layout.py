"""Every page at 1280x800 and at tablet width: loads without console errors, shares the
navigation, labels every control, passes axe-core, does not scroll sideways; screenshots."""

from __future__ import annotations

import pytest

pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("browser")]

PAGES = {
    "/": "index",
    "/design.html": "design",
    "/magnets.html": "magnets",
    "/sweeps.html": "sweeps",
    "/optimize.html": "optimize",
    "/control.html": "control",
    "/simulation.html": "simulation",
    "/bench.html": "bench",
    "/dynamic.html": "dynamic",
    "/sessions.html": "sessions",
}

# Controls without a visible <label> around them nor an aria-label.
UNLABELLED = """() => Array.from(document.querySelectorAll('input, select, textarea'))
    .filter((c) => c.type !== 'hidden' && !c.closest('[hidden]'))
    .filter((c) => c.labels.length === 0 && !c.getAttribute('aria-label'))
    .map((c) => c.outerHTML.slice(0, 120))"""


def _check(page, path: str) -> None:
    page.goto(path)
    page.wait_for_selector("#health:text('server: ok')")
    nav = page.locator(".site-header nav a")
    assert nav.count() == len(PAGES)
    assert page.locator(".site-header nav a[aria-current=page]").get_attribute("href") == path
    assert page.evaluate(UNLABELLED) == []
    width = page.viewport_size["width"]
    assert page.evaluate("document.documentElement.scrollWidth") <= width


@pytest.mark.parametrize("path", list(PAGES))
def test_page_at_desktop_and_tablet_width(page, tablet_page, ui, path) -> None:
    # The flow tests save each page's 1280x800 screenshot after its main flow.
    _check(page, path)
    # axe-core on the loaded page: no serious or critical violation (issue 12).
    assert ui.serious_violations(page) == []
    _check(tablet_page, path)
    ui.screenshot(tablet_page, f"{PAGES[path]}-tablet-820x1180")


def test_overview_counts_what_is_stored(page, ui, server) -> None:
    page.goto("/")
    page.wait_for_selector('[data-count="magnets"]:text("force-curve datasets")')
    n = len(server.api("GET", "/api/magnets"))
    assert page.inner_text('[data-count="magnets"]') == f"{n} force-curve datasets"
    # Issue 12 defect 8: the API reports the port's `state`; the emulator is connected.
    status = server.api("GET", "/api/bench/status")
    assert status["state"] == "connected"
    page.wait_for_selector('[data-count="bench"]:text-matches("^connected to")')
    assert page.inner_text('[data-count="bench"]') == "connected to the emulator"
    ui.screenshot(page, "index-1280")


def test_api_token_is_asked_for_and_then_used(browser, second_app, console) -> None:
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    page = context.new_page()
    page.on("console", lambda m: console.errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: console.errors.append(str(e)))
    console.allow(r"status of 401")
    try:
        page.goto(second_app.url + "/design.html")
        page.wait_for_selector("#curve-status:text('401 points')")  # reads need no token
        page.fill("#design-name", "needs a token")
        page.click("#save")
        page.wait_for_selector("summary:text('API token needed')")
        assert "token" in page.inner_text("#page-error").lower()
        page.fill("#api-token", "lab-secret")
        page.click("#api-token-save")
        page.click("#save")
        page.wait_for_selector("#save-status:text('Saved as design')")
        assert page.inner_text("#token-box summary") == "API token ✓"
    finally:
        context.close()
    assert console.unexpected() == []
