"""The dynamic bench's acquisition on the emulator and a real (migrated) database:
every frame stored, runs that trip (lost frames, over-current, silence) stop the motor
and say why, limits checked before a run, long runs moved to Parquet."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from sqlalchemy import Engine
from sqlalchemy.orm import Session
from tests.conftest import wait_until

from magsea.bench.dynamic import protocol as P
from magsea.bench.dynamic.acquisition import DynamicBench, RunRequest, SafetyLimits, si_columns
from magsea.bench.dynamic.emulator import DynamicEmulatorConfig
from magsea.core.excitation import Excitation
from magsea.db import dynamic_repo
from magsea.errors import ConflictError, InputError

MakeBench = Callable[..., DynamicBench]


@pytest.fixture
def make_bench(migrated_engine: Engine, tmp_path: Path) -> Iterator[MakeBench]:
    benches: list[DynamicBench] = []

    def make(**options: Any) -> DynamicBench:
        bench = DynamicBench(
            dynamic_repo.SqlFrameStore(migrated_engine),
            data_dir=tmp_path,
            emulator_config=DynamicEmulatorConfig(seed=5),
            **options,
        )
        bench.start()
        benches.append(bench)
        return bench

    yield make
    for b in benches:
        b.stop()


def finish(bench: DynamicBench, run_id: int, timeout_s: float = 10.0) -> dict[str, Any]:
    assert bench.wait_run(run_id, timeout_s)
    with Session(bench.store._engine) as db:  # type: ignore[attr-defined]
        return dynamic_repo.run_out(dynamic_repo.get_run(db, run_id=run_id))


def columns(bench: DynamicBench, run_id: int) -> dict[str, np.ndarray]:
    with Session(bench.store._engine) as db:  # type: ignore[attr-defined]
        return dynamic_repo.frame_columns(db, run_id=run_id, data_dir=bench.data_dir)


@pytest.mark.slow  # 0.75 s of board time, plus the emulator's plant and controller
def test_a_short_chirp_runs_end_to_end_with_every_frame_stored(make_bench: MakeBench) -> None:
    bench = make_bench()
    bench.connect()
    sig = Excitation("chirp", sample_rate_hz=2000, duration_s=0.75, amplitude_nm=1.0,
                     offset_nm=0.5, f0_hz=5.0, f1_hz=80.0).signal()  # fmt: skip
    run_id = bench.start_run(RunRequest("torque", sig.setpoint_nm, sig.excitation.to_dict()))
    with pytest.raises(ConflictError, match="in progress"):
        bench.start_run(RunRequest("torque", sig.setpoint_nm))
    run = finish(bench, run_id)
    n = sig.setpoint_nm.size
    assert run["status"] == "done", run
    assert run["frames_received"] == run["frames_stored"] == n and run["frames_lost"] == 0
    assert run["truth"]["reflected_inertia_kg_m2"] > 0
    cols = columns(bench, run_id)
    assert np.array_equal(cols["sample"], np.arange(n))
    assert np.all(np.diff(cols["seq"]) == 1) and np.all(np.diff(cols["t_us"]) == 500)
    np.testing.assert_array_equal(cols["setpoint"], sig.setpoint_nm.astype(np.float32))
    si = si_columns(cols, run["board"])
    slow = slice(100, 600)  # 50..300 ms: below about 20 Hz, well inside the loop's bandwidth
    err = si["torque_nm"][slow] - si["setpoint"][slow]
    assert np.corrcoef(si["torque_nm"][slow], si["setpoint"][slow])[0, 1] > 0.97
    assert np.sqrt(np.mean(err**2)) < 0.2
    assert abs(si["deflection_rad"]).max() < run["limits"]["deflection_rad"]
    assert not bench.emulator.mode  # motor off after the run  # type: ignore[union-attr]


def test_lost_frames_trip_the_watchdog_and_the_motor_goes_off(make_bench: MakeBench) -> None:
    bench = make_bench()
    bench.connect()
    emu = bench.emulator
    assert emu is not None
    run_id = bench.start_run(
        RunRequest("current", np.full(4000, 1.0), limits=SafetyLimits(max_lost_frames=3))
    )
    assert wait_until(lambda: bench.status()["run"] and bench.status()["run"]["stored"] > 200, 5)
    emu.drop_frames(10)
    run = finish(bench, run_id)
    assert run["status"] == "tripped" and run["trip_reason"] == "lost_frames"
    assert "10 frame(s) lost (at most 3 allowed)" in run["message"]
    assert run["frames_lost"] == 10
    assert run["frames_stored"] == run["frames_received"] < 4000
    assert emu.mode == P.MODE_OFF
    assert bench.status()["last_run"]["status"] == "tripped"


def test_an_over_current_transient_trips_the_run(make_bench: MakeBench) -> None:
    bench = make_bench()
    # a 1.5 Nm step needs 2.0 A held, but the controller's first samples ask far more
    sp = np.r_[np.zeros(200), np.full(1800, 1.5)]
    run_id = bench.start_run(RunRequest("torque", sp, limits=SafetyLimits(current_a=4.0)))
    run = finish(bench, run_id)
    assert run["status"] == "tripped" and run["trip_reason"] == "over_current", run
    assert "beyond 4 A" in run["message"]
    cols = columns(bench, run_id)
    assert cols["sample"].size == run["frames_stored"]
    assert 200 <= cols["sample"][-1] < 400  # it tripped at the step, not later
    assert bench.emulator is not None and bench.emulator.mode == P.MODE_OFF


def test_frames_that_stop_coming_trip_the_run(make_bench: MakeBench) -> None:
    bench = make_bench()
    bench.connect()
    run_id = bench.start_run(
        RunRequest("current", np.full(4000, 0.5), limits=SafetyLimits(frame_timeout_s=0.1))
    )
    assert wait_until(lambda: bench.status()["run"]["stored"] > 100, 5)
    assert bench.emulator is not None
    bench.emulator.pause()
    run = finish(bench, run_id)
    assert run["status"] == "tripped" and run["trip_reason"] == "frame_timeout"
    assert bench.emulator.mode == P.MODE_OFF


def test_stop_ends_the_run_with_its_frames_stored(make_bench: MakeBench) -> None:
    bench = make_bench()
    run_id = bench.start_run(RunRequest("current", np.full(20000, 0.2)))
    assert wait_until(lambda: bench.status()["run"]["stored"] > 100, 5)
    assert bench.stop_run() == run_id
    run = finish(bench, run_id)
    assert run["status"] == "stopped" and run["frames_stored"] == run["frames_received"] > 100
    assert columns(bench, run_id)["sample"].size == run["frames_stored"]


@pytest.mark.parametrize(
    ("mode", "setpoints", "limits", "message"),
    [
        ("torque", [0.0, 30.0], SafetyLimits(), "stay within +-11.074 Nm"),
        ("torque", [0.0, 9.0], SafetyLimits(deflection_rad=0.05), "the element's torque at the"),
        ("current", [0.0, 6.0], SafetyLimits(current_a=5.0), "stay within +-5 A"),
        ("open_loop", [0.0, 60.0], SafetyLimits(), "stay within +-48 V"),
        ("speed", [0.0], SafetyLimits(), "be one of"),
        ("torque", [0.0], SafetyLimits(deflection_rad=1.0), "limits.deflection_rad"),
    ],
)
def test_limits_are_checked_before_a_run(
    make_bench: MakeBench, mode: str, setpoints: list[float], limits: SafetyLimits, message: str
) -> None:
    bench = make_bench()
    with pytest.raises(InputError, match=message.replace("+", r"\+")):
        bench.check_run(RunRequest(mode, setpoints, limits=limits), 2000)


def test_a_long_run_moves_to_parquet_and_reads_back_the_same(make_bench: MakeBench) -> None:
    pytest.importorskip("pyarrow")
    bench = make_bench(parquet_after_frames=500)
    sp = np.linspace(0.0, 1.0, 1000)
    run_id = bench.start_run(RunRequest("current", sp))
    run = finish(bench, run_id)
    assert run["status"] == "done" and run["frames_file"]
    with Session(bench.store._engine) as db:  # type: ignore[attr-defined]
        assert dynamic_repo.count_frames(db, run_id=run_id) == 0  # rows moved out
        page = dynamic_repo.frame_columns(db, run_id=run_id, data_dir=bench.data_dir,
                                          offset=100, limit=50)  # fmt: skip
    assert (bench.data_dir / "dynamic_runs" / f"run-{run_id}.parquet").is_file()
    cols = columns(bench, run_id)
    assert np.array_equal(cols["sample"], np.arange(1000))
    np.testing.assert_array_equal(cols["setpoint"], sp.astype(np.float32))
    assert np.array_equal(page["sample"], np.arange(100, 150))
    time.sleep(0)  # nothing else to wait for: the run finished before returning


def test_a_driven_output_under_torque_control_is_transparent(make_bench: MakeBench) -> None:
    bench = make_bench()
    drive = {"kind": "driven", "velocity_amplitude_rad_per_s": 0.5, "f0_hz": 2.0,
             "f1_hz": 10.0, "sweep": "linear"}  # fmt: skip
    run_id = bench.start_run(RunRequest("torque", np.zeros(1000), output=drive))
    run = finish(bench, run_id)
    assert run["status"] == "done" and run["output"] == drive, run
    si = si_columns(columns(bench, run_id), run["board"])
    flags = si["flags"]
    assert np.all(flags[:-1] & P.FLAG_OUTPUT_DRIVEN)
    q = si["output_angle_rad"]
    assert np.ptp(q) > 0.03  # the output moved (0.5 rad/s at 2..10 Hz)
    k0 = run["truth"]["spring"]["stiffness_at_zero_nm_per_rad"]
    held = k0 * np.ptp(q) / 2  # the torque had the motor stood still, about
    tau = si["torque_nm"][50:]
    assert np.sqrt(np.mean(tau**2)) < 0.1 * held  # the loop follows: little torque
    with pytest.raises(InputError, match=r"output.f1_hz must be within \(0.001, 1000\]"):
        bench.check_run(RunRequest("torque", [0.0], output={**drive, "f1_hz": 5000.0}), 2000)


def test_a_loop_at_the_drives_current_clamp_does_not_trip_on_its_noise(
    make_bench: MakeBench,
) -> None:
    """With the default limits a run whose loop saturates (the drive clamps at its 15 A
    peak) runs to its end with the frames flagged current-limited: the measured current
    at the clamp plus its noise is no fault (the host tripped at 'measured current
    15.003 A beyond 15 A'); a run's own lower limit still trips, and set-points still stay
    within what the drive's peak current gives."""
    bench = make_bench()
    prbs = Excitation(kind="prbs", amplitude_nm=1.0, offset_nm=2.0, duration_s=0.5,
                      prbs_order=10, clock_divider=2)  # fmt: skip
    run_id = bench.start_run(RunRequest("torque", prbs.signal().setpoint_nm))
    run = finish(bench, run_id)
    assert run["status"] == "done", run
    flags = columns(bench, run_id)["flags"]
    assert np.mean((flags & P.FLAG_CURRENT_LIMITED) != 0) > 0.05
    assert run["limits"]["current_a"] > 15.0
    with pytest.raises(InputError, match=r"stay within \+-11\.074 Nm \(n tau / g within the"):
        bench.check_run(RunRequest("torque", [0.0, 11.2]), 2000)
    low = bench.start_run(RunRequest("torque", prbs.signal().setpoint_nm,
                                     limits=SafetyLimits(current_a=10.0)))  # fmt: skip
    assert finish(bench, low)["trip_reason"] == "over_current"
