"""Jobs: long work (a plan, a sweep, a catalog) run in the background, stored, resumable.

A job is split into the tasks of :mod:`planner.batch` (a sweep's chunks of points, a catalog's
subtrees, a plan's single solve). :class:`JobService` runs them on its own pool of worker
processes (``GRASP_PLANNER_JOB_WORKERS``, apart from the request pool: a sweep cannot starve
``/v1/plan``), or on a Dask cluster when ``GRASP_PLANNER_DASK_SCHEDULER`` is set, and saves each
finished task's rows in the store (:mod:`api.store`) in the same transaction as the progress.

Surviving a crash: every process that runs jobs has an owner id and beats a heartbeat for its
running jobs every second. A running job whose heartbeat is older than :data:`STALE_S` (its
process died: kill -9, power loss) is queued again by whichever service process notices first,
also one started afterwards, and runs only its tasks without a saved part: every row exactly
once. A graceful shutdown gives its running jobs back to the queue at once.

Cancelling is cooperative: tasks poll a flag (a file under ``DATA_DIR/cancel`` for the own
workers, a Dask ``Event`` on a cluster) at most every half second and stop; a cancellation
requested through another service process reaches the owner with its next heartbeat.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import secrets
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from planner import batch

from .limits import Settings
from .pool import JOB_WORKER_NICE, TaskError, WorkerPool
from .store import CANCELLED, FAILED, Store, sqlite_url

log = logging.getLogger("grasp_planner.api")

#: seconds between heartbeats (also how often cancellation requests and stale jobs are looked for)
HEARTBEAT_S = 1.0
#: a running job whose owner has not beaten for this long is queued again
STALE_S = 5.0
#: a task still running after this long is stopped (its worker killed) and the job fails
TASK_TIMEOUT_S = 6 * 3600.0
KINDS = ("plan", "sweep", "catalog")


class QueueFull(Exception):
    """``GRASP_PLANNER_MAX_QUEUED_JOBS`` jobs are queued already (503)."""


@dataclass
class Plan:
    """What a job's spec becomes: its tasks, how their rows merge, what progress counts."""

    tasks: list[batch.Task]
    merge: Callable[[list[list[dict[str, Any]]]], list[dict[str, Any]]]
    total: int
    unit: str


def plan_of(kind: str, spec: dict[str, Any]) -> Plan:
    """The tasks of a (validated, JSON) spec; the same spec always gives the same tasks, so a
    resumed job recognises its saved parts."""
    if kind == "plan":
        return Plan([batch.Task("plan", "api.tasks:plan_job_task", (spec,))], lambda parts: parts[0], 1, "solve")
    if kind == "sweep":
        from planner import sweep

        s = sweep.parse_sweep(spec)
        return Plan(sweep.tasks(s), sweep.merge, s.size, "points")
    if kind == "catalog":
        from planner import catalog
        from planner.schema import Finger

        finger = Finger.model_validate(spec["finger"])
        k = int(spec["phalanges"])
        size = catalog.finger_size(finger, k)
        tasks = catalog.tasks(finger, k)
        return Plan(tasks, lambda parts: catalog.merge(parts, size), len(tasks), "tasks")
    raise ValueError(f"kind: unknown job kind {kind!r}; one of {', '.join(KINDS)}")


@dataclass
class _Run:
    """A job this process is running."""

    id: str
    flag_path: Path
    cancelled: bool = False
    dask_cancel: Callable[[], None] | None = None
    tasks: set[asyncio.Task[Any]] = field(default_factory=set)

    def cancel(self) -> None:
        if self.cancelled:
            return
        self.cancelled = True
        with contextlib.suppress(OSError):
            self.flag_path.touch()
        if self.dask_cancel is not None:
            with contextlib.suppress(Exception):
                self.dask_cancel()


class JobService:
    """The store, the job workers and the loops that run and watch jobs (one per app)."""

    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        self.data_dir = Path(os.path.expanduser(settings.data_dir)).resolve()
        self.store = Store(settings.database_url or sqlite_url(str(self.data_dir)))
        self.owner = f"{socket.gethostname()}:{os.getpid()}:{secrets.token_hex(4)}"
        self.flags = self.data_dir / "cancel"
        self._pool: WorkerPool | None = None
        self._pool_lock: asyncio.Lock | None = None
        self._dask: Any = None
        self._runs: dict[str, _Run] = {}
        self._loops: list[asyncio.Task[Any]] = []
        self._wake: asyncio.Event | None = None

    # -- life cycle ----------------------------------------------------------------------------

    async def start(self) -> None:
        await asyncio.to_thread(self._init)
        self._wake = asyncio.Event()
        self._pool_lock = asyncio.Lock()
        self._loops = [asyncio.create_task(self._consume(), name=f"grasp-planner-jobs-{i}")
                       for i in range(self.settings.running_jobs)]
        self._loops.append(asyncio.create_task(self._watch(), name="grasp-planner-jobs-watch"))

    def _init(self) -> None:
        self.flags.mkdir(parents=True, exist_ok=True)
        self.store.init()

    async def close(self) -> None:
        """Stop the loops and the running tasks; running jobs go back to the queue (the next
        start, of this or another process, resumes them at once)."""
        running = list(self._runs)
        for run in list(self._runs.values()):
            run.cancel()  # the tasks stop; the loops are cancelled before they can record it
        for task in self._loops:
            task.cancel()
        for task in self._loops:
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
        for job_id in running:
            await asyncio.to_thread(self.store.release, job_id, self.owner)
        if self._pool is not None:
            await self._pool.close()
        if self._dask is not None:
            with contextlib.suppress(Exception):
                await asyncio.to_thread(self._dask.close)
        await asyncio.to_thread(self.store.close)

    async def _job_pool(self) -> WorkerPool:
        """The job workers, started with the first job (an idle service does not hold them)."""
        assert self._pool_lock is not None
        async with self._pool_lock:
            if self._pool is None:
                from . import tasks

                n = self.settings.job_workers
                pool = WorkerPool(n, n * self.settings.running_jobs, warmup=tasks.warmup, nice=JOB_WORKER_NICE,
                                  name="job-worker")
                await pool.start()
                self._pool = pool
            return self._pool

    # -- requests ------------------------------------------------------------------------------

    async def submit(self, kind: str, spec: dict[str, Any], plan: Plan) -> dict[str, Any]:
        """A new queued job (QueueFull past the limit); its id is random (128 bits)."""
        job_id = secrets.token_urlsafe(16)
        ok = await asyncio.to_thread(self.store.create, job_id, kind, spec, plan.total, plan.unit,
                                     self.settings.max_queued_jobs)
        if not ok:
            raise QueueFull(f"{self.settings.max_queued_jobs} jobs are queued already "
                            "(GRASP_PLANNER_MAX_QUEUED_JOBS)")
        if self._wake is not None:
            self._wake.set()
        job = await asyncio.to_thread(self.store.get, job_id)
        assert job is not None
        return job

    async def cancel(self, job_id: str) -> dict[str, Any] | None:
        job = await asyncio.to_thread(self.store.request_cancel, job_id)
        run = self._runs.get(job_id)
        if run is not None:
            run.cancel()
        return job

    async def delete(self, job_id: str) -> bool:
        run = self._runs.get(job_id)
        if run is not None:
            run.cancel()
        return await asyncio.to_thread(self.store.delete, job_id)

    # -- loops ---------------------------------------------------------------------------------

    async def _consume(self) -> None:
        assert self._wake is not None
        while True:
            try:
                job = await asyncio.to_thread(self.store.claim, self.owner)
            except Exception:  # noqa: BLE001 - e.g. the database is briefly unavailable
                log.exception("claiming a job failed")
                job = None
            if job is None:
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(self._wake.wait(), HEARTBEAT_S)
                self._wake.clear()
                continue
            await self._run(job)

    async def _watch(self) -> None:
        """Heartbeat, cancellation requests from elsewhere, stale jobs, retention."""
        next_purge = 0.0
        while True:
            try:
                for job_id in await asyncio.to_thread(self.store.heartbeat, self.owner):
                    run = self._runs.get(job_id)
                    if run is not None:
                        run.cancel()
                if await asyncio.to_thread(self.store.requeue_stale, STALE_S):
                    assert self._wake is not None
                    self._wake.set()
                if self.settings.job_ttl > 0 and time.monotonic() >= next_purge:
                    next_purge = time.monotonic() + min(30.0, max(HEARTBEAT_S, self.settings.job_ttl / 4))
                    for job_id in await asyncio.to_thread(self.store.expired, self.settings.job_ttl):
                        log.info("job expired", extra={"fields": {"event": "job_expired", "job": job_id}})
                        await self.delete(job_id)
            except Exception:  # noqa: BLE001 - the next round tries again
                log.exception("job watch round failed")
            await asyncio.sleep(HEARTBEAT_S)

    # -- running -------------------------------------------------------------------------------

    async def _run(self, job: dict[str, Any]) -> None:
        job_id, kind = job["id"], job["kind"]
        run = _Run(job_id, self.flags / job_id)
        with contextlib.suppress(OSError):
            run.flag_path.unlink()
        self._runs[job_id] = run
        t0 = time.monotonic()
        log.info("job started", extra={"fields": {"event": "job_started", "job": job_id, "kind": kind,
                                                  "run": job["runs"]}})
        if job.get("cancel_requested"):
            run.cancel()
        try:
            work = plan_of(kind, job["spec"])
            saved = await asyncio.to_thread(self.store.part_weights, job_id)
            todo = [t for t in work.tasks if t.id not in saved]
            if self.settings.dask_scheduler:
                await asyncio.to_thread(self._run_on_dask, run, kind, todo)
            else:
                await self._run_locally(run, todo)
            if run.cancelled:
                await asyncio.to_thread(self.store.end, job_id, self.owner, CANCELLED)
            else:
                parts = await asyncio.to_thread(self.store.parts, job_id)
                rows = await asyncio.to_thread(work.merge, [parts[t.id] for t in work.tasks])
                if kind == "plan":
                    await asyncio.to_thread(self.store.finish_plan, job_id, self.owner, rows[0])
                else:
                    await asyncio.to_thread(self.store.finish_table, job_id, self.owner, rows)
        except _Failed as exc:
            status = CANCELLED if run.cancelled else FAILED
            await asyncio.to_thread(self.store.end, job_id, self.owner, status, None if run.cancelled else str(exc))
        except Exception as exc:  # noqa: BLE001 - a job's failure is the job's, not the service's
            log.exception("job %s failed", job_id)
            await asyncio.to_thread(self.store.end, job_id, self.owner, FAILED, f"{type(exc).__name__}: {exc}")
        finally:
            self._runs.pop(job_id, None)
            with contextlib.suppress(OSError):
                run.flag_path.unlink()
        log.info("job ended", extra={"fields": {"event": "job_ended", "job": job_id, "kind": kind,
                                                "wall_time": round(time.monotonic() - t0, 3)}})

    async def _run_locally(self, run: _Run, todo: list[batch.Task]) -> None:
        pool = await self._job_pool()
        flag = f"file:{run.flag_path}"
        slots = asyncio.Semaphore(pool.size)
        failure: list[BaseException] = []

        async def one(task: batch.Task) -> None:
            async with slots:
                if run.cancelled or failure:
                    return
                try:
                    rows = await pool.run(batch.call, (task.target, task.args, flag), TASK_TIMEOUT_S)
                except TaskError as exc:
                    if not run.cancelled:
                        failure.append(_Failed(f"task {task.id}: {_last_line(exc.message)}"))
                        run.cancel()  # stop the others: the job has failed
                    return
                except Exception as exc:  # noqa: BLE001 - e.g. TaskTimeout
                    failure.append(_Failed(f"task {task.id}: {exc}"))
                    run.cancel()
                    return
            if not await asyncio.to_thread(self.store.save_part, run.id, self.owner, task.id, task.weight, rows):
                run.cancel()  # deleted, cancelled elsewhere or taken over: stop spending on it

        await asyncio.gather(*(one(t) for t in todo))
        if failure:
            run.cancelled = False  # the flag was raised to stop the rest: the job failed
            raise failure[0]

    def _run_on_dask(self, run: _Run, kind: str, todo: list[batch.Task]) -> None:
        """In a thread: the tasks on the cluster, each finished one saved as it arrives."""
        from distributed import Client, Event, wait

        if self._dask is None:
            self._dask = Client(self.settings.dask_scheduler, timeout="20s")
        client = self._dask
        flag = f"grasp-planner-job-{run.id}"
        futures = {client.submit(batch.call, t.target, t.args, flag, key=f"{kind}-{run.id}-{t.id}", retries=3,
                                 pure=False): t for t in todo}

        def cancel() -> None:
            Event(flag, client=client).set()
            client.cancel(list(futures))

        run.dask_cancel = cancel
        if run.cancelled:
            cancel()
        pending = set(futures)
        try:
            while pending and not run.cancelled:
                try:
                    finished, pending = wait(pending, timeout=0.5, return_when="FIRST_COMPLETED")
                except TimeoutError:  # none finished in the half second: look at the flag again
                    continue
                for fut in finished:
                    task = futures[fut]
                    if fut.status != "finished":
                        if run.cancelled:
                            break
                        raise _Failed(f"task {task.id}: {_last_line(str(fut.exception()))}")
                    if not self.store.save_part(run.id, self.owner, task.id, task.weight, fut.result()):
                        run.cancel()
                    fut.release()
        finally:
            if pending:
                with contextlib.suppress(Exception):
                    client.cancel(list(pending))
            with contextlib.suppress(Exception):
                Event(flag, client=client).clear()


class _Failed(Exception):
    """A task of the job failed (its message is the job's error)."""


def _last_line(message: str) -> str:
    lines = [line for line in message.strip().splitlines() if line.strip()]
    return lines[-1].strip() if lines else message

