"""Simulation results: the recorded series, the metrics, warnings in words."""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from magsea.core.control import Controller, ScheduleRangeWarning
from magsea.core.encoding import plain
from magsea.core.plant import Plant, electrical
from magsea.core.response import (
    FrequencyResponse,
    estimate_sweep_response,
    step_metrics,
)
from magsea.core.simulate.hardware_kernel import COUNTERS, HARDWARE_SERIES, HardwareRecord
from magsea.core.simulate.kernel import SERIES, StepRecord
from magsea.core.simulate.scenarios import Scenario
from magsea.core.simulate.setup import ControlSetup, gain_table

__all__ = ["SimulationResult", "build_hardware_result", "build_result", "discrete_loop_check"]


def _decimate(n: int, max_points: int | None) -> slice:
    if max_points is None or n <= max_points:
        return slice(None)
    return slice(None, None, math.ceil(n / max_points))


@dataclass
class SimulationResult:
    """Time series and metrics of one simulation.

    ``series`` holds every recorded channel at full recorded resolution (names in
    :data:`SERIES`, plus ``voltage_v`` and ``winding_loss_w``); :meth:`to_dict`
    decimates them for transport.
    """

    plant: dict[str, Any]
    controller: dict[str, Any]
    scenario: dict[str, Any]
    dt_s: float
    steps: int
    series: dict[str, NDArray[np.float64]]
    metrics: dict[str, Any]
    frequency_response: FrequencyResponse | None = None
    warnings: list[str] = field(default_factory=list)
    compute_time_s: float = 0.0
    assumptions: str = "thesis"

    @property
    def time_s(self) -> NDArray[np.float64]:
        """Recorded sample times in s."""
        return self.series["time_s"]

    def to_dict(
        self, *, max_points: int | None = 2000, include_series: bool = True
    ) -> dict[str, Any]:
        """JSON-safe dict; series decimated to at most ``max_points`` samples (None: all)."""
        out: dict[str, Any] = {
            "assumptions": self.assumptions,
            "plant": self.plant,
            "controller": self.controller,
            "scenario": self.scenario,
            "dt_s": self.dt_s,
            "steps": self.steps,
            "samples": int(self.time_s.size),
            "metrics": plain(self.metrics),
            "frequency_response": (
                None if self.frequency_response is None else self.frequency_response.to_dict()
            ),
            "warnings": list(self.warnings),
            "compute_time_s": self.compute_time_s,
        }
        if include_series:
            sl = _decimate(self.time_s.size, max_points)
            out["series"] = {k: _json_list(v[sl]) for k, v in self.series.items()}
        return out


def _json_list(values: NDArray[np.float64]) -> list[float | None]:
    if np.all(np.isfinite(values)):
        return values.tolist()  # the fast path: series are long and almost always finite
    return plain(values)


def build_result(
    plant: Plant,
    controller: Controller,
    scenario: Scenario,
    setup: ControlSetup,
    rec: NDArray[np.float64],
    clamps: int,
    max_defl: float,
    dt: float,
    n_steps: int,
    elapsed: float,
    estimate: bool,
    warn: bool,
) -> SimulationResult:
    series = {name: rec[i] for i, name in enumerate(SERIES)}
    if controller.kind == "lqr":
        series.pop("n2_a_s_per_nm")
    series.update(electrical(series["current_a"], series["motor_speed_rad_per_s"], plant.params))
    notes: list[str] = []
    _note_schedule_clamps(notes, setup, clamps, warn)
    if plant.kind == "nonlinear":
        lo, hi = plant.spring.deflection_range_rad
        if max_defl > min(-lo, hi):
            notes.append(
                f"the deflection reached {max_defl:.4g} rad, beyond the modelled spring range "
                f"({lo:.4g}..{hi:.4g} rad); the spring was extended linearly there"
            )
    diverged = _note_divergence(notes, series)
    if diverged:
        estimate = False
    metrics, fr = _metrics(plant, scenario, series, estimate)
    metrics["diverged"] = diverged
    metrics["max_abs_deflection_rad"] = max_defl
    metrics["schedule_clamped_updates"] = int(clamps)
    return SimulationResult(
        plant=plant.to_dict(),
        controller=controller.to_dict(),
        scenario=scenario.to_dict(),
        dt_s=dt,
        steps=int(n_steps),
        series=series,
        metrics=metrics,
        frequency_response=fr,
        warnings=notes,
        compute_time_s=elapsed,
        assumptions=plant.assumptions,
    )


def _note_schedule_clamps(notes: list[str], setup: ControlSetup, clamps: int, warn: bool) -> None:
    """Note (and optionally warn) that the gain schedule ran outside its grid."""
    if not clamps:
        return
    lo, hi = float(setup.grid[0]), float(setup.grid[1])
    msg = (
        f"the gain schedule was evaluated outside its grid {lo:g}..{hi:g} Nm/rad in "
        f"{clamps} controller updates; the nearest gain was held"
    )
    notes.append(msg)
    if warn:
        # Attributed to the caller of simulate(): one frame deeper than the builders.
        warnings.warn(msg, ScheduleRangeWarning, stacklevel=5)


def _note_divergence(notes: list[str], series: dict[str, NDArray[np.float64]]) -> bool:
    """True (and a note) when the torque is not finite or left +-100x the reference range."""
    tau = series["torque_nm"]
    bound = 100.0 * (float(np.max(np.abs(series["reference_nm"]))) + 1.0)
    diverged = bool(not np.all(np.isfinite(tau)) or np.nanmax(np.abs(tau)) > bound)
    if diverged:
        notes.append(
            "the closed loop diverged (unstable): the torque left +-100x the reference range; "
            "check the loop rate, the gains and the current limit"
        )
    return diverged


def _pct(count: float, total: float) -> float:
    return 100.0 * float(count) / max(float(total), 1.0)


def discrete_loop_check(
    plant: Plant,
    controller: Controller,
    table: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None,
) -> dict[str, Any] | None:
    """Poles of the sampled linear loop over the stiffnesses the plant presents.

    The gains are those the controller applies at each stiffness (its table, the
    schedule seeing the true stiffness); None for a continuous-time controller.
    """
    from magsea.core.control import DiscreteLqrResult, discrete_closed_loop

    rate = controller.sample_rate_hz
    if rate is None:
        return None
    if plant.kind == "linear":
        ks = np.array([float(plant.stiffness_nm_per_rad or 0.0)])
    else:
        lo, hi = plant.spring.deflection_range_rad
        ks = np.asarray(plant.spring.stiffness_nm_per_rad(np.linspace(lo, hi, 41)), dtype=float)
        ks = np.unique(np.round(ks[ks > 0], 9))
    tab_k, tab = table if table is not None else gain_table(plant, controller)
    worst, worst_k = 0.0, float(ks[0])
    for k in ks:
        row = [float(np.interp(k, tab_k, tab[:, j])) for j in range(tab.shape[1])]
        gains = DiscreteLqrResult(
            float(k), rate, controller.delay_samples, row[0], row[1], tuple(row[3:]), row[2],
            np.zeros(0, dtype=complex), controller.discretisation,
        )  # fmt: skip
        mag = float(np.max(np.abs(discrete_closed_loop(float(k), gains, plant.params).poles())))
        if mag > worst:
            worst, worst_k = mag, float(k)
    return {
        "stable": worst < 1.0,
        "max_pole_magnitude": worst,
        "at_stiffness_nm_per_rad": worst_k,
        "design": controller.discretisation,
        "delay_samples": controller.delay_samples,
        "sample_rate_hz": rate,
    }


def build_hardware_result(
    plant: Plant,
    controller: Controller,
    scenario: Scenario,
    setup: ControlSetup,
    rec: NDArray[np.float64],
    counters: NDArray[np.float64],
    hw: HardwareRecord,
    table: tuple[NDArray[np.float64], NDArray[np.float64]],
    grid: StepRecord,
    elapsed: float,
    estimate: bool,
    warn: bool,
) -> SimulationResult:
    """The result of a hardware-loop run: metrics, limits, contacts, warnings in words."""
    series = {name: rec[i] for i, name in enumerate(HARDWARE_SERIES)}
    if controller.kind == "lqr":
        series.pop("n2_a_s_per_nm")
    i = series["current_a"]
    series["winding_loss_w"] = plant.params.winding_resistance_ohm * i * i
    c = dict(zip(COUNTERS, (float(v) for v in counters), strict=True))
    steps = max(c["steps"], 1.0)
    notes: list[str] = []
    clamps = int(c["schedule_clamped_updates"])
    _note_schedule_clamps(notes, setup, clamps, warn)
    diverged = _note_divergence(notes, series)
    if diverged:
        estimate = False
    loop = discrete_loop_check(plant, controller, table)
    if loop is not None and not loop["stable"]:
        notes.append(
            f"the {loop['design']} discrete loop at {loop['sample_rate_hz']:g} Hz with "
            f"{loop['delay_samples']} sample(s) of delay is unstable: closed-loop pole "
            f"magnitude {loop['max_pole_magnitude']:.4g} > 1 at k = "
            f"{loop['at_stiffness_nm_per_rad']:.4g} Nm/rad"
        )
    metrics, fr = _metrics(plant, scenario, series, estimate)
    limits: dict[str, Any] = {
        "current_limit_a": hw.peak_a if math.isfinite(hw.peak_a) else None,
        "continuous_current_a": hw.continuous_a if math.isfinite(hw.continuous_a) else None,
        "supply_voltage_v": hw.supply_v if math.isfinite(hw.supply_v) else None,
        "max_winding_temperature_rise_k": hw.max_rise if math.isfinite(hw.max_rise) else None,
        "current_limited_pct": _pct(c["current_limited_steps"], c["controller_updates"] or steps)
        if controller.sample_rate_hz is not None
        else _pct(c["current_limited_steps"], steps),
        "thermal_limited_pct": _pct(c["thermal_limited_steps"], steps),
        "voltage_limited_pct": _pct(c["voltage_limited_steps"], steps),
    }
    if limits["current_limited_pct"] > 0:
        notes.append(
            f"the current limit ({hw.peak_a:.4g} A) held the command for "
            f"{limits['current_limited_pct']:.3g} % of the time"
        )
    if limits["voltage_limited_pct"] > 0:
        notes.append(
            f"the supply voltage ({hw.supply_v:.4g} V, against back-EMF and winding "
            f"resistance) limited the current for {limits['voltage_limited_pct']:.3g} % of "
            "the time"
        )
    if limits["thermal_limited_pct"] > 0:
        notes.append(
            f"the winding reached its temperature limit ({hw.max_rise:.4g} K rise): the "
            f"current was held to {hw.continuous_a:.3g} A for "
            f"{limits['thermal_limited_pct']:.3g} % of the time"
        )
    if c["contact_events"] > 0:
        notes.append(
            f"the arms hit the mechanical stop at {hw.travel:.4g} rad "
            f"{int(c['contact_events'])} time(s): {1e3 * c['contact_time_s']:.3g} ms in "
            f"contact, peak impact torque {c['peak_contact_torque_nm']:.4g} Nm"
        )
    if plant.stop is None and plant.kind == "nonlinear":
        lo, hi = plant.spring.deflection_range_rad
        if c["max_abs_deflection_rad"] > min(-lo, hi):
            notes.append(
                f"the deflection reached {c['max_abs_deflection_rad']:.4g} rad, beyond the "
                f"modelled spring range ({lo:.4g}..{hi:.4g} rad); the spring was extended "
                "linearly there"
            )
    dur = float(series["time_s"][-1]) if series["time_s"].size else 0.0
    loss = series["winding_loss_w"]
    metrics.update(
        {
            "diverged": diverged,
            "max_abs_deflection_rad": c["max_abs_deflection_rad"],
            "schedule_clamped_updates": clamps,
            "mean_winding_loss_w": float(np.nanmean(loss)),
            "max_winding_temperature_rise_k": float(
                np.nanmax(series["winding_temperature_rise_k"])
            ),
            "peak_current_command_a": float(np.nanmax(np.abs(series["current_command_a"]))),
            "limits": limits,
            "contact_events": int(c["contact_events"]),
            "contact_time_s": c["contact_time_s"],
            "contact_time_pct": 100.0 * c["contact_time_s"] / dur if dur > 0 else 0.0,
            "peak_impact_torque_nm": c["peak_contact_torque_nm"],
            "discrete_loop": loop,
            "limit_hit": bool(
                limits["current_limited_pct"] > 0
                or limits["voltage_limited_pct"] > 0
                or limits["thermal_limited_pct"] > 0
            ),
        }
    )
    return SimulationResult(
        plant=plant.to_dict(),
        controller=controller.to_dict(),
        scenario=scenario.to_dict(),
        dt_s=grid.dt,
        steps=int(grid.n_steps),
        series=series,
        metrics=metrics,
        frequency_response=fr,
        warnings=notes,
        compute_time_s=elapsed,
        assumptions=plant.assumptions,
    )


IMPEDANCE_FREQUENCIES_HZ = (2.0, 10.0, 100.0)


def _metrics(
    plant: Plant, scenario: Scenario, s: dict[str, NDArray[np.float64]], estimate: bool
) -> tuple[dict[str, Any], FrequencyResponse | None]:
    t = s["time_s"]
    peak_current = float(np.nanmax(np.abs(s["current_a"])))
    common: dict[str, Any] = {
        "peak_current_a": peak_current,
        "rms_current_a": float(np.sqrt(np.nanmean(s["current_a"] ** 2))),
        "peak_winding_loss_w": float(np.nanmax(s["winding_loss_w"])),
        "peak_voltage_v": float(np.nanmax(np.abs(s["voltage_v"]))),
        "stiffness_range_nm_per_rad": [
            float(np.nanmin(s["stiffness_nm_per_rad"])),
            float(np.nanmax(s["stiffness_nm_per_rad"])),
        ],
    }
    if scenario.kind == "step" and not estimate:  # diverged: no step metrics
        keys = ("rise_time_s", "settling_time_s", "overshoot_pct", "final_error_nm")
        return {**dict.fromkeys(keys), **common}, None
    if scenario.kind == "step":
        m = step_metrics(
            t, s["torque_nm"], scenario.tau0_nm, scenario.tau1_nm, current_a=s["current_a"]
        )
        out: dict[str, Any] = dict(m.to_dict())
        out.update(common)
        return out, None
    if scenario.kind == "sequence":  # analysed by magsea.core.frequency_response
        err = s["torque_nm"] - s["reference_nm"]
        out = {
            "max_tracking_error_nm": float(np.nanmax(np.abs(err))),
            "rms_tracking_error_nm": float(np.sqrt(np.nanmean(err**2))),
        }
        out.update(common)
        return out, None
    if not estimate:
        return dict(common), None
    kw: dict[str, Any] = {
        "f0_hz": scenario.f0_hz,
        "f1_hz": scenario.f1_hz,
        "duration_s": scenario.effective_duration_s,
        "sweep": scenario.sweep,
    }
    if scenario.kind == "tracking":
        fr = estimate_sweep_response(
            t, s["reference_nm"] - scenario.offset_nm, s["torque_nm"] - scenario.offset_nm, **kw
        )
        mag = fr.magnitude_db
        out = {
            "bandwidth_hz": fr.bandwidth_hz,
            "phase_at_bandwidth_deg": fr.phase_at_bandwidth_deg,
            "low_frequency_gain_db": fr.reference_gain_db,
            "peak_gain_db": float(np.max(mag)),
            "peak_gain_hz": float(fr.frequency_hz[int(np.argmax(mag))]),
            "max_tracking_error_nm": float(np.max(np.abs(s["torque_nm"] - s["reference_nm"]))),
        }
        out.update(common)
        return out, fr
    # transparency: residual torque over load velocity, times j omega = over load angle
    residual = s["torque_nm"] - scenario.offset_nm
    fr_v = estimate_sweep_response(t, s["load_velocity_rad_per_s"], residual, **kw)
    z = fr_v.response * (2j * np.pi * fr_v.frequency_hz)
    mag = 20 * np.log10(np.abs(z))
    ph = np.degrees(np.unwrap(np.angle(z)))
    fr = FrequencyResponse(fr_v.frequency_hz, z, float(mag[0]), None, None)
    out = {
        "max_impedance_db": float(np.max(mag)),
        "max_impedance_hz": float(fr.frequency_hz[int(np.argmax(mag))]),
        "rms_residual_torque_nm": float(np.sqrt(np.mean(residual**2))),
        "max_residual_torque_nm": float(np.max(np.abs(residual))),
    }
    for f in IMPEDANCE_FREQUENCIES_HZ:
        key = f"impedance_{f:g}hz_db"
        if fr.frequency_hz[0] <= f <= fr.frequency_hz[-1]:
            out[key] = float(np.interp(math.log(f), np.log(fr.frequency_hz), mag))
            out[f"impedance_{f:g}hz_phase_deg"] = float(
                np.interp(math.log(f), np.log(fr.frequency_hz), ph)
            )
        else:
            out[key] = None
            out[f"impedance_{f:g}hz_phase_deg"] = None
    out.update(common)
    return out, fr
