"""Design page: the 3-D preview of both hubs with the magnets, and the CAD download."""

from __future__ import annotations

import json
import zipfile

import numpy as np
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


def test_preview_of_an_edited_design_says_when_it_is_out_of_date_or_refused(page, console) -> None:
    require_optional("build123d", "MAGSEA_REQUIRE_CAD", module="build123d")
    console.allow(r"status of 422")
    page.goto("/design.html")
    page.wait_for_selector("#curve-status:text('401 points')")
    page.click("#cad-preview")
    page.wait_for_selector("#cad-status:text('2 hubs, 12 magnets at rest')", timeout=90_000)
    # an edit: the drawn preview is said to be out of date (it went on showing 3 arms)
    page.select_option("select[name=magnet_type]", "arc")
    page.fill("input[name=n_arms]", "4")
    page.wait_for_selector("#cad-status:text('out of date')")
    assert "stale" in page.locator("#cad-plot").get_attribute("class")
    page.wait_for_selector("#curve-status:text('401 points')")
    page.click("#cad-preview")
    page.wait_for_selector("#cad-status:text('2 hubs, 8 magnets at rest')", timeout=90_000)
    assert "stale" not in page.locator("#cad-plot").get_attribute("class")
    traces = page.evaluate(
        "() => document.getElementById('cad-plot').data.map(t => [t.name, t.i.length])"
    )
    assert [name for name, _ in traces][2:] == ["magnets, N counter-clockwise",
                                                "magnets, N clockwise"]  # fmt: skip
    assert traces[2][1] > 12 * 4  # arcs: more triangles than 4 boxes
    assert "8 magnets" in page.inner_text("#cad-parts")
    # a design that does not close: refused by name at its field, the status says so
    page.fill("input[name=inner_radius]", "70")
    page.click("#cad-preview")
    page.wait_for_selector("#cad-status:text('not built: see the message')", timeout=30_000)
    error = page.locator('[data-field="outer_radius_m"] ~ .field-error')
    error.wait_for()
    text = error.inner_text()  # in the page's labels and units
    assert "Outer radius R2" in text and "(70 mm)" in text and "received 60 mm" in text


def test_preview_of_a_stored_design_keeps_its_face_setback_through_an_edit(page, server) -> None:
    # the form has no set-back field: the page keeps the stored design's, under the edits
    # (the physics preset's own is 1.84 mm)
    require_optional("build123d", "MAGSEA_REQUIRE_CAD", module="build123d")
    body = {"name": "set back 2 mm", "preset": "okken2021-prototype-physics",
            "design": {"face_setback_m": 0.002, "magnet_width_m": 0.01}}  # fmt: skip
    created = server.api("POST", "/api/designs", body)
    page.goto(f"/design.html?id={created['id']}")
    page.wait_for_selector("#curve-status:text('401 points')")
    page.fill("input[name=outer_radius]", "61")  # an edit, not saved
    page.wait_for_selector("#curve-status:text('401 points')")
    page.click("#cad-preview")
    page.wait_for_selector("#cad-status:text('2 hubs, 12 magnets at rest')", timeout=90_000)
    drawn = page.evaluate(
        """() => document.getElementById('cad-plot').data.slice(2).map(t =>
            t.x.map((x, n) => [x, t.y[n], t.z[n]]))"""
    )
    plain = {
        "preset": "okken2021-prototype-physics",
        "design": {"magnet_width_m": 0.01, "outer_radius_m": 0.061, "face_setback_m": 0.0},
    }
    edited = {**plain, "design": {**plain["design"], "face_setback_m": 0.002}}
    expected = server.api("POST", "/api/cad/preview", edited)["magnets"]
    without = server.api("POST", "/api/cad/preview", plain)["magnets"]

    def vertices_mm(magnets, polarity):
        return np.array([[c * 1e3 for c in v] for m in magnets if m["polarity"] == polarity
                         for v in m["vertices_m"]])  # fmt: skip

    for trace, polarity in zip(drawn, (1, -1), strict=True):
        np.testing.assert_allclose(np.array(trace), vertices_mm(expected, polarity), atol=1e-6)
        # 2 mm set back: the magnets sit 2 mm from where they are without any
        shift = np.linalg.norm(np.array(trace) - vertices_mm(without, polarity), axis=1)
        assert shift.min() > 1.9 and shift.max() < 2.1, (shift.min(), shift.max())
