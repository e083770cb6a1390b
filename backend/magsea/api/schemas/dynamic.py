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
    """Safety limits of a run; missing values come from the plant (peak current, 95 %
    of the free travel)."""

    current_a: float | None = Field(default=None, gt=0, le=100)
    deflection_rad: float | None = Field(default=None, gt=0, le=3.2)
    max_lost_frames: int = Field(default=0, ge=0, le=1_000_000)
    frame_timeout_s: float = Field(default=1.0, ge=0.01, le=10)
    board_watchdog_ms: int = Field(default=1000, ge=0, le=10_000)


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
