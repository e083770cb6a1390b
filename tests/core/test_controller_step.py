"""The exported controller's one-step twin reproduces the simulator's discrete controller."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from magsea.core.assumptions import assumption_set
from magsea.core.control import parse_controller
from magsea.core.controller_step import (
    ExportedController,
    StiffnessModel,
    export_controller,
    sampled_inputs,
)
from magsea.core.plant import ActuatorParams
from magsea.core.simulate import parse_scenario, simulate
from magsea.core.springs import okken2021_polynomial_spring, polynomial_spring
from magsea.errors import ControlError, DataError


def _sampled(assumptions: str, text: str, scenario: str = "step:0:5", **options: object):
    """Simulate; return the export and the simulator's inputs and currents at each sample."""
    aset = assumption_set(assumptions)
    spring = aset.spring()
    plant = aset.plant("nonlinear", spring)
    ctl = aset.controller(text, spring=spring, **options)
    res = simulate(plant, ctl, parse_scenario(scenario), warn=False)
    ex = export_controller(ctl, plant.params, spring, drivetrain=plant.drivetrain, stop=plant.stop)
    return ex, sampled_inputs(res, plant, ctl), res


CASES = [
    ("hardware", "scheduled", {}),  # 10 kHz dlqr, one sample of delay, a 46-row table
    ("hardware", "lqr:40", {}),
    ("hardware", "scheduled", {"torque_rate_estimator": "difference",
                               "encoder_counts_per_rev": 2**14}),
    ("hardware", "lqr:40", {"torque_rate_estimator": "difference",
                            "encoder_counts_per_rev": 2**16, "delay_samples": 2}),
    ("hardware", "scheduled", {"discretisation": "emulate", "delay_samples": 0}),
    ("thesis", "scheduled", {"sample_rate_hz": 5000.0}),  # ideal plant: the fraction fit
    ("thesis", "scheduled:table", {"sample_rate_hz": 5000.0}),
]  # fmt: skip


@pytest.mark.parametrize(("assumptions", "text", "options"), CASES)
def test_step_reproduces_the_simulators_commands(
    assumptions: str, text: str, options: dict[str, object]
) -> None:
    ex, inputs, res = _sampled(assumptions, text, **options)
    run = ex.run(**inputs.as_kwargs())
    want = inputs.current_a
    assert_allclose(run.current_a, want, rtol=1e-9, atol=1e-12)
    if "torque_rate_estimate_nm_per_s" in res.series:
        recorded = np.interp(inputs.time_s, res.time_s, res.series["torque_rate_estimate_nm_per_s"])
        assert_allclose(run.rate_estimate_nm_per_s, recorded, rtol=1e-9, atol=1e-9)
    # the run exercises the limit and, when scheduled, a range of stiffness
    assert np.max(np.abs(want)) > 1.0
    if ex.scheduled:
        assert np.ptp(run.stiffness_estimate_nm_per_rad) > 1.0


def test_hardware_export_carries_the_drivetrain_limits_and_the_dlqr_table() -> None:
    ex, inputs, _ = _sampled("hardware", "scheduled")
    want = inputs.current_a
    aset = assumption_set("hardware")
    dt = aset.drivetrain
    assert dt is not None
    assert ex.peak_current_a == dt.peak_current_a
    assert ex.continuous_current_a == pytest.approx(
        dt.continuous_current_a(aset.params.winding_resistance_ohm)
    )
    assert ex.schedule == "table" and ex.delay_samples == 1 and ex.gains.shape[1] == 4
    assert np.max(want) == pytest.approx(dt.peak_current_a)  # the step saturates
    # a hot winding holds the continuous limit
    hot = ex.run(**{**inputs.as_kwargs(), "thermal_limited": np.ones(want.size, dtype=bool)})
    assert np.max(np.abs(hot.command_a)) == pytest.approx(ex.continuous_current_a)


def test_json_round_trip_runs_the_same() -> None:
    ex, inputs, _ = _sampled("hardware", "scheduled")
    text = json.dumps(ex.to_dict(), allow_nan=False)
    back = ExportedController.from_dict(json.loads(text))
    assert back.to_dict() == ex.to_dict()
    a = ex.run(**inputs.as_kwargs()).current_a
    b = back.run(**inputs.as_kwargs()).current_a
    assert np.array_equal(a, b)


def test_stiffness_model_is_the_derivative_of_the_spring() -> None:
    spring = okken2021_polynomial_spring()
    model = StiffnessModel.from_spring(spring)
    d = np.linspace(-0.3, 0.3, 301)  # inside and beyond the modelled +-10 deg
    got = np.array([model(v) for v in d])
    assert_allclose(got, spring.stiffness_nm_per_rad(d), rtol=1e-10)  # degree 11: rounding
    s = polynomial_spring([100.0, 0.0, 30.0, 0.0], deflection_range_rad=(-0.2, 0.2))
    h = 1e-6
    fd = (s.torque_nm(0.05 + h) - s.torque_nm(0.05 - h)) / (2 * h)
    assert StiffnessModel.from_spring(s)(0.05) == pytest.approx(fd, rel=1e-8)


def test_delay_line_and_reset() -> None:
    ctl = parse_controller("lqr:30", sample_rate_hz=1e4, delay_samples=2)
    step = export_controller(ctl, ActuatorParams(), okken2021_polynomial_spring()).runner(0.5)
    first = [step.step(1.0, 0.0, 0.0) for _ in range(3)]
    assert first[:2] == [0.5, 0.5] and first[2] != 0.5
    step.reset(0.25)
    assert step.step(1.0, 0.0, 0.0) == 0.25


def test_continuous_controller_and_bad_json_are_refused() -> None:
    with pytest.raises(ControlError, match="sample_rate_hz"):
        export_controller(parse_controller("lqr:30"), ActuatorParams(),
                          okken2021_polynomial_spring())  # fmt: skip
    ex = export_controller(parse_controller("lqr:30", sample_rate_hz=1e3), ActuatorParams(),
                           okken2021_polynomial_spring())  # fmt: skip
    bad = ex.to_dict()
    bad["schedule"]["gains"] = [[1.0, 2.0]]
    with pytest.raises(ControlError, match="gains"):
        ExportedController.from_dict(bad)
    bad = ex.to_dict()
    bad["delay_samples"] = "one"
    with pytest.raises(ControlError, match=r"delay_samples.*'one'"):
        ExportedController.from_dict(bad)
    with pytest.raises(DataError, match="format"):
        ExportedController.from_dict({"format": "other"})
    assert math.isfinite(ex.current_limit_a()) is False
