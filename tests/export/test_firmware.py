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
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from tests.conftest import require_optional

from magsea.cli import main
from magsea.core.assumptions import assumption_set
from magsea.core.controller_step import ExportedController, export_controller, sampled_inputs
from magsea.core.simulate import parse_scenario, simulate
from magsea.export.firmware import (
    c_sources,
    exported_for_design,
    firmware_zip,
    fixed_sources,
    write_controller,
)
from magsea.export.firmware_fixed import FIXED_FORMATS, fixed_layout

FLOAT_DRIVER = r"""
#include <stdio.h>
#include <stdlib.h>
#include "magsea_controller.h"
/* first line: holding current; then reference,torque,deflection,rate,hot per sample */
int main(int argc, char **argv)
{
    char line[512];
    magsea_controller ctl;
    FILE *in = argc == 2 ? fopen(argv[1], "r") : NULL;
    if (in == NULL || fgets(line, sizeof line, in) == NULL) {
        return 2;
    }
    magsea_controller_reset(&ctl, (float)strtod(line, NULL));
    while (fgets(line, sizeof line, in) != NULL) {
        magsea_measurement m;
        char *p = line;
        m.reference_nm = (float)strtod(p, &p);
        m.torque_nm = (float)strtod(p + 1, &p);
        m.deflection_rad = (float)strtod(p + 1, &p);
        m.torque_rate_nm_per_s = (float)strtod(p + 1, &p);
        m.thermal_limited = (int)strtol(p + 1, &p, 10);
        printf("%.9g\n", (double)magsea_controller_step(&ctl, &m));
    }
    fclose(in);
    return 0;
}
"""

FIXED_DRIVER = r"""
#include <stdio.h>
#include <stdlib.h>
#include "magsea_controller_fixed.h"
int main(int argc, char **argv)
{
    char line[512];
    magsea_fx_controller ctl;
    FILE *in = argc == 2 ? fopen(argv[1], "r") : NULL;
    if (in == NULL || fgets(line, sizeof line, in) == NULL) {
        return 2;
    }
    magsea_fx_controller_reset(&ctl, (int32_t)strtol(line, NULL, 10));
    while (fgets(line, sizeof line, in) != NULL) {
        magsea_fx_measurement m;
        char *p = line;
        m.reference_q20 = (int32_t)strtol(p, &p, 10);
        m.torque_q20 = (int32_t)strtol(p + 1, &p, 10);
        m.deflection_counts = (int32_t)strtol(p + 1, &p, 10);
        m.torque_rate_q12 = (int32_t)strtol(p + 1, &p, 10);
        m.thermal_limited = (int)strtol(p + 1, &p, 10);
        printf("%ld\n", (long)magsea_fx_controller_step(&ctl, &m));
    }
    fclose(in);
    return 0;
}
"""

CFLAGS = ["-Wall", "-Wextra", "-Werror", "-std=c99", "-pedantic", "-O2"]


def _build(gcc: str, tmp: Path, files: dict[str, str], driver: str, source: str) -> Path:
    for name, text in files.items():
        (tmp / name).write_text(text)
    (tmp / "driver.c").write_text(driver)
    exe = tmp / "driver"
    out = subprocess.run(
        [gcc, *CFLAGS, "-I", str(tmp), "-o", str(exe), str(tmp / "driver.c"), str(tmp / source)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    return exe


def _run(exe: Path, path: Path, lines: list[str]) -> np.ndarray:
    path.write_text("\n".join(lines) + "\n")
    out = subprocess.run([str(exe), str(path)], capture_output=True, text=True, check=True)
    return np.array(out.stdout.split(), dtype=float)


def _simulated(assumptions: str, text: str, **options: object):
    aset = assumption_set(assumptions)
    spring = aset.spring()
    plant = aset.plant("nonlinear", spring)
    ctl = aset.controller(text, spring=spring, **options)
    res = simulate(plant, ctl, parse_scenario("step:0:5"), warn=False)
    ex = export_controller(ctl, plant.params, spring, drivetrain=plant.drivetrain, stop=plant.stop)
    return ex, sampled_inputs(res, plant, ctl)


CASES = {
    "scheduled": ("hardware", "scheduled", {}),  # dlqr table, one sample of delay
    "lqr": ("hardware", "lqr:40", {}),
    "difference": ("hardware", "scheduled", {"torque_rate_estimator": "difference",
                                             "encoder_counts_per_rev": 2**14}),
    "fraction": ("thesis", "scheduled", {"sample_rate_hz": 5000.0}),  # the fit, no delay
}  # fmt: skip


@pytest.mark.parametrize("case", list(CASES))
def test_c_step_matches_the_python_controller(case: str, tmp_path: Path) -> None:
    gcc = require_optional("gcc", "MAGSEA_REQUIRE_CC")
    assumptions, text, options = CASES[case]
    ex, inputs = _simulated(assumptions, text, **options)
    py = ex.run(**inputs.as_kwargs())
    # the Python step is the simulator's controller
    np.testing.assert_allclose(py.current_a, inputs.current_a, rtol=1e-9, atol=1e-12)
    assert np.max(np.abs(py.current_a)) > 1.0

    # float
    exe = _build(gcc, tmp_path, c_sources(ex), FLOAT_DRIVER, "magsea_controller.c")
    keys = ("reference_nm", "torque_nm", "deflection_rad", "torque_rate_nm_per_s")
    rows = [repr(float(inputs.holding_current_a))]
    for i in range(inputs.time_s.size):
        vals = [repr(float(getattr(inputs, k)[i])) for k in keys]
        rows.append(",".join([*vals, str(int(inputs.thermal_limited[i]))]))
    c = _run(exe, tmp_path / "in.csv", rows)
    assert c.shape == py.current_a.shape
    scale = np.maximum(np.abs(py.current_a), py.term_scale_a)
    assert np.all(np.abs(c - py.current_a) <= 1e-5 * scale)

    # fixed point, from the same inputs in its Q formats
    lay = fixed_layout(ex)
    fm = FIXED_FORMATS
    exe = _build(gcc, tmp_path, fixed_sources(ex), FIXED_DRIVER, "magsea_controller_fixed.c")
    rows = [str(round(inputs.holding_current_a * 2 ** fm["current"]))]
    for i in range(inputs.time_s.size):
        rows.append(",".join(str(v) for v in (
            round(inputs.reference_nm[i] * 2 ** fm["torque"]),
            round(inputs.torque_nm[i] * 2 ** fm["torque"]),
            round(inputs.deflection_rad[i] / lay.lsb_rad),
            round(inputs.torque_rate_nm_per_s[i] * 2 ** fm["rate"]),
            int(inputs.thermal_limited[i]),
        )))  # fmt: skip
    fx = _run(exe, tmp_path / "in_fixed.csv", rows) / 2 ** fm["current"]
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
    assert main(["export-controller", "--preset", "nope", "--out", str(out)]) == 2
