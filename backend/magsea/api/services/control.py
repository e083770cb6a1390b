"""Numerical work started from requests: breakdowns become errors naming the inputs."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

from magsea.api.schemas.control import FirmwareIn, LqrIn, ScheduleIn
from magsea.core.plant import ActuatorParams
from magsea.errors import ControlError, MagseaError

if TYPE_CHECKING:
    from magsea.core.assumptions import AssumptionSet
    from magsea.core.controller_step import ExportedController

_T = TypeVar("_T")


def numerically(what: str, compute: Callable[[], _T], *, strict: bool = False) -> _T:
    """Run a numerical computation; turn numerical breakdowns into a ControlError.

    With ``strict`` a division by zero, an overflow or an invalid operation inside NumPy is
    such a breakdown too (for designs such as LQR gains, where no inf or NaN is a result).
    """
    try:
        if strict:
            with np.errstate(divide="raise", over="raise", invalid="raise"):
                return compute()
        return compute()
    except MagseaError:
        raise
    except (ArithmeticError, ValueError, np.linalg.LinAlgError) as exc:
        msg = (
            f"The {what} cannot be computed for these inputs ({exc}); "
            "change the weights or parameters."
        )
        raise ControlError(msg, field="params") from None


def _tagged(out: dict[str, Any], aset: AssumptionSet) -> dict[str, Any]:
    """``out`` naming the assumption set and design, with no discrete design yet."""
    out["assumptions"] = aset.name
    out["design"] = aset.design_name
    out["discrete"] = None
    return out


def lqr_design(body: LqrIn) -> dict[str, Any]:
    """The LQR of a request under its assumptions (hardware: also the discrete designs)."""
    from magsea.core.assumptions import assumption_set
    from magsea.core.control import discrete_lqr, lqr

    aset = assumption_set(body.assumptions, params=ActuatorParams(**body.params.model_dump()))
    k = body.stiffness_nm_per_rad

    def compute() -> dict[str, Any]:
        out = lqr(k, aset.params, body.q1, body.q2, body.r, analyse=body.analyse).to_dict()
        out = _tagged(out, aset)
        if aset.name == "hardware":
            rate = aset.controller_defaults["sample_rate_hz"]
            delay = aset.controller_defaults["delay_samples"]
            out["discrete"] = {
                design: discrete_lqr(
                    k, aset.params, sample_rate_hz=rate, delay_samples=delay,
                    q1=body.q1, q2=body.q2, r=body.r, design=design,
                ).to_dict()
                for design in ("dlqr", "emulate")
            }  # fmt: skip
        return out

    return numerically("LQR design", compute, strict=True)


def schedule_design(body: ScheduleIn) -> dict[str, Any]:
    """The gain schedule of a request under its assumptions (hardware: the element's
    stiffness range by default, and the discrete gain table)."""
    from magsea.core.assumptions import assumption_set
    from magsea.core.control import gain_schedule

    aset = assumption_set(body.assumptions, params=ActuatorParams(**body.params.model_dump()))
    k_min, k_max = aset.schedule_range_nm_per_rad(body.k_min_nm_per_rad, body.k_max_nm_per_rad)

    def compute() -> dict[str, Any]:
        s = gain_schedule(
            k_min, k_max, points=body.points, params=aset.params, q1=body.q1, q2=body.q2,
            r=body.r,
        )  # fmt: skip
        out = _tagged(s.to_dict(), aset)
        out["discrete"] = aset.discrete_schedule(s.stiffness_nm_per_rad, body.q1, body.q2, body.r)
        return out

    return numerically("gain schedule", compute, strict=True)


def firmware_export(body: FirmwareIn) -> tuple[ExportedController, bytes | None]:
    """The exported controller of a request, and the zip of its files (``format=zip``)."""
    from magsea.export.firmware import exported_for_design, firmware_zip

    options = {
        "q1": body.q1, "q2": body.q2, "r": body.r, "current_limit_a": body.current_limit_a,
        "k_min_nm_per_rad": body.k_min_nm_per_rad, "k_max_nm_per_rad": body.k_max_nm_per_rad,
        "delay_samples": body.delay_samples, "torque_rate_estimator": body.torque_rate_estimator,
        "encoder_counts_per_rev": body.encoder_counts_per_rev,
    }  # fmt: skip

    def compute() -> tuple[ExportedController, bytes | None]:
        ex = exported_for_design(
            body.preset, controller=body.controller, assumptions=body.assumptions,
            sample_rate_hz=body.sample_rate_hz, options=options,
            params=ActuatorParams(**body.params.model_dump()),
        )  # fmt: skip
        data = firmware_zip(ex, fixed_point=body.fixed_point) if body.format == "zip" else None
        return ex, data

    return numerically("firmware export", compute)
