"""Replay recorded controller inputs through the generated C on the host.

:func:`replay` writes the C sources of an exported controller and a small driver
program into a directory, compiles them with the system C compiler
(``-Wall -Wextra -Werror -std=c99 -pedantic``), feeds it the inputs a simulation's
controller read at each sample (:func:`magsea.core.controller_step.sampled_inputs`) and
returns the currents the C step applied, in A. The float build reads the inputs as
decimal numbers; the fixed-point build reads them converted to its Q formats
(rounded to nearest) and its output is converted back. The tests and
``benchmarks/firmware_accuracy.py`` compare these with the Python controller.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from magsea.core.controller_step import ExportedController, SampledInputs
from magsea.export.firmware import c_sources, fixed_sources
from magsea.export.firmware_fixed import FIXED_FORMATS, fixed_layout

__all__ = ["CFLAGS", "FIXED_DRIVER", "FLOAT_DRIVER", "replay"]

#: Warnings as errors, strict C99.
CFLAGS = ("-Wall", "-Wextra", "-Werror", "-std=c99", "-pedantic", "-O2")

FLOAT_DRIVER = r"""/* Replays measurements through magsea_controller_step: the first line is
 * the holding current, then reference,torque,deflection,rate,thermal_limited per
 * sample; prints the current applied at each sample. */
#include <stdio.h>
#include <stdlib.h>
#include "magsea_controller.h"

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

FIXED_DRIVER = r"""/* The same for the fixed-point step: integers in its Q formats, counts. */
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


def _float_rows(inputs: SampledInputs) -> list[str]:
    rows = [repr(float(inputs.holding_current_a))]
    for i in range(inputs.time_s.size):
        vals = (inputs.reference_nm[i], inputs.torque_nm[i], inputs.deflection_rad[i],
                inputs.torque_rate_nm_per_s[i])  # fmt: skip
        rows.append(
            ",".join([*(repr(float(v)) for v in vals), str(int(inputs.thermal_limited[i]))])
        )
    return rows


def _fixed_rows(ex: ExportedController, inputs: SampledInputs) -> list[str]:
    fm = FIXED_FORMATS
    lsb = fixed_layout(ex).lsb_rad
    rows = [str(round(inputs.holding_current_a * 2 ** fm["current"]))]
    for i in range(inputs.time_s.size):
        vals = (
            round(inputs.reference_nm[i] * 2 ** fm["torque"]),
            round(inputs.torque_nm[i] * 2 ** fm["torque"]),
            round(inputs.deflection_rad[i] / lsb),
            round(inputs.torque_rate_nm_per_s[i] * 2 ** fm["rate"]),
            int(inputs.thermal_limited[i]),
        )
        rows.append(",".join(str(v) for v in vals))
    return rows


def replay(
    ex: ExportedController,
    inputs: SampledInputs,
    work_dir: str | Path,
    *,
    fixed_point: bool = False,
    compiler: str = "gcc",
) -> NDArray[np.float64]:
    """Compile the C step of ``ex`` with a driver and run it over ``inputs``.

    Returns
    -------
    ndarray, shape (n,)
        The current the C step applied at each sample, in A.
    """
    work = Path(work_dir)
    work.mkdir(parents=True, exist_ok=True)
    files = fixed_sources(ex) if fixed_point else c_sources(ex)
    for name, text in files.items():
        (work / name).write_text(text)
    stem = "replay_fixed" if fixed_point else "replay"
    (work / f"{stem}.c").write_text(FIXED_DRIVER if fixed_point else FLOAT_DRIVER)
    source = next(n for n in files if n.endswith(".c"))
    exe = work / stem
    built = subprocess.run(
        [compiler, *CFLAGS, "-I", str(work), "-o", str(exe), str(work / f"{stem}.c"),
         str(work / source)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    if built.returncode != 0:
        raise RuntimeError(f"{compiler} failed on the generated C:\n{built.stderr}")
    rows = _fixed_rows(ex, inputs) if fixed_point else _float_rows(inputs)
    data = work / f"{stem}.csv"
    data.write_text("\n".join(rows) + "\n")
    out = subprocess.run([str(exe), str(data)], capture_output=True, text=True, check=True)
    values = np.array(out.stdout.split(), dtype=float)
    return values / 2 ** FIXED_FORMATS["current"] if fixed_point else values
