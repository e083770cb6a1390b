"""Analysis and identification of dynamic-bench runs on the emulator through the API."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from starlette.testclient import TestClient
from tests.conftest import wait_until

CHIRP = {"kind": "chirp", "amplitude_nm": 1.0, "offset_nm": 2.0, "duration_s": 3.0,
         "f0_hz": 2.0, "f1_hz": 300.0}  # fmt: skip


def finished_run(
    client: TestClient,
    excitation: dict[str, Any],
    timeout_s: float = 30.0,
    output: dict[str, Any] | None = None,
) -> int:
    body: dict[str, Any] = {"mode": "torque", "excitation": excitation}
    if output is not None:
        body["output"] = output
    r = client.post("/api/dynamic/runs", json=body)
    assert r.status_code == 201, r.text
    run_id = r.json()["id"]
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        run = client.get(f"/api/dynamic/runs/{run_id}").json()
        if run["status"] != "running":
            assert run["status"] == "done", run
            return int(run_id)
        time.sleep(0.05)
    raise AssertionError(f"run {run_id} still running")


@pytest.mark.slow
@pytest.mark.xdist_group("dynamic-bench")
def test_a_chirp_is_analysed_and_identified_against_the_emulators_truth(
    client: TestClient, wait_final: Callable[..., dict[str, Any]]
) -> None:
    run_id = finished_run(client, CHIRP)
    r = client.post(f"/api/dynamic/runs/{run_id}/analysis", json={})
    assert r.status_code == 202, r.text
    job = r.json()
    assert job["url"] == f"/api/dynamic/analyses/{job['id']}"
    done = wait_final(client, job["url"], timeout_s=60.0)
    assert done["status"] == "done", done
    res = done["result"]
    a = res["analysis"]
    measured, simulated, comparison = a["measured"], a["simulated"], a["comparison"]
    print(comparison, measured["bandwidth_hz"], res["truth"], res["identification"]["summary"])
    # acceptance: the bandwidth within 5 % of the simulator's, on the same bins
    assert abs(comparison["bandwidth_error_pct"]) < 5
    assert measured["frequency_hz"] == simulated["frequency_hz"]
    assert measured["bandwidth_low_hz"] < measured["bandwidth_hz"] < measured["bandwidth_high_hz"]
    # acceptance: the identified inertia and stiffness within 5 % of the emulator's truth
    truth = res["truth"]
    assert abs(truth["inertia_error_pct"]) < 5
    assert truth["stiffness_max_error_pct"] < 5
    assert len(res["series"]["simulated_torque_nm"]) == len(res["series"]["torque_nm"])
    # the analysis is the dynamic bench's, not a simulation of the Simulation page
    listed = client.get("/api/simulations").json()
    assert all(s["id"] != job["id"] for s in listed)
    # identify and save as a plant parameter set the Simulation page can use
    saved = client.post(f"/api/dynamic/runs/{run_id}/identify", json={"name": "emulator chirp"})
    assert saved.status_code == 200, saved.text
    body = saved.json()
    plant_id = body["saved"]["id"]
    stored = client.get(f"/api/plant-parameter-sets/{plant_id}").json()
    assert stored["params"] == body["plant_parameter_set"]["params"]
    assert "J = " in stored["notes"]
    sim = client.post(
        "/api/simulations",
        json={"params": stored["params"], "scenario": {"kind": "step", "tau0_nm": 0, "tau1_nm": 1}},
    )
    assert sim.status_code == 201, sim.text
    hw = sim.json()["result"]["plant"]["params"]["motor_side_inertia_kg_m2"]
    j_fit = body["identification"]["motor"]["inertia_kg_m2"]["value"]
    assert hw == pytest.approx(j_fit, rel=1e-9)  # the hub is added back to the total J
    again = client.post(f"/api/dynamic/runs/{run_id}/identify", json={"name": "emulator chirp"})
    assert again.status_code == 409


def test_analysis_errors_name_their_field(
    client: TestClient, check_error: Callable[..., dict]
) -> None:
    check_error(client.post("/api/dynamic/runs/999/analysis", json={}), 404, field="run_id")
    check_error(client.post("/api/dynamic/runs/999/identify", json={}), 404, field="run_id")
    check_error(client.get("/api/dynamic/analyses/999"), 404)
    r = client.post("/api/dynamic/runs", json={"mode": "torque", "setpoints": [0.5] * 400})
    assert r.status_code == 201, r.text
    run_id = r.json()["id"]
    deadline = time.monotonic() + 10
    while client.get(f"/api/dynamic/runs/{run_id}").json()["status"] == "running":
        assert time.monotonic() < deadline
        time.sleep(0.05)
    err = check_error(client.post(f"/api/dynamic/runs/{run_id}/analysis", json={}), 422,
                      field="run_id")  # fmt: skip
    assert "excitation" in err["message"]
    bad = client.post(f"/api/dynamic/runs/{run_id}/identify", json={"spring_degree": 12})
    check_error(bad, 422, field="spring_degree")
    client.post("/api/dynamic/disconnect")


def test_frames_in_a_limit_are_reported() -> None:
    import numpy as np

    from magsea.api.services.dynamic_analysis import _limit_notes
    from magsea.bench.dynamic import protocol as P

    flags = np.zeros(1000, dtype=np.int64)
    flags[:300] |= P.FLAG_CURRENT_LIMITED
    flags[:5] |= P.FLAG_VOLTAGE_LIMITED  # 0.5 %: below the note's 1 %
    notes = _limit_notes(flags)
    assert len(notes) == 1 and notes[0].startswith("30 % of the frames were current-limited")
    assert _limit_notes(np.zeros(10, dtype=np.int64)) == []


@pytest.mark.slow
@pytest.mark.xdist_group("dynamic-bench")
def test_a_driven_output_is_analysed_and_says_what_its_prediction_lacks(
    client: TestClient, wait_final: Callable[..., dict[str, Any]]
) -> None:
    """A run whose output motor drives the output (transparency): the tracking response
    is still torque over set-point (the output's motion adds an interaction torque, it
    does not change the loop) and is compared with the locked-output prediction, but the
    result says so, and states the interaction torque (measured minus predicted) and the
    output's speed; a locked run has neither."""
    chirp = {**CHIRP, "duration_s": 1.5, "f0_hz": 5.0}
    driven = {"kind": "driven", "velocity_amplitude_rad_per_s": 2.0, "f0_hz": 0.5, "f1_hz": 5.0}
    results = {}
    for kind, output in (("locked", None), ("driven", driven)):
        run_id = finished_run(client, chirp, output=output)
        r = client.post(f"/api/dynamic/runs/{run_id}/analysis", json={})
        assert r.status_code == 202, r.text
        done = wait_final(client, r.json()["url"], timeout_s=60.0)
        assert done["status"] == "done", done
        results[kind] = done["result"]
    locked, moved = results["locked"], results["driven"]
    assert locked["transparency"] is None
    assert not any("output was driven" in n for n in locked["notes"])
    assert any("output was driven" in n and "locked" in n for n in moved["notes"]), moved["notes"]
    t = moved["transparency"]
    # the output turns at 2 rad/s amplitude: its rms speed is near 2 / sqrt(2)
    assert t["output_velocity_rms_rad_per_s"] == pytest.approx(2.0 / 2**0.5, rel=0.15)
    assert t["velocity_amplitude_rad_per_s"] == 2.0
    # the loop keeps the interaction torque small, but it is there (locked: noise only)
    residual = [
        a - b
        for a, b in zip(
            locked["series"]["torque_nm"], locked["series"]["simulated_torque_nm"], strict=True
        )
    ]
    locked_rms = (sum(x * x for x in residual) / len(residual)) ** 0.5
    assert t["interaction_torque_rms_nm"] > 2 * locked_rms
    # the tracking response still agrees with the prediction
    assert abs(moved["analysis"]["comparison"]["bandwidth_error_pct"]) < 5
    client.post("/api/dynamic/disconnect")


@pytest.mark.slow
@pytest.mark.xdist_group("dynamic-bench")
def test_lost_frames_leave_the_analysis_on_the_boards_sample_grid(
    client: TestClient, wait_final: Callable[..., dict[str, Any]]
) -> None:
    """A run allowed to lose frames (limits.max_lost_frames) that lost 40 in one gap: the
    signals are put back on the board's sample grid (the gap interpolated and said), so
    the measured series stays aligned with the prediction after the gap and the sensor
    channels are paired with their own sample's set-point (by index the series slid 40
    samples against the prediction: 0.9 Nm rms after the gap, J off by 4.6 %)."""
    r = client.post(
        "/api/dynamic/runs", json={"excitation": CHIRP, "limits": {"max_lost_frames": 100}}
    )
    assert r.status_code == 201, r.text
    run_id = r.json()["id"]
    bench = client.app.state.magsea.services["dynamic"]
    assert wait_until(lambda: client.get("/api/dynamic/status").json()["run"]["stored"] > 3000)
    bench.emulator.drop_frames(40)
    deadline = time.monotonic() + 30
    while (run := client.get(f"/api/dynamic/runs/{run_id}").json())["status"] == "running":
        assert time.monotonic() < deadline
        time.sleep(0.05)
    assert run["status"] == "done" and run["frames_lost"] == 40, run
    a = client.post(f"/api/dynamic/runs/{run_id}/analysis", json={})
    assert a.status_code == 202, a.text
    done = wait_final(client, a.json()["url"], timeout_s=60.0)
    assert done["status"] == "done", done
    res = done["result"]
    assert any("40 sample(s) missing in 1 gap(s)" in n for n in res["notes"]), res["notes"]
    series = res["series"]
    assert series["time_s"][-1] == pytest.approx((6000 - 1) / 2000.0, abs=2e-3)
    diff = np.asarray(series["torque_nm"]) - np.asarray(series["simulated_torque_nm"])
    half = diff.size // 2  # the gap (20 ms, 1.3 % of the second half) is interpolated
    before, after = (float(np.percentile(np.abs(d), 95)) for d in (diff[:half], diff[half:]))
    assert after < 2 * before + 0.005, (before, after)
    assert abs(res["truth"]["inertia_error_pct"]) < 3
    assert abs(res["analysis"]["comparison"]["bandwidth_error_pct"]) < 5
    client.post("/api/dynamic/disconnect")


@pytest.mark.slow
@pytest.mark.xdist_group("dynamic-bench")
def test_a_multisine_of_whole_periods_is_analysed_on_all_of_them(
    client: TestClient, wait_final: Callable[..., dict[str, Any]]
) -> None:
    """A multisine run of k whole periods gives k periods to the analysis: the sensor
    channels' one-sample lag must not cost the last period (it did: 3 periods left 2
    segments and the analysis failed on 'segment_samples'; 4 periods kept the start's
    transient because 7999 samples are fewer than 4 periods)."""
    base = {"kind": "multisine", "amplitude_nm": 0.5, "offset_nm": 2.0, "period_s": 0.25,
            "f0_hz": 4.0, "f1_hz": 200.0, "lines": 20}  # fmt: skip
    for periods in (3, 4):
        run_id = finished_run(client, {**base, "duration_s": 0.25 * periods})
        r = client.post(f"/api/dynamic/runs/{run_id}/analysis", json={})
        assert r.status_code == 202, r.text
        done = wait_final(client, r.json()["url"], timeout_s=60.0)
        assert done["status"] == "done", (periods, done.get("error"))
        res = done["result"]
        measured = res["analysis"]["measured"]
        assert measured["segment_samples"] == 500
        left_out = any("first period" in n for n in res["notes"])
        assert left_out == (periods == 4), res["notes"]
        assert measured["averages"] == pytest.approx(3.0), measured["averages"]
        comparison = res["analysis"]["comparison"]
        assert comparison["bins"] >= 3 and comparison["rms_gain_difference_db"] < 0.5
    client.post("/api/dynamic/disconnect")


def test_a_step_is_not_identified(client: TestClient, check_error: Callable[..., dict]) -> None:
    """A step excites no band the motor equation can be fitted on (on the emulator its J
    came out 26-44 % low, with a stated 1.3 % uncertainty, a negative damping and delay):
    identify refuses it naming run_id, and the analysis says why it has none."""
    run_id = finished_run(client, {"kind": "step", "amplitude_nm": 1.0, "offset_nm": 2.0,
                                   "duration_s": 0.5})  # fmt: skip
    err = check_error(client.post(f"/api/dynamic/runs/{run_id}/identify", json={}), 422,
                      field="run_id")  # fmt: skip
    assert "step" in err["message"] and "chirp, multisine or PRBS" in err["message"]
    client.post("/api/dynamic/disconnect")


def test_analysis_options_that_leave_no_response_are_refused_up_front(
    client: TestClient, check_error: Callable[..., dict]
) -> None:
    """settle_s or segment_samples that leave too little of the run are a 422 naming the
    option the user set (they were a 202 and a failed job blaming segment_samples, 'in
    [16, 0]', for a settle_s)."""
    run_id = finished_run(client, {**CHIRP, "duration_s": 1.0})
    url = f"/api/dynamic/runs/{run_id}/analysis"
    err = check_error(client.post(url, json={"settle_s": 0.99}), 422, field="settle_s")
    assert "below 0.968 s" in err["message"] and "0.99" in err["message"], err["message"]
    err = check_error(client.post(url, json={"segment_samples": 2**22}), 422,
                      field="segment_samples")  # fmt: skip
    assert "2000" in err["message"], err["message"]
    check_error(client.post(url, json={"segment_samples": 1500}), 422, field="segment_samples")
    assert client.post(url, json={"settle_s": 0.2}).status_code == 202
    client.post("/api/dynamic/disconnect")
