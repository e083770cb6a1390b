"""The real-time plant step reproduces the hardware loop it is built from."""

from __future__ import annotations

import numpy as np
import pytest

from magsea.core.assumptions import assumption_set
from magsea.core.simulate.hardware_kernel import DiscreteRecord, run_hardware_kernel
from magsea.core.simulate.kernel import ScenarioRecord, StepRecord
from magsea.core.simulate.realtime import RealtimePlant
from magsea.core.simulate.setup import (
    hardware_record,
    hardware_state0,
    plant_record,
    spring_record,
)


@pytest.mark.parametrize("current_a", [3.0, 14.0])  # 14 A drives the arms into the stop
def test_realtime_steps_match_the_hardware_kernel_with_a_pass_through_controller(
    current_a: float,
) -> None:
    from magsea.core.control import parse_controller

    hw = assumption_set("hardware")
    plant = hw.plant("nonlinear", hw.spring())
    rate = 2000.0
    rt = RealtimePlant(plant, sample_rate_hz=rate)
    n_samples = 600
    torques = [rt.step(current_a).torque_nm for _ in range(n_samples)]
    # the kernel's own controller reduced to "current = reference" at the same rate
    sp = spring_record(plant.spring)
    dc = DiscreteRecord(False, 0, np.array([1.0]), np.array([[0.0, 0.0, 1.0]]), sp, 0, 0.0,
                        0.0, 0.0, 0)  # fmt: skip
    sr = ScenarioRecord(0, current_a, 0.0, 1.0, 1.0, 1.0, False, 0.0, np.zeros(1), 0.0)
    m = rt.substeps
    grid = StepRecord(1.0 / rate / m, n_samples * m, m, m)
    state0, _ = hardware_state0(plant, 0.0)
    rec, counters = run_hardware_kernel(
        plant_record(plant), sp, hardware_record(plant, parse_controller("lqr:30")), dc, sr,
        grid, state0, 0.0,
    )  # fmt: skip
    np.testing.assert_allclose(torques, rec[1, 1:], rtol=1e-9, atol=1e-9)
    assert (counters[5] > 0) == (current_a > 10.0)  # contact events only at 14 A
    assert (rt.counters[5] > 0) == (current_a > 10.0)


def test_a_driven_output_matches_the_kernels_transparency_load_motion() -> None:
    from magsea.core.control import parse_controller

    hw = assumption_set("hardware")
    plant = hw.plant("nonlinear", hw.spring())
    rate, n_samples, current_a = 2000.0, 800, 1.0
    rt = RealtimePlant(plant, sample_rate_hz=rate)
    rt.drive_output(velocity_amplitude_rad_per_s=0.5, f0_hz=2.0, f1_hz=40.0, duration_s=1.0,
                    sweep="linear")  # fmt: skip
    outs = [rt.step(current_a) for _ in range(n_samples)]
    assert rt.output_driven
    sp = spring_record(plant.spring)
    dc = DiscreteRecord(False, 0, np.array([1.0]), np.array([[0.0, 0.0, 1.0]]), sp, 0, 0.0,
                        0.0, 0.0, 0)  # fmt: skip
    sr = ScenarioRecord(2, current_a, 0.0, 2.0, 40.0, 1.0, False, 0.5, np.zeros(1), 0.0)
    m = rt.substeps
    grid = StepRecord(1.0 / rate / m, n_samples * m, m, m)
    state0, _ = hardware_state0(plant, 0.0)
    rec, _ = run_hardware_kernel(
        plant_record(plant), sp, hardware_record(plant, parse_controller("lqr:30")), dc, sr,
        grid, state0, 0.0,
    )  # fmt: skip
    np.testing.assert_allclose([o.torque_nm for o in outs], rec[1, 1:], rtol=1e-9, atol=1e-9)
    q = rec[8, 1:]  # the load angle moved (a chirp of 0.5 rad/s: about 0.04 rad at 2 Hz)
    assert np.ptp(q) > 0.02
    rt.lock_output()
    held = rt.load_angle_rad
    for _ in range(50):
        rt.step(current_a)
    assert rt.load_angle_rad == held and not rt.output_driven
