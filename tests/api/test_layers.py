"""The same inputs give the same answer through the API, the CLI and the core."""

from __future__ import annotations

import json
import math
from collections.abc import Callable

import httpx
import pytest

from magsea.bench.analysis import MeasuredPoint, analyse, default_protocol_deg
from magsea.cli import main
from magsea.core.actuator import Plant, spline_spring
from magsea.core.control import Controller
from magsea.core.simulate import Scenario, simulate


def cli_json(capsys: pytest.CaptureFixture[str], *args: str) -> dict:
    assert main([*args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_simulation_defaults_match_magsea_simulate(
    client: httpx.Client, capsys: pytest.CaptureFixture[str]
) -> None:
    # Nothing given: the same plant spring, controller and scenario as the CLI's defaults.
    response = client.post("/api/simulations", json={})
    assert response.status_code == 201, response.text
    api = response.json()["result"]
    cli = cli_json(capsys, "simulate")
    assert api["plant"]["spring"] == cli["plant"]["spring"]
    assert api["controller"] == cli["controller"]
    assert api["scenario"] == cli["scenario"]
    assert api["dt_s"] == pytest.approx(cli["dt_s"], rel=1e-12)
    for name in ("rise_time_s", "settling_time_s", "overshoot_pct", "peak_current_a"):
        assert api["metrics"][name] == pytest.approx(cli["metrics"][name], rel=1e-9), name


def _thesis_csv(torque: Callable[[float], float]) -> tuple[str, list[float]]:
    protocol = default_protocol_deg(10.0)
    lines = ["raw value , signed value , Voltage [mV], torque[Nm]"]
    lines += [f"0,0,0,{torque(math.radians(d)):.6f}" for d in protocol]
    return "\n".join(lines) + "\n", protocol


def test_a_measured_session_spring_drives_a_simulation(client: httpx.Client) -> None:
    # A stiffening spring like the prototype's, measured at the thesis protocol positions.
    def torque(x: float) -> float:
        return 30.0 * x + 2500.0 * x**3

    text, protocol = _thesis_csv(torque)
    imported = client.post("/api/sessions/import", json={"csv": text, "element_label": "m"})
    assert imported.status_code == 201, imported.text
    sid = imported.json()["id"]
    spring = client.get(f"/api/sessions/{sid}/spring").json()

    # The route's points and fit are those of bench.analysis on the same points.
    torques = [round(torque(math.radians(d)), 6) for d in protocol]
    pairs = enumerate(zip(protocol, torques, strict=True))
    points = [MeasuredPoint(i, d, t) for i, (d, t) in pairs]
    local = analyse(points, protocol)
    assert spring["deflection_rad"] == pytest.approx(local.deflection_rad.tolist(), abs=1e-12)
    assert spring["torque_nm"] == pytest.approx(local.torque_nm.tolist(), abs=1e-9)
    assert spring["fit_coefficients"] == pytest.approx(local.fit_coefficients.tolist(), rel=1e-9)
    analysis = client.get(f"/api/sessions/{sid}/analysis").json()
    assert analysis["base_stiffness_nm_per_rad"] == pytest.approx(
        local.base_stiffness_nm_per_rad, rel=1e-9
    )

    # Posted as given, the measured spring is the non-linear plant's (and the schedule's).
    body = {
        "spring": spring["simulation_spring"],
        "controller": {"kind": "scheduled"},
        "scenario": {"kind": "step", "tau0_nm": 4.5, "tau1_nm": 5.5},
    }
    response = client.post("/api/simulations", json=body)
    assert response.status_code == 201, response.text
    result = response.json()["result"]
    assert result["plant"]["spring"]["source"] == "points"
    expected = simulate(
        Plant.nonlinear(spline_spring(local.deflection_rad, local.torque_nm, smooth=True)),
        Controller(kind="scheduled"),
        Scenario("step", tau0_nm=4.5, tau1_nm=5.5),
    )
    for name in ("rise_time_s", "settling_time_s", "overshoot_pct"):
        assert result["metrics"][name] == pytest.approx(expected.metrics[name], rel=1e-9), name
    k_lo, k_hi = result["metrics"]["stiffness_range_nm_per_rad"]
    # Around 5 Nm the measured spring is far stiffer than at rest (30 Nm/rad).
    assert k_lo > 60.0 and k_hi < 300.0
    assert result["series"]["torque_nm"][-1] == pytest.approx(5.5, abs=0.02)
