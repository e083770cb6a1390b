"""Request schemas of /api/dynamic (the dynamic bench)."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, model_validator

from magsea.api.schemas.common import StrictModel


class DynamicConnectIn(StrictModel):
    """Open the board: ``"emulator"`` (the default) or an allow-listed port path."""

    port: str = Field(
        default="emulator",
        max_length=300,
        description="'emulator' or a path matching the serial allow-list.",
        examples=["emulator", "/dev/ttyACM0"],
    )


class LimitsIn(StrictModel):
    """Safety limits of a run; missing values come from the plant (5 % above the drive's
    peak current, where it clamps; 95 % of the free travel)."""

    current_a: float | None = Field(default=None, gt=0, le=100)
    deflection_rad: float | None = Field(default=None, gt=0, le=3.2)
    max_lost_frames: int = Field(default=0, ge=0, le=1_000_000)
    frame_timeout_s: float = Field(default=1.0, ge=0.01, le=10)
    board_watchdog_ms: int = Field(default=1000, ge=0, le=10_000)


class OutputIn(StrictModel):
    """The output: locked (torque tracking), or driven by the output motor at velocity
    ``A sin(chirp phase)`` from ``f0_hz`` to ``f1_hz`` over the run (transparency)."""

    kind: Literal["locked", "driven"] = "locked"
    velocity_amplitude_rad_per_s: float | None = Field(default=None, gt=0, le=100)
    f0_hz: float | None = Field(default=None, gt=0)
    f1_hz: float | None = Field(default=None, gt=0)
    sweep: Literal["log", "linear"] = "log"

    @model_validator(mode="after")
    def _driven_needs_its_chirp(self) -> OutputIn:
        if self.kind == "driven":
            for name in ("velocity_amplitude_rad_per_s", "f0_hz", "f1_hz"):
                if getattr(self, name) is None:
                    raise ValueError(f"Input output.{name} is required for a driven output.")
        return self


class DynamicRunIn(StrictModel):
    """An experiment: a set-point signal (an excitation, or samples at the board's rate)
    in the mode's unit (torque: Nm, current: A, open_loop: V)."""

    mode: Literal["torque", "current", "open_loop"] = "torque"
    excitation: dict[str, Any] | None = Field(
        default=None,
        description="core.excitation dict form ({'kind': 'chirp', 'f0_hz': ..}); its "
        "sample_rate_hz is the board's.",
        examples=[
            {"kind": "chirp", "amplitude_nm": 1.0, "duration_s": 5, "f0_hz": 1, "f1_hz": 100}
        ],
    )
    setpoints: list[float] | None = Field(default=None, max_length=3_000_000)
    limits: LimitsIn = Field(default_factory=LimitsIn)
    output: OutputIn = Field(default_factory=OutputIn)
    name: str = Field(default="", max_length=200)
    controller: dict[str, Any] | None = Field(
        default=None,
        description="An exported controller (core.controller_step JSON) to upload; "
        "default: the board's own.",
    )

    @model_validator(mode="after")
    def _one_signal(self) -> DynamicRunIn:
        if (self.excitation is None) == (self.setpoints is None):
            raise ValueError("Input excitation or setpoints is required (exactly one of them).")
        return self
