"""Schemas of /api/control."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from magsea.api.schemas.common import StrictModel


class ActuatorParamsIn(StrictModel):
    """Actuator parameters; defaults are Okken (2021), Table III."""

    torque_constant_nm_per_a: float = Field(default=5.25e-2, gt=0, le=100)
    motor_damping_nms_per_rad: float = Field(default=1.5e-4, ge=0, le=100)
    output_damping_nms_per_rad: float = Field(default=1.5e-4, ge=0, le=100)
    motor_inertia_kg_m2: float = Field(default=4.45e-7, gt=0, le=100)
    gear_ratio: float = Field(default=16.0 / 225.0, gt=0, le=100)
    winding_resistance_ohm: float = Field(default=3.44, gt=0, le=1e4)


AssumptionsField = Field(
    default="hardware",
    description="thesis: Okken (2021) Table III as printed (no hub inertia), continuous "
    "control, no limits, no stop. hardware: the element hub's inertia on the motor side, "
    "drivetrain limits, the mechanical stop, a 10 kHz discrete LQR with one sample of delay.",
)


class DrivetrainIn(StrictModel):
    """Overrides of the hardware drivetrain defaults (None: the default)."""

    supply_voltage_v: float | None = Field(default=None, gt=0, le=1e4)
    peak_current_a: float | None = Field(default=None, gt=0, le=1e4)
    thermal_resistance_k_per_w: float | None = Field(default=None, gt=0, le=1e4)
    thermal_time_constant_s: float | None = Field(default=None, gt=0, le=1e6)
    max_winding_temperature_rise_k: float | None = Field(default=None, gt=0, le=1e3)
    winding_inductance_h: float | None = Field(default=None, ge=0, le=1.0)
    current_loop_bandwidth_hz: float | None = Field(default=None, gt=0, le=1e6)
    coulomb_friction_nm: float | None = Field(default=None, ge=0, le=100)
    backlash_rad: float | None = Field(default=None, ge=0, le=0.5)


class StopIn(StrictModel):
    """Overrides of the mechanical stop (hardware; None: the default)."""

    contact_stiffness_nm_per_rad: float | None = Field(default=None, gt=0, le=1e8)
    restitution: float | None = Field(default=None, ge=1e-3, le=1)  # MIN_RESTITUTION


class Weights(StrictModel):
    """LQR weights Q = diag(q1, q2) and R (defaults Okken (2021), Table IV)."""

    q1: float = Field(default=1.0, gt=0, le=1e9, description="Weight on the torque error.")
    q2: float = Field(default=5e-8, gt=0, le=1e9, description="Weight on the torque rate.")
    r: float = Field(default=1e-2, ge=1e-9, le=1e9, description="Weight on the current.")


class LqrIn(Weights):
    """An LQR design at one spring stiffness."""

    stiffness_nm_per_rad: float = Field(default=30.0, ge=1e-3, le=1e6)
    params: ActuatorParamsIn = Field(default_factory=ActuatorParamsIn)
    analyse: bool = Field(default=True, description="Also step metrics, Bode data, bandwidth.")
    assumptions: Literal["thesis", "hardware"] = AssumptionsField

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
    assumptions: str
    design: str = Field(
        default="",
        description="The design the assumptions model (hardware: its hub inertia and, for a "
        "schedule, its stiffness range): okken2021-prototype-physics or okken2021-prototype.",
    )
    discrete: dict[str, Any] | None = Field(
        default=None,
        description="hardware: the discrete LQR (dlqr) and the emulated continuous gains at "
        "the loop rate with the computation delay, their z-plane poles and stability.",
    )


class ScheduleIn(Weights):
    """LQR gains over a stiffness grid and the fraction fit N2(k) = (a k + b)/(k + c)."""

    k_min_nm_per_rad: float | None = Field(
        default=None, ge=1e-3, le=1e6,
        description="Default: thesis 30; hardware the prototype element's stiffness at rest.",
    )  # fmt: skip
    k_max_nm_per_rad: float | None = Field(
        default=None, ge=1e-3, le=1e6,
        description="Default: thesis 300; hardware the element's stiffness at its free travel.",
    )  # fmt: skip
    points: int = Field(default=271, ge=4, le=5000)
    params: ActuatorParamsIn = Field(default_factory=ActuatorParamsIn)
    assumptions: Literal["thesis", "hardware"] = AssumptionsField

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
    n1_relative_variation: float | None = Field(
        description="(max - min) / mean of N1 over the grid; null when the mean is 0."
    )
    stable: dict[str, bool]
    all_stable: bool
    q1: float
    q2: float
    r: float
    params: dict[str, Any]
    assumptions: str
    design: str = Field(
        default="",
        description="The design the assumptions model (hardware: its hub inertia and, for a "
        "schedule, its stiffness range): okken2021-prototype-physics or okken2021-prototype.",
    )
    discrete: dict[str, Any] | None = Field(
        default=None,
        description="hardware: N1, N2, N_FF and M_j of the discrete LQR at each grid point.",
    )


class FirmwareIn(Weights):
    """The controller of a design to export for firmware (C sources and JSON)."""

    preset: str | None = Field(
        default=None,
        description="Built-in design (GET /api/element/presets); default: the one the "
        "assumptions model.",
    )
    controller: str = Field(
        default="scheduled",
        description="scheduled[:fraction|table|exact] or lqr:K (K in Nm/rad).",
        max_length=40,
    )
    assumptions: Literal["thesis", "hardware"] = AssumptionsField
    sample_rate_hz: float | None = Field(
        default=None, ge=10, le=1e7,
        description="Loop rate in Hz (default: the assumptions'; thesis needs one).",
    )  # fmt: skip
    current_limit_a: float | None = Field(default=None, gt=0, le=1e4)
    delay_samples: int | None = Field(default=None, ge=0, le=10)
    torque_rate_estimator: Literal["measured", "difference"] | None = Field(
        default=None,
        description="measured: dtau/dt is an input of the step; difference: estimated from "
        "the deflection (what a board without a torque-rate measurement needs).",
    )
    encoder_counts_per_rev: int | None = Field(default=None, ge=4, le=2**40)
    k_min_nm_per_rad: float | None = Field(default=None, ge=1e-3, le=1e6)
    k_max_nm_per_rad: float | None = Field(default=None, ge=1e-3, le=1e6)
    params: ActuatorParamsIn = Field(default_factory=ActuatorParamsIn)
    format: Literal["zip", "json"] = Field(
        default="zip",
        description="zip: magsea_controller.h/.c (float), the fixed-point pair and the JSON; "
        "json: the JSON form only.",
    )
    fixed_point: bool = Field(default=True, description="Include the fixed-point pair (zip).")

    model_config = ConfigDict(
        json_schema_extra={"examples": [{}, {"controller": "lqr:40", "format": "json"}]}
    )
