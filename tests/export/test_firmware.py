"""The controller as C: compiled with the system compiler, run over a simulator's inputs.

Float: every step within 1e-5 of the Python controller relative to the larger of the
command and the sum of the magnitudes of the law's terms (``term_scale_a``): where the
command is near zero the terms cancel, and a single-precision step cannot be closer
than a few float roundings of those terms (the float rounding of the measured torque
alone is ``N1 ulp(tau)``, about 3e-6 A at 5 Nm). Fixed point: within 1e-4 of the run's
largest command (its full scale).
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest
from tests.conftest import require_optional

from magsea.cli import main
from magsea.core.assumptions import assumption_set
from magsea.core.controller_step import (
    ExportedController,
    SampledInputs,
    export_controller,
    sampled_inputs,
)
from magsea.core.simulate import parse_scenario, simulate
from magsea.export.firmware import (
    c_sources,
    exported_for_design,
    firmware_zip,
    write_controller,
)
from magsea.export.firmware_replay import replay

SWEEP = parse_scenario("tracking:5", amplitude_nm=3.0, f0_hz=1.0, f1_hz=200.0, duration_s=0.5)


def _simulated(assumptions: str, text: str, sweep: bool = False, **options: object):
    aset = assumption_set(assumptions)
    spring = aset.spring()
    plant = aset.plant("nonlinear", spring)
    ctl = aset.controller(text, spring=spring, **options)
    scenario = SWEEP if sweep else parse_scenario("step:0:5")
    res = simulate(plant, ctl, scenario, warn=False, record_rate_hz=1e9)  # every step
    ex = export_controller(ctl, plant.params, spring, drivetrain=plant.drivetrain, stop=plant.stop)
    return ex, sampled_inputs(res, plant, ctl)


CASES = {
    "scheduled": ("hardware", "scheduled", {}),  # dlqr table, one sample of delay
    "lqr": ("hardware", "lqr:40", {}),
    "difference": ("hardware", "scheduled", {"torque_rate_estimator": "difference",
                                             "encoder_counts_per_rev": 2**14}),
    "fraction": ("thesis", "scheduled", {"sample_rate_hz": 5000.0}),  # the fit, no delay
    "sweep": ("hardware", "scheduled", {"sweep": True}),  # 1..200 Hz tracking, 5001 samples
}  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize("case", list(CASES))
def test_c_step_matches_the_python_controller(case: str, tmp_path: Path) -> None:
    gcc = require_optional("gcc", "MAGSEA_REQUIRE_CC")
    assumptions, text, options = CASES[case]
    ex, inputs = _simulated(assumptions, text, **options)
    py = ex.run(**inputs.as_kwargs())
    # the Python step is the simulator's controller
    np.testing.assert_allclose(py.current_a, inputs.current_a, rtol=1e-9, atol=1e-12)
    assert np.max(np.abs(py.current_a)) > 1.0

    # float: the compiled step over the same inputs
    c = replay(ex, inputs, tmp_path, compiler=gcc)
    assert c.shape == py.current_a.shape
    scale = np.maximum(np.abs(py.current_a), py.term_scale_a)
    assert np.all(np.abs(c - py.current_a) <= 1e-5 * scale)
    # fixed point, from the same inputs rounded to its Q formats
    fx = replay(ex, inputs, tmp_path, fixed_point=True, compiler=gcc)
    full_scale = float(np.max(np.abs(py.current_a)))
    assert np.max(np.abs(fx - py.current_a)) <= 1e-4 * full_scale


def test_json_round_trips_and_the_files_say_what_they_are(tmp_path: Path) -> None:
    ex = exported_for_design("okken2021-prototype-physics")
    paths = write_controller(ex, tmp_path, fmt="json")
    back = ExportedController.from_dict(json.loads(paths[0].read_text()))
    assert back.to_dict() == ex.to_dict()
    assert back.info["design"] == "okken2021-prototype-physics"
    files = c_sources(ex)
    h = files["magsea_controller.h"]
    assert "okken2021-prototype-physics" in h and "#define MAGSEA_DELAY_SAMPLES 1" in h
    assert "malloc" not in files["magsea_controller.c"]
    data = firmware_zip(ex)
    (tmp_path / "fw.zip").write_bytes(data)
    with zipfile.ZipFile(tmp_path / "fw.zip") as zf:
        assert sorted(zf.namelist()) == [
            "magsea_controller.c", "magsea_controller.h", "magsea_controller.json",
            "magsea_controller_fixed.c", "magsea_controller_fixed.h",
        ]  # fmt: skip


def test_cli_export_controller(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "fw"
    code = main([
        "export-controller", "--preset", "okken2021-prototype-physics",
        "--controller", "lqr:40", "--format", "c", "--fixed-point", "--out", str(out),
    ])  # fmt: skip
    assert code == 0
    printed = capsys.readouterr().out
    assert "magsea_controller.h" in printed and "magsea_controller_fixed.c" in printed
    assert sorted(p.name for p in out.iterdir()) == [
        "magsea_controller.c", "magsea_controller.h",
        "magsea_controller_fixed.c", "magsea_controller_fixed.h",
    ]  # fmt: skip
    code = main(["export-controller", "--preset", "okken2021-prototype", "--assumptions",
                 "thesis", "--format", "json", "--out", str(out)])  # fmt: skip
    assert code == 2
    assert "sample_rate_hz" in capsys.readouterr().err
    code = main([
        "export-controller", "--preset", "okken2021-prototype", "--assumptions", "thesis",
        "--sample-rate-hz", "5000", "--format", "json", "--out", str(out),
    ])  # fmt: skip
    assert code == 0
    data = json.loads((out / "magsea_controller.json").read_text())
    assert data["schedule"]["kind"] == "fraction" and data["sample_rate_hz"] == 5000.0
    code = main([
        "export-controller", "--estimator", "difference", "--encoder-counts", "16384",
        "--delay", "2", "--current-limit-a", "4", "--format", "json", "--out", str(out),
    ])  # fmt: skip
    assert code == 0
    data = json.loads((out / "magsea_controller.json").read_text())
    assert data["estimator"]["torque_rate"] == "difference" and data["delay_samples"] == 2
    assert data["estimator"]["alpha"] > 0 and data["limits"]["peak_current_a"] == 4.0
    assert not any("board measures" in n for n in data["info"]["notes"])
    assert main(["export-controller", "--preset", "nope", "--out", str(out)]) == 2


def test_fixed_point_saturates_instead_of_wrapping(tmp_path: Path) -> None:
    """A command beyond the Q11.20 range (2048 A) saturates there; a limit clamps first."""
    gcc = require_optional("gcc", "MAGSEA_REQUIRE_CC")
    n = 6
    ref = np.array([0.0, 500.0, 500.0, -500.0, -500.0, 0.0])  # N_FF 500 Nm ~ 5000 A
    inputs = SampledInputs(np.arange(n) * 1e-4, ref, np.zeros(n), np.zeros(n), np.zeros(n),
                           np.zeros(n, dtype=bool), 0.0, np.zeros(n))  # fmt: skip
    free = exported_for_design("okken2021-prototype", controller="lqr:30", assumptions="thesis",
                               sample_rate_hz=1e4)  # fmt: skip
    py = free.run(**inputs.as_kwargs()).current_a
    assert np.max(np.abs(py)) > 4000.0
    fx = replay(free, inputs, tmp_path / "free", fixed_point=True, compiler=gcc)
    top = (2**31 - 1) / 2**20
    np.testing.assert_allclose(fx, np.clip(py, -top - 1e-6, top), rtol=1e-5, atol=1e-4)
    limited = exported_for_design("okken2021-prototype", controller="lqr:30",
                                  assumptions="thesis", sample_rate_hz=1e4,
                                  options={"current_limit_a": 10.0})  # fmt: skip
    fx = replay(limited, inputs, tmp_path / "limited", fixed_point=True, compiler=gcc)
    c = replay(limited, inputs, tmp_path / "limited", compiler=gcc)
    assert fx.tolist() == pytest.approx([0.0, 10.0, 10.0, -10.0, -10.0, 0.0], abs=1e-6)
    assert c.tolist() == pytest.approx([0.0, 10.0, 10.0, -10.0, -10.0, 0.0], abs=1e-6)


def test_cli_refuses_bad_stiffness_and_out_by_name(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """lqr:1e308 overflowed the LQR (a traceback); --out naming a file was a traceback."""
    out = tmp_path / "fw"
    for k in ("1e308", "2e6", "1e-4"):
        assert main(["export-controller", "--controller", f"lqr:{k}", "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert f"'lqr:{k}'" in err and "0.001..1e6 Nm/rad" in err and "Traceback" not in err
        assert err.startswith("magsea: error: Input controller") and err.count("\n") == 1
    (tmp_path / "a_file").write_text("x")
    assert main(["export-controller", "--out", str(tmp_path / "a_file")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("magsea: error: Input --out must be a directory") and "a_file" in err


def test_cli_names_the_loop_rate_range_for_zero_and_nan(tmp_path: Path, capsys) -> None:
    # 0 and nan said 'a finite number larger than 0', which 1 Hz is and is refused too
    for rate in ("0", "nan", "-5", "1e12"):
        rc = main(["export-controller", "--sample-rate-hz", rate, "--out", str(tmp_path)])
        err = capsys.readouterr().err
        assert rc == 2 and "sample_rate_hz must be in 10..1e7 Hz" in err, err
        assert err.count("\n") == 1 and "Traceback" not in err
