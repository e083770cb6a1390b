"""/api/cad: the zip of STEP/STL/DXF with the checks, the preview mesh, and the missing extra."""

from __future__ import annotations

import io
import json
import sys
import zipfile
from collections.abc import Callable

import numpy as np
import pytest
from numpy.testing import assert_allclose
from starlette.testclient import TestClient
from tests.conftest import require_optional

from magsea.core.element import element_metrics
from magsea.core.presets import get_preset


@pytest.fixture(autouse=True)
def _cad() -> None:
    require_optional("build123d", "MAGSEA_REQUIRE_CAD", module="build123d")


def test_meta_says_cad_is_available(client: TestClient) -> None:
    extras = client.get("/api/meta").json()["extras"]
    assert extras == {"cad": True, "cad_message": None}


def test_preview_meshes_both_hubs_and_every_magnet(client: TestClient) -> None:
    r = client.post("/api/cad/preview", json={"preset": "okken2021-prototype"})
    assert r.status_code == 200, r.text
    body = r.json()
    assert [h["name"] for h in body["hubs"]] == ["hub_motor", "hub_output"]
    assert [h["hub"] for h in body["hubs"]] == ["inner", "outer"]
    assert len(body["magnets"]) == 12
    for hub in body["hubs"]:
        v = np.array(hub["vertices_m"])
        f = np.array(hub["faces"])
        assert f.min() == 0 and f.max() == len(v) - 1
        # in metres: the outer diameter is 132 mm, the element 39.5 mm thick
        assert_allclose(np.hypot(v[:, 0], v[:, 1]).max(), 0.066, rtol=1e-6)
        assert v[:, 2].min() >= -0.0395 / 2 - 1e-9 and v[:, 2].max() <= 0.0395 / 2 + 1e-9
    metrics = element_metrics(get_preset("okken2021-prototype"))
    parts = body["parts"]
    hubs = parts["hub_motor"]["mass_kg"] + parts["hub_output"]["mass_kg"]
    assert_allclose(hubs, metrics.hub_mass_kg, rtol=1e-9)
    assert_allclose(parts["magnets"]["mass_kg"], metrics.magnet_mass_kg, rtol=1e-12)
    assert body["geometry"]["pocket_clearance_m"] == 1e-4


def test_zip_holds_the_files_and_passing_checks(client: TestClient) -> None:
    r = client.post(
        "/api/cad",
        json={"preset": "okken2021-prototype-physics", "design": {"free_travel_rad": 0.15},
              "geometry": {"pocket_clearance_m": 0.00015}},
    )  # fmt: skip
    assert r.status_code == 200, r.text
    assert r.headers["content-type"] == "application/zip"
    assert 'filename="magsea-cad.zip"' in r.headers["content-disposition"]
    zf = zipfile.ZipFile(io.BytesIO(r.content))
    assert sorted(zf.namelist()) == sorted(
        ["hub_motor.step", "hub_motor.stl", "hub_output.step", "hub_output.stl",
         "profile.dxf", "checks.json"]
    )  # fmt: skip
    assert zf.read("hub_motor.step").startswith(b"ISO-10303-21")
    checks = json.loads(zf.read("checks.json"))
    assert checks["passed"] is True
    assert all(c["passed"] for c in checks["checks"])
    assert "pockets hub_output (STEP)" in {c["name"] for c in checks["checks"]}


def test_designs_that_do_not_fit_are_422_naming_the_field(
    client: TestClient, check_error: Callable[..., dict]
) -> None:
    r = client.post(
        "/api/cad/preview", json={"preset": "okken2021-prototype", "design": {"rim_width_m": 0.003}}
    )
    error = check_error(r, 422, field="design.rim_width_m")
    assert "rim" in error["message"]
    r = client.post("/api/cad", json={"preset": "okken2021-prototype",
                                      "geometry": {"bore_diameter_m": 0.08}})  # fmt: skip
    check_error(r, 422, field="geometry.bore_diameter_m")
    r = client.post("/api/cad", json={"preset": "okken2021-prototype",
                                      "geometry": {"flange_hole_count": 1}})  # fmt: skip
    assert r.status_code == 422


def test_without_the_extra_the_api_says_so(
    client: TestClient, check_error: Callable[..., dict], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "build123d", None)  # as if it were not installed
    extras = client.get("/api/meta").json()["extras"]
    assert extras["cad"] is False and "magsea[cad]" in extras["cad_message"]
    for path in ("/api/cad", "/api/cad/preview"):
        r = client.post(path, json={"preset": "okken2021-prototype"})
        error = check_error(r, 503)
        assert "magsea[cad]" in error["message"]


def test_unprintable_walls_and_features_are_422_naming_the_field(
    client: TestClient, check_error: Callable[..., dict]
) -> None:
    base = {"preset": "okken2021-prototype-physics"}
    for geometry, field in (
        ({"pocket_wall_m": 1e-9}, "geometry.pocket_wall_m"),  # was a 500 (no solid)
        ({"bore_diameter_m": 1e-300, "key_width_m": 0}, "geometry.bore_diameter_m"),  # was a 500
        ({"min_wall_m": 0.003}, "geometry.pocket_wall_m"),
    ):
        for path in ("/api/cad/preview", "/api/cad"):
            error = check_error(client.post(path, json={**base, "geometry": geometry}), 422,
                                field=field)  # fmt: skip
            assert "min_wall_m" in error["message"]
    # 10 um of wall between the pocket and the contact face
    r = client.post("/api/cad/preview", json={**base, "design": {"face_setback_m": 1.1e-4}})
    error = check_error(r, 422, field="design.face_setback_m")
    assert "0.0005" in error["message"] and "min_wall_m (0.0004)" in error["message"]
