"""Datasheet benchmark: what a sheet costs, against the simulations it has to run anyway.

Prints, for the physics preset under the hardware assumptions (median of ``--runs``):

- the wall time of :func:`magsea.export.datasheet.datasheet_data` (first call, and the
  median of the next ones, when the spring and the simulator's tables are cached), and the named
  baseline: the two :func:`magsea.core.simulate.simulate` calls of the same step and
  tracking sweep alone (what any datasheet with simulated results must compute); their
  ratio is the sheet's overhead (element evaluation, demagnetisation check, gain
  schedule, BOM);
- the discrete gain table at the 12 rows the sheet shows against the full 271-point
  table (one DARE per point), the cut the sheet makes;
- :func:`render_html` (plotly.js inlined) with the file size, and the PDF print by headless
  Chromium when it is installed.

Run: ``PYTHONPATH=backend .venv/bin/python benchmarks/datasheet.py``
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

PRESET = "okken2021-prototype-physics"


def _median(fn: Callable[[], Any], runs: int) -> tuple[float, Any]:
    times, out = [], None
    for _ in range(runs):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()

    from magsea.core.assumptions import assumption_set
    from magsea.core.control import gain_schedule
    from magsea.core.presets import get_preset
    from magsea.core.simulate import Scenario, simulate
    from magsea.export.datasheet import (
        DatasheetOptions,
        chromium_path,
        datasheet_data,
        print_pdf,
        render_html,
    )

    design = get_preset(PRESET)
    opts = DatasheetOptions()
    t0 = time.perf_counter()  # cold: the spring, the simulator's gain tables (then cached)
    datasheet_data(design, name=PRESET, preset=PRESET)
    cold_s = time.perf_counter() - t0
    sheet_s, data = _median(lambda: datasheet_data(design, name=PRESET, preset=PRESET), args.runs)

    aset = assumption_set("hardware", design=design, design_name=PRESET)
    spring = aset.spring()
    plant = aset.plant("nonlinear", spring)
    ctrl = aset.controller("scheduled", spring=spring)
    step = Scenario(**{k: data["simulations"]["step"]["scenario"][k]
                       for k in ("kind", "tau0_nm", "tau1_nm", "duration_s")})  # fmt: skip
    sc = data["simulations"]["tracking"]["scenario"]
    tracking = Scenario("tracking", offset_nm=sc["offset_nm"], amplitude_nm=sc["amplitude_nm"],
                        f0_hz=opts.tracking_f0_hz, f1_hz=opts.tracking_f1_hz,
                        duration_s=opts.tracking_duration_s)  # fmt: skip

    def sims() -> None:
        simulate(plant, ctrl, step, warn=False)
        simulate(plant, ctrl, tracking, warn=False)

    base_s, _ = _median(sims, args.runs)
    lo, hi = aset.schedule_range_nm_per_rad()
    sched = gain_schedule(lo, hi, params=aset.params)
    k = sched.stiffness_nm_per_rad
    rows = k[[round(i * (len(k) - 1) / 11) for i in range(12)]]
    # the tables are cached by their stiffness values: a relative 1e-9 shift per call is a
    # new table (cold), numerically the same
    shift = iter(range(1, 1000))

    def table(ks: Any) -> Any:
        return aset.discrete_schedule(ks * (1 + 1e-9 * next(shift)), sched.q1, sched.q2, sched.r)

    few_s, _ = _median(lambda: table(rows), args.runs)
    full_s, _ = _median(lambda: table(k), 1)
    html_s, text = _median(lambda: render_html(data), args.runs)

    print(f"datasheet of {PRESET}, hardware assumptions (median of {args.runs})")
    print(f"  datasheet_data, first call         {cold_s:7.2f} s   (the spring and the "
          "simulator's gain tables, then cached)")  # fmt: skip
    print(f"  datasheet_data                     {sheet_s:7.2f} s")
    print(f"  baseline: the two simulations      {base_s:7.2f} s   (step 0 -> "
          f"{step.tau1_nm:g} Nm, sweep {opts.tracking_f0_hz:g}..{opts.tracking_f1_hz:g} Hz in "
          f"{opts.tracking_duration_s:g} s)")  # fmt: skip
    print(f"  ratio sheet / baseline             {sheet_s / base_s:7.2f}")
    print(f"  discrete table, 12 shown rows      {few_s:7.3f} s")
    print(f"  discrete table, all {len(k)} rows     {full_s:7.3f} s   (ratio {full_s / few_s:.1f})")
    print(f"  render_html                        {html_s:7.2f} s   ({len(text) / 1e6:.1f} MB)")
    if chromium_path() is None:
        print("  PDF: headless Chromium not installed, not measured")
        return
    with tempfile.TemporaryDirectory() as tmp:
        html_path = Path(tmp) / "sheet.html"
        html_path.write_text(text, encoding="utf-8")
        pdf_s, pdf = _median(lambda: print_pdf(html_path, Path(tmp) / "sheet.pdf"), 1)
        print(f"  print_pdf (headless Chromium)      {pdf_s:7.2f} s   "
              f"({pdf.stat().st_size / 1e6:.2f} MB)")  # fmt: skip


if __name__ == "__main__":
    main()
