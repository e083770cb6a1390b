"""The compiled simulator against python-control, solve_ivp and the plant's physics."""

from __future__ import annotations

import json
import math
import warnings

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import cumulative_trapezoid, solve_ivp

from magsea.core.actuator import Plant, element_spring, linear_spring, okken2021_polynomial_spring
from magsea.core.control import Controller, ScheduleRangeWarning, parse_controller
from magsea.core.presets import get_preset
from magsea.core.simulate import (
    Scenario,
    linear_closed_loop,
    parse_plant,
    parse_scenario,
    reference_rhs,
    simulate,
)
from magsea.errors import ControlError, InputError

CONTROLLERS = ("lqr:30", "lqr:300", "scheduled")


@pytest.fixture(scope="module")
def poly_spring():
    return okken2021_polynomial_spring()


@pytest.mark.parametrize("k", [30.0, 300.0])
@pytest.mark.parametrize("code", CONTROLLERS)
def test_linear_plant_step_equals_python_control(k, code):
    plant = Plant.linear(k)
    ctrl = parse_controller(code)
    res = simulate(plant, ctrl, parse_scenario("step:4.5:5.5", duration_s=0.01))
    sys = linear_closed_loop(plant, ctrl)
    # from equilibrium at 4.5 Nm: response = 4.5 + step response of 1 Nm
    ref = control.step_response(sys, res.time_s)
    outputs = np.asarray(ref.outputs).reshape(2, -1)
    assert_allclose(res.series["torque_nm"], 4.5 + outputs[0], atol=2e-6)
    assert_allclose(
        res.series["current_a"][1:], (16 / 225) / 0.0525 * 4.5 + outputs[1][1:], atol=2e-4
    )


@pytest.mark.parametrize("scenario", ["step:0:1", "transparency:2", "tracking:1"])
def test_nonlinear_plant_with_linear_spring_equals_linear_plant(scenario):
    sc = parse_scenario(scenario, duration_s=0.02, f0_hz=50.0, f1_hz=500.0)
    ctrl = parse_controller("lqr:30")
    lin = simulate(Plant.linear(30.0), ctrl, sc, dt_s=5e-6)
    nl = simulate(Plant.nonlinear(linear_spring(30.0)), ctrl, sc, dt_s=5e-6)
    assert_allclose(nl.series["torque_nm"], lin.series["torque_nm"], atol=1e-7)
    assert_allclose(nl.series["current_a"], lin.series["current_a"], atol=1e-5)
    assert_allclose(nl.series["deflection_rad"], lin.series["deflection_rad"], atol=1e-9)


@pytest.mark.parametrize("code", CONTROLLERS)
@pytest.mark.parametrize("rate", [None, 20_000.0])
def test_zero_steady_state_error_on_the_nonlinear_plant(poly_spring, code, rate):
    ctrl = parse_controller(code, sample_rate_hz=rate)
    for tau0, tau1 in ((0.0, 1.0), (9.0, 10.0), (10.0, 0.0)):
        res = simulate(
            Plant.nonlinear(poly_spring),
            ctrl,
            Scenario(tau0_nm=tau0, tau1_nm=tau1, duration_s=0.05),
        )
        assert abs(res.metrics["final_error_nm"]) < 1e-4
        assert res.metrics["settling_time_s"] is not None


def test_accuracy_against_solve_ivp_on_a_10ms_step(poly_spring):
    for plant, code, scenario in (
        (Plant.nonlinear(poly_spring), "scheduled", "step:0:10"),
        (Plant.nonlinear(poly_spring), "lqr:300", "step:4.5:5.5"),
        (Plant.nonlinear(poly_spring), "scheduled:exact", "step:9:10"),
        (Plant.linear(30.0), "lqr:300", "step:0:1"),
    ):
        ctrl = parse_controller(code)
        sc = parse_scenario(scenario, duration_s=0.01)
        res = simulate(plant, ctrl, sc)  # step size chosen from the poles
        rhs, x0 = reference_rhs(plant, ctrl, sc)
        ref = solve_ivp(
            rhs,
            (0.0, res.time_s[-1]),
            x0,
            method="DOP853",
            rtol=1e-10,
            atol=1e-12,
            t_eval=res.time_s,
        )
        assert ref.success
        tau = np.array([plant.measure(x)[0] for x in ref.y.T])
        assert np.max(np.abs(tau - res.series["torque_nm"])) < 1e-4, (scenario, code)


def _exact_step_torque(plant: Plant, code: str, t: np.ndarray) -> np.ndarray:
    """Torque of the linear closed loop after a 1 Nm step, from the eigen-decomposition
    ``A = V diag(lambda) V^-1``: ``y(t) = C A^-1 (V diag(e^(lambda t)) V^-1 - I) B``
    (an independent reference on any time grid)."""
    sys = linear_closed_loop(plant, parse_controller(code))
    a, b, c = np.asarray(sys.A), np.asarray(sys.B), np.asarray(sys.C)[:1]
    lam, v = np.linalg.eig(a)
    left = c @ np.linalg.solve(a, v)  # C A^-1 V
    right = np.linalg.solve(v, b)  # V^-1 B
    y = (left * right.T) @ np.exp(np.outer(lam, t)) - c @ np.linalg.solve(a, b)
    return np.real(y).ravel()


@pytest.mark.parametrize(
    ("k", "code"),
    [
        (300.0, "lqr:300"),  # a fast oscillatory pair
        (300.0, "lqr:30"),  # low-stiffness gains on a stiff plant: a fast real pole
        (30.0, "lqr:30"),
        (30.0, "lqr:300"),
    ],
)
def test_the_chosen_step_resolves_the_step_response(k, code):
    # The step the simulator picks from the closed-loop poles keeps the torque within
    # 1e-5 of a 1 Nm step of the exact response (a 4x coarser step misses that for
    # the fast poles: the error of fourth-order Runge-Kutta grows 16x per doubling).
    plant = Plant.linear(k)
    res = simulate(plant, parse_controller(code), parse_scenario("step:0:1", duration_s=0.01))
    exact = _exact_step_torque(plant, code, res.time_s)
    assert np.max(np.abs(res.series["torque_nm"] - exact)) < 1e-5


def test_a_sweep_gives_the_closed_loop_frequency_response_up_to_its_end():
    # A 2 s log sweep 1 Hz .. 1 kHz at the chosen step: the estimated frequency response
    # and -3 dB bandwidth are those of the linear closed loop (python-control).
    plant, ctrl = Plant.linear(30.0), parse_controller("lqr:30")
    sc = parse_scenario("tracking:1", duration_s=2.0, f0_hz=1.0, f1_hz=1000.0)
    res = simulate(plant, ctrl, sc)
    fr = res.frequency_response
    assert fr is not None and fr.frequency_hz[-1] > 900.0
    sys = linear_closed_loop(plant, ctrl)[0, 0]
    h = np.asarray(control.frequency_response(sys, 2 * np.pi * fr.frequency_hz).complex).ravel()
    assert_allclose(20 * np.log10(np.abs(fr.response)), 20 * np.log10(np.abs(h)), atol=0.15)
    assert_allclose(np.angle(fr.response / h, deg=True), 0.0, atol=0.5)
    bandwidth_hz = control.bandwidth(sys) / (2 * np.pi)
    assert res.metrics["bandwidth_hz"] == pytest.approx(bandwidth_hz, rel=0.01)


def test_discrete_controller_holds_the_current_and_converges_to_continuous(poly_spring):
    plant = Plant.nonlinear(poly_spring)
    sc = parse_scenario("step:4.5:5.5", duration_s=0.01)
    cont = simulate(plant, parse_controller("scheduled"), sc)
    disc = simulate(plant, parse_controller("scheduled", sample_rate_hz=10_000.0), sc)
    u = disc.series["current_a"]
    per = round(1e-4 / disc.dt_s)
    blocks = u[: (u.size // per) * per].reshape(-1, per)
    assert np.all(blocks == blocks[:, :1])  # zero-order hold
    errors = []
    for rate in (5_000.0, 50_000.0, 1e6):
        run = simulate(plant, parse_controller("scheduled", sample_rate_hz=rate), sc)
        errors.append(
            np.max(
                np.abs(
                    np.interp(cont.time_s, run.time_s, run.series["torque_nm"])
                    - cont.series["torque_nm"]
                )
            )
        )
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 1e-3


def test_current_limit_saturates(poly_spring):
    plant = Plant.nonlinear(poly_spring)
    sc = parse_scenario("step:0:10", duration_s=0.03)
    free = simulate(plant, parse_controller("lqr:30"), sc)
    limited = simulate(plant, parse_controller("lqr:30", current_limit_a=20.0), sc)
    assert free.metrics["peak_current_a"] > 50
    assert_allclose(limited.metrics["peak_current_a"], 20.0)
    assert limited.metrics["rise_time_s"] > free.metrics["rise_time_s"]


def test_schedule_outside_grid_warns_and_holds():
    spring = element_spring(get_preset("okken2021-prototype"))  # k up to ~378 Nm/rad
    plant = Plant.nonlinear(spring)
    with pytest.warns(ScheduleRangeWarning, match="outside its grid"):
        res = simulate(
            plant, parse_controller("scheduled"), parse_scenario("step:9:11", duration_s=0.01)
        )
    assert res.metrics["schedule_clamped_updates"] > 0
    assert any("outside its grid" in w for w in res.warnings)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        simulate(plant, parse_controller("scheduled"), parse_scenario("step:0:1", duration_s=0.01))


def test_result_is_json_safe_and_decimated(poly_spring):
    res = simulate(
        Plant.nonlinear(poly_spring), parse_controller("scheduled"), Scenario(duration_s=0.02)
    )
    d = res.to_dict(max_points=500)
    text = json.dumps(d, allow_nan=False)
    assert len(d["series"]["time_s"]) <= 500
    assert d["samples"] == res.time_s.size > 500
    assert set(d["metrics"]) >= {
        "settling_time_s",
        "rise_time_s",
        "overshoot_pct",
        "peak_current_a",
    }
    assert "NaN" not in text


def test_transparency_load_motion_is_imposed():
    res = simulate(
        Plant.linear(30.0),
        parse_controller("lqr:30"),
        parse_scenario("transparency:0", duration_s=1.0, f0_hz=1.0, f1_hz=10.0),
        estimate=False,
        record_rate_hz=20_000.0,
    )
    t = res.time_s
    v = res.series["load_velocity_rad_per_s"]
    phase = 2 * math.pi * 1.0 * 1.0 / math.log(10) * np.expm1(math.log(10) * t)
    assert_allclose(v, 0.1 * np.sin(phase), atol=1e-9)
    assert_allclose(
        res.series["load_angle_rad"], cumulative_trapezoid(v, t, initial=0.0), atol=1e-8
    )


def test_parsers_and_validation():
    assert parse_plant("linear:30").code == "linear:30"
    with pytest.raises(ControlError, match="spring"):
        parse_plant("nonlinear")
    with pytest.raises(InputError, match="scenario"):
        parse_scenario("ramp:1")
    with pytest.raises(InputError, match="tau1_nm"):
        parse_scenario("step:1:1")
    with pytest.raises(InputError, match="duration_s"):
        Scenario(duration_s=-1)
    with pytest.raises(InputError, match="dt_s"):
        simulate(Plant.linear(30.0), Controller(), Scenario(), dt_s=1.0)
    with pytest.raises(InputError, match="record_rate_hz"):
        simulate(
            Plant.linear(30.0),
            Controller(),
            Scenario("tracking", duration_s=1000.0),
            record_rate_hz=1e6,
        )
    with pytest.raises(ControlError, match="sample_rate_hz"):
        reference_rhs(Plant.linear(30.0), Controller(sample_rate_hz=1000.0), Scenario())


def test_nonlinear_plant_at_small_deflection_matches_the_linear_plant_at_k0(poly_spring):
    k0 = poly_spring.stiffness_nm_per_rad(0.0)
    ctrl = parse_controller("lqr:30")
    sc = parse_scenario("step:0:0.01", duration_s=0.01)
    nl = simulate(Plant.nonlinear(poly_spring), ctrl, sc, dt_s=2e-6)
    lin = simulate(Plant.linear(k0), ctrl, sc, dt_s=2e-6)
    # a 0.01 Nm step deflects 0.3 mrad: the stiffness changes by < 1e-3 relative
    assert_allclose(nl.series["torque_nm"], lin.series["torque_nm"], atol=2e-3 * 0.01)
    far = simulate(Plant.linear(1.2 * k0), ctrl, sc, dt_s=2e-6)
    assert np.max(np.abs(far.series["torque_nm"] - lin.series["torque_nm"])) > 2e-2 * 0.01


def test_a_too_slow_discrete_loop_is_reported_as_diverged():
    plant = Plant.linear(300.0)
    sc = parse_scenario("step:0:1", duration_s=0.05)
    bad = simulate(plant, parse_controller("lqr:300", sample_rate_hz=500.0), sc)
    assert bad.metrics["diverged"] is True
    assert bad.metrics["settling_time_s"] is None
    assert any("diverged" in w for w in bad.warnings)
    json.dumps(bad.to_dict(), allow_nan=False)
    good = simulate(plant, parse_controller("lqr:300", sample_rate_hz=20_000.0), sc)
    assert good.metrics["diverged"] is False


def test_a_set_point_sequence_is_held_sample_by_sample():
    """The sequence scenario (a bench experiment's set-points) on the ideal and the
    hardware loop: a step sequence is the step scenario, delayed; a dense chirp
    sequence is the tracking scenario."""
    from magsea.core.excitation import Excitation
    from magsea.core.response import sweep_phase

    plant, ctrl = Plant.linear(30.0), parse_controller("lqr:30")
    ex = Excitation("step", sample_rate_hz=10_000, duration_s=0.021, step_time_s=0.001)
    seq = simulate(plant, ctrl, Scenario.from_excitation(ex))
    ref = simulate(plant, ctrl, parse_scenario("step:0:1"), dt_s=seq.dt_s, record_rate_hz=1e4)
    assert seq.series["time_s"].size == 211  # one record per set-point (and the end)
    assert_allclose(seq.series["torque_nm"][:10], 0.0, atol=1e-12)
    # the kernel sees the new set-point from the end of the step before the edge
    assert_allclose(seq.series["torque_nm"][10:210], ref.series["torque_nm"][:200], atol=5e-3)
    assert seq.scenario["kind"] == "sequence" and seq.scenario["setpoints"] == 210
    assert seq.scenario["excitation"]["kind"] == "step"

    t = np.arange(20_000) / 1e5
    chirp = 1 + 0.5 * np.sin(sweep_phase(t, 5.0, 300.0, 0.2))
    seq = simulate(plant, ctrl, Scenario.from_setpoints(chirp, 1e5), record_rate_hz=1e4)
    track = Scenario("tracking", offset_nm=1, amplitude_nm=0.5, f0_hz=5, f1_hz=300,
                     duration_s=0.2)  # fmt: skip
    ref = simulate(plant, ctrl, track, dt_s=seq.dt_s, record_rate_hz=1e4)
    assert_allclose(seq.series["torque_nm"], ref.series["torque_nm"], atol=0.01)
    assert seq.metrics["rms_tracking_error_nm"] > 0


def test_sequence_scenario_inputs_are_checked():
    with pytest.raises(InputError) as err:
        Scenario.from_setpoints([1.0], 1000.0)
    assert err.value.field == "setpoints_nm"
    with pytest.raises(InputError) as err:
        Scenario.from_setpoints([1.0, float("nan")], 1000.0)
    assert err.value.field == "setpoints_nm"
    with pytest.raises(InputError) as err:
        Scenario.from_setpoints([1.0, 2.0], 0.0)
    assert err.value.field == "setpoint_rate_hz"


def test_a_sequence_can_start_from_another_torque():
    plant, ctrl = Plant.linear(30.0), parse_controller("lqr:30")
    sc = Scenario.from_setpoints(np.full(100, 2.0), 10_000.0, start_torque_nm=0.0)
    res = simulate(plant, ctrl, sc)
    assert sc.initial_torque_nm == 0.0 and sc.to_dict()["start_torque_nm"] == 0.0
    assert res.series["torque_nm"][0] == 0.0
    assert_allclose(res.series["torque_nm"][-1], 2.0, rtol=0.02)  # the step to 2 Nm settled
    with pytest.raises(InputError) as err:
        Scenario.from_setpoints([1.0, 2.0], 10.0, start_torque_nm=float("inf"))
    assert err.value.field == "start_torque_nm"
