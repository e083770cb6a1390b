"""Schemas of /api/control."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from magsea.api.schemas.common import StrictModel


class ActuatorParamsIn(StrictModel):
    """Actuator parameters; defaults are Okken (2021), Table III."""

    torque_constant_nm_per_a: float = Field(default=5.25e-2, gt=0, le=100)
    motor_damping_nms_per_rad: float = Field(default=1.5e-4, gt=0, le=100)
    output_damping_nms_per_rad: float = Field(default=1.5e-4, gt=0, le=100)
    motor_inertia_kg_m2: float = Field(default=4.45e-7, gt=0, le=100)
    gear_ratio: float = Field(default=16.0 / 225.0, gt=0, le=100)
    winding_resistance_ohm: float = Field(default=3.44, gt=0, le=1e4)


class Weights(StrictModel):
    """LQR weights Q = diag(q1, q2) and R (defaults Okken (2021), Table IV)."""

    q1: float = Field(default=1.0, gt=0, le=1e9, description="Weight on the torque error.")
    q2: float = Field(default=5e-8, gt=0, le=1e9, description="Weight on the torque rate.")
    r: float = Field(default=1e-2, ge=1e-9, le=1e9, description="Weight on the current.")


class LqrIn(Weights):
    """An LQR design at one spring stiffness."""

    stiffness_nm_per_rad: float = Field(default=30.0, gt=0, le=1e6)
    params: ActuatorParamsIn = Field(default_factory=ActuatorParamsIn)
    analyse: bool = Field(default=True, description="Also step metrics, Bode data, bandwidth.")

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [{"stiffness_nm_per_rad": 30.0}, {"stiffness_nm_per_rad": 300}]
        }
    )


class Pole(BaseModel):
    """A complex pole in rad/s."""

    real: float
    imag: float


class LqrOut(BaseModel):
    """Gains N1 [A/Nm], N2 [A s/Nm], N_FF [A/Nm] and the linear closed loop's analysis."""

    stiffness_nm_per_rad: float
    q1: float
    q2: float
    r: float
    n1: float
    n2: float
    n_ff: float
    poles: list[Pole]
    stable: bool
    damping_ratio: float
    natural_frequency_rad_per_s: float
    natural_frequency_hz: float
    step: dict[str, float | None]
    bode: dict[str, list[float]]
    bandwidth_hz: float | None
    phase_at_bandwidth_deg: float | None
    params: dict[str, float]


class ScheduleIn(Weights):
    """LQR gains over a stiffness grid and the fraction fit N2(k) = (a k + b)/(k + c)."""

    k_min_nm_per_rad: float = Field(default=30.0, gt=0, le=1e6)
    k_max_nm_per_rad: float = Field(default=300.0, gt=0, le=1e6)
    points: int = Field(default=271, ge=4, le=5000)
    params: ActuatorParamsIn = Field(default_factory=ActuatorParamsIn)

    model_config = ConfigDict(
        json_schema_extra={"examples": [{"k_min_nm_per_rad": 30, "k_max_nm_per_rad": 300}]}
    )


class ScheduleOut(BaseModel):
    """The gain table, the fraction fit and the stability of each scheduling option."""

    stiffness_nm_per_rad: list[float]
    n1: list[float]
    n2: list[float]
    n_ff: list[float]
    fraction_n2: list[float]
    poles: list[list[Pole]]
    fit: dict[str, float]
    n1_relative_variation: float
    stable: dict[str, bool]
    all_stable: bool
    q1: float
    q2: float
    r: float
    params: dict[str, Any]
