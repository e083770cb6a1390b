"""Background jobs (sweeps, simulations): worker threads outside the event loop.

A job is a function ``work(ctx) -> store`` run in a worker thread: it computes,
reporting ``ctx.progress(fraction)`` and honouring ``ctx.cancel``, then returns a
``store(session)`` callback that writes its results; the runner commits them
together with the final status. Status and progress live in the database (so a
restart finds every job; :func:`magsea.db.repo.mark_unfinished_jobs_interrupted`
marks the ones that were running) and are pushed to websocket watchers through
asyncio queues, never by blocking the event loop.

Reliability rules:

- Two lanes, ``"short"`` and ``"long"``, each with its own worker threads: long
  jobs (physics sweeps, big sweeps, long simulations) never hold the workers short
  jobs wait for.
- Computations that cannot check for cancellation often (the compiled integrator,
  physics sweeps) run in a child process (:meth:`JobContext.run_in_process`) that is
  ended on cancel or shutdown, so both take effect within a fraction of a second.
  Child processes end with the server, even after a ``kill -9`` (a parent-death
  signal plus a watch on the server's pid).
- No database transaction stays open across a computation; a progress write that
  fails (a locked database) is skipped and retried later, and the final status is
  retried until it is stored.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import multiprocessing
import multiprocessing.forkserver
import os
import signal
import sys
import threading
import time
from collections.abc import AsyncIterator, Callable
from concurrent.futures import Future, ProcessPoolExecutor, ThreadPoolExecutor
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from typing import Any, Literal

from fastapi import Response, WebSocket, WebSocketDisconnect
from fastapi.responses import JSONResponse
from pydantic import BaseModel
from sqlalchemy.exc import OperationalError
from sqlalchemy.orm import Session, sessionmaker
from starlette.concurrency import run_in_threadpool

from magsea.api.lifeline import die_with_parent
from magsea.api.schemas.common import Accepted
from magsea.api.security import accept_websocket
from magsea.db import repo
from magsea.db.models import FINAL_STATUSES, INTERRUPTED_ERROR, job_error
from magsea.db.session import session_scope
from magsea.errors import JobCancelled, MagseaError, NotFoundError

log = logging.getLogger("magsea.jobs")

#: Job tables: ``"sweep"`` (sweeps), ``"simulation"`` (simulation runs, paper runs) and
#: ``"optimisation"`` (design optimisations).
JOB_KINDS = tuple(repo.JOB_MODELS)
#: Where a job of each kind is polled (``/api/<collection>/{id}``) and watched.
_COLLECTIONS = {"sweep": "sweeps", "simulation": "simulations", "optimisation": "optimisations"}

Lane = Literal["short", "long"]
#: Worker lanes: a long job never occupies a worker of the short lane.
LANES: tuple[Lane, ...] = ("short", "long")


def _preload_modules() -> list[str]:
    # The fork server first ties its life to the server's (forkserver_init), then imports
    # what the server has imported of magsea (the route modules, where job functions
    # live, and the core) once, so job processes start warm.
    loaded = sorted(name for name in sys.modules if name.startswith("magsea."))
    return ["magsea.api.forkserver_init", *loaded]


Store = Callable[[Session], None]
Work = Callable[["JobContext"], Store | None]


def _set_status(db: Session, kind: str, job_id: int, **values: Any) -> None:
    repo.set_job_status(db, kind=kind, job_id=job_id, **values)


def accepted(kind: str, job_id: int, *, collection: str | None = None) -> Accepted:
    """The 202 answer for a queued job: its id and where to poll and watch it
    (``/api/<collection>/{id}``, by default the collection of ``kind``)."""
    url = f"/api/{collection or _COLLECTIONS[kind]}/{job_id}"
    return Accepted(id=job_id, status="queued", url=url, progress_url=f"{url}/progress")


def accepted_response(kind: str, job_id: int, *, collection: str | None = None) -> JSONResponse:
    """:func:`accepted` as a 202 response."""
    return JSONResponse(accepted(kind, job_id, collection=collection).model_dump(), 202)


def cancel_or_delete(
    db: Session,
    jobs: JobManager,
    kind: str,
    job_id: int,
    summary: Callable[[Any], BaseModel],
) -> Response:
    """Cancel a queued or running job (202 with its ``summary``, status ``cancelled``), or
    delete a finished one (204)."""
    record = repo.get_job(db, kind=kind, job_id=job_id)
    if record.status not in FINAL_STATUSES:
        if not jobs.cancel(kind, job_id):
            # Unfinished in the database, but no runner of this process holds it (its
            # runner could not record the end): record the cancel here.
            message = "Cancelled; no runner of this server held the job any more."
            _set_status(db, kind, job_id, status="cancelled", error=job_error("cancelled", message))
        body = summary(record).model_dump(mode="json") | {"status": "cancelled"}
        return JSONResponse(body, 202)
    repo.delete_job(db, kind=kind, job_id=job_id)
    return Response(status_code=204)


async def watch_job(websocket: WebSocket, jobs: JobManager, kind: str, job_id: int) -> None:
    """Serve a job's progress websocket: ``{id, kind, status, progress, error}`` until the
    job is final (close code 4404 when it does not exist)."""
    factory = jobs.session_factory

    def snapshot() -> dict[str, Any]:
        with session_scope(factory) as db:
            record = repo.get_job(db, kind=kind, job_id=job_id)
            return {
                "id": record.id,
                "kind": kind,
                "status": record.status,
                "progress": record.progress,
                "error": record.error,
            }

    await accept_websocket(websocket)
    try:
        await run_in_threadpool(snapshot)
    except NotFoundError as exc:
        await websocket.close(code=4404, reason=exc.message[:120])
        return
    try:
        async for message in jobs.watch(kind, job_id, snapshot):
            await websocket.send_json(message)
    except WebSocketDisconnect:
        return
    await websocket.close(code=1000)


@dataclass
class JobContext:
    """Handed to a job's work function."""

    kind: str
    job_id: int
    cancel: threading.Event
    session_factory: sessionmaker[Session]
    _manager: JobManager
    shutdown: bool = False

    def progress(self, fraction: float) -> None:
        """Report progress in [0, 1]; raises JobCancelled once cancelled."""
        self._manager._progress(self, float(fraction))
        if self.cancel.is_set():
            raise JobCancelled("The job was cancelled.")

    def cancelled(self) -> bool:
        """Whether the job was asked to stop (a callable for the core's ``cancel``)."""
        return self.cancel.is_set()

    def run_in_process(self, fn: Callable[..., Any], *args: Any) -> Any:
        """Run ``fn(*args, progress=callback)`` in a child process and return its result.

        Cancel and shutdown end the child at once (:class:`JobCancelled` here);
        ``progress(fraction)`` calls in the child arrive as :meth:`progress` here.
        ``fn`` and its arguments must be picklable; a :class:`MagseaError` raised in
        the child is raised here with its field and value.
        """
        return self._manager.run_in_process(self, fn, *args)


@dataclass
class _Job:
    ctx: JobContext
    future: Future[None] | None = None
    progress: float = 0.0
    last_persist: float = 0.0
    last_publish: float = 0.0
    watchers: set[tuple[asyncio.AbstractEventLoop, asyncio.Queue[dict[str, Any]]]] = field(
        default_factory=set
    )


class JobManager:
    """Runs jobs in a thread pool and fans their progress out to watchers.

    Parameters
    ----------
    session_factory : sessionmaker
        Sessions for status and result writes.
    workers : int
        Number of worker threads.
    persist_interval_s : float
        Minimum time between progress writes to the database.
    """

    def __init__(
        self,
        session_factory: sessionmaker[Session],
        *,
        workers: int = 2,
        persist_interval_s: float = 0.5,
        publish_interval_s: float = 0.05,
        final_write_timeout_s: float = 60.0,
    ) -> None:
        self._session_factory = session_factory
        self._workers = workers
        self._persist_interval = persist_interval_s
        self._publish_interval = publish_interval_s
        self._final_write_timeout = final_write_timeout_s
        self._executors: dict[Lane, ThreadPoolExecutor] = {}
        self._jobs: dict[tuple[str, int], _Job] = {}
        self._lock = threading.Lock()
        self._closed = False
        self._processes: ProcessPoolExecutor | None = None
        self._children: set[multiprocessing.process.BaseProcess] = set()

    @property
    def session_factory(self) -> sessionmaker[Session]:
        """The sessions the runner writes status and results with."""
        return self._session_factory

    # -- life cycle -------------------------------------------------------------------
    def start(self) -> None:
        """Start the worker lanes."""
        if not self._executors:
            self._executors = {
                lane: ThreadPoolExecutor(self._workers, thread_name_prefix=f"magsea-job-{lane}")
                for lane in LANES
            }
            self._closed = False
            # Start the fork server (it imports the core once) before the first job needs it.
            threading.Thread(target=self._start_fork_server, daemon=True).start()

    def _start_fork_server(self) -> None:
        self._mp_context()
        try:
            multiprocessing.forkserver.ensure_running()
        except Exception as exc:  # the first job will report the problem
            log.warning("could not start the job fork server: %s", exc)

    @staticmethod
    def _mp_context() -> multiprocessing.context.ForkServerContext:
        # A fork server: forking this multi-threaded server process directly could copy
        # a lock another thread holds. It imports the core once (PRELOAD_MODULES).
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(_preload_modules())
        return context

    def process_pool(self) -> ProcessPoolExecutor:
        """A shared pool of worker processes for large computations (started on first use).

        Its workers end with the server process, even when that is killed.
        """
        with self._lock:
            if self._processes is None:
                workers = max(1, os.cpu_count() or 1)
                self._processes = ProcessPoolExecutor(
                    workers,
                    mp_context=self._mp_context(),
                    initializer=die_with_parent,
                    initargs=(os.getpid(),),
                )
            return self._processes

    def discard_process_pool(self, pool: ProcessPoolExecutor) -> None:
        """Drop a broken pool (a worker died); the next :meth:`process_pool` starts anew."""
        with self._lock:
            if self._processes is pool:
                self._processes = None
        pool.shutdown(wait=False, cancel_futures=True)

    def shutdown(self, timeout_s: float = 2.0) -> None:
        """Stop every job (they end as ``interrupted``) within about ``timeout_s``."""
        with self._lock:
            self._closed = True
            jobs = list(self._jobs.values())
            children = list(self._children)
        for job in jobs:
            job.ctx.shutdown = True
            job.ctx.cancel.set()
        for child in children:
            _end_process(child)
        pool, self._processes = self._processes, None
        if pool is not None:
            _end_pool(pool)
        deadline = time.monotonic() + timeout_s
        for executor in self._executors.values():
            executor.shutdown(wait=False, cancel_futures=True)
        for job in jobs:
            if job.future is not None:
                with contextlib.suppress(Exception):
                    job.future.result(max(0.0, deadline - time.monotonic()))
        self._executors = {}
        # Jobs that never started (their futures were cancelled) or did not stop in time.
        for job in jobs:
            if job.future is not None and (job.future.cancelled() or not job.future.done()):
                self._finish(job, "interrupted", error=_interrupted_error())

    # -- child processes ----------------------------------------------------------------
    def run_in_process(self, ctx: JobContext, fn: Callable[..., Any], *args: Any) -> Any:
        """See :meth:`JobContext.run_in_process`."""
        if ctx.cancel.is_set():
            raise JobCancelled("The job was cancelled.")
        context = self._mp_context()
        receiver, sender = context.Pipe(duplex=False)
        child = context.Process(
            target=_child_main,
            args=(sender, os.getpid(), fn, args),
            name=f"magsea-{ctx.kind}-{ctx.job_id}",
            daemon=True,
        )
        with self._lock:
            if self._closed:
                raise JobCancelled("The server is shutting down.")
            self._children.add(child)
        try:
            child.start()
            sender.close()
            while True:
                if ctx.cancel.is_set():
                    raise JobCancelled("The job was cancelled.")
                if receiver.poll(0.05):
                    try:
                        kind, value = receiver.recv()
                    except EOFError:
                        child.join(1.0)
                        if ctx.cancel.is_set():  # ended by shutdown or cancel
                            raise JobCancelled("The job was cancelled.") from None
                        raise _child_died(child) from None
                    if kind == "progress":
                        ctx.progress(value)
                    elif kind == "done":
                        return value
                    else:
                        raise value
                elif not child.is_alive() and not receiver.poll(0):
                    if ctx.cancel.is_set():
                        raise JobCancelled("The job was cancelled.")
                    raise _child_died(child)
        finally:
            receiver.close()
            _end_process(child)
            with self._lock:
                self._children.discard(child)

    # -- submitting and cancelling -----------------------------------------------------
    def submit(self, kind: str, job_id: int, work: Work, lane: Lane = "short") -> None:
        """Queue ``work`` for the stored job ``(kind, job_id)`` in ``lane``."""
        executor = self._executors.get(lane)
        if executor is None or self._closed:
            raise MagseaError("The job runner is not running.")
        ctx = JobContext(kind, job_id, threading.Event(), self._session_factory, self)
        job = _Job(ctx)
        with self._lock:
            self._jobs[(kind, job_id)] = job
        job.future = executor.submit(self._run, job, work)

    def cancel(self, kind: str, job_id: int) -> bool:
        """Ask a job to stop; returns False when it is not active here."""
        with self._lock:
            job = self._jobs.get((kind, job_id))
        if job is None:
            return False
        job.ctx.cancel.set()
        if job.future is not None and job.future.cancel():
            self._finish(job, "cancelled")
        return True

    def is_active(self, kind: str, job_id: int) -> bool:
        """Whether the job is queued or running in this process."""
        with self._lock:
            return (kind, job_id) in self._jobs

    def wait(self, kind: str, job_id: int, timeout: float | None = None) -> bool:
        """Block until the job is finished (for the command line and tests)."""
        with self._lock:
            job = self._jobs.get((kind, job_id))
        if job is None or job.future is None:
            return True
        try:
            job.future.result(timeout)
        except Exception:  # the runner handles and records errors itself
            return job.future.done()
        return True

    # -- watching ---------------------------------------------------------------------
    async def watch(
        self,
        kind: str,
        job_id: int,
        snapshot: Callable[[], dict[str, Any]],
        *,
        poll_s: float = 0.1,
        wait_for_start_s: float = 10.0,
    ) -> AsyncIterator[dict[str, Any]]:
        """Yield the job's state now and on every change until it is final.

        A job that is stored but not (yet) queued here, e.g. while the request that created
        it is still handing it over, is followed from the database every ``poll_s`` until
        it is queued here, becomes final, or ``wait_for_start_s`` pass without a change.
        """
        loop = asyncio.get_running_loop()
        queue: asyncio.Queue[dict[str, Any]] = asyncio.Queue()
        key = (kind, job_id)
        job = self._add_watcher(key, loop, queue)
        try:
            last = await run_in_threadpool(snapshot)
            yield last
            quiet_since = time.monotonic()
            while job is None and last["status"] not in FINAL_STATUSES:
                if time.monotonic() - quiet_since > wait_for_start_s:
                    return  # not run by this process: the snapshot is the last word
                await asyncio.sleep(poll_s)
                job = self._add_watcher(key, loop, queue)
                now = await run_in_threadpool(snapshot)
                if now != last:
                    last, quiet_since = now, time.monotonic()
                    yield now
            if last["status"] in FINAL_STATUSES:
                return
            while True:
                message = await queue.get()
                yield message
                if message["status"] in FINAL_STATUSES:
                    return
        finally:
            if job is not None:
                with self._lock:
                    job.watchers.discard((loop, queue))

    def _add_watcher(
        self,
        key: tuple[str, int],
        loop: asyncio.AbstractEventLoop,
        queue: asyncio.Queue[dict[str, Any]],
    ) -> _Job | None:
        with self._lock:
            job = self._jobs.get(key)
            if job is not None:
                job.watchers.add((loop, queue))
            return job

    def _publish(self, job: _Job, message: dict[str, Any]) -> None:
        with self._lock:
            watchers = list(job.watchers)
        _deliver(watchers, message)

    # -- running ----------------------------------------------------------------------
    def _progress(self, ctx: JobContext, fraction: float) -> None:
        with self._lock:
            job = self._jobs.get((ctx.kind, ctx.job_id))
        if job is None:
            return
        fraction = min(max(fraction, 0.0), 1.0)
        job.progress = max(job.progress, fraction)
        now = time.monotonic()
        if now - job.last_publish >= self._publish_interval:
            job.last_publish = now
            self._publish(job, self._message(ctx, "running", job.progress))
        if now - job.last_persist >= self._persist_interval:
            job.last_persist = now
            try:
                with session_scope(self._session_factory) as db:
                    _set_status(db, ctx.kind, ctx.job_id, status="running", progress=job.progress)
            except Exception as exc:
                # A busy database must not end the job: the next report tries again.
                log.warning("job %s %s: progress not stored (%s)", ctx.kind, ctx.job_id, exc)

    @staticmethod
    def _message(
        ctx: JobContext, status: str, progress: float, error: dict[str, Any] | None = None
    ) -> dict[str, Any]:
        return {
            "id": ctx.job_id,
            "kind": ctx.kind,
            "status": status,
            "progress": progress,
            "error": error,
        }

    def _run(self, job: _Job, work: Work) -> None:
        ctx = job.ctx
        try:
            if ctx.cancel.is_set():
                raise JobCancelled("The job was cancelled before it started.")
            try:
                with session_scope(self._session_factory) as db:
                    _set_status(db, ctx.kind, ctx.job_id, status="running", progress=0.0)
            except Exception as exc:
                log.warning("job %s %s: status not stored (%s)", ctx.kind, ctx.job_id, exc)
            job.last_persist = time.monotonic()
            self._publish(job, self._message(ctx, "running", 0.0))
            store = work(ctx)
            if ctx.cancel.is_set():
                raise JobCancelled("The job was cancelled.")

            def write_result(db: Session) -> None:
                if store is not None:
                    store(db)
                _set_status(db, ctx.kind, ctx.job_id, status="done", progress=1.0)

            self._write_until_stored(ctx, write_result)
            self._finish(job, "done", write=False)
        except JobCancelled:
            if ctx.shutdown:
                self._finish(job, "interrupted", error=_interrupted_error())
            else:
                self._finish(job, "cancelled")
        except MagseaError as exc:
            error = job_error(exc.__class__.__name__, exc.message, exc.field)
            self._finish(job, "failed", error=error)
        except Exception as exc:
            log.exception("job %s %s failed", ctx.kind, ctx.job_id)
            message = f"Internal error ({exc.__class__.__name__}); see the server log."
            self._finish(job, "failed", error=job_error("internal", message))

    def _finish(
        self, job: _Job, status: str, *, error: dict[str, Any] | None = None, write: bool = True
    ) -> None:
        ctx = job.ctx
        if write:
            try:
                self._write_until_stored(
                    ctx,
                    lambda db: _set_status(db, ctx.kind, ctx.job_id, status=status, error=error),
                )
            except Exception:
                log.exception("could not record the end of job %s %s", ctx.kind, ctx.job_id)
        progress = 1.0 if status == "done" else job.progress
        message = self._message(ctx, status, progress, error)
        # Remove the job and take its watchers at once: a watcher that arrives later
        # finds no job and reads the final state from the database instead.
        with self._lock:
            self._jobs.pop((ctx.kind, ctx.job_id), None)
            watchers = list(job.watchers)
        _deliver(watchers, message)

    def _write_until_stored(self, ctx: JobContext, write: Callable[[Session], None]) -> None:
        """Run ``write`` in a transaction, retrying while the database is busy.

        Gives up after ``final_write_timeout_s`` (or at once when shutting down and the
        database is not busy) and raises the last error.
        """
        deadline = time.monotonic() + self._final_write_timeout
        delay = 0.05
        while True:
            try:
                with session_scope(self._session_factory) as db:
                    write(db)
                return
            except OperationalError as exc:
                if time.monotonic() + delay > deadline:
                    raise
                log.warning("job %s %s: result not stored yet (%s)", ctx.kind, ctx.job_id, exc)
                time.sleep(delay)
                delay = min(2 * delay, 1.0)


def _deliver(
    watchers: list[tuple[asyncio.AbstractEventLoop, asyncio.Queue[dict[str, Any]]]],
    message: dict[str, Any],
) -> None:
    for loop, queue in watchers:
        with contextlib.suppress(RuntimeError):  # the watcher's loop has closed
            loop.call_soon_threadsafe(queue.put_nowait, message)


def _interrupted_error() -> dict[str, Any]:
    return dict(INTERRUPTED_ERROR)


def _child_main(sender: Connection, server_pid: int, fn: Callable[..., Any], args: Any) -> None:
    die_with_parent(server_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the server handles Ctrl-C

    def progress(fraction: float) -> None:
        sender.send(("progress", float(fraction)))

    try:
        result = fn(*args, progress=progress)
    except BaseException as exc:  # everything goes back to the job thread
        try:
            sender.send(("error", exc))
        except Exception:  # an unpicklable exception
            sender.send(("error", RuntimeError(f"{exc.__class__.__name__}: {exc}")))
        return
    sender.send(("done", result))


def _child_died(child: multiprocessing.process.BaseProcess) -> MagseaError:
    return MagseaError(
        f"The job's worker process ended unexpectedly (exit code {child.exitcode}); "
        "see the server log.",
        details={"exit_code": child.exitcode},
    )


def _end_process(child: multiprocessing.process.BaseProcess) -> None:
    """Terminate a child (SIGTERM, then SIGKILL after 0.5 s) and reap it."""
    if child.pid is None:
        return
    if child.is_alive():
        child.terminate()
        child.join(0.5)
        if child.is_alive():
            child.kill()
    child.join(1.0)


def _end_pool(pool: ProcessPoolExecutor) -> None:
    """Stop a process pool now: queued tasks are dropped, running workers are ended."""
    workers = list(getattr(pool, "_processes", {}).values())  # no public handle (3.11)
    pool.shutdown(wait=False, cancel_futures=True)
    for worker in workers:
        _end_process(worker)
