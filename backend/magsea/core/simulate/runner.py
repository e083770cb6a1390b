"""Run one simulation: check the inputs, choose the grid, call the kernel, build the result."""

from __future__ import annotations

import math
import time

import numpy as np

from magsea.core.control import Controller
from magsea.core.limits import MAX_RECORD, MAX_STEPS
from magsea.core.plant import Plant
from magsea.core.simulate.hardware_kernel import run_hardware_kernel
from magsea.core.simulate.kernel import StepRecord, run_kernel
from magsea.core.simulate.results import SimulationResult, build_hardware_result, build_result
from magsea.core.simulate.scenarios import Scenario
from magsea.core.simulate.setup import (
    ControlSetup,
    choose_step,
    control_setup,
    discrete_record,
    hardware_record,
    hardware_state0,
    kernel_inputs,
    needs_hardware_kernel,
    plant_record,
    scenario_record,
    spring_record,
)
from magsea.errors import ControlError, input_error

__all__ = ["MAX_RECORD", "MAX_STEPS", "plan_steps", "simulate"]


def plan_steps(
    controller: Controller,
    scenario: Scenario,
    *,
    dt_s: float,
    record_rate_hz: float | None = None,
    max_steps: int = MAX_STEPS,
    max_record: int = MAX_RECORD,
    check_step: bool = True,
) -> StepRecord:
    """The integration grid of a run, checked against the size limits before any work.

    Parameters
    ----------
    controller : Controller
        Its sample rate (if discrete) rounds the step to whole steps per sample.
    scenario : Scenario
        Its duration and kind (a sweep records at ``10 f1`` by default).
    dt_s : float
        Integrator step in s, within 1e-9..1e-3.
    record_rate_hz : float, optional
        Recording rate (default: every step for a step; ``10 f1`` for a sweep; the
        set-point rate for a sequence).
    max_steps, max_record : int
        Limits of integrator steps and recorded samples.
    check_step : bool
        Check ``dt_s`` against 1e-9..1e-3 s (off for a step :func:`choose_step` chose).

    Returns
    -------
    StepRecord
        ``dt``, ``n_steps``, ``hold_every`` (0: continuous controller), ``rec_every``.

    Examples
    --------
    >>> from magsea.core.control import parse_controller
    >>> from magsea.core.simulate import parse_scenario
    >>> grid = plan_steps(parse_controller("lqr:30"), parse_scenario("step:0:1"), dt_s=1e-5)
    >>> grid.n_steps, grid.rec_every  # the step scenario lasts 0.02 s
    (2000, 1)
    """
    try:
        dt = float(dt_s)
    except (TypeError, ValueError):
        raise input_error("dt_s", "be a number", dt_s) from None
    if check_step and not (math.isfinite(dt) and 1e-9 <= dt <= 1e-3):
        raise input_error("dt_s", "be in 1e-9..1e-3 s", dt_s)
    hold_every = 0
    if controller.sample_rate_hz is not None:
        hold_every = max(1, round(1.0 / (controller.sample_rate_hz * dt)))
        dt = 1.0 / (controller.sample_rate_hz * hold_every)
    duration = scenario.effective_duration_s
    if record_rate_hz is None:
        if scenario.kind == "step":
            rec_every = 1
        elif scenario.kind == "sequence":  # one record per set-point sample
            rec_every = max(1, round(1.0 / (scenario.setpoint_rate_hz * dt)))
        else:
            rec_every = max(1, int(1.0 / (10.0 * scenario.f1_hz * dt)))
    else:
        try:
            rate = float(record_rate_hz)
        except (TypeError, ValueError):
            raise input_error("record_rate_hz", "be a number", record_rate_hz) from None
        if not (math.isfinite(rate) and rate > 0):
            raise input_error("record_rate_hz", "be larger than 0", record_rate_hz)
        rec_every = max(1, round(1.0 / (rate * dt)))
    n_steps = math.ceil(duration / dt / rec_every - 1e-9) * rec_every
    if n_steps > max_steps:
        raise input_error(
            "duration_s",
            f"need at most {max_steps} integrator steps (dt = {dt:.3g} s)",
            duration,
        )
    if n_steps // rec_every + 1 > max_record:
        raise input_error(
            "record_rate_hz",
            f"keep the record at most {max_record} samples "
            f"({n_steps // rec_every + 1} for {duration:g} s)",
            record_rate_hz,
        )
    return StepRecord(dt, n_steps, hold_every, rec_every)


def simulate(
    plant: Plant,
    controller: Controller,
    scenario: Scenario,
    *,
    dt_s: float | None = None,
    record_rate_hz: float | None = None,
    estimate: bool = True,
    warn: bool = True,
) -> SimulationResult:
    """Simulate plant + controller in a scenario with the compiled integrator.

    Parameters
    ----------
    plant : Plant
        Linear plant at a stiffness or non-linear plant with a spring.
    controller : Controller
        Fixed or gain-scheduled LQR, continuous or discrete-time.
    scenario : Scenario
        Step, torque tracking or transparency.
    dt_s : float, optional
        Integrator step in s (default: :func:`choose_step`).
    record_rate_hz : float, optional
        Recording rate (default: every step for a step; ``10 f1`` for a sweep).
    estimate : bool
        Compute the frequency response of a sweep.
    warn : bool
        Issue a :class:`ScheduleRangeWarning` when the schedule left its grid (the
        note is in ``result.warnings`` either way).

    Returns
    -------
    SimulationResult

    Examples
    --------
    >>> from magsea.core.control import parse_controller
    >>> from magsea.core.simulate import parse_scenario
    >>> res = simulate(Plant.linear(30.0), parse_controller("lqr:30"), parse_scenario("step:0:1"))
    >>> round(res.metrics["settling_time_s"] * 1e3, 2)
    2.79
    """
    if not isinstance(plant, Plant):
        raise input_error("plant", "be a Plant", type(plant).__name__, cls=ControlError)
    if not isinstance(controller, Controller):
        raise input_error(
            "controller", "be a Controller", type(controller).__name__, cls=ControlError
        )
    if not isinstance(scenario, Scenario):
        raise input_error("scenario", "be a Scenario", type(scenario).__name__)
    setup = control_setup(plant, controller)
    dt = choose_step(plant, controller, scenario) if dt_s is None else dt_s
    grid = plan_steps(
        controller, scenario, dt_s=dt, record_rate_hz=record_rate_hz, check_step=dt_s is not None
    )
    dt, n_steps = grid.dt, grid.n_steps
    if needs_hardware_kernel(plant, controller):
        return _simulate_hardware(plant, controller, scenario, setup, grid, estimate, warn)
    state0 = plant.equilibrium(scenario.initial_torque_nm)
    inputs = kernel_inputs(plant, setup, scenario, grid)
    start = time.perf_counter()
    rec, clamps, max_defl = run_kernel(
        inputs.plant, inputs.spring, setup.record, inputs.scenario, inputs.grid, state0
    )
    elapsed = time.perf_counter() - start
    with np.errstate(all="ignore"):  # a diverged run holds huge values and NaN
        return build_result(plant, controller, scenario, setup, rec, clamps, max_defl, dt,
                            n_steps, elapsed, estimate, warn)  # fmt: skip


def _simulate_hardware(
    plant: Plant,
    controller: Controller,
    scenario: Scenario,
    setup: ControlSetup,
    grid: StepRecord,
    estimate: bool,
    warn: bool,
) -> SimulationResult:
    state0, u0 = hardware_state0(plant, scenario.initial_torque_nm)
    pl = plant_record(plant)
    sp = spring_record(plant.spring)
    hw = hardware_record(plant, controller)
    dc = discrete_record(plant, controller)
    start = time.perf_counter()
    rec, counters = run_hardware_kernel(pl, sp, hw, dc, scenario_record(scenario), grid, state0, u0)
    elapsed = time.perf_counter() - start
    with np.errstate(all="ignore"):
        return build_hardware_result(
            plant,
            controller,
            scenario,
            setup,
            rec,
            counters,
            hw,
            (dc.tab_k, dc.tab_g),
            grid,
            elapsed,
            estimate,
            warn,
        )
