"""Everything the compiled loop needs, built in one place, and the step-size rule.

:func:`control_setup` turns a :class:`~magsea.core.control.Controller` on a plant into
its :class:`~.kernel.ControlRecord` (fixed LQR gains, or the schedule's table, fit
and grid); :func:`kernel_inputs` adds the plant, spring, scenario and step records.
:func:`choose_step` picks the integrator step from the closed-loop poles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from magsea.core.control import Controller, _loop_poles, lqr_gains
from magsea.core.plant import Plant
from magsea.core.simulate.hardware_kernel import DiscreteRecord, HardwareRecord
from magsea.core.simulate.kernel import (
    ControlRecord,
    PlantRecord,
    ScenarioRecord,
    SpringRecord,
    StepRecord,
)
from magsea.core.simulate.scenarios import Scenario
from magsea.core.springs import Spring

__all__ = ["ControlSetup", "KernelInputs", "choose_step", "control_setup", "kernel_inputs"]

ACCURACY = 0.05  # |lambda| * dt for oscillatory closed-loop poles
REAL_POLE_ACCURACY = 0.25  # |lambda| * dt for real (non-oscillating, fast-decaying) poles
_SCHEDULE_METHODS = {"fraction": 0, "table": 1, "exact": 2}
_SCENARIO_KINDS = {"step": 0, "tracking": 1, "transparency": 2, "sequence": 3}
_NO_SEQUENCE = np.zeros(1)


def _uniform_inverse_spacing(bp: NDArray[np.float64]) -> float:
    """``1 / spacing`` if the breakpoints are equally spaced, else 0."""
    h = np.diff(bp)
    if h.size and np.all(np.abs(h - h.mean()) <= 1e-9 * h.mean()):
        return float(1.0 / h.mean())
    return 0.0


def spring_record(spring: Spring) -> SpringRecord:
    """A spring for the compiled loop."""
    x = spring.breakpoints_rad
    return SpringRecord(x, np.ascontiguousarray(spring.coefficients.T), _uniform_inverse_spacing(x))


def plant_record(plant: Plant) -> PlantRecord:
    """A plant for the compiled loop."""
    p = plant.params
    return PlantRecord(
        plant.kind == "linear",
        float(plant.stiffness_nm_per_rad or 1.0),
        p.torque_constant_nm_per_a,
        p.gear_ratio,
        p.motor_damping_nms_per_rad,
        p.output_damping_nms_per_rad,
        p.motor_side_inertia_kg_m2,
    )


def scenario_record(scenario: Scenario) -> ScenarioRecord:
    """A scenario for the compiled loop."""
    level = scenario.tau1_nm if scenario.kind == "step" else scenario.offset_nm
    seq = scenario.setpoints_nm if scenario.kind == "sequence" else None
    return ScenarioRecord(
        _SCENARIO_KINDS[scenario.kind],
        level,
        scenario.amplitude_nm,
        scenario.f0_hz,
        scenario.f1_hz,
        scenario.effective_duration_s,
        scenario.sweep == "log" and seq is None,
        scenario.load_velocity_amplitude_rad_per_s,
        _NO_SEQUENCE if seq is None else np.ascontiguousarray(seq, dtype=float),
        float(scenario.setpoint_rate_hz) if seq is not None else 0.0,
    )


@dataclass(frozen=True)
class ControlSetup:
    """A controller on a plant: its kernel record, model spring and schedule grid."""

    record: ControlRecord
    model: Spring
    grid: tuple[float, float]

    def gains_at(self, plant: Plant, k: NDArray[np.float64]) -> tuple[Any, Any]:
        """``(N1, N2)`` the loop applies at estimated stiffness(es) ``k``."""
        c = self.record
        if not c.scheduled:
            return np.full_like(k, c.n1), np.full_like(k, c.n2)
        kh = np.clip(k, self.grid[0], self.grid[1])
        if c.method == 2:
            return lqr_gains(kh, plant.params, c.q1, c.q2, c.r)
        n2 = (
            (c.fraction_a * kh + c.fraction_b) / (kh + c.fraction_c)
            if c.method == 0
            else np.interp(kh, c.table_k, c.table_n2)
        )
        return np.full_like(k, c.n1), n2


def control_setup(plant: Plant, controller: Controller) -> ControlSetup:
    """The controller's kernel record on this plant (gains designed with its parameters)."""
    p = plant.params
    limit = math.inf if controller.current_limit_a is None else float(controller.current_limit_a)
    model = controller.model_spring or plant.spring
    model_rec = spring_record(model)
    same = model is plant.spring
    if controller.kind == "lqr":
        n1, n2 = lqr_gains(
            float(controller.stiffness_nm_per_rad or 0.0),
            p,
            controller.q1,
            controller.q2,
            controller.r,
        )
        rec = ControlRecord(
            False, float(n1), float(n2), limit, 0, 0.0, 0.0, 0.0, 0.0, 0.0,
            float(controller.q1), float(controller.q2), float(controller.r),
            np.zeros(2), np.zeros(2),
            model_rec, same,
        )  # fmt: skip
        return ControlSetup(rec, model, (0.0, 0.0))
    sched = controller.schedule(p)
    lo, hi = sched.k_range
    rec = ControlRecord(
        True,
        float(sched.n1_constant),
        0.0,
        limit,
        _SCHEDULE_METHODS[controller.schedule_method],
        float(sched.fit.a),
        float(sched.fit.b),
        float(sched.fit.c),
        float(lo),
        float(hi),
        float(controller.q1),
        float(controller.q2),
        float(controller.r),
        sched.stiffness_nm_per_rad.copy(),
        sched.n2.copy(),
        model_rec,
        same,
    )
    return ControlSetup(rec, model, (lo, hi))


@dataclass(frozen=True)
class KernelInputs:
    """All records of one run of :func:`~.kernel.run_kernel`."""

    plant: PlantRecord
    spring: SpringRecord
    control: ControlSetup
    scenario: ScenarioRecord
    grid: StepRecord


def kernel_inputs(
    plant: Plant, control: ControlSetup, scenario: Scenario, grid: StepRecord
) -> KernelInputs:
    """The records of one run (a linear plant's spring record is a placeholder)."""
    if plant.kind == "linear":
        spring = SpringRecord(np.array([-1.0, 1.0]), np.array([[1.0, -1.0]]), 0.5)
    else:
        spring = spring_record(plant.spring)
    return KernelInputs(plant_record(plant), spring, control, scenario_record(scenario), grid)


def choose_step(plant: Plant, controller: Controller, scenario: Scenario) -> float:
    """Step size in s from the closed-loop poles over the spring's stiffness range.

    For every pole ``lambda`` of the linearised closed loop at the stiffnesses the plant
    can present (its modelled range): ``|lambda| dt <= 0.05`` for an oscillatory pole,
    ``<= 0.25`` for a real one (a fast, barely excited decay that fourth-order
    Runge-Kutta resolves well there). A sweep also keeps ``dt <= 1/(50 f1)`` and a
    discrete controller gets an integer number of steps per sample.

    Examples
    --------
    >>> from magsea.core.control import parse_controller
    >>> dt = choose_step(Plant.linear(300.0), parse_controller("lqr:300"), Scenario())
    >>> round(dt * 1e6, 2)
    9.92
    """
    setup = control_setup(plant, controller)
    if plant.kind == "linear":
        ks = np.array([float(plant.stiffness_nm_per_rad or 0.0)])
        k_est = ks
    else:
        lo, hi = plant.spring.deflection_range_rad
        defl = np.linspace(lo, hi, 201)
        ks = np.asarray(plant.spring.stiffness_nm_per_rad(defl))
        k_est = np.asarray(setup.model.stiffness_nm_per_rad(defl))
    n1, n2 = setup.gains_at(plant, k_est)
    poles = _loop_poles(
        np.maximum(ks, 1e-9), np.broadcast_to(n1, ks.shape), np.broadcast_to(n2, ks.shape),
        plant.params,
    ).ravel()  # fmt: skip
    size = np.abs(poles)
    keep = size > 0
    limit = np.where(np.abs(poles.imag) > 1e-9 * size, ACCURACY, REAL_POLE_ACCURACY)
    dt = float(np.min(limit[keep] / size[keep])) if np.any(keep) else 1e-5
    if scenario.kind in ("tracking", "transparency"):
        dt = min(dt, 1.0 / (50.0 * scenario.f1_hz))
    elif scenario.kind == "sequence":  # whole steps per set-point sample
        period = 1.0 / scenario.setpoint_rate_hz
        dt = period / math.ceil(period / dt - 1e-9)
    if controller.sample_rate_hz is not None:
        period = 1.0 / controller.sample_rate_hz
        dt = period / math.ceil(period / dt - 1e-9)
    return dt


# ----------------------------------------------------------------------- hardware kernel

#: Largest gain-table size of a scheduled discrete LQR (one dlqr per grid point).
DLQR_TABLE_POINTS = 46
#: Sub-step near the stop: ``h`` times the contact's fastest rate (``omega_n``, or the
#: overdamped contact's fast eigenvalue) at most ``CONTACT_ACCURACY``.
CONTACT_ACCURACY = 0.05


def needs_hardware_kernel(plant: Plant, controller: Controller) -> bool:
    """Whether a run needs the hardware loop (limits, stop, delay, dlqr or sensing)."""
    return bool(
        not plant.ideal
        or controller.discretisation != "emulate"
        or controller.delay_samples > 0
        or controller.torque_rate_estimator != "measured"
        or controller.encoder_counts_per_rev is not None
        or controller.load_cell_noise_nm is not None
    )


def gain_table(
    plant: Plant, controller: Controller
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Stiffness grid and rows ``[N1, N2, N_FF, M_1..M_delay]`` the controller applies."""
    from magsea.core.control import discrete_gain_table

    p = plant.params
    delay = controller.delay_samples
    dlqr = controller.discretisation == "dlqr"
    if controller.kind == "lqr":
        ks = np.array([float(controller.stiffness_nm_per_rad or 0.0)])
    elif dlqr:
        points = min(controller.schedule_points, DLQR_TABLE_POINTS)
        ks = np.linspace(controller.k_min_nm_per_rad, controller.k_max_nm_per_rad, points)
    else:
        ks = controller.schedule(p).stiffness_nm_per_rad.copy()
    if dlqr:
        rate = float(controller.sample_rate_hz or 0.0)
        tab = discrete_gain_table(
            ks, p, sample_rate_hz=rate, delay_samples=delay,
            q1=controller.q1, q2=controller.q2, r=controller.r,
        )  # fmt: skip
        return ks, np.ascontiguousarray(tab)
    n1, n2 = control_setup(plant, controller).gains_at(plant, ks)
    n1 = np.broadcast_to(np.asarray(n1, dtype=float), ks.shape)
    n2 = np.broadcast_to(np.asarray(n2, dtype=float), ks.shape)
    nff = n1 + p.gear_ratio / p.torque_constant_nm_per_a
    tab = np.column_stack([n1, n2, nff, np.zeros((ks.size, delay))])
    return ks, np.ascontiguousarray(tab)


def output_side_inertia(plant: Plant) -> float:
    """The inertia the stop decelerates, seen at the output: ``(Im + n^2 J_hub) / n^2``."""
    n = plant.params.gear_ratio
    return plant.params.motor_side_inertia_kg_m2 / (n * n)


def hardware_record(plant: Plant, controller: Controller) -> HardwareRecord:
    """The drivetrain and stop of a plant for the hardware loop (none: unlimited)."""
    p = plant.params
    ctrl_limit = math.inf if controller.current_limit_a is None else controller.current_limit_a
    inf = math.inf
    d = plant.drivetrain
    if d is None:
        limits = (inf, ctrl_limit, inf, 0.0, 1.0, inf, 0.0, 0.0, 0.0, 1.0, 0.0)
    else:
        limits = (
            d.supply_voltage_v,
            min(d.peak_current_a, ctrl_limit),
            d.continuous_current_a(p.winding_resistance_ohm),
            d.thermal_resistance_k_per_w,
            d.thermal_time_constant_s,
            d.max_winding_temperature_rise_k,
            d.winding_inductance_h,
            2.0 * math.pi * d.current_loop_bandwidth_hz,
            d.coulomb_friction_nm,
            1e-3 * p.gear_ratio**-1,  # friction sign smoothed over 1 mrad/s at the output
            0.5 * d.backlash_rad,
        )
    s = plant.stop
    if s is None:
        stop = (inf, 0.0, 0.0, inf)
    else:
        j_out = output_side_inertia(plant)
        k_c = s.contact_stiffness_nm_per_rad
        stop = (s.travel_rad, k_c, s.damping_nms_per_rad(j_out),
                CONTACT_ACCURACY / s.fastest_rate_per_s(j_out))  # fmt: skip
    return HardwareRecord(
        float(limits[0]), float(limits[1]), float(limits[2]), p.winding_resistance_ohm,
        float(limits[3]), float(limits[4]), float(limits[5]), float(limits[6]),
        float(limits[7]), float(limits[8]), float(limits[9]), float(limits[10]),
        float(stop[0]), float(stop[1]), float(stop[2]), float(stop[3]),
    )  # fmt: skip


def discrete_record(plant: Plant, controller: Controller) -> DiscreteRecord:
    """The controller for the hardware loop: gain table, delay, sensing, estimator."""
    ks, tab = gain_table(plant, controller)
    model = controller.model_spring or plant.spring
    rate = controller.sample_rate_hz
    alpha = 0.0
    if rate is not None and controller.torque_rate_estimator == "difference":
        cutoff = controller.estimator_cutoff_hz or rate / 5.0
        alpha = math.exp(-2.0 * math.pi * cutoff / rate)
    counts = controller.encoder_counts_per_rev
    return DiscreteRecord(
        rate is None,
        controller.delay_samples,
        np.ascontiguousarray(ks, dtype=float),
        tab,
        spring_record(model),
        0 if controller.torque_rate_estimator == "measured" else 1,
        alpha,
        0.0 if counts is None else 2.0 * math.pi / counts,
        float(controller.load_cell_noise_nm or 0.0),
        int(controller.noise_seed),
    )


def hardware_state0(plant: Plant, torque_nm: float) -> tuple[NDArray[np.float64], float]:
    """``[phi, w, q, current]`` at rest holding ``torque_nm``, and the holding current."""
    p = plant.params
    if plant.kind == "linear":
        delta = float(torque_nm) / float(plant.stiffness_nm_per_rad or 1.0)
    else:
        delta = plant.spring.deflection_at_torque(torque_nm)
    if plant.drivetrain is not None and plant.drivetrain.backlash_rad > 0.0 and delta != 0.0:
        delta += math.copysign(0.5 * plant.drivetrain.backlash_rad, delta)
    u0 = p.gear_ratio * float(torque_nm) / p.torque_constant_nm_per_a
    return np.array([delta / p.gear_ratio, 0.0, 0.0, u0]), u0
