"""Accuracy of the exported controller: Python step, C float step, C fixed-point step.

For each case a 0 -> 5 Nm step (20 ms) and a torque-tracking sweep (5 Nm offset, 3 Nm
amplitude, 1 -> 200 Hz in 0.5 s, recorded at every step) are simulated (the hardware
loop, or the ideal-plant loop for the thesis case); the controller's inputs at each of
its samples are replayed through the Python step
(:class:`magsea.core.controller_step.ControllerStep`) and through the generated C,
compiled with the system gcc (``-Wall -Wextra -Werror -std=c99 -pedantic -O2``). The
baseline of each comparison is named in its column:

- ``py/sim``: the Python step against the simulator's applied currents (max relative);
- ``float |d|``, ``float rel``, ``float /scale``: the C float step against the Python
  step: the largest absolute difference in A, the largest plain relative difference
  (large only where the command is near zero and the law's terms cancel) and the
  largest difference relative to the larger of |u| and the sum of the terms'
  magnitudes (the test's criterion, bound 1e-5) with its margin ``bound / figure``;
- ``fixed |d|``, ``fixed /FS``: the fixed-point step against the Python step, in A and
  relative to the run's largest command (the test's bound 1e-4).

Run: ``PYTHONPATH=backend .venv/bin/python benchmarks/firmware_accuracy.py``
"""

from __future__ import annotations

import tempfile

import numpy as np

from magsea.core.assumptions import assumption_set
from magsea.core.controller_step import (
    ExportedController,
    SampledInputs,
    export_controller,
    sampled_inputs,
)
from magsea.core.simulate import parse_scenario, simulate
from magsea.export.firmware_replay import replay

CASES = [
    ("hardware scheduled (dlqr, delay 1)", "hardware", "scheduled", {}),
    ("hardware lqr:40", "hardware", "lqr:40", {}),
    ("hardware scheduled, difference, 2^14 enc.", "hardware", "scheduled",
     {"torque_rate_estimator": "difference", "encoder_counts_per_rev": 2**14}),
    ("hardware scheduled, difference, no enc.", "hardware", "scheduled",
     {"torque_rate_estimator": "difference"}),
    ("hardware lqr:40, difference, delay 2", "hardware", "lqr:40",
     {"torque_rate_estimator": "difference", "encoder_counts_per_rev": 2**16,
      "delay_samples": 2}),
    ("thesis scheduled (fraction fit), 5 kHz", "thesis", "scheduled", {"sample_rate_hz": 5e3}),
]  # fmt: skip


SCENARIOS = {
    "step": parse_scenario("step:0:5"),
    "sweep": parse_scenario("tracking:5", amplitude_nm=3.0, f0_hz=1.0, f1_hz=200.0,
                            duration_s=0.5),
}  # fmt: skip
HEAD = ("case", "samples", "py/sim", "float |d| A", "float rel", "float /scale", "margin",
        "fixed |d| A", "fixed /FS", "margin")  # fmt: skip


def _report(name: str, ex: ExportedController, inputs: SampledInputs, tmp: str) -> None:
    py = ex.run(**inputs.as_kwargs())
    sim = float(np.max(np.abs(py.current_a - inputs.current_a)
                       / np.maximum(np.abs(inputs.current_a), 1e-300)))  # fmt: skip
    c = replay(ex, inputs, tmp)
    fx = replay(ex, inputs, tmp, fixed_point=True)
    d = np.abs(c - py.current_a)
    rel = float(np.max(d / np.maximum(np.abs(py.current_a), 1e-300)))
    scaled = float(np.max(d / np.maximum(np.abs(py.current_a), py.term_scale_a)))
    dfx = float(np.max(np.abs(fx - py.current_a)))
    fs = dfx / float(np.max(np.abs(py.current_a)))
    row = (inputs.time_s.size, f"{sim:.1e}", f"{np.max(d):.1e}", f"{rel:.1e}",
           f"{scaled:.1e}", f"{1e-5 / scaled:.0f}x", f"{dfx:.1e}", f"{fs:.1e}",
           f"{1e-4 / fs:.0f}x")  # fmt: skip
    print(f"{name:<48}  " + "  ".join(f"{v!s:>12}" for v in row))


def main() -> None:
    print("  ".join(f"{h:>12}" if i else f"{h:<48}" for i, h in enumerate(HEAD)))
    with tempfile.TemporaryDirectory() as tmp:
        for name, assumptions, text, options in CASES:
            aset = assumption_set(assumptions)
            spring = aset.spring()
            plant = aset.plant("nonlinear", spring)
            ctl = aset.controller(text, spring=spring, **options)
            ex = export_controller(ctl, plant.params, spring, drivetrain=plant.drivetrain,
                                   stop=plant.stop)  # fmt: skip
            for label, sc in SCENARIOS.items():
                res = simulate(plant, ctl, sc, warn=False, record_rate_hz=1e9)
                _report(f"{name}, {label}", ex, sampled_inputs(res, plant, ctl), tmp)


if __name__ == "__main__":
    main()
