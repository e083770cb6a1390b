"""Bill of materials and datasheet routes: stored designs and presets."""

from __future__ import annotations

from collections.abc import Callable

import pytest
from starlette.testclient import TestClient

from magsea.core.element import element_metrics
from magsea.core.presets import get_preset
from magsea.core.tables import csv_rows
from magsea.export.bom import BOM_COLUMNS

PHYSICS = "okken2021-prototype-physics"


def test_bom_of_a_stored_design_and_of_a_preset(client: TestClient, check_error: Callable) -> None:
    created = client.post(
        "/api/designs",
        json={
            "name": "four arms",
            "preset": PHYSICS,
            "design": {"n_arms": 4, "magnet_width_m": 0.007},
        },
    ).json()
    bom = client.get(f"/api/designs/{created['id']}/bom.json")
    assert bom.status_code == 200
    design = get_preset(PHYSICS).replace(n_arms=4, magnet_width_m=0.007)
    magnet = bom.json()["rows"][0]
    assert magnet["quantity"] == 16 == design.magnet_count
    assert len(bom.json()["pockets"]) == 16
    assert bom.json()["element_mass_kg"] == pytest.approx(element_metrics(design).element_mass_kg)
    csv = client.get(f"/api/designs/{created['id']}/bom.csv")
    assert csv.headers["content-type"].startswith("text/csv")
    assert f'filename="design-{created["id"]}-bom.csv"' in csv.headers["content-disposition"]
    rows = csv_rows(csv.text, comments=True)
    assert tuple(rows[0][1]) == BOM_COLUMNS and rows[1][1][3] == "16"
    preset = client.get(f"/api/element/presets/{PHYSICS}/bom.json").json()
    assert preset["rows"][0]["quantity"] == 12
    check_error(client.get("/api/designs/999/bom.json"), 404)
    from magsea.export.datasheet import chromium_path

    assert client.get("/api/meta").json()["datasheet"]["pdf"] is (chromium_path() is not None)
    check_error(client.get("/api/element/presets/no-such-preset/bom.csv"), 404)


@pytest.mark.slow
def test_datasheet_of_a_stored_design_names_it_and_its_requirements(
    client: TestClient, check_error: Callable
) -> None:
    reqs = client.post(
        "/api/requirement-sets",
        json={
            "name": "small lab",
            "requirements": [{"metric": "outer_diameter_m", "maximum": 0.1}],
        },
    ).json()
    created = client.post(
        "/api/designs",
        json={"name": "lab element", "preset": PHYSICS, "requirement_set_id": reqs["id"]},
    ).json()
    res = client.get(f"/api/designs/{created['id']}/datasheet.html?assumptions=thesis")
    assert res.status_code == 200 and res.headers["content-type"].startswith("text/html")
    assert "datasheet-thesis.html" in res.headers["content-disposition"]
    text = res.text
    assert "<h1>lab element</h1>" in text and f"stored design #{created['id']}" in text
    assert "Requirements: small lab" in text and "FAIL" in text  # 132 mm > 100 mm
    assert "<td>assumptions</td><td>set</td><td>thesis</td>" in text
    check_error(client.get(f"/api/designs/{created['id']}/datasheet.html?assumptions=lab"), 422)


def test_pdf_without_chromium_is_a_503_that_says_so(
    client: TestClient, check_error: Callable, monkeypatch, tmp_path
) -> None:
    monkeypatch.setenv("MAGSEA_CHROMIUM", str(tmp_path / "missing"))
    sheet = client.get("/api/meta").json()["datasheet"]
    assert sheet["pdf"] is False and "Chromium is not installed" in sheet["pdf_message"]
    body = check_error(client.get(f"/api/element/presets/{PHYSICS}/datasheet.pdf"), 503,
                       field="pdf")  # fmt: skip
    assert "Chromium is not installed" in body["message"] and body["code"] == "missing_extra"


@pytest.mark.slow
def test_a_stored_3d_check_of_the_same_design_is_on_its_sheet(
    client: TestClient, wait_final: Callable
) -> None:
    preset = "okken2021-prototype"
    before = client.get(f"/api/element/presets/{preset}/datasheet.html?assumptions=thesis").text
    assert "Not computed for this sheet" in before
    body = {"preset": preset, "deflection_rad": [0.1], "face_points": 4}
    accepted = client.post("/api/element/verify", json=body).json()
    assert wait_final(client, accepted["url"])["status"] == "done"
    # a check of another design (a different set-back) is not this design's
    other = {**body, "design": {"face_setback_m": 0.001}}
    assert (
        wait_final(client, client.post("/api/element/verify", json=other).json()["url"])["status"]
        == "done"
    )
    text = client.get(f"/api/element/presets/{preset}/datasheet.html?assumptions=thesis").text
    assert "Not computed for this sheet" not in text
    assert "3-D model (every magnet)" in text and "4 face points" in text
    ratio = client.get(accepted["url"]).json()["result"]["ratio_3d_to_slice"][0]
    assert f'<td class="num">{ratio:.4g}</td>' in text


@pytest.mark.slow
def test_the_sheets_of_an_edited_unsaved_design_are_of_the_edit(
    client: TestClient, check_error: Callable
) -> None:
    # the Design page had no sheet for an edit until it was saved
    edits = {"outer_radius_m": 0.061, "n_arms": 4, "magnet_width_m": 0.007}
    body = {"preset": PHYSICS, "design": edits, "name": "R2 61 mm", "based_on": f"preset {PHYSICS}"}
    design = get_preset(PHYSICS).replace(outer_radius_m=0.061, n_arms=4, magnet_width_m=0.007)
    csv = client.post("/api/designs/draft/bom.csv", json=body)
    assert csv.status_code == 200, csv.text
    assert 'filename="edited-design-bom.csv"' in csv.headers["content-disposition"]
    rows = csv_rows(csv.text, comments=True)
    assert rows[1][1][3] == str(design.magnet_count) == "16"
    assert "31 x 12" in rows[1][1][2]  # b = R2 - R1 = 31 mm
    res = client.post("/api/designs/draft/datasheet.html?assumptions=thesis", json=body)
    assert res.status_code == 200, res.text
    assert "edited-design-datasheet-thesis.html" in res.headers["content-disposition"]
    text = res.text
    assert "<h1>R2 61 mm</h1>" in text
    assert f"source: edited design, not saved (based on preset {PHYSICS})" in text
    assert "4 arms per hub" in text and "R2 = 61 mm" in text
    json_part = text.split('<pre id="design-json">')[1].split("</pre>")[0]
    assert "&quot;outer_radius_m&quot;: 0.061" in json_part
    # an edit that does not close is refused by name, as on the page
    bad = {"preset": PHYSICS, "design": {"inner_radius_m": 0.07}}
    r = client.post("/api/designs/draft/datasheet.html", json=bad)
    check_error(r, 422, field="design.outer_radius_m")
    check_error(client.post("/api/designs/draft/bom.csv", json={"preset": "nope"}), 404)
    check_error(client.post("/api/designs/draft/bom.csv", json={**body, "name": ""}), 422)
