"""Accessibility: every page has a working skip link (issue 12, "Keyboard and
accessibility"). axe-core runs on every page in test_layout (Ui.serious_violations)."""

from __future__ import annotations

import pytest

pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("browser")]


def test_skip_link_moves_focus_to_the_content(page) -> None:
    page.goto("/design.html")
    page.wait_for_selector("#health:text('server: ok')")
    page.keyboard.press("Tab")
    focused = page.evaluate("document.activeElement.textContent")
    assert focused == "Skip to the content"
    page.keyboard.press("Enter")
    assert page.evaluate("document.activeElement.tagName") == "MAIN"


def test_design_page_with_the_thesis_preset_passes_axe(page, ui) -> None:
    """The thesis fit's basis note is a warning (.hint.warn): its colours were 4.44:1."""
    page.goto("/design.html?preset=okken2021-prototype")
    page.wait_for_selector("#basis-note.warn")
    assert ui.serious_violations(page) == []
