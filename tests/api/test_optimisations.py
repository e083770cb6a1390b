"""/api/optimisations: a long job in a child process, progress, the stored result, errors."""

from __future__ import annotations

import json
from collections.abc import Callable

import pytest
from starlette.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from magsea.core.optimize import OptimizeSpec, optimize, optimize_from_dict
from magsea.core.presets import DEFAULT_PRESET, get_preset

BODY = {
    "name": "lighter",
    "objectives": ["min:element_mass_kg", "max:torque_range_nm"],
    "budget": 120,
    "population": 20,
    "seed": 1,
    "check_3d": 1,
}


@pytest.mark.slow
def test_optimisation_runs_as_a_job_and_stores_the_cores_result(
    client: TestClient, read_socket: Callable, wait_final: Callable
) -> None:
    response = client.post("/api/optimisations", json=BODY)
    assert response.status_code == 202, response.text
    accepted = response.json()
    assert accepted["url"] == f"/api/optimisations/{accepted['id']}"
    messages, code = read_socket(client, accepted["progress_url"])
    assert code == 1000 and messages[-1]["status"] == "done"
    progress = [m["progress"] for m in messages]
    assert progress == sorted(progress) and progress[-1] == 1.0
    done = wait_final(client, accepted["url"])
    assert done["status"] == "done", done
    # the same front as the core with the same seed
    body = {k: v for k, v in BODY.items() if k != "name"}
    spec: OptimizeSpec = optimize_from_dict(get_preset(DEFAULT_PRESET), body)
    expected = json.loads(json.dumps(optimize(spec).to_dict()))
    assert done["result"] == expected  # front, closest, history, warnings: everything
    assert done["n_evaluations"] == 120 == done["result"]["evaluations"]
    assert done["n_front"] == len(expected["front"])
    assert expected["front"] or expected["closest"]["design"]
    assert done["spec"]["spec"]["seed"] == 1 and done["spec"]["base"]["n_arms"] == 3
    listed = client.get("/api/optimisations").json()
    assert [o["id"] for o in listed] == [accepted["id"]] and "result" not in listed[0]


def test_cancel_a_running_optimisation(client: TestClient) -> None:
    body = {**BODY, "budget": 20000, "population": 100, "check_3d": 0}
    job_id = client.post("/api/optimisations", json=body).json()["id"]
    with client.websocket_connect(f"/api/optimisations/{job_id}/progress") as ws:
        assert ws.receive_json()["status"] in ("queued", "running")
        assert client.delete(f"/api/optimisations/{job_id}").status_code == 202
        last = None
        try:
            while True:
                last = ws.receive_json()
        except WebSocketDisconnect as closed:
            assert closed.code == 1000
    assert last is not None and last["status"] == "cancelled"
    stored = client.get(f"/api/optimisations/{job_id}").json()
    assert stored["status"] == "cancelled" and stored["result"] is None
    assert client.delete(f"/api/optimisations/{job_id}").status_code == 204
    assert client.get(f"/api/optimisations/{job_id}").status_code == 404


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({"objectives": ["min:colour"]}, "objective"),
        ({"objectives": []}, "objectives"),
        ({"objectives": ["min:element_mass_kg"], "ranges": {"n_arms": [1, 5]}}, "ranges.n_arms"),
        ({"objectives": ["min:element_mass_kg"], "budget": 10**6}, "budget"),
        ({"objectives": ["min:element_mass_kg"], "grades": ["N99"]}, "grades"),
        ({"objectives": ["min:element_mass_kg"], "force_model": "guess"}, "force_model"),
    ],
)
def test_bad_input_is_a_422_naming_the_field(
    client: TestClient, check_error: Callable, body: dict, field: str
) -> None:
    error = check_error(client.post("/api/optimisations", json=body), 422, field=field)
    assert error["code"] == "invalid_input"
    assert client.get("/api/optimisations").json() == []


M = ["min:element_mass_kg"]


@pytest.mark.parametrize(
    ("body", "field", "expected"),
    [
        ({"objectives": ["min:nosuchmetric"]}, "objective", ["'nosuchmetric'", "element_mass_kg"]),
        ({"objectives": ["foo"]}, "objective", ["'foo'", "min:METRIC or max:METRIC"]),
        (
            {"objectives": [*M, "max:torque_range_nm", "max:dynamic_range", "min:thickness_m"]},
            "objectives",
            ["at most 3", "not 4"],
        ),
        ({"objectives": M, "budget": 0}, "budget", ["[40, 20000]", "received 0"]),
        ({"objectives": M, "budget": 1e12}, "budget", ["[40, 20000]", "received 1000000000000"]),
        ({"objectives": M, "budget": 10, "population": 20}, "budget", ["[20, 20000]"]),
        ({"objectives": M, "budget": 1e300}, "budget", ["max_budget", "1e+300"]),
        ({"objectives": M, "budget": 2.5}, "budget", ["integer", "2.5"]),
        ({"objectives": M, "budget": "abc"}, "budget", ["integer", "'abc'"]),
        ({"objectives": M, "seed": -1}, "seed", ["[0, 4294967295]", "received -1"]),
        ({"objectives": M, "seed": 2**40}, "seed", ["[0, 4294967295]", "1099511627776"]),
        ({"objectives": M, "seed": True}, "seed", ["[0, 4294967295]", "True"]),
        ({"objectives": M, "population": 1}, "population", ["[4, 1000]", "received 1"]),
        ({"objectives": M, "check_3d": 99}, "check_3d", ["[0, 20]", "received 99"]),
        ({"objectives": M, "requirements": "nosuch"}, "requirements", ["JSON object", "nosuch"]),
    ],
)
def test_hostile_input_is_a_422_naming_field_value_and_range(
    client: TestClient, check_error: Callable, body: dict, field: str, expected: list[str]
) -> None:
    error = check_error(client.post("/api/optimisations", json=body), 422, field=field)
    assert error["message"].startswith(f"Input {field} ")
    for text in expected:
        assert text in error["message"], (text, error["message"])
    assert client.get("/api/optimisations").json() == []


def test_options_come_from_the_core(client: TestClient) -> None:
    options = client.get("/api/optimisations/options").json()
    metrics = [m["metric"] for m in options["objective_metrics"]]
    assert "element_mass_kg" in metrics and "torque_range_nm" in metrics
    assert options["default_ranges"]["n_arms"] == [2, 8]
    assert {"label": "12x30x12", "size_m": [0.012, 0.03, 0.012]} in options["magnets"]
    assert "okken2021-table-2.2" in options["requirement_sets"]
    assert options["max_budget"] == 20000
    assert client.get("/api/optimisations/12345").status_code == 404
