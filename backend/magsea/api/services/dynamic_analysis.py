"""Analysis and identification of stored dynamic-bench runs.

A run's frames (:func:`magsea.api.services.dynamic.frames_si`) become the signals the
core analyses (:mod:`magsea.core.frequency_response`, :mod:`magsea.core.identify`):

* **Alignment.** A frame carries the set-point and the current of its sample (held
  from the sample's start, board time ``t_us``) and the encoders and load cell read at
  the sample's end, after they acted (:mod:`magsea.bench.dynamic.emulator`). The
  simulator records the state at the start of each set-point. So the state channels
  of frame ``k - 1`` are the state at ``t_k``: they are moved one sample
  (:data:`STATE_LAG_SAMPLES`) before anything is compared or fitted.
* **Prediction.** The simulator runs the run's set-points (a sequence scenario) on the
  plant of the hardware assumptions for the run's design (the emulator's) with the
  board's default controller (scheduled dlqr at the board's rate, difference
  estimator); a run that uploaded another controller is predicted with the default and
  says so.
* An analysis is a job (a ``simulation_runs`` row of kind ``dynamic-analysis``,
  polled at ``/api/dynamic/analyses/{id}``): the prediction integrates the whole run.
  Identification alone is quick and answers at once.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from fastapi import BackgroundTasks
from fastapi.responses import JSONResponse
from sqlalchemy.orm import Session

from magsea.api.jobs import JobContext, JobManager, Lane, Store, accepted_response
from magsea.api.schemas.dynamic_analysis import AnalysisIn, IdentifyIn, IdentifyOptions
from magsea.api.services.dynamic import frames_si
from magsea.api.services.simulations import store_result
from magsea.bench.dynamic import protocol as P
from magsea.core.assumptions import AssumptionSet, assumption_set
from magsea.core.encoding import plain
from magsea.core.excitation import Excitation, parse_excitation
from magsea.core.frequency_response import analyse, predict
from magsea.core.identify import Identification, identify
from magsea.db import control_repo, dynamic_repo, repo
from magsea.errors import ConflictError, InputError, MagseaError, input_error

__all__ = [
    "ANALYSIS_KIND",
    "STATE_LAG_SAMPLES",
    "identify_run",
    "run_signals",
    "start_analysis",
]

#: The ``kind`` of an analysis in the simulation runs table.
ANALYSIS_KIND = "dynamic-analysis"
#: Samples the state channels of a frame lag its set-point and current (see above).
STATE_LAG_SAMPLES = 1
#: Samples of the measured and simulated time series in an analysis result.
SERIES_POINTS = 2000


@dataclass(frozen=True)
class RunSignals:
    """A run's signals on the simulator's time base (state at the set-point's start)."""

    run_id: int
    excitation: Excitation
    time_s: np.ndarray
    setpoint_nm: np.ndarray
    torque_nm: np.ndarray
    motor_angle_rad: np.ndarray
    output_angle_rad: np.ndarray
    current_a: np.ndarray
    current_cmd_a: np.ndarray
    first_sample: int
    start_torque_nm: float
    assumptions: AssumptionSet
    truth: dict[str, Any] | None
    controller_uploaded: bool
    notes: tuple[str, ...]
    #: The run's output: ``{"kind": "locked"}`` or driven (its velocity chirp).
    output: dict[str, Any] | None = None

    @property
    def driven(self) -> bool:
        return (self.output or {}).get("kind") == "driven"


def _assumptions_of(run: Any) -> AssumptionSet:
    design = (run.truth or {}).get("design") or (run.board or {}).get("design")
    if design:
        from magsea.core.presets import PRESETS, get_preset

        if design in PRESETS:
            return assumption_set("hardware", design=get_preset(design), design_name=design)
    return assumption_set("hardware")


def run_signals(db: Session, *, run_id: int, data_dir: Path) -> RunSignals:
    """A stored run's SI signals, aligned, with its excitation and plant assumptions."""
    run = dynamic_repo.get_run(db, run_id=run_id)
    if run.status == "running":
        raise ConflictError(
            f"Run {run_id} is still running; analyse it when it has ended.",
            field="run_id",
            value=run_id,
        )
    if run.mode != "torque":
        raise input_error(
            "run_id", "name a torque-mode run (the on-board torque controller)", run.mode
        )
    if (run.excitation or {}).get("kind") not in ("step", "chirp", "multisine", "prbs"):
        raise input_error(
            "run_id",
            "name a run of an excitation (step, chirp, multisine or PRBS); given set-point "
            "samples have no band to analyse",
            (run.excitation or {}).get("kind"),
        )
    excitation = parse_excitation(run.excitation, sample_rate_hz=float(run.rate_hz))
    si = frames_si(db, run_id=run_id, data_dir=data_dir)
    n = int(si["sample"].size)
    lag = STATE_LAG_SAMPLES
    if n < 64 + lag:
        raise input_error("run_id", "name a run with at least 65 stored frames", n)
    notes: list[str] = []
    if run.status != "done":
        notes.append(f"the run ended {run.status} ({run.message or run.trip_reason or ''})")
    if run.frames_lost:
        notes.append(f"{run.frames_lost} frame(s) lost on the link")
    notes.extend(_limit_notes(np.asarray(si["flags"], dtype=np.int64)))
    output = dict(run.output or {"kind": "locked"})
    if output.get("kind") == "driven":
        notes.append(_DRIVEN_NOTE.format(**{"sweep": "log", **output}))
    sample = np.asarray(si["sample"], dtype=np.int64)
    channels = {k: np.asarray(si[k], dtype=float) for k in _CHANNELS}
    # lost frames: every channel back on the board's sample grid (a gap interpolated), so
    # that the lag below pairs a sample's set-point with its own state and the series
    # stays aligned with the prediction (which has every sample)
    grid = np.arange(int(sample[0]), int(sample[-1]) + 1)
    if grid.size != sample.size:
        steps = np.diff(sample)
        missing = int(grid.size - sample.size)
        notes.append(
            f"{missing} sample(s) missing in {int(np.count_nonzero(steps > 1))} gap(s), "
            "linearly interpolated (the set-point, the sensors and the currents alike)"
        )
        channels = {k: np.interp(grid, sample, v) for k, v in channels.items()}
        sample = grid
    # the set-point and current of every frame with the state read at the end of the one
    # before; the first sample's state (read before the run, not stored) is taken as its
    # own end's, one sample of the start's transient, so the run keeps all its samples
    # (a multisine of k whole periods has k to analyse)
    t = sample / float(run.rate_hz)

    def state(key: str) -> np.ndarray:
        v = channels[key]
        return np.concatenate([v[:lag], v[:-lag]]) if lag else v

    return RunSignals(
        run_id=run_id,
        excitation=excitation,
        time_s=t,
        setpoint_nm=channels["setpoint"],
        torque_nm=state("torque_nm"),
        motor_angle_rad=state("motor_angle_rad"),
        output_angle_rad=state("output_angle_rad"),
        current_a=channels["current_a"],
        current_cmd_a=channels["current_cmd_a"],
        first_sample=int(sample[0]),
        start_torque_nm=float(channels["torque_nm"][0]),
        assumptions=_assumptions_of(run),
        truth=run.truth,
        controller_uploaded=run.controller is not None,
        notes=tuple(notes),
        output=output,
    )


#: What the analysis of a run with a driven output is (and is not).
_DRIVEN_NOTE = (
    "the output was driven (transparency: velocity amplitude "
    "{velocity_amplitude_rad_per_s:g} rad/s, {sweep} chirp {f0_hz:g}..{f1_hz:g} Hz) while "
    "the simulator's prediction holds the output locked: the measured torque carries the "
    "interaction torque of the moving output, which the simulated series lacks (its rms is "
    "the transparency figure); torque over set-point stays comparable, since the output's "
    "motion adds to the torque without changing the loop, at a lower coherence; the "
    "identification's spring uses n phi - q and holds, its damping (Rm against Rd) is "
    "approximate"
)


#: The frames' SI channels the analysis uses.
_CHANNELS = (
    "setpoint", "torque_nm", "motor_angle_rad", "output_angle_rad", "current_a",
    "current_cmd_a",
)  # fmt: skip

#: Frame flags under which the loop is not the linear one an FRF describes.
_NONLINEAR_FLAGS = {
    "current-limited": P.FLAG_CURRENT_LIMITED,
    "voltage-limited": P.FLAG_VOLTAGE_LIMITED,
    "in contact with the stop": P.FLAG_STOP_CONTACT,
}


def _limit_notes(flags: np.ndarray) -> list[str]:
    """Notes on the share of frames where a limit or the stop acted (a saturated loop has
    no frequency response: lower the amplitude)."""
    out = []
    for words, bit in _NONLINEAR_FLAGS.items():
        share = 100.0 * float(np.mean((flags & bit) != 0)) if flags.size else 0.0
        if share >= 1.0:
            out.append(
                f"{share:.0f} % of the frames were {words}: the loop was not linear there, "
                "so the frequency response and the identification describe it poorly; "
                "lower the amplitude"
            )
    return out


def _identify(sig: RunSignals, options: IdentifyOptions) -> Identification:
    ex = sig.excitation
    if ex.kind == "step":
        raise input_error(
            "run_id",
            "name a run of a chirp, multisine or PRBS to identify the plant from: a step "
            "excites no band the motor equation can be fitted on (on the emulator a step "
            "gave J 26-44 % low with a stated 1.3 % uncertainty)",
            f"run {sig.run_id}, a step",
        )
    params = sig.assumptions.params
    current = sig.current_a if options.current == "measured" else sig.current_cmd_a
    try:
        return identify(
            sig.motor_angle_rad, sig.output_angle_rad, sig.torque_nm, current,
            ex.sample_rate_hz, band_hz=ex.band_hz, params=params,
            spring_degree=options.spring_degree, odd_spring=options.odd_spring,
            current_signal=options.current, coulomb=options.coulomb,
        )  # fmt: skip
    except MagseaError:
        raise
    except (ArithmeticError, ValueError, np.linalg.LinAlgError) as exc:
        msg = (
            f"Input run_id must name a run the plant can be identified from; the fit broke "
            f"down on run {sig.run_id} ({exc}); instead received {sig.run_id}."
        )
        raise InputError(msg, field="run_id", value=sig.run_id) from None


def truth_check(idn: Identification, truth: dict[str, Any] | None) -> dict[str, Any] | None:
    """The identification against the emulator's true plant (None on hardware)."""
    if not truth:
        return None
    p = truth.get("params") or {}
    j = p.get("motor_side_inertia_kg_m2")
    out: dict[str, Any] = {}
    if j:
        out["inertia_kg_m2"] = float(j)
        out["inertia_error_pct"] = 100.0 * (idn.motor.inertia.value / float(j) - 1.0)
    spring = truth.get("spring") or {}
    if spring.get("deflection_rad"):
        lo, hi = idn.spring.deflection_range_rad
        grid = np.linspace(lo, hi, 41)[2:-2]  # inside the measured range
        k_true = np.interp(grid, spring["deflection_rad"], spring["stiffness_nm_per_rad"])
        k_fit, _ = idn.spring.stiffness_nm_per_rad(grid)
        err = 100.0 * (k_fit / k_true - 1.0)
        out["stiffness_max_error_pct"] = float(np.max(np.abs(err)))
        out["stiffness_deflection_rad"] = grid
        out["stiffness_true_nm_per_rad"] = k_true
    coulomb = truth.get("coulomb_friction_nm_at_motor")
    if coulomb is not None:
        out["coulomb_friction_nm"] = float(coulomb)
    return plain(out)


def _plant_set(sig: RunSignals, idn: Identification) -> dict[str, Any]:
    p = sig.assumptions.params
    return idn.plant_parameter_set(p, hub_inertia_motor_side_kg_m2=p.hub_inertia_motor_side_kg_m2)


def identify_run(db: Session, *, run_id: int, body: IdentifyIn, data_dir: Path) -> dict[str, Any]:
    """Identify a run's plant; with ``body.name`` save it as a plant parameter set."""
    sig = run_signals(db, run_id=run_id, data_dir=data_dir)
    idn = _identify(sig, body)
    proposal = _plant_set(sig, idn)
    out: dict[str, Any] = {
        "run_id": run_id,
        "identification": idn.to_dict(),
        "plant_parameter_set": proposal,
        "truth": truth_check(idn, sig.truth),
        "notes": list(sig.notes),
        "saved": None,
    }
    if body.name:
        notes = body.notes or f"Dynamic run {run_id}. {idn.summary()}"
        record = control_repo.create_plant_parameter_set(
            db, name=body.name, params=proposal["params"], notes=notes
        )
        out["saved"] = {"id": record.id, "name": record.name, "notes": record.notes}
    return plain(out)


def _decimate(n: int) -> slice:
    return slice(None, None, max(1, math.ceil(n / SERIES_POINTS)))


def _analysis_in_child(
    sig: RunSignals, body: AnalysisIn, *, progress: Callable[[float], None]
) -> dict[str, Any]:
    ex = sig.excitation
    notes = list(sig.notes)
    simulated = None
    predicted: dict[str, Any] | None = None
    if body.predict:
        aset = sig.assumptions
        spring = aset.spring()
        plant = aset.plant("nonlinear", spring)
        ctrl = aset.controller(
            "scheduled", spring=spring, sample_rate_hz=ex.sample_rate_hz,
            torque_rate_estimator="difference",
        )  # fmt: skip
        progress(0.05)
        # from where the board was when the run began (its first frame's torque)
        simulated = predict(plant, ctrl, ex, start_torque_nm=float(sig.start_torque_nm))
        predicted = {
            "design": aset.design_name,
            "plant": plant.label,
            "controller": ctrl.label,
            "compute_time_s": simulated.compute_time_s,
        }
        limits = simulated.metrics.get("limits") or {}
        for key, words in (("current_limited_pct", "current-limited"),
                           ("voltage_limited_pct", "voltage-limited")):  # fmt: skip
            if (limits.get(key) or 0.0) >= 1.0:
                notes.append(f"the prediction is {words} {limits[key]:.0f} % of the time")
        if sig.controller_uploaded:
            notes.append(
                "the run uploaded its own controller; the prediction uses the board's "
                "default (scheduled dlqr at the board's rate)"
            )
        progress(0.8)
    s = sig.first_sample
    n = sig.time_s.size
    kw: dict[str, Any] = {}
    if body.segment_samples is not None:
        kw["segment_samples"] = body.segment_samples
    analysis = analyse(
        ex, sig.time_s, sig.setpoint_nm, sig.torque_nm, current_a=sig.current_a,
        simulated=simulated, simulated_start=s, settle_s=body.settle_s, **kw,
    )  # fmt: skip
    notes.extend(analysis.notes)
    identification: dict[str, Any] | None = None
    truth = None
    plant_set = None
    try:
        idn = _identify(sig, body)
    except InputError as exc:
        notes.append(f"identification failed: {exc.message}")
    else:
        identification = idn.to_dict()
        truth = truth_check(idn, sig.truth)
        plant_set = _plant_set(sig, idn)
    cut = _decimate(n)
    series_out: dict[str, Any] = {
        "time_s": sig.time_s[cut],
        "setpoint_nm": sig.setpoint_nm[cut],
        "torque_nm": sig.torque_nm[cut],
        "current_a": sig.current_a[cut],
    }
    transparency = None
    if simulated is not None:
        sim_torque = np.asarray(simulated.series["torque_nm"], dtype=float)[s : s + n]
        series_out["simulated_torque_nm"] = sim_torque[cut]
        if sig.driven and sim_torque.size == n:
            speed = np.diff(sig.output_angle_rad) * ex.sample_rate_hz
            transparency = {
                "interaction_torque_rms_nm": float(
                    np.sqrt(np.mean((sig.torque_nm - sim_torque) ** 2))
                ),
                "output_velocity_rms_rad_per_s": float(np.sqrt(np.mean(speed**2))),
                "velocity_amplitude_rad_per_s": float(
                    (sig.output or {}).get("velocity_amplitude_rad_per_s", 0.0)
                ),
                "what": "rms of the measured torque minus the locked-output prediction, and "
                "of the output's speed (from its encoder)",
            }
    progress(0.99)
    return plain(
        {
            "run_id": sig.run_id,
            "excitation": ex.to_dict(),
            "analysis": analysis.to_dict(),
            "prediction": predicted,
            "identification": identification,
            "plant_parameter_set": plant_set,
            "truth": truth,
            "series": series_out,
            "transparency": transparency,
            "alignment": (
                f"state channels moved {STATE_LAG_SAMPLES} sample earlier: a frame's encoders "
                "and load cell are read at the end of its sample"
            ),
            "notes": notes,
        }
    )


#: Fewest samples a frequency response is estimated from.
MIN_FRF_SAMPLES = 64


def check_options(sig: RunSignals, body: AnalysisIn) -> None:
    """Refuse, before the job, options that leave the run no frequency response: a
    ``settle_s`` or ``segment_samples`` beyond what the run has, or too few averages
    (the measured estimate alone is made here; it is quick next to the prediction)."""
    ex = sig.excitation
    if ex.kind == "step":
        return
    n = int(sig.time_s.size)
    fs = ex.sample_rate_hz
    keep = n - round(body.settle_s * fs)
    if keep < MIN_FRF_SAMPLES:
        raise input_error(
            "settle_s",
            f"leave at least {MIN_FRF_SAMPLES} samples of run {sig.run_id} ({n} samples, "
            f"{n / fs:g} s): be below {(n - MIN_FRF_SAMPLES) / fs:g} s",
            body.settle_s,
        )
    if body.segment_samples is not None and body.segment_samples > keep:
        raise input_error(
            "segment_samples",
            f"be at most the {keep} samples analysed (run {sig.run_id}'s {n} after settle_s)",
            body.segment_samples,
        )
    kw: dict[str, Any] = {}
    if body.segment_samples is not None:
        kw["segment_samples"] = body.segment_samples
    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            analyse(
                ex, sig.time_s, sig.setpoint_nm, sig.torque_nm, current_a=sig.current_a,
                settle_s=body.settle_s, **kw,
            )  # fmt: skip
    except MagseaError:
        raise
    except (ArithmeticError, ValueError, np.linalg.LinAlgError):
        return  # not an option's fault: the job runs and reports it


def _work(run_id: int, sig: RunSignals, body: AnalysisIn) -> Any:
    def work(ctx: JobContext) -> Store:
        ctx.progress(0.0)
        return store_result(run_id, ctx.run_in_process(_analysis_in_child, sig, body))

    return work


def start_analysis(
    db: Session,
    *,
    run_id: int,
    body: AnalysisIn,
    data_dir: Path,
    jobs: JobManager,
    background: BackgroundTasks,
) -> JSONResponse:
    """Check the run, store the analysis job and queue it; answer 202 with its id."""
    sig = run_signals(db, run_id=run_id, data_dir=data_dir)
    check_options(sig, body)
    inputs = {"run_id": run_id, **body.model_dump(mode="json")}
    record = repo.create_simulation_run(db, inputs=inputs, kind=ANALYSIS_KIND)
    lane: Lane = "long" if sig.time_s.size > 200_000 else "short"
    background.add_task(jobs.submit, "simulation", record.id, _work(record.id, sig, body), lane)
    return accepted_response("simulation", record.id, collection="dynamic/analyses")
