"""Where sweeps and optimisations run: this machine's processes, or a Dask cluster.

Two engines:

- ``local`` (default): the core's own choice, the calling thread for small work and a
  pool of local processes for large scaled sweeps (:func:`magsea.core.sweep.run_sweep`).
- ``dask`` (extra ``magsea[dask]``): a Dask distributed cluster, either embedded (a
  ``LocalCluster`` of ``workers`` single-threaded worker processes started and stopped
  here) or an existing one reached at ``scheduler`` (``tcp://host:8786``; the
  ``MAGSEA_DASK_SCHEDULER`` environment variable).

On Dask the chunks go through ``Client.get_executor()`` (``concurrent.futures`` futures,
so the core's progress, bounded window and cancellation work unchanged), the physics
force curves are computed on the workers (each size once, up to 8 a task) and scattered
to every worker once (:meth:`DaskExecutor.share`), and a chunk whose worker dies is run
again elsewhere by the scheduler (``allowed_failures`` deaths per chunk on the embedded cluster;
an external scheduler has its own ``distributed.scheduler.allowed-failures``).
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import logging
import math
import os
import re
import threading
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Literal

from magsea.core.sweep import Executor
from magsea.errors import InputError, MagseaError, input_error

log = logging.getLogger("magsea.compute")

Engine = Literal["local", "dask"]
ENGINES: tuple[Engine, ...] = ("local", "dask")
#: The environment variable naming an existing scheduler.
SCHEDULER_ENV = "MAGSEA_DASK_SCHEDULER"
MAX_WORKERS = 256
#: The Dask setting whose None leaves the embedded workers' malloc trim threshold unset.
_TRIM_KEY = "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_"
_ADDRESS = re.compile(r"^(tcp|tls|ucx|ws|wss)://[^\s/:]+(:\d{1,5})?/?$")


@dataclass(frozen=True)
class EngineConfig:
    """Which engine to run on.

    Parameters
    ----------
    engine : {"local", "dask"}
    workers : int, optional
        Dask: worker processes of the embedded cluster (default: one per core).
    scheduler : str, optional
        Dask: address of an existing scheduler (``tcp://host:8786``) instead of an
        embedded cluster.
    retries : int, optional
        Dask: times a task that raised is run again (a transient failure on a worker).
    allowed_failures : int, optional
        Dask, embedded cluster: worker deaths a task may meet before it is given up.
    """

    engine: Engine = "local"
    workers: int | None = None
    scheduler: str | None = None
    retries: int = 1
    allowed_failures: int = 3

    def __post_init__(self) -> None:
        if self.engine not in ENGINES:
            raise input_error("engine", "be 'local' or 'dask'", self.engine, allowed="local, dask")
        if self.workers is not None:
            if isinstance(self.workers, bool) or not isinstance(self.workers, int):
                raise input_error("workers", "be an integer", self.workers)
            if not 1 <= self.workers <= MAX_WORKERS:
                raise input_error(
                    "workers", f"lie in [1, {MAX_WORKERS}]", self.workers,
                    allowed=f"[1, {MAX_WORKERS}]",
                )  # fmt: skip
        if self.scheduler is not None and not _ADDRESS.match(self.scheduler):
            raise input_error(
                "scheduler", "be a scheduler address such as tcp://host:8786", self.scheduler
            )
        if self.engine == "local" and (self.workers is not None or self.scheduler is not None):
            name = "workers" if self.workers is not None else "scheduler"
            raise InputError(
                f"Input {name} needs the engine 'dask'; instead received engine 'local'.",
                field=name,
                value=getattr(self, name),
            )
        if self.workers is not None and self.scheduler is not None:
            raise InputError(
                "Input workers must not be given with scheduler (an existing cluster has its "
                f"own workers); instead received {self.workers}.",
                field="workers",
                value=self.workers,
            )
        for name in ("retries", "allowed_failures"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= 100:
                raise input_error(name, "be an integer in [0, 100]", value, allowed="[0, 100]")

    @property
    def embedded(self) -> bool:
        """Whether magsea starts the cluster itself (Dask without a scheduler)."""
        return self.engine == "dask" and self.scheduler is None

    @property
    def embedded_workers(self) -> int:
        """Worker processes of the embedded cluster."""
        return self.workers or max(1, os.cpu_count() or 1)

    def describe(self) -> dict[str, Any]:
        """What runs the work, for ``/api/meta`` and the command line."""
        if self.engine == "local":
            return {"engine": "local", "cluster": None, "workers": os.cpu_count() or 1,
                    "scheduler": None}  # fmt: skip
        if self.embedded:
            return {"engine": "dask", "cluster": "embedded", "workers": self.embedded_workers,
                    "scheduler": None}  # fmt: skip
        return {"engine": "dask", "cluster": "external", "workers": None,
                "scheduler": self.scheduler}  # fmt: skip


def engine_config(
    engine: str | None = None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    environ: Mapping[str, str] | None = None,
    **options: Any,
) -> EngineConfig:
    """An :class:`EngineConfig` from command-line style options.

    A scheduler implies the ``dask`` engine; the ``dask`` engine without ``workers`` or
    ``scheduler`` takes ``MAGSEA_DASK_SCHEDULER`` when it is set.

    Examples
    --------
    >>> engine_config("dask", environ={"MAGSEA_DASK_SCHEDULER": "tcp://10.0.0.5:8786"}).scheduler
    'tcp://10.0.0.5:8786'
    >>> engine_config("dask", workers=2, environ={}).describe()["cluster"]
    'embedded'
    """
    env = os.environ if environ is None else environ
    if scheduler is not None and engine is None:
        engine = "dask"
    engine = engine or "local"
    if engine == "dask" and workers is None and scheduler is None:
        scheduler = (env.get(SCHEDULER_ENV) or "").strip() or None
    return EngineConfig(engine=engine, workers=workers, scheduler=scheduler, **options)  # type: ignore[arg-type]


def _distributed() -> Any:
    try:
        import distributed
    except ImportError as exc:
        msg = (
            "The dask engine needs Dask distributed (pip install 'magsea[dask]'); "
            f"it could not be imported ({exc})."
        )
        raise MagseaError(msg, field="engine", value="dask") from None
    return distributed


class DaskExecutor:
    """The core's executor on a Dask client (:class:`magsea.core.sweep.SharingExecutor`).

    ``submit`` goes through ``Client.get_executor(pure=False, retries=...)`` and returns
    ``concurrent.futures`` futures (cancelling one cancels its task); ``share`` scatters a
    value to every worker once and returns its future, which tasks take as an argument.
    """

    def __init__(self, client: Any, *, retries: int = 1) -> None:
        self._client = client
        self._executor = client.get_executor(pure=False, retries=retries)

    @property
    def client(self) -> Any:
        """The ``distributed.Client``."""
        return self._client

    def submit(self, fn: Callable[..., Any], /, *args: Any) -> cf.Future[Any]:
        """Run ``fn(*args)`` on a worker."""
        return self._executor.submit(fn, *args)  # type: ignore[no-any-return]

    def share(self, value: Any) -> Any:
        """Scatter ``value`` to every worker (a copy each, so losing a worker loses none)."""
        [future] = self._client.scatter([value], broadcast=True, hash=False)
        return future

    def share_many(self, values: Sequence[Any]) -> list[Any]:
        """:meth:`share` of each value, in one scatter."""
        if not values:
            return []
        return list(self._client.scatter(list(values), broadcast=True, hash=False))

    @property
    def window(self) -> int:
        """Tasks worth keeping in flight: two per worker thread."""
        threads = sum(self._client.nthreads().values()) or 1
        return 2 * threads


class DaskEngine:
    """A Dask cluster for the work of one process: started on first use, closed by
    :meth:`close` (or the ``with`` block).

    Thread-safe: the API's job threads share one engine.
    """

    def __init__(self, config: EngineConfig) -> None:
        if config.engine != "dask":
            raise ValueError("DaskEngine needs an EngineConfig with engine 'dask'")
        self.config = config
        self._lock = threading.Lock()
        self._cluster: Any = None
        self._client: Any = None
        self._executor: DaskExecutor | None = None

    def executor(self) -> DaskExecutor:
        """The executor, starting the cluster (or connecting to it) the first time."""
        with self._lock:
            if self._executor is None:
                self._start()
            assert self._executor is not None
            return self._executor

    def _start(self) -> None:
        distributed = _distributed()
        import dask

        cfg = self.config
        try:
            if cfg.embedded:
                settings = {
                    "distributed.scheduler.allowed-failures": cfg.allowed_failures,
                    # the nanny's MALLOC_TRIM_THRESHOLD_ (65536) turns off glibc's dynamic
                    # mmap threshold: every large numpy temporary is mapped and unmapped,
                    # and a Magpylib curve took 2-3 times as long on a worker as here
                    _TRIM_KEY: None,
                }
                with dask.config.set(settings):
                    self._cluster = distributed.LocalCluster(
                        n_workers=cfg.embedded_workers, threads_per_worker=1, processes=True,
                        dashboard_address=None, scheduler_port=0, host="127.0.0.1",
                        silence_logs=logging.ERROR,
                    )  # fmt: skip
                self._client = distributed.Client(self._cluster)
            else:
                self._client = distributed.Client(cfg.scheduler, timeout=10)
        except (OSError, TimeoutError) as exc:
            self._close()
            where = cfg.scheduler or "the embedded cluster"
            msg = f"The dask engine could not reach {where} ({exc.__class__.__name__}: {exc})."
            raise MagseaError(msg, field="scheduler", value=cfg.scheduler) from None
        self._executor = DaskExecutor(self._client, retries=cfg.retries)
        log.info("dask engine: %s", self.describe())

    def describe(self) -> dict[str, Any]:
        """The configuration, with the live worker count once started."""
        info = self.config.describe()
        client = self._client
        if client is not None:
            # a cluster going away: the configured figure stays
            with contextlib.suppress(Exception):
                info["workers"] = len(client.nthreads())
        return info

    def close(self) -> None:
        """Close the client and, if it is the embedded one, the cluster and its workers."""
        with self._lock:
            self._close()

    def _close(self) -> None:
        client, cluster = self._client, self._cluster
        self._client = self._cluster = self._executor = None
        if client is not None:
            try:
                client.close()
            except Exception as exc:  # closing must not mask the work's own outcome
                log.warning("dask client did not close cleanly: %s", exc)
        if cluster is not None:
            try:
                cluster.close()
            except Exception as exc:
                log.warning("dask cluster did not close cleanly: %s", exc)

    def __enter__(self) -> DaskEngine:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class Compute:
    """The engine of a long-lived process (the server): ``local``, or a :class:`DaskEngine`
    started on the first job that needs it and closed with :meth:`close`."""

    def __init__(self, config: EngineConfig) -> None:
        self.config = config
        self._dask = DaskEngine(config) if config.engine == "dask" else None

    @property
    def name(self) -> Engine:
        """``"local"`` or ``"dask"``."""
        return self.config.engine

    def executor(self) -> Executor | None:
        """The Dask executor (starting the cluster), or None for the local engine."""
        return None if self._dask is None else self._dask.executor()

    def describe(self) -> dict[str, Any]:
        """What runs the work (the live worker count once a cluster is up)."""
        return self.config.describe() if self._dask is None else self._dask.describe()

    def close(self) -> None:
        """Stop the embedded cluster (or leave the external one)."""
        if self._dask is not None:
            self._dask.close()


def generation_chunk(population: int, executor: Executor) -> int:
    """Designs per chunk so that one generation of ``population`` fills the executor's
    window (every worker busy), for :func:`magsea.core.optimize.optimize`.

    Examples
    --------
    >>> class Two:
    ...     window = 4
    >>> generation_chunk(40, Two())
    10
    """
    return max(1, math.ceil(population / max(1, int(getattr(executor, "window", 2)))))


@contextmanager
def open_executor(config: EngineConfig) -> Iterator[Executor | None]:
    """The executor of ``config`` for the length of a ``with`` block (None: local, the
    core's own choice); an embedded cluster is started and stopped with the block."""
    if config.engine == "local":
        yield None
        return
    with DaskEngine(config) as engine:
        yield engine.executor()


__all__ = (
    "ENGINES", "SCHEDULER_ENV", "Compute", "DaskEngine", "DaskExecutor", "EngineConfig",
    "engine_config", "generation_chunk", "open_executor",
)  # fmt: skip
