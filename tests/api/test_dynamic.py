"""/api/dynamic on the emulator: a chirp run from the API with every frame stored, its
frames (paged JSON, CSV), the live stream, stop, and errors that name their field."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
from starlette.testclient import TestClient
from tests.conftest import wait_until

from magsea.core.excitation import parse_excitation

CHIRP = {"kind": "chirp", "amplitude_nm": 0.8, "offset_nm": 0.4, "duration_s": 0.5,
         "f0_hz": 5.0, "f1_hz": 60.0}  # fmt: skip


def wait_final(client: TestClient, run_id: int, timeout_s: float = 15.0) -> dict[str, Any]:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        run = client.get(f"/api/dynamic/runs/{run_id}").json()
        if run["status"] != "running":
            return run
        time.sleep(0.05)
    raise AssertionError(f"run {run_id} still running")


def test_a_chirp_run_from_the_api_is_stored_with_every_frame(client: TestClient) -> None:
    with client.websocket_connect("/api/dynamic/stream") as ws:
        first = ws.receive_json()
        assert first["type"] == "status" and not first["status"]["connected"]
        r = client.post("/api/dynamic/runs", json={"mode": "torque", "excitation": CHIRP,
                                                    "name": "chirp 5-60 Hz"})  # fmt: skip
        assert r.status_code == 201, r.text
        run = r.json()
        assert run["status"] == "running" and run["board"]["rate_hz"] == 2000
        assert run["board"]["protocol_version"] == 1 and run["board"]["emulator"]
        frames: list[dict[str, Any]] = []
        last_run = None
        while last_run is None:
            msg = ws.receive_json()
            if msg["type"] == "frames":
                frames += msg["frames"]
            elif (
                msg["type"] == "status" and (msg["status"]["last_run"] or {}).get("id") == run["id"]
            ):
                last_run = msg["status"]["last_run"]
    assert last_run["status"] == "done"
    stored = [f for f in frames if f["stored"]]
    assert 30 <= len(stored) <= 60  # decimated to about 100 per second of the 0.5 s run
    assert all(0 <= f["sample"] < 1000 for f in stored)
    done = wait_final(client, run["id"])
    assert done["frames_stored"] == done["frames_received"] == 1000 and done["frames_lost"] == 0
    assert done["excitation"]["kind"] == "chirp" and done["truth"]["reflected_inertia_kg_m2"] > 0
    page = client.get(f"/api/dynamic/runs/{run['id']}/frames", params={"offset": 200, "limit": 300})
    body = page.json()
    assert body["count"] == 300 and body["next_offset"] == 500 and body["total"] == 1000
    cols = body["columns"]
    assert cols["sample"] == list(range(200, 500))
    np.testing.assert_allclose(cols["time_s"], np.arange(200, 500) / 2000.0)
    expected = parse_excitation(CHIRP, sample_rate_hz=2000).signal().setpoint_nm[200:500]
    np.testing.assert_allclose(cols["setpoint"], expected, rtol=1e-6, atol=1e-6)
    assert np.corrcoef(cols["torque_nm"][:200], cols["setpoint"][:200])[0, 1] > 0.9
    csv = client.get(f"/api/dynamic/runs/{run['id']}/frames.csv")
    assert (
        csv.headers["content-disposition"] == f'attachment; filename="dynamic-run-{run["id"]}.csv"'
    )
    lines = csv.text.strip().splitlines()
    assert (
        lines[0].startswith("sample,time_s,setpoint,torque_nm,deflection_rad")
        and len(lines) == 1001
    )
    listed = client.get("/api/dynamic/runs").json()
    assert listed[0]["id"] == run["id"]
    assert client.post("/api/dynamic/disconnect").json()["connected"] is False


def test_stop_ends_a_run(client: TestClient) -> None:
    r = client.post("/api/dynamic/runs", json={"mode": "current", "setpoints": [0.3] * 20000})
    assert r.status_code == 201, r.text
    run_id = r.json()["id"]
    assert wait_until(lambda: client.get("/api/dynamic/status").json()["run"]["stored"] > 50, 5.0)
    stopped = client.post("/api/dynamic/stop").json()
    assert stopped["run_id"] == run_id
    run = client.get(f"/api/dynamic/runs/{run_id}").json()
    assert run["status"] == "stopped" and 50 < run["frames_stored"] < 20000
    assert client.post("/api/dynamic/stop").json()["run_id"] is None
    assert client.delete(f"/api/dynamic/runs/{run_id}").status_code == 204
    assert client.get(f"/api/dynamic/runs/{run_id}").status_code == 404


def test_bad_runs_name_their_field(client: TestClient, check_error: Callable[..., dict]) -> None:
    over = client.post("/api/dynamic/runs", json={"mode": "torque", "setpoints": [0.0, 40.0]})
    err = check_error(over, 422, field="setpoints")
    assert "11.074 Nm" in err["message"] and "40" in err["message"]
    nyquist = client.post("/api/dynamic/runs", json={"excitation": {**CHIRP, "f1_hz": 1500.0}})
    assert "Nyquist" in check_error(nyquist, 422, field="f1_hz")["message"]
    both = client.post("/api/dynamic/runs", json={"excitation": CHIRP, "setpoints": [0.0]})
    check_error(both, 422)
    limits = client.post(
        "/api/dynamic/runs", json={"setpoints": [0.0], "limits": {"deflection_rad": 1.0}}
    )
    assert "free travel" in check_error(limits, 422, field="limits.deflection_rad")["message"]
    driven = client.post(
        "/api/dynamic/runs", json={"setpoints": [0.0], "output": {"kind": "driven", "f0_hz": 1}}
    )
    assert "output.velocity_amplitude_rad_per_s is required" in check_error(driven, 422)["message"]
    check_error(client.get("/api/dynamic/runs/999"), 404, field="run_id")
    check_error(client.post("/api/dynamic/connect", json={"port": "/etc/passwd"}), 422)
    client.post("/api/dynamic/disconnect")


def test_a_bad_controller_upload_is_refused_before_the_run(
    client: TestClient, check_error: Callable[..., dict]
) -> None:
    """A controller the board would refuse (not an export, wrong gain-table shape, a rate
    that is not a multiple of the board's) is a 422 naming the field; no run is stored
    (it was a 201 and then a run 'failed' with the board's refusal code)."""
    from magsea.bench.dynamic.emulator import default_controller_json

    good = default_controller_json(None, 2000.0)
    sp = [0.0] * 10
    empty = client.post("/api/dynamic/runs", json={"setpoints": sp, "controller": {}})
    assert "magsea-controller" in check_error(empty, 422, field="controller.format")["message"]
    table = good["schedule"]
    assert isinstance(table, dict) and "gains" in table
    rows = [row[:2] for row in table["gains"]]  # each row one column short
    shape = client.post(
        "/api/dynamic/runs",
        json={"setpoints": sp, "controller": {**good, "schedule": {**table, "gains": rows}}},
    )
    check_error(shape, 422, field="controller.gains")
    at_3k = client.post(
        "/api/dynamic/runs", json={"setpoints": sp, "controller": {**good, "sample_rate_hz": 3000}}
    )
    err = check_error(at_3k, 422, field="controller.sample_rate_hz")
    assert "2000 Hz" in err["message"] and "3000" in err["message"]
    rate = client.post(
        "/api/dynamic/runs", json={"excitation": {**CHIRP, "sample_rate_hz": 1000.0}}
    )
    assert "2000 Hz" in check_error(rate, 422, field="excitation.sample_rate_hz")["message"]
    assert client.get("/api/dynamic/runs").json() == []
    client.post("/api/dynamic/disconnect")


def test_a_tiny_limit_states_the_range_it_leaves(
    client: TestClient, check_error: Callable[..., dict]
) -> None:
    """Limits far below the set-points: the message gives the range they leave in digits
    that show it (it said 'at most 0.000 Nm' at the deflection limit '0.0000 rad')."""
    small = client.post(
        "/api/dynamic/runs", json={"setpoints": [0.5], "limits": {"deflection_rad": 1e-6}}
    )
    err = check_error(small, 422, field="setpoints")
    assert "0.000 Nm" not in err["message"] and "1e-06 rad" in err["message"], err["message"]
    assert "3.89e-05 Nm" in err["message"], err["message"]  # k(0) ~ 38.9 Nm/rad times 1e-6
    weak = client.post(
        "/api/dynamic/runs", json={"setpoints": [0.5], "limits": {"current_a": 1e-6}}
    )
    err = check_error(weak, 422, field="setpoints")
    assert "+-0.000 Nm" not in err["message"] and "7.38e-07 Nm" in err["message"], err["message"]
    client.post("/api/dynamic/disconnect")


def test_every_leaf_of_a_run_given_hostile_values_is_a_4xx_naming_it(client: TestClient) -> None:
    """One leaf of a valid run (excitation, limits, driven output, mode, name) at a time
    is NaN, +-inf, 1e308, 5e-324, 2**63, a lone surrogate, a huge string...: every answer
    is a 201 or a 4xx in the error shape that names a field, never a 500 (a lone surrogate
    in excitation.kind was: the error echoed it and could not be encoded)."""
    import json as _json

    body: dict[str, Any] = {
        "mode": "torque",
        "name": "fuzz",
        "excitation": {"kind": "chirp", "amplitude_nm": 0.3, "offset_nm": 0.1,
                       "duration_s": 0.02, "f0_hz": 20.0, "f1_hz": 200.0, "sweep": "log"},
        "limits": {"current_a": 10.0, "deflection_rad": 0.1, "max_lost_frames": 5,
                   "frame_timeout_s": 1.0, "board_watchdog_ms": 1000},
        "output": {"kind": "driven", "velocity_amplitude_rad_per_s": 0.5, "f0_hz": 1.0,
                   "f1_hz": 5.0, "sweep": "linear"},
    }  # fmt: skip
    numbers: list[Any] = [float("nan"), float("inf"), float("-inf"), 1e308, 5e-324, -1.0,
                          2**63, None]  # fmt: skip
    strings: list[Any] = ["", "\ud800", "x" * 5000, 3]
    leaves = [(group, key) for group in ("excitation", "limits", "output") for key in body[group]]
    leaves += [(None, "mode"), (None, "name")]
    idle = lambda: client.get("/api/dynamic/status").json()["run"] is None  # noqa: E731
    assert client.post("/api/dynamic/runs", json=body).status_code == 201
    failures, count, last = [], 0, ""
    for group, key in leaves:
        original = body[group][key] if group else body[key]
        for value in strings if isinstance(original, str) else numbers:
            mutated = _json.loads(_json.dumps(body))
            (mutated[group] if group else mutated)[key] = value
            assert wait_until(idle, 10.0), last
            raw = _json.dumps(mutated, allow_nan=True).encode()
            r = client.post(
                "/api/dynamic/runs", content=raw, headers={"content-type": "application/json"}
            )
            count += 1
            what = last = f"{group}.{key}={value!r:.30} -> {r.status_code}"
            if r.status_code == 201:  # a valid run (None: a default, e.g. 10 s): end it
                client.post("/api/dynamic/stop")
            if r.status_code >= 500 or r.status_code not in (201, 409, 413, 422):
                failures.append(f"{what}: {r.status_code} {r.text[:200]}")
            elif r.status_code >= 400:
                error = r.json().get("error") or {}
                if not error.get("field") or not error.get("message"):
                    failures.append(f"{what}: no field named: {r.text[:200]}")
    assert count > 100 and not failures, "\n".join(failures)
    assert wait_until(idle, 10.0)
    client.post("/api/dynamic/disconnect")
