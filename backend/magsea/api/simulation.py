"""Building and running simulations from API input (shared by simulations and paper)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from sqlalchemy.orm import Session

from magsea.api.evaluate import build_design
from magsea.api.routes.control import numerically
from magsea.api.schemas.element import DesignSource
from magsea.api.schemas.simulations import SimulationCreate, SpringIn
from magsea.core.actuator import (
    ActuatorParams,
    Plant,
    Spring,
    element_spring,
    okken2021_polynomial_spring,
    polynomial_spring,
    spline_spring,
)
from magsea.core.control import Controller
from magsea.core.element import ElementDesign
from magsea.core.paper import prototype_spring
from magsea.core.simulate import Scenario, choose_step, simulate
from magsea.db import repo
from magsea.errors import ControlError, InputError, MagseaError, input_error


@dataclass(frozen=True)
class SimulationSetup:
    """Core objects of one simulation and its step count."""

    plant: Plant
    controller: Controller
    scenario: Scenario
    dt_s: float
    steps: int


def _prefix(exc: MagseaError, prefix: str) -> MagseaError:
    if exc.field and not exc.field.startswith(prefix):
        exc.field = f"{prefix}.{exc.field}"
    return exc


def build_spring(session: Session, spec: SpringIn) -> Spring:
    """The spring a request names (preset, design, polynomial or points)."""
    try:
        if spec.source == "preset":
            if spec.preset == "okken2021-polynomial":
                return okken2021_polynomial_spring()
            return prototype_spring()
        if spec.source == "design":
            if spec.design_id is not None:
                record = repo.get_design(session, design_id=spec.design_id)
                return element_spring(ElementDesign.from_dict(record.design))
            if spec.design_preset is None and spec.design is None:
                msg = "Input spring.design_id, spring.design_preset or spring.design must be given."
                raise InputError(msg, field="spring.design_id")
            source = DesignSource(preset=spec.design_preset, design=spec.design)
            return element_spring(build_design(session, source))
        if spec.source == "polynomial":
            if spec.coefficients is None or spec.deflection_range_rad is None:
                msg = (
                    "Input spring.coefficients and spring.deflection_range_rad must be given "
                    "for a polynomial spring."
                )
                raise InputError(msg, field="spring.coefficients")
            return polynomial_spring(
                spec.coefficients, deflection_range_rad=spec.deflection_range_rad
            )
        if spec.deflection_rad is None or spec.torque_nm is None:
            msg = "Input spring.deflection_rad and spring.torque_nm must be given for points."
            raise InputError(msg, field="spring.deflection_rad")
        return spline_spring(spec.deflection_rad, spec.torque_nm, smooth=spec.smooth)
    except MagseaError as exc:
        raise _prefix(exc, "spring") from None


def build_simulation(
    session: Session, body: SimulationCreate, *, max_steps: int
) -> SimulationSetup:
    """Validate a simulation request and build its core objects."""
    params = ActuatorParams(**body.params.model_dump())
    # A scheduled controller infers the stiffness through the plant's own spring (on a
    # linear plant: that plant's stiffness), as in Okken (2021) §V, so only the
    # non-linear plant needs the request's spring.
    spring = build_spring(session, body.spring) if body.plant.kind == "nonlinear" else None
    try:
        if body.plant.kind == "linear":
            if body.plant.stiffness_nm_per_rad is None:
                raise input_error(
                    "stiffness_nm_per_rad", "be given for a linear plant", None, cls=ControlError
                )
            plant = Plant.linear(body.plant.stiffness_nm_per_rad, params)
        else:
            assert spring is not None
            plant = Plant.nonlinear(spring, params)
    except MagseaError as exc:
        raise _prefix(exc, "plant") from None
    c = body.controller
    try:
        if c.k_max_nm_per_rad <= c.k_min_nm_per_rad:
            raise input_error(
                "k_max_nm_per_rad",
                f"be larger than k_min_nm_per_rad ({c.k_min_nm_per_rad:g})",
                c.k_max_nm_per_rad,
                cls=ControlError,
            )
        controller = Controller(
            kind=c.kind,
            stiffness_nm_per_rad=c.stiffness_nm_per_rad,
            schedule_method=c.schedule_method,
            k_min_nm_per_rad=c.k_min_nm_per_rad,
            k_max_nm_per_rad=c.k_max_nm_per_rad,
            schedule_points=c.schedule_points,
            q1=c.q1,
            q2=c.q2,
            r=c.r,
            sample_rate_hz=c.sample_rate_hz,
            current_limit_a=c.current_limit_a,
        )
    except MagseaError as exc:
        raise _prefix(exc, "controller") from None
    try:
        scenario = Scenario(**body.scenario.model_dump())
    except MagseaError as exc:
        raise _prefix(exc, "scenario") from None
    dt = body.dt_s or numerically(
        "integrator step", lambda: choose_step(plant, controller, scenario)
    )
    if controller.sample_rate_hz is not None:
        hold = max(1, round(1.0 / (controller.sample_rate_hz * dt)))
        dt = 1.0 / (controller.sample_rate_hz * hold)
    steps = math.ceil(scenario.duration / dt)
    if steps > max_steps:
        raise input_error(
            "scenario.duration_s",
            f"keep the run within {max_steps} integrator steps (MAGSEA_MAX_SIMULATION_STEPS; "
            f"dt = {dt:.3g} s gives {steps})",
            scenario.duration,
        )
    return SimulationSetup(plant, controller, scenario, dt, steps)


def run_simulation(setup: SimulationSetup, body: SimulationCreate) -> dict[str, Any]:
    """Simulate and return the JSON-ready result (series decimated to ``max_points``)."""

    def compute() -> Any:
        # warn=False: range notes go into the result's warnings, not the warnings module.
        return simulate(
            setup.plant,
            setup.controller,
            setup.scenario,
            dt_s=body.dt_s,
            record_rate_hz=body.record_rate_hz,
            warn=False,
        )

    result = numerically("simulation", compute)
    return plain(result.to_dict(max_points=body.max_points))


def plain(value: Any) -> Any:
    """Numpy scalars to Python, non-finite floats to None (JSON columns need plain data)."""
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return plain(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
