"""The bench and session API on a real server, with the emulator on a real pty."""

from __future__ import annotations

import asyncio
import base64
import json
import math
import os
import socket
import threading
import time
from collections.abc import Callable
from typing import Any

import pytest
from tests.bench.conftest import BenchServer, bench_options, wait_until
from websockets.asyncio.client import connect as ws_connect

from magsea.bench.protocol import counts_for_torque, firmware_row
from magsea.core.element import element_torque
from magsea.core.presets import DEFAULT_PRESET, get_preset

MakeServer = Callable[..., BenchServer]


def test_ports_status_and_readings(make_server: MakeServer) -> None:
    srv = make_server()
    c = srv.client()
    ports = c.get("/api/bench/ports").json()
    emu = [p for p in ports if p["name"] == "emulator"]
    assert emu and emu[0]["allowed"] and emu[0]["vid"] == 0x0D28
    wait_until(lambda: c.get("/api/bench/status").json()["state"] == "connected")
    r = c.post("/api/bench/emulator/deflection", json={"deflection_deg": 4})
    assert r.status_code == 200
    model = r.json()["model_torque_nm"]
    assert c.post("/api/bench/emulator/press").status_code == 200
    rows = wait_until(lambda: c.get("/api/bench/readings", params={"since": 0}).json()["readings"])
    reading = rows[-1]
    assert set(reading) >= {"id", "received_at", "counts", "torque_nm", "firmware_torque_nm"}
    assert reading["kind"] == "reading"
    assert reading["firmware_torque_nm"] == pytest.approx(model, abs=0.01)
    # No calibration of ours: torque_nm is the firmware's calibration.
    assert reading["torque_nm"] == pytest.approx(reading["firmware_torque_nm"], abs=1e-3)
    assert abs(reading["received_at"] - time.time()) < 60
    # since= pages on.
    later = c.get("/api/bench/readings", params={"since": reading["id"]}).json()
    assert later["readings"] == [] and later["last_id"] == reading["id"]


def test_only_allow_listed_ports_can_be_opened(make_server: MakeServer) -> None:
    srv = make_server()
    c = srv.client()
    for path in ("/etc/passwd", "/dev/ttyS0", "/dev/pts/4242", "../../dev/ttyACM0"):
        r = c.post("/api/bench/connect", json={"port": path})
        assert r.status_code == 422
        body = r.json()["error"]
        assert body["field"] == "port"
        assert "allow-list" in body["message"] and repr(path) in body["message"]
    r = c.post("/api/bench/connect", json={"vid": 1})
    assert r.status_code == 422
    assert "vid and pid must both be given" in r.json()["error"]["message"]
    # The emulator is always allowed, and still connected.
    r = c.post("/api/bench/connect", json={"port": "emulator"})
    assert r.status_code == 200 and r.json()["state"] == "connected"


def test_emulator_controls_validate_their_input(make_server: MakeServer) -> None:
    srv = make_server()
    c = srv.client()
    r = c.post("/api/bench/emulator/deflection", json={"deflection_deg": 45})
    assert r.status_code == 422
    assert "deflection_deg must be within" in r.json()["error"]["message"]
    r = c.post("/api/bench/emulator/deflection", json={"deflection_deg": "x"})
    assert r.status_code == 422
    c.post("/api/bench/disconnect")
    r = c.post("/api/bench/emulator/press")
    assert r.status_code == 409
    assert "not connected to the emulator" in r.json()["error"]["message"]


def test_unplug_and_replug_through_the_api(make_server: MakeServer) -> None:
    srv = make_server()
    c = srv.client()
    wait_until(lambda: c.get("/api/bench/status").json()["state"] == "connected")
    assert c.get("/api/bench/status").json()["path"] == srv.acquisition.emulator.path
    c.post("/api/bench/emulator/plug", json={"plugged": False})
    st = wait_until(
        lambda: (s := c.get("/api/bench/status").json())["state"] == "reconnecting" and s
    )
    assert st["error"]
    new = c.post("/api/bench/emulator/plug", json={"plugged": True}).json()["path"]
    st = wait_until(lambda: (s := c.get("/api/bench/status").json())["state"] == "connected" and s)
    assert st["path"] == new and st["reconnects"] == 1


def test_tare_creates_a_calibration_that_zeroes_the_readings(make_server: MakeServer) -> None:
    opts = bench_options()
    opts.emulator.zero_error_nm = 0.4  # the bridge is off by 0.4 Nm at rest
    srv = make_server(opts)
    c = srv.client()
    wait_until(lambda: c.get("/api/bench/status").json()["state"] == "connected")
    r = c.post("/api/bench/tare", json={"count": 5, "press_emulator": True})
    assert r.status_code == 200, r.text
    cal = r.json()["calibration"]
    assert cal["kind"] == "firmware+tare" and cal["zero_offset_counts"] > 0
    assert c.get("/api/bench/status").json()["drift"]["warning"] is None
    c.post("/api/bench/emulator/deflection", json={"deflection_deg": 6})
    before = c.get("/api/bench/status").json()["last_reading_id"]
    c.post("/api/bench/emulator/press")
    reading = wait_until(
        lambda: c.get("/api/bench/readings", params={"since": before}).json()["readings"]
    )[0]
    model = float(element_torque(get_preset(DEFAULT_PRESET), math.radians(6))[0])
    assert reading["calibration_id"] == cal["id"]
    assert reading["torque_nm"] == pytest.approx(model, abs=0.02)
    assert reading["firmware_torque_nm"] == pytest.approx(model + 0.4, abs=0.02)


def test_the_active_calibration_survives_a_restart(make_server: MakeServer) -> None:
    first = make_server()
    c = first.client()
    wait_until(lambda: c.get("/api/bench/status").json()["state"] == "connected")
    cal = c.post("/api/bench/tare", json={"count": 3, "press_emulator": True}).json()
    cid = cal["calibration"]["id"]
    assert c.get("/api/bench/status").json()["calibration_id"] == cid
    first.stop()
    second = make_server()
    c2 = second.client()
    assert c2.get("/api/bench/status").json()["calibration_id"] == cid
    # choosing the firmware's calibration is remembered too
    assert c2.post("/api/bench/calibration", json={"calibration_id": None}).is_success
    second.stop()
    third = make_server()
    assert third.client().get("/api/bench/status").json()["calibration_id"] is None


def test_tare_timeout_is_a_clear_error(make_server: MakeServer) -> None:
    srv = make_server()
    c = srv.client()
    r = c.post("/api/bench/tare", json={"count": 3, "timeout_s": 0.2})
    assert r.status_code == 503
    assert "Waited 0.2 s for 3 readings" in r.json()["error"]["message"]


def test_linear_calibration_with_masses(make_server: MakeServer) -> None:
    srv = make_server()
    c = srv.client()
    slope, zero = 1.2e-5, 80_000.0
    runs = []
    for k in (1.0, 1.04):
        pts = [
            {"counts": zero + m * 9.80665 * 0.15 / (slope * k), "mass_kg": m, "lever_m": 0.15}
            for m in (0.0, 1.0, 3.0, 6.0)
        ]
        runs.append({"label": f"run {k}", "points": pts})
    r = c.post("/api/bench/calibrations", json={"name": "masses", "runs": runs, "activate": True})
    assert r.status_code == 201, r.text
    body = r.json()
    assert len(body["runs"]) == 2
    assert body["report"]["spread_at_ends_percent"][1] == pytest.approx(100 * 0.04 / 1.02, rel=0.02)
    assert c.get("/api/bench/status").json()["calibration_id"] == body["id"]
    bad = {"name": "x", "runs": [{"points": [{"counts": 1, "mass_kg": 1}]}]}
    r = c.post("/api/bench/calibrations", json=bad)
    assert r.status_code == 422


def _capture_all(c, sid: int, emulator_deg: bool = True) -> dict:
    out = None
    while True:
        s = c.get(f"/api/sessions/{sid}").json()
        if s["complete"]:
            return out or s
        c.post("/api/bench/emulator/deflection", json={"deflection_deg": s["next_deflection_deg"]})
        r = c.post(f"/api/sessions/{sid}/capture", json={"press_emulator": True})
        assert r.status_code == 200, r.text
        out = r.json()


def test_guided_session_analysis_against_the_model(make_server: MakeServer) -> None:
    srv = make_server()
    c = srv.client()
    # the emulated board carries the default (physics) model of the prototype
    d = c.post("/api/designs", json={"name": "prototype", "preset": DEFAULT_PRESET})
    assert d.status_code == 201, d.text
    r = c.post("/api/sessions", json={"design_id": d.json()["id"], "notes": "first run"})
    assert r.status_code == 201, r.text
    s = r.json()
    assert s["element_label"] == "prototype" and s["next_position_index"] == 0
    assert len(s["protocol_deg"]) == 22
    final = _capture_all(c, s["id"])
    assert final["complete"] and len(final["points"]) == 22
    # Every point keeps the raw readings behind it.
    pid = final["points"][5]["id"]
    rr = c.get(f"/api/sessions/{s['id']}/points/{pid}/readings").json()
    assert len(rr) == 1 and rr[0]["kind"] == "reading"
    a = c.get(f"/api/sessions/{s['id']}/analysis").json()
    k0 = float(element_torque(get_preset(DEFAULT_PRESET), 0.0)[1])
    assert a["base_stiffness_nm_per_rad"] == pytest.approx(k0, rel=0.1)
    assert a["max_stiffness_nm_per_rad"] > 2 * a["base_stiffness_nm_per_rad"]
    assert a["model"]["force_scale_factor"] == pytest.approx(1.0, abs=0.03)
    assert a["model"]["rmse_nm"] < 0.1
    assert abs(a["asymmetry"]["max_abs_nm"]) < 0.1


def test_undo_redo_and_finish(make_server: MakeServer) -> None:
    srv = make_server()
    c = srv.client()
    sid = c.post(
        "/api/sessions", json={"element_label": "free label", "protocol_deg": [0, 2, 4, 0, -2, -4]}
    ).json()["id"]
    for _ in range(3):
        assert c.post(f"/api/sessions/{sid}/capture", json={"press_emulator": True}).is_success
    s = c.post(f"/api/sessions/{sid}/undo").json()
    assert [p["position_index"] for p in s["points"]] == [0, 1]
    assert s["next_position_index"] == 2
    redo = c.post(
        f"/api/sessions/{sid}/capture", json={"position_index": 0, "press_emulator": True}
    )
    assert redo.status_code == 200
    s = c.get(f"/api/sessions/{sid}", params={"include_discarded": True}).json()
    assert len(s["points"]) == 4  # nothing is deleted: two are marked discarded
    assert sum(p["discarded"] for p in s["points"]) == 2
    c.post(f"/api/sessions/{sid}/finish")
    r = c.post(f"/api/sessions/{sid}/capture", json={"press_emulator": True})
    assert r.status_code == 409 and "finished" in r.json()["error"]["message"]
    r = c.post(f"/api/sessions/{sid}/capture", json={"position_index": 9})
    assert r.status_code == 409 and "finished" in r.json()["error"]["message"]
    # an open session refuses a position beyond its protocol, naming the range
    assert c.post(f"/api/sessions/{sid}/reopen").is_success
    r = c.post(f"/api/sessions/{sid}/capture", json={"position_index": 9})
    assert r.status_code == 422 and "position_index must be within [0, 5]" in r.text


def test_a_restart_mid_session_loses_no_point(make_server: MakeServer) -> None:
    first = make_server()
    c = first.client()
    sid = c.post("/api/sessions", json={"element_label": "proto"}).json()["id"]
    captured = []
    for deg in (0, 1, 2):
        c.post("/api/bench/emulator/deflection", json={"deflection_deg": deg})
        r = c.post(f"/api/sessions/{sid}/capture", json={"press_emulator": True})
        captured.append(r.json()["captured"])
    first.stop()

    second = make_server()
    c2 = second.client()
    s = c2.get(f"/api/sessions/{sid}").json()
    assert [p["id"] for p in s["points"]] == [p["id"] for p in captured]
    assert [p["torque_nm"] for p in s["points"]] == pytest.approx(
        [p["torque_nm"] for p in captured]
    )
    assert s["next_position_index"] == 3 and s["status"] == "open"
    c2.post("/api/bench/emulator/deflection", json={"deflection_deg": 3})
    r = c2.post(f"/api/sessions/{sid}/capture", json={"press_emulator": True})
    assert r.status_code == 200 and r.json()["captured"]["position_index"] == 3
    # Readings of both runs are all stored, with increasing ids.
    ids = [
        x["id"] for x in c2.get("/api/bench/readings", params={"limit": 10000}).json()["readings"]
    ]
    assert ids == sorted(ids) and len(ids) >= 4


def test_capture_while_unplugged_fails_cleanly_and_keeps_the_points(
    make_server: MakeServer,
) -> None:
    srv = make_server()
    c = srv.client()
    sid = c.post("/api/sessions", json={"element_label": "proto"}).json()["id"]
    assert c.post(f"/api/sessions/{sid}/capture", json={"press_emulator": True}).is_success
    c.post("/api/bench/emulator/plug", json={"plugged": False})
    r = c.post(f"/api/sessions/{sid}/capture", json={"timeout_s": 0.3})
    assert r.status_code == 503
    assert "Waited 0.3 s for 1 readings" in r.json()["error"]["message"]
    c.post("/api/bench/emulator/plug", json={"plugged": True})
    wait_until(lambda: c.get("/api/bench/status").json()["state"] == "connected")
    r = c.post(f"/api/sessions/{sid}/capture", json={"press_emulator": True, "timeout_s": 5})
    assert r.status_code == 200
    assert [p["position_index"] for p in r.json()["points"]] == [0, 1]


def test_window_capture_in_streaming_mode(make_server: MakeServer) -> None:
    # no zero drift: its random walk grows with the wall time a loaded machine takes and
    # would shift the mean this test compares with the model to 0.01 Nm
    srv = make_server(bench_options(mode="stream", rate_hz=200.0, spike_probability=0.0,
                                    drift_walk_counts_per_sqrt_s=0.0))  # fmt: skip
    c = srv.client()
    c.post("/api/bench/emulator/deflection", json={"deflection_deg": 7})
    sid = c.post(
        "/api/sessions",
        json={"element_label": "proto", "capture_mode": "window", "window_s": 0.5},
    ).json()["id"]
    emu = srv.acquisition.emulator
    spike = round(counts_for_torque(emu.model_torque_nm + 20.0))  # a 20 Nm spike
    result: dict = {}

    def capture() -> None:
        result["r"] = srv.client().post(f"/api/sessions/{sid}/capture", json={})

    worker = threading.Thread(target=capture)
    worker.start()
    # Once the capture collects, two isolated spikes (10 readings apart) fall in its window.
    acq = srv.acquisition
    wait_until(lambda: acq._collectors, timeout_s=10.0, step_s=0.002)  # no public signal
    first = acq.stats.readings_stored
    emu.inject(firmware_row(spike & 0xFFFFFF, spike))
    wait_until(lambda: acq.stats.readings_stored >= first + 10, timeout_s=5.0, step_s=0.002)
    emu.inject(firmware_row(spike & 0xFFFFFF, spike))
    worker.join(10)
    r = result["r"]
    assert r.status_code == 200, r.text
    point = r.json()["captured"]
    assert point["n_readings"] >= 20
    model = float(element_torque(get_preset(DEFAULT_PRESET), math.radians(7))[0])
    # Without the median-of-3 the two spikes would shift the mean by about 0.4 Nm.
    assert point["torque_nm"] == pytest.approx(model, abs=0.01)
    # The raw readings behind the point keep the spikes: raw data is never altered.
    rr = c.get(f"/api/sessions/{sid}/points/{point['id']}/readings").json()
    assert len(rr) == point["n_readings"]
    assert sum(1 for x in rr if x["counts"] == spike) == 2


def test_export_and_import_thesis_csv(make_server: MakeServer) -> None:
    srv = make_server()
    c = srv.client()
    sid = c.post("/api/sessions", json={"element_label": "proto"}).json()["id"]
    final = _capture_all(c, sid)
    text = c.get(f"/api/sessions/{sid}/export", params={"format": "thesis"}).text
    lines = text.strip().splitlines()
    assert lines[0] == "raw value , signed value , Voltage [mV], torque[Nm]"
    torques = [float(line.split(",")[3]) for line in lines[1:]]
    assert torques == pytest.approx([p["torque_nm"] for p in final["points"]], abs=5e-4)
    tidy = c.get(f"/api/sessions/{sid}/export", params={"format": "csv"}).text
    assert tidy.splitlines()[0].startswith("position_index,deflection_deg,deflection_rad")
    r = c.post("/api/sessions/import", json={"csv": text, "element_label": "proto (thesis)"})
    assert r.status_code == 201, r.text
    imported = r.json()
    assert imported["protocol_deg"] == final["protocol_deg"]
    assert [p["torque_nm"] for p in imported["points"]] == pytest.approx(torques)
    cmp = c.post("/api/sessions/compare", json={"session_ids": [sid, imported["id"]]}).json()
    assert abs(cmp["sessions"][1]["base_stiffness_nm_per_rad_change_percent"]) < 1.0
    assert cmp["warnings"] == [
        "the sessions are of different elements (design or element label differ)"
    ]
    spring = c.get(f"/api/sessions/{imported['id']}/spring").json()
    assert len(spring["deflection_rad"]) == 21
    assert spring["simulation_spring"]["source"] == "points"
    assert spring["simulation_spring"]["torque_nm"] == spring["torque_nm"]
    bad = c.post("/api/sessions/import", json={"csv": "1,2,3\n", "element_label": "x"})
    assert bad.status_code == 422 and "row 1" in bad.json()["error"]["message"]


def _stalled_websocket(port: int) -> socket.socket:
    """A websocket client that completes the handshake and then never reads."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    sock.connect(("127.0.0.1", port))
    key = base64.b64encode(os.urandom(16)).decode()
    sock.sendall(
        (
            f"GET /api/bench/stream?queue=50 HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n"
            "Upgrade: websocket\r\nConnection: Upgrade\r\n"
            f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n"
        ).encode()
    )
    head = b""
    while b"\r\n\r\n" not in head:
        head += sock.recv(1)
    assert head.startswith(b"HTTP/1.1 101")
    return sock


async def _listen(url: str, seconds: float) -> list[int]:
    ids: list[int] = []
    async with ws_connect(url, max_size=None) as ws:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            try:
                msg = json.loads(await asyncio.wait_for(ws.recv(), 0.5))
            except TimeoutError:
                continue
            if msg["type"] == "readings":
                ids.extend(r["id"] for r in msg["readings"])
    return ids


def test_websocket_fan_out_and_a_stalled_client(
    make_server: MakeServer, run_async: Callable[..., Any]
) -> None:
    srv = make_server(bench_options(mode="stream", rate_hz=1000.0))
    c = srv.client()
    wait_until(lambda: c.get("/api/bench/status").json()["state"] == "connected")
    stalled = _stalled_websocket(srv.port)
    try:

        async def both() -> list[list[int]]:
            return list(await asyncio.gather(_listen(srv.ws_url, 2.5), _listen(srv.ws_url, 2.5)))

        a, b = run_async(both())
        clients = c.get("/api/bench/status").json()["subscribers"]
        dropped = max(s["dropped"] for s in clients)
    finally:
        stalled.close()
    assert len(a) > 500 and len(b) > 500
    # Both got every line in the time they were both listening, gap-free and identical.
    lo, hi = max(a[0], b[0]), min(a[-1], b[-1])
    sa = [i for i in a if lo <= i <= hi]
    sb = [i for i in b if lo <= i <= hi]
    assert sa == sb == list(range(lo, hi + 1))
    # The stalled client lost readings of its own queue; the others lost none.
    assert dropped > 0
    # Storage never waited for anyone: after a disconnect every received line is stored.
    c.post("/api/bench/disconnect")
    status = wait_until(
        lambda: (
            (s := c.get("/api/bench/status").json())["lines_stored"] == s["lines_received"] and s
        )
    )
    assert status["store_errors"] == 0 and status["lines_stored"] > 2000


def test_a_session_can_be_re_evaluated_with_another_calibration(make_server: MakeServer) -> None:
    srv = make_server()
    c = srv.client()
    sid = c.post("/api/sessions", json={"element_label": "proto", "calibration_id": None}).json()[
        "id"
    ]
    c.post("/api/bench/emulator/deflection", json={"deflection_deg": 0})
    point = c.post(f"/api/sessions/{sid}/capture", json={"press_emulator": True}).json()["captured"]
    assert point["torque_nm"] == pytest.approx(point["firmware_torque_nm"], abs=1e-3)
    run = {"points": [{"counts": 0, "torque_nm": 0.0}, {"counts": 100_000, "torque_nm": 2.0}]}
    cal = c.post("/api/bench/calibrations", json={"name": "2 Nm per 1e5", "runs": [run]}).json()
    s = c.patch(f"/api/sessions/{sid}", json={"calibration_id": cal["id"]}).json()
    assert s["calibration_id"] == cal["id"]
    assert s["points"][0]["torque_nm"] == pytest.approx(2e-5 * point["counts"], rel=1e-9)
    # With a longer arm the same counts mean more torque (Eq 6.1).
    s = c.patch(
        f"/api/sessions/{sid}",
        json={"geometry": {"total_length_m": 0.3, "sensor_distance_m": 0.15}},
    ).json()
    assert s["points"][0]["torque_nm"] == pytest.approx(4e-5 * point["counts"], rel=1e-9)
    s = c.patch(f"/api/sessions/{sid}", json={"use_firmware_calibration": True}).json()
    assert s["calibration_id"] is None
    r = c.delete(f"/api/bench/calibrations/{cal['id']}")
    assert r.status_code == 204


def test_zero_drift_at_rest_warns_to_tare_again(make_server: MakeServer) -> None:
    opts = bench_options(mode="stream", rate_hz=200.0, spike_probability=0.0)
    srv = make_server(opts)
    c = srv.client()
    wait_until(lambda: c.get("/api/bench/status").json()["state"] == "connected")
    r = c.post("/api/bench/tare", json={"count": 20})
    assert r.status_code == 200, r.text
    emu = srv.acquisition.emulator
    emu.config.zero_error_nm = 0.2  # the bridge drifts away at rest
    st = wait_until(lambda: (s := c.get("/api/bench/status").json())["drift"]["warning"] and s)
    assert st["drift"]["at_rest"] and st["drift"]["drift_nm"] == pytest.approx(0.2, abs=0.02)
    assert "tare again" in st["drift"]["warning"]
    sid = c.post(
        "/api/sessions", json={"element_label": "x", "capture_mode": "window", "window_s": 0.1}
    ).json()["id"]
    out = c.post(f"/api/sessions/{sid}/capture", json={}).json()
    assert out["warnings"] and "drifted" in out["warnings"][0]


def test_connect_by_usb_identity_waits_for_that_board(make_server: MakeServer) -> None:
    srv = make_server()
    c = srv.client()
    r = c.post("/api/bench/connect", json={"vid": 0x1366, "pid": 0x1015, "serial_number": "X1"})
    assert r.status_code == 200
    st = wait_until(lambda: (s := c.get("/api/bench/status").json())["error"] and s)
    assert st["state"] == "reconnecting"
    assert "No serial port with USB 1366:1015 serial X1 is present." in st["error"]
    # The emulator's identity finds the emulator.
    r = c.post("/api/bench/connect", json={"vid": 0x0D28, "pid": 0x0204})
    st = wait_until(lambda: (s := c.get("/api/bench/status").json())["state"] == "connected" and s)
    assert st["path"] == srv.acquisition.emulator.path


def test_a_tiny_protocol_step_is_refused_before_building_it(make_server: MakeServer) -> None:
    c = make_server().client()
    for sweep in (False, True):
        body = {"protocol": {"max_deg": 90, "step_deg": 1e-9, "return_sweep": sweep}}
        r = c.post("/api/sessions", json=body)
        assert r.status_code == 422, r.text
        error = r.json()["error"]
        assert error["field"] == "protocol.step_deg"
        assert "at most 1000 positions" in error["message"]


def _thesis_csv(degrees: list[float]) -> str:
    """A thesis-style Data.csv of a stiffening spring at the given pointer positions."""
    lines = ["raw value , signed value , Voltage [mV], torque[Nm]"]
    for d in degrees:
        torque = 0.5 * d + 0.01 * d**3
        lines.append(f"{int(d * 1000) & 0xFFFFFF}, {int(d * 1000)}, {d * 0.1:.4f}, {torque:.6f}")
    return "\n".join(lines) + "\n"


def test_compare_notes_that_the_deflection_ranges_differ(make_server: MakeServer) -> None:
    c = make_server().client()
    wide = [float(d) for d in [*range(11), *range(0, -11, -1)]]
    narrow = [float(d) for d in [*range(9), *range(0, -9, -1)]]
    ids = []
    for protocol in (wide, narrow):
        body = {"csv": _thesis_csv(protocol), "element_label": "same", "protocol_deg": protocol}
        r = c.post("/api/sessions/import", json=body)
        assert r.status_code == 201, r.text
        ids.append(r.json()["id"])
    cmp = c.post("/api/sessions/compare", json={"session_ids": ids}).json()
    (note,) = cmp["warnings"]
    assert f"#{ids[0]}: -10 to 10 deg" in note and f"#{ids[1]}: -8 to 8 deg" in note
    assert cmp["deflection_ranges_deg"][str(ids[1])] == pytest.approx([-8.0, 8.0])
    # The same range twice: no note.
    same = c.post("/api/sessions/compare", json={"session_ids": [ids[0], ids[0]]}).json()
    assert same["warnings"] == []
