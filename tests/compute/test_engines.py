"""The Dask engine: a real LocalCluster of two worker processes gives the local engine's
rows, computes each physics curve once and scatters it, survives a worker killed mid-sweep
without losing or duplicating a row, and cancels; the engine options are validated."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import pytest
from tests.conftest import require_optional

from magsea.compute.engines import EngineConfig, engine_config
from magsea.core.presets import get_preset
from magsea.core.sweep import SweepSpec, _evaluate_chunk, _physics_curves, iter_values, run_sweep
from magsea.errors import InputError, JobCancelled

BASE = get_preset("okken2021-prototype-physics")
SCALED = SweepSpec(
    base=BASE, grid={"n_arms": [2, 3, 4], "free_travel_rad": iter_values(0.05, 0.3, 30)}
)
PHYSICS = SweepSpec(
    base=BASE, force_model="physics",
    grid={"magnet_height_m": [0.008, 0.010, 0.012], "n_arms": [2, 3, 4],
          "free_travel_rad": iter_values(0.12, 0.18, 4)},
)  # fmt: skip


def _same_rows(a: list[dict[str, Any]], b: list[dict[str, Any]]) -> bool:
    # NaN != NaN: compare the JSON texts (NaN spelled alike on both sides)
    return json.dumps(a) == json.dumps(b)


# -- options (no cluster) ---------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"engine": "spark"}, "engine"),
        ({"engine": "dask", "workers": 0}, "workers"),
        ({"engine": "dask", "workers": 10_000}, "workers"),
        ({"engine": "local", "workers": 2}, "workers"),
        ({"engine": "dask", "scheduler": "http://x"}, "scheduler"),
        ({"engine": "dask", "scheduler": "tcp://x:8786", "workers": 2}, "workers"),
        ({"engine": "dask", "retries": -1}, "retries"),
    ],
)
def test_engine_options_are_checked_naming_the_field(kwargs, field):
    with pytest.raises(InputError) as exc:
        EngineConfig(**kwargs)
    assert exc.value.field == field


def test_a_scheduler_implies_dask_and_the_environment_names_one():
    env = {"MAGSEA_DASK_SCHEDULER": "tcp://10.1.2.3:8786"}
    assert engine_config(scheduler="tcp://h:8786", environ={}).engine == "dask"
    assert engine_config("dask", environ=env).describe() == {
        "engine": "dask", "cluster": "external", "workers": None,
        "scheduler": "tcp://10.1.2.3:8786",
    }  # fmt: skip
    # explicit workers mean the embedded cluster, whatever the environment says
    assert engine_config("dask", workers=2, environ=env).embedded
    assert engine_config(None, environ=env).engine == "local"


# -- a real cluster ---------------------------------------------------------------------------
class Recording:
    """Passes through to an executor, recording what is submitted and shared."""

    def __init__(self, inner: Any, wrap: Any = None) -> None:
        self.inner, self.wrap = inner, wrap
        self.submitted: list[tuple[Any, tuple[Any, ...]]] = []
        self.shared: list[Any] = []

    @property
    def window(self) -> int:
        return self.inner.window

    def share(self, value: Any) -> Any:
        handle = self.inner.share(value)
        self.shared.append((value, handle))
        return handle

    def share_many(self, values: Any) -> Any:
        handles = self.inner.share_many(values)
        self.shared.extend(zip(values, handles, strict=True))
        return handles

    def submit(self, fn: Any, /, *args: Any) -> Any:
        self.submitted.append((fn, args))
        if self.wrap is not None:
            return self.inner.submit(self.wrap, fn, *args)
        return self.inner.submit(fn, *args)


def _kill_once(marker: str, first: int, fn: Any, *args: Any) -> Any:
    """Run ``fn(*args)``; the first chunk from design ``first`` on kills its worker once."""
    if fn is _evaluate_chunk and args[1][0][0] >= first:
        try:
            os.close(os.open(marker, os.O_CREAT | os.O_EXCL))
        except FileExistsError:
            pass
        else:
            os.kill(os.getpid(), signal.SIGKILL)
    return fn(*args)


@pytest.fixture(scope="module")
def dask_engine():
    require_optional("dask distributed", "MAGSEA_REQUIRE_DASK", module="distributed")
    import cloudpickle

    from magsea.compute.engines import DaskEngine

    # the workers cannot import this test module: its helpers travel by value
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    with DaskEngine(EngineConfig("dask", workers=2, allowed_failures=3)) as engine:
        yield engine
    cloudpickle.unregister_pickle_by_value(sys.modules[__name__])


@pytest.mark.slow
@pytest.mark.xdist_group("dask")
def test_two_workers_give_the_local_rows_scaled_and_physics(dask_engine):
    executor = dask_engine.executor()
    assert len(executor.client.nthreads()) == 2
    assert dask_engine.describe()["workers"] == 2
    assert _same_rows(run_sweep(SCALED, executor=executor, chunk_size=16).rows,
                      run_sweep(SCALED).rows)  # fmt: skip
    recording = Recording(executor)
    seen: list[float] = []
    rows = run_sweep(PHYSICS, executor=recording, chunk_size=5, progress=seen.append).rows
    assert _same_rows(rows, run_sweep(PHYSICS).rows)
    # each magnet size computed once, on the workers; the curves scattered once and every
    # chunk handed the scattered future, not a copy of the curves
    sizes = [k for fn, args in recording.submitted if fn is _physics_curves for k, _ in args[0]]
    chunks = [args for fn, args in recording.submitted if fn is _evaluate_chunk]
    assert len(sizes) == len(set(sizes)) == 3
    assert len(chunks) == math.ceil(PHYSICS.size / 5)
    [(curves, handle)] = recording.shared
    assert set(curves) == set(sizes) and type(handle).__name__ == "Future"
    assert all(args[2] is handle for args in chunks)
    assert seen[:3] == pytest.approx([0.3, 0.6, 0.9]) and seen[-1] == 1.0
    assert seen == sorted(seen)


@pytest.mark.slow
@pytest.mark.xdist_group("dask")
def test_embedded_workers_keep_glibc_s_dynamic_mmap_threshold(dask_engine):
    # the nanny's default MALLOC_TRIM_THRESHOLD_ made every large numpy temporary an
    # mmap/munmap pair: a Magpylib curve took 2-3 times as long on a worker as here
    client = dask_engine.executor().client
    ours = os.environ.get("MALLOC_TRIM_THRESHOLD_")
    assert set(client.run(os.environ.get, "MALLOC_TRIM_THRESHOLD_").values()) == {ours}
    # the other settings of the nanny stay: one BLAS/OpenMP thread a single-threaded worker
    assert set(client.run(os.environ.get, "OMP_NUM_THREADS").values()) == {"1"}


@pytest.mark.slow
@pytest.mark.xdist_group("dask")
def test_a_worker_killed_mid_sweep_loses_and_duplicates_no_row(dask_engine, tmp_path: Path):
    executor = dask_engine.executor()
    marker = tmp_path / "killed"
    killer = Recording(executor, wrap=lambda fn, *a: _kill_once(str(marker), 18, fn, *a))
    rows = run_sweep(PHYSICS, executor=killer, chunk_size=3).rows
    assert marker.exists()  # a worker did die
    assert [r["index"] for r in rows] == list(range(PHYSICS.size))
    assert _same_rows(rows, run_sweep(PHYSICS).rows)
    # the nanny restarts the killed worker: the cluster is whole again for the next tests
    deadline = time.monotonic() + 15
    while len(executor.client.nthreads()) < 2 and time.monotonic() < deadline:
        time.sleep(0.1)
    assert len(executor.client.nthreads()) == 2


@pytest.mark.slow
@pytest.mark.xdist_group("dask")
def test_an_optimisation_on_two_workers_finds_the_local_front(dask_engine):
    from magsea.core.optimize import Objective, OptimizeSpec, _evaluate_rows, optimize

    spec = OptimizeSpec(
        base=BASE, budget=60, population=20, seed=3, check_3d=0,
        objectives=(Objective.parse("min:element_mass_kg"), Objective.parse("max:torque_range_nm")),
    )  # fmt: skip
    here = optimize(spec).to_dict()
    recording = Recording(dask_engine.executor())
    there = optimize(spec, executor=recording, chunk_size=5).to_dict()
    for key in ("front", "closest", "best", "history"):  # the same search, design by design
        assert json.dumps(there[key]) == json.dumps(here[key]), key
    assert there["front"] or there["closest"]
    assert there["evaluations"] == here["evaluations"] == 60
    # the curves: computed on the workers, once per size, each scattered once; the chunks
    # carry the scattered futures
    sizes = [k for fn, args in recording.submitted if fn is _physics_curves for k, _ in args[0]]
    assert len(sizes) == len(set(sizes)) == there["curves_computed"] == here["curves_computed"]
    assert [type(h).__name__ for _, h in recording.shared] == ["Future"] * len(sizes)
    chunks = [args for fn, args in recording.submitted if fn is _evaluate_rows]
    assert len(chunks) >= 60 // 5
    handles = {id(h) for _, h in recording.shared}
    assert all(id(v) in handles for args in chunks for v in (args[2] or {}).values())


def _slow_chunk(marks: str, fn: Any, *args: Any) -> Any:
    time.sleep(0.3)
    rows = fn(*args)
    Path(marks, f"{args[1][0][0]}").touch()  # this chunk ran to the end
    return rows


@pytest.mark.slow
@pytest.mark.xdist_group("dask")
def test_cancel_stops_the_sweep_and_its_tasks(dask_engine, tmp_path: Path):
    executor = dask_engine.executor()
    slow = Recording(executor, wrap=lambda fn, *a: _slow_chunk(str(tmp_path), fn, *a))
    stop = threading.Event()
    handed: list[float] = []

    def progress(fraction: float) -> None:
        handed.append(fraction)
        if fraction > 0.1:
            stop.set()

    with pytest.raises(JobCancelled):
        run_sweep(SCALED, executor=slow, chunk_size=2, progress=progress, cancel=stop)
    chunks = math.ceil(SCALED.size / 2)
    # bounded window: the chunks ever submitted are those handed over plus one window
    assert len(slow.submitted) <= len(handed) + executor.window < chunks
    client = executor.client
    deadline = time.monotonic() + 15
    while any(client.processing().values()):
        assert time.monotonic() < deadline, client.processing()
        time.sleep(0.05)
    # the cancelled chunks never ran: only those in flight at the cancel finished
    assert len(list(tmp_path.iterdir())) <= len(handed) + executor.window < chunks


@pytest.mark.slow
@pytest.mark.parametrize("model", ["physics", "scaled"])
def test_cli_dask_engine_writes_the_local_csv(tmp_path: Path, model: str):
    require_optional("dask distributed", "MAGSEA_REQUIRE_DASK", module="distributed")
    args = ["sweep", "--axis", "n_arms=2,3,4", "--axis", "free_travel_deg=3:15:10",
            "--force-model", model, "--axis", "magnet_height_mm=8,12"]  # fmt: skip
    run = [sys.executable, "-c", "from magsea.cli import main; raise SystemExit(main())"]
    local = subprocess.run([*run, *args], capture_output=True, text=True, timeout=60)
    out = tmp_path / "d.csv"
    dask = subprocess.run(
        [*run, *args, "--engine", "dask", "--workers", "2", "--out", str(out)],
        capture_output=True, text=True, timeout=90,
    )  # fmt: skip
    assert local.returncode == 0 and dask.returncode == 0, dask.stderr
    assert out.read_text() == local.stdout
    assert local.stdout.count("\n") == 1 + 60
    assert "wrote 60 designs" in dask.stderr and not (tmp_path / "d.csv.part").exists()
