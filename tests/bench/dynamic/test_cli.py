"""``magsea dynamic``: a run on the emulator into the settings' database, listed, exported."""

from __future__ import annotations

from pathlib import Path

import pytest

from magsea.cli import main


def test_dynamic_run_runs_lists_and_exports(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv("MAGSEA_DATA_DIR", str(tmp_path))
    argv = ["dynamic", "run", "--excitation", "step", "-p", "amplitude_nm=1.0",
            "-p", "duration_s=0.4", "--csv", str(tmp_path / "run.csv")]  # fmt: skip
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "run 1 done: 800 frames stored, 0 lost, 0 damaged packets" in out
    lines = (tmp_path / "run.csv").read_text().splitlines()
    assert len(lines) == 801 and lines[0].startswith("sample,time_s,setpoint,torque_nm")
    assert main(["dynamic", "runs"]) == 0
    assert "1\tdone\ttorque\tstep\t800 samples\t800 stored\t0 lost" in capsys.readouterr().out
    assert main(["dynamic", "frames", "1", "--out", str(tmp_path / "again.csv")]) == 0
    assert (tmp_path / "again.csv").read_text() == (tmp_path / "run.csv").read_text()


def test_dynamic_run_refuses_a_set_point_beyond_the_limits(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv("MAGSEA_DATA_DIR", str(tmp_path))
    argv = ["dynamic", "run", "--mode", "current", "--current-limit-a", "2",
            "-p", "amplitude_nm=3", "-p", "duration_s=0.1"]  # fmt: skip
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "Input setpoints must stay within +-2 A (limits.current_a)" in err
    assert "Traceback" not in err
