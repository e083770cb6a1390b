"""Design page: the 3-D preview of both hubs with the magnets, and the CAD download."""

from __future__ import annotations

import json
import zipfile

import pytest
from tests.conftest import require_optional

pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("browser"), pytest.mark.slow]


def test_preview_shows_both_hubs_and_the_magnets_and_downloads_the_zip(page, ui, server) -> None:
    require_optional("build123d", "MAGSEA_REQUIRE_CAD", module="build123d")
    page.goto("/design.html")  # the default, physics preset
    page.wait_for_selector("#curve-status:text('401 points')")
    page.click("#cad-preview")
    page.wait_for_selector("#cad-status:text('2 hubs, 12 magnets at rest')", timeout=90_000)
    traces = page.evaluate(
        """() => document.getElementById('cad-plot').data.map(t => ({
            type: t.type, name: t.name, vertices: t.x.length, triangles: t.i.length,
            zmax: Math.max(...t.z), rmax: Math.max(...t.x.map((x, n) => Math.hypot(x, t.y[n]))),
        }))"""
    )
    assert [t["type"] for t in traces] == ["mesh3d"] * 4
    assert [t["name"] for t in traces] == [
        "motor-side hub", "output hub", "magnets, N counter-clockwise", "magnets, N clockwise",
    ]  # fmt: skip
    # drawn in mm: the hubs out to R2 + rim = 66 mm; the magnets (box, 8 corners each,
    # 12 triangles) inside the 12 mm layer, 6 per polarity
    assert traces[0]["rmax"] == pytest.approx(66.0, abs=1e-3)
    assert traces[2]["triangles"] == 6 * 12 and traces[3]["triangles"] == 6 * 12
    assert traces[2]["zmax"] == pytest.approx(6.0, abs=1e-6)
    # the parts' masses are the element metrics' (the same solids)
    body = {"preset": "okken2021-prototype-physics"}
    metrics = server.api("POST", "/api/element/curve", body)["metrics"]
    text = page.inner_text("#cad-parts")
    hubs_g = [float(part.split(" g")[0].rsplit(" ", 1)[1]) for part in text.split(";")[:2]]
    assert sum(hubs_g) == pytest.approx(metrics["hub_mass_kg"] * 1e3, abs=0.11)
    assert "12 magnets" in text
    assert ui.serious_violations(page) == []  # axe-core with the 3-D figure drawn
    with page.expect_download(timeout=90_000) as info:
        page.click("#cad-download")
    assert info.value.suggested_filename == "magsea-cad.zip"
    with zipfile.ZipFile(info.value.path()) as zf:
        assert "hub_output.stl" in zf.namelist()
        assert json.loads(zf.read("checks.json"))["passed"] is True
    page.wait_for_selector("#cad-status:text('downloaded magsea-cad.zip')")
