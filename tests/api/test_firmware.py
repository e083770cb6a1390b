"""POST /api/control/firmware: the core's exported controller as a zip or JSON."""

from __future__ import annotations

import io
import json
import zipfile
from collections.abc import Callable

from starlette.testclient import TestClient

from magsea.core.controller_step import ExportedController
from magsea.export.firmware import exported_for_design


def test_zip_holds_the_c_sources_and_the_cores_json(client: TestClient) -> None:
    response = client.post("/api/control/firmware", json={})
    assert response.status_code == 200, response.text
    assert response.headers["content-type"] == "application/zip"
    assert (
        "magsea-controller-okken2021-prototype-physics.zip"
        in (response.headers["content-disposition"])
    )
    with zipfile.ZipFile(io.BytesIO(response.content)) as zf:
        names = set(zf.namelist())
        data = json.loads(zf.read("magsea_controller.json"))
        header = zf.read("magsea_controller.h").decode()
    assert {"magsea_controller.c", "magsea_controller_fixed.h"} <= names
    assert "#define MAGSEA_DELAY_SAMPLES 1" in header
    core = exported_for_design().to_dict()
    assert data["schedule"] == core["schedule"]
    assert ExportedController.from_dict(data).gains.shape == (46, 4)


def test_json_follows_the_request(client: TestClient) -> None:
    body = {"controller": "lqr:40", "format": "json", "q1": 2.0, "current_limit_a": 5.0,
            "assumptions": "thesis", "sample_rate_hz": 4000}  # fmt: skip
    response = client.post("/api/control/firmware", json=body)
    assert response.status_code == 200, response.text
    data = response.json()
    assert data["sample_rate_hz"] == 4000.0 and data["limits"]["peak_current_a"] == 5.0
    assert data["info"]["controller"]["q1"] == 2.0 and data["info"]["assumptions"] == "thesis"
    assert len(data["schedule"]["gains"]) == 1
    assert any("board measures" in n for n in data["info"]["notes"])
    body = {"format": "json", "torque_rate_estimator": "difference",
            "encoder_counts_per_rev": 4096, "delay_samples": 0}  # fmt: skip
    data = client.post("/api/control/firmware", json=body).json()
    assert data["estimator"]["torque_rate"] == "difference" and data["delay_samples"] == 0
    assert len(data["schedule"]["columns"]) == 3


def test_firmware_errors_name_the_field(client: TestClient, check_error: Callable) -> None:
    post = lambda body: client.post("/api/control/firmware", json=body)  # noqa: E731
    check_error(post({"assumptions": "thesis"}), 422, field="sample_rate_hz")
    check_error(post({"preset": "nope"}), 404, field="preset")
    check_error(post({"controller": "pid"}), 422, field="controller")
    check_error(post({"sample_rate_hz": 1}), 422, field="sample_rate_hz")


def test_a_stiffness_out_of_range_is_422(client: TestClient) -> None:
    # named as sent, controller (the request has no stiffness_nm_per_rad), with the range
    for text in ("lqr:1e308", "lqr:-5", "lqr:0", "lqr:abc", "lqr:nan", "lqr:"):  # 1e308: a 500
        r = client.post("/api/control/firmware", json={"controller": text, "format": "json"})
        assert r.status_code == 422, r.text
        error = r.json()["error"]
        assert error["field"] == "controller" and error["details"]["value"] == text
        assert "0.001..1e6 Nm/rad" in error["message"] and repr(text) in error["message"]
    r = client.post("/api/control/firmware", json={"controller": "scheduled:foo"})
    assert r.status_code == 422 and r.json()["error"]["field"] == "controller"  # schedule_method
    assert "scheduled[:fraction|table|exact]" in r.json()["error"]["message"]


def test_a_schedule_range_upside_down_names_its_bound(client: TestClient) -> None:
    # was 'stiffness_grid_nm_per_rad must be finite and strictly increasing', [100, 98, ...]
    body = {"k_min_nm_per_rad": 100, "k_max_nm_per_rad": 10, "format": "json"}
    r = client.post("/api/control/firmware", json=body)
    assert r.status_code == 422, r.text
    error = r.json()["error"]
    assert error["field"] == "k_max_nm_per_rad" and error["details"]["value"] == 10
    assert "larger than k_min_nm_per_rad (100)" in error["message"]
