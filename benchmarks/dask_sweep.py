"""Dask-engine benchmark: physics sweep throughput on 1 and 2 Dask workers against the
local engine, and an estimate for 10^6 physics designs on a 100-worker cluster.

A physics sweep costs one Magpylib pair-force curve per distinct magnet size, the moment
tables of each curve, and a vectorised evaluation per design. The named baseline is the
local engine as ``magsea sweep --force-model physics`` runs it: every curve and every
chunk in the calling process. The Dask engine (``magsea sweep --engine dask --workers N``)
computes the curves on the workers (up to 8 sizes a task), scatters them once and
evaluates the chunks there. Both run the same sweeps with the same chunks (4096
designs, the command line's and the API's). Two grids, given as ``magsea sweep`` axes:

- "few sizes": 8 magnet heights x N x free travel, fixed sizing (8 sizes, 2000
  designs); the per-design cost dominates;
- "a size per design": R2 x N x free travel with Eq 2 sizing (160 designs, each with
  its own magnets: 160 sizes); the per-size cost dominates.

Measured:

- compute, in this process: ``run_sweep`` on the local engine (best of three before
  and three after the clusters are up: their schedulers run in this process), and on a
  running cluster's executor (``DaskEngine``, a 1-worker and a 2-worker cluster up
  together; best of three, taking turns); the pair-force and moment-table caches
  cleared before each run (on the workers too); each cluster first runs a small
  warm-up sweep (imports, Magpylib's first call) of other sizes;
- the cluster's start-up (spawned worker processes importing magsea), apart;
- whole process: the ``magsea sweep ... --out`` command itself, start to end (the
  interpreter, imports, for Dask the cluster's start-up and stop, writing the CSV),
  best of three, taking turns; each engine's CSV is compared byte for byte with the
  local one's;
- the per-size cost (a curve; its moment tables: the first evaluation with a new curve
  less the second) and the per-design cost (evaluation with the tables made), timed in
  this process (``_curves_of`` and ``_evaluate_chunk``); the cost of a trivial task on
  the 2-worker cluster with the sweep's window in flight (latency) and with 200 in flight
  (what the client and scheduler hand out per second); the pickled size of a curve.

These feed the written estimate for 10^6 designs on 100 single-threaded workers. The
machine is shared: the load average is printed with the figures.

Run: ``.venv/bin/python benchmarks/dask_sweep.py``
"""

from __future__ import annotations

import contextlib
import filecmp
import math
import os
import pickle
import subprocess
import sys
import tempfile
import time
from typing import Any

from magsea.cli.element import _parse_axis
from magsea.compute.engines import DaskEngine, EngineConfig
from magsea.core import element, magnets
from magsea.core.presets import DEFAULT_PRESET, get_preset
from magsea.core.sweep import (
    CURVES_PER_TASK,
    SHARE_SIZES_MAX,
    SweepSpec,
    _curves_of,
    _evaluate_chunk,
    _in_order,
    _param_chunks,
    _size_reach,
    run_sweep,
)

FEW = "few sizes (8 sizes, 2000 designs)"
OWN = "a size per design (160 sizes)"
AXES = {
    FEW: ["magnet_height_m=0.006:0.013:8", "n_arms=2,3,4,5,6", "free_travel_rad=0.08:0.2:50"],
    OWN: ["outer_radius_m=0.05:0.09:20", "n_arms=3,4", "free_travel_rad=0.1:0.17:4"],
}
CHUNK = 4096  # the command line's and the API's chunk, on both engines
REPEATS = 3  # best of: the machine is shared
WIDE_WINDOW = 200  # trivial tasks in flight for the client's and scheduler's throughput


def spec_of(axes: list[str]) -> SweepSpec:
    """The sweep ``magsea sweep --force-model physics --axis ...`` runs."""
    grid = dict(_parse_axis(a, random=False) for a in axes)
    return SweepSpec(base=get_preset(DEFAULT_PRESET), grid=grid, force_model="physics")


GRIDS = {name: spec_of(axes) for name, axes in AXES.items()}
WARM_UP = spec_of(["magnet_height_m=0.0051,0.0052"])


def clear_caches() -> None:
    """Forget the pair forces and moment tables of earlier runs (in this process)."""
    magnets._box_pair_forces.cache_clear()
    element._moments_cached.cache_clear()


def costs(spec: SweepSpec) -> tuple[int, float, float, float, int]:
    """In this process: distinct sizes, seconds per size for the curves, seconds for the
    whole evaluation on the first pass (each new curve's moment tables made) and on a
    second pass (tables cached), and the pickled bytes of one curve."""
    clear_caches()
    reach = _size_reach(spec, _param_chunks(spec, CHUNK))
    t0 = time.perf_counter()
    curves = _curves_of(reach, progress=None, cancel=None, executor=None)
    curve_s = time.perf_counter() - t0
    size = len(pickle.dumps(next(iter(curves.values()))))  # as sent: not yet evaluated
    times = []
    for _ in range(2):
        t0 = time.perf_counter()
        for chunk in _param_chunks(spec, CHUNK):
            _evaluate_chunk(spec, chunk, curves)
        times.append(time.perf_counter() - t0)
    return len(reach), curve_s / len(reach), times[0], times[1], size


class Windowed:
    """An executor with another window (tasks in flight)."""

    def __init__(self, executor: Any, window: int) -> None:
        self._executor, self.window = executor, window

    def submit(self, fn: Any, /, *args: Any) -> Any:
        return self._executor.submit(fn, *args)


def task_cost(executor: Any, n: int) -> float:
    """Seconds per trivial task through the executor, its window in flight."""
    t0 = time.perf_counter()
    for _ in _in_order(executor, ((abs, (-1,)) for _ in range(n)), cancel=lambda: False):
        pass
    return (time.perf_counter() - t0) / n


def timed(run: Any) -> float:
    t0 = time.perf_counter()
    run()
    return time.perf_counter() - t0


def local_runs(best: dict[str, dict[str, float]]) -> None:
    """The local engine's compute seconds per grid into ``best`` (no cluster up: the
    embedded schedulers run in this process)."""
    for name, spec in GRIDS.items():
        for _ in range(REPEATS):
            clear_caches()
            t = timed(lambda spec=spec: run_sweep(spec, chunk_size=CHUNK))
            best[name]["local"] = min(best[name]["local"], t)


def compute() -> tuple[dict[str, dict[str, float]], dict[int, tuple[float, float, float]]]:
    """Compute seconds per grid and engine: the local engine's best of its repeats before
    and after the clusters are up, the clusters' best of theirs (taking turns), and per
    cluster its start-up and per-task seconds (the sweep's window, then 200 in flight)."""
    best = {name: {"local": math.inf} for name in GRIDS}
    local_runs(best)
    with contextlib.ExitStack() as stack:
        executors, clusters = {}, {}
        for n in (1, 2):
            t0 = time.perf_counter()
            engine = stack.enter_context(DaskEngine(EngineConfig("dask", workers=n)))
            executor = engine.executor()
            startup = time.perf_counter() - t0
            run_sweep(WARM_UP, executor=executor)
            latency = task_cost(executor, 200)
            throughput = task_cost(Windowed(executor, WIDE_WINDOW), 1000)
            executors[f"dask, {n} worker{'s' if n > 1 else ''}"] = executor
            clusters[n] = (startup, latency, throughput)
        for name, spec in GRIDS.items():
            best[name].update(dict.fromkeys(executors, math.inf))
            for _ in range(REPEATS):
                for label, ex in executors.items():
                    ex.client.run(clear_caches)  # on every worker: no curve reused
                    t = timed(lambda s=spec, ex=ex: run_sweep(s, executor=ex, chunk_size=CHUNK))
                    best[name][label] = min(best[name][label], t)
    local_runs(best)
    return best, clusters


ENGINE_ARGS = {
    "local": ["--engine", "local"],
    "dask --workers 1": ["--engine", "dask", "--workers", "1"],
    "dask --workers 2": ["--engine", "dask", "--workers", "2"],
}


def whole_process(tmp: str) -> dict[str, dict[str, tuple[float, bool]]]:
    """Seconds of the ``magsea sweep`` command per grid and engine (best of the repeats,
    the engines taking turns within each), and whether its CSV is the local engine's,
    byte for byte."""
    out: dict[str, dict[str, tuple[float, bool]]] = {}
    for g, (name, axes) in enumerate(AXES.items()):
        best = dict.fromkeys(ENGINE_ARGS, math.inf)
        for _ in range(REPEATS):
            for e, (label, engine) in enumerate(ENGINE_ARGS.items()):
                path = os.path.join(tmp, f"g{g}-e{e}.csv")
                cmd = [sys.executable, "-m", "magsea", "sweep", "--force-model", "physics",
                       *(f"--axis={a}" for a in axes), *engine, "--out", path]  # fmt: skip
                t = timed(lambda cmd=cmd: subprocess.run(cmd, check=True, capture_output=True))
                best[label] = min(best[label], t)
        local_csv = os.path.join(tmp, f"g{g}-e0.csv")
        out[name] = {
            label: (best[label], filecmp.cmp(os.path.join(tmp, f"g{g}-e{e}.csv"), local_csv,
                                             shallow=False))
            for e, label in enumerate(ENGINE_ARGS)
        }  # fmt: skip
    return out


def rounds(tasks: int, task_s: float, workers: int) -> float:
    """Seconds for ``tasks`` tasks of ``task_s`` each in whole rounds on ``workers``."""
    return math.ceil(tasks / workers) * task_s


def span(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.1f} min"


def main() -> None:
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} (start)")
    run_sweep(WARM_UP)
    measured = {name: costs(spec) for name, spec in GRIDS.items()}
    best, clusters = compute()
    print(f"compute measured; load average {os.getloadavg()[0]:.1f}")
    with tempfile.TemporaryDirectory() as tmp:
        whole = whole_process(tmp)
    print(f"whole process measured; load average {os.getloadavg()[0]:.1f}")

    print(f"\ncompute (in this process, a running cluster; chunks of {CHUNK} designs):")
    for name, spec in GRIDS.items():
        sizes, curve_s, first_s, second_s, _ = measured[name]
        print(
            f"{name}: {spec.size} designs, {sizes} sizes; in one process: curves "
            f"{curve_s * 1e3:.0f} ms per size, evaluation {first_s * 1e6 / spec.size:.0f} us "
            f"per design ({second_s * 1e6 / spec.size:.0f} us with the moment tables cached)"
        )
        ref = best[name]["local"]
        for label, t in best[name].items():
            print(f"  {label + (' (baseline)' if label == 'local' else ''):<17} {t:7.2f} s  "
                  f"{spec.size / t:8.1f} designs/s  x{ref / t:.2f} vs local")  # fmt: skip
    for n, (startup, latency, throughput) in clusters.items():
        print(f"cluster start-up, {n} worker(s): {startup:.1f} s (not counted above); a trivial "
              f"task {latency * 1e3:.1f} ms ({throughput * 1e3:.1f} ms with "
              f"{WIDE_WINDOW} in flight)")  # fmt: skip

    print("\nwhole process (magsea sweep --force-model physics --axis ... --out FILE):")
    for name, by_engine in whole.items():
        n = GRIDS[name].size
        ref = by_engine["local"][0]
        print(f"{name}:")
        for label, (t, same) in by_engine.items():
            print(f"  --engine {label:<17} {t:7.2f} s  {n / t:8.1f} designs/s  x{ref / t:.2f} vs "
                  f"local  CSV {'= local' if same else 'DIFFERS from local'}")  # fmt: skip
    print(f"machine load average {os.getloadavg()[0]:.1f} (end)")

    # per size: its curve, and its moment tables (the first evaluation of the grid with a
    # size per design less the second); per design: the evaluation with cached tables of
    # the grid with few sizes
    sizes2, curve_s, first2, second2, curve_bytes = measured[OWN]
    table_s = (first2 - second2) / sizes2
    per_design = measured[FEW][3] / GRIDS[FEW].size
    per_task = clusters[2][2]
    n, workers = 1_000_000, 100
    print(
        f"\nper magnet size: curve {curve_s * 1e3:.0f} ms, moment tables {table_s * 1e3:.1f} ms; "
        f"per design {per_design * 1e6:.0f} us; per task handed out {per_task * 1e3:.1f} ms "
        f"(2 workers, {WIDE_WINDOW} in flight); a curve pickles to {curve_bytes} bytes"
    )
    print(
        f"estimate for {n:.0e} physics designs on {workers} single-threaded workers: the curves "
        f"({CURVES_PER_TASK} sizes a task), then the chunks ({CHUNK} designs), each phase in "
        "whole rounds of tasks (work) or the tasks handed out one after another at the "
        "per-task cost above (hand-out), whichever is longer; each chunk makes the moment "
        "tables of every size it meets:"
    )
    for label, sizes in (("10^3 distinct sizes", 1_000), ("a size per design", n)):
        curve_tasks = math.ceil(sizes / CURVES_PER_TASK)
        chunks = math.ceil(n / CHUNK)
        chunk_s = CHUNK * per_design + min(CHUNK, sizes) * table_s
        serial = sizes * curve_s + chunks * chunk_s
        work = [rounds(curve_tasks, CURVES_PER_TASK * curve_s, workers),
                rounds(chunks, chunk_s, workers)]  # fmt: skip
        hand_out = [curve_tasks * per_task, chunks * per_task]
        total = sum(max(w, h) for w, h in zip(work, hand_out, strict=True))
        print(f"  {label}: one process {serial / 3600:.2f} h; {workers} workers: curves "
              f"({curve_tasks} tasks) work {span(work[0])}, hand-out {span(hand_out[0])}; "
              f"chunks ({chunks}) work {span(work[1])}, hand-out {span(hand_out[1])}: about "
              f"{span(total)} (the work alone {span(sum(work))})")  # fmt: skip
        if sizes > SHARE_SIZES_MAX:
            print(f"    more than {SHARE_SIZES_MAX} sizes: the client gathers "
                  f"{sizes * curve_bytes / 1e9:.1f} GB of curves and sends each chunk its "
                  "own (not counted)")  # fmt: skip


if __name__ == "__main__":
    main()
