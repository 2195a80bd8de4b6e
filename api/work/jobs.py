"""Jobs: long work (a plan, a sweep, a catalog) run in the background, stored, resumable.

A job is split into the tasks of :mod:`planner.batch.runner` as its kind says (:mod:`api.work.kinds`: a
sweep's chunks of points, a catalog's subtrees, a plan's single solve). :class:`JobService` runs
them on its own pool of worker processes (``GRASP_PLANNER_JOB_WORKERS``, apart from the request
pool: a sweep cannot starve ``/v1/plan``), or on a Dask cluster when ``GRASP_PLANNER_DASK_SCHEDULER``
is set, and saves each finished task's rows in the store (:mod:`api.core.store`) in the same
transaction as the progress. The routers call it, never the store.

Surviving a crash: every process that runs jobs has an owner id and beats a heartbeat for its
running jobs every second. A running job whose heartbeat is older than
``GRASP_PLANNER_JOB_STALE_AFTER`` seconds (its process died: kill -9, power loss) is queued again
by whichever service process notices first, also one started afterwards, and runs only its tasks
without a saved part: every row exactly once. A graceful shutdown gives its running jobs back to
the queue at once; so does a run whose Dask cluster went away, or whose database stayed
unreachable (then its heartbeat stops, and the stale check queues it).

Each run of a job (``runs`` counts them) has its own cancellation flag, so that a run that lost
its job (taken over after a false "stale", deleted) stops without touching the next run's.

Cancelling is cooperative: tasks poll the flag (a file under ``DATA_DIR/cancel`` for the own
workers, a Dask ``Event`` on a cluster) at most every half second and stop, a plan or a sweep's
point inside its search; a cancellation (or a delete) through another service process reaches
the owner with its next heartbeat. Clocks of the hosts sharing a database must agree (NTP):
staleness compares one host's heartbeat time with another's clock.
"""

from __future__ import annotations

import asyncio
import contextlib
import functools
import logging
import os
import re
import secrets
import socket
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sqlalchemy.exc import SQLAlchemyError

from planner.batch import runner as batch
from planner.model.schema import MAX_TIME_LIMIT_S, error_text

from ..core.config import DEFAULT_NAME, Settings
from ..core.pool import JOB_WORKER_NICE, TaskError, WorkerPool
from ..core.store import CANCELLED, FAILED, NameFull, Store, sqlite_url
from .kinds import SpecError, job_kind

log = logging.getLogger("grasp_planner.api")

#: seconds between heartbeats (also how often cancellation requests and stale jobs are looked for);
#: a job whose owner has not beaten for GRASP_PLANNER_JOB_STALE_AFTER seconds is queued again
HEARTBEAT_S = 1.0
#: a task still running after this long (at least: a sweep chunk gets 305 s a point, JobKind.plans) is
#: stopped, its worker killed, and the job fails
TASK_TIMEOUT_S = 6 * 3600.0
#: a database call that fails is tried this many times more, after these pauses (seconds)
DB_RETRIES = (0.5, 1.0, 2.0)
#: service processes that may share one data directory (each holds an instance slot)
MAX_INSTANCES = 256
#: a task's error when its worker process died (api.core.pool)
DIED = re.compile(r"worker \d+ died")
#: what a job id looks like (:func:`secrets.token_urlsafe` of 16 bytes); anything else is no job
JOB_ID = re.compile(r"[A-Za-z0-9_-]{22}")


class QueueFull(Exception):
    """``GRASP_PLANNER_MAX_QUEUED_JOBS`` jobs are queued already (503)."""


@dataclass
class _Run:
    """One run of a job in this process."""

    id: str
    number: int
    flags: Path
    cancelled: bool = False
    lost: bool = False  # the job is no longer this process's (deleted, taken over): record nothing
    dask_cancel: Callable[[], None] | None = None

    @property
    def flag_path(self) -> Path:
        return self.flags / f"{self.id}.{self.number}"

    @property
    def dask_flag(self) -> str:
        return f"grasp-planner-job-{self.id}-{self.number}"

    def cancel(self) -> None:
        """Raise this run's flag (never blocks: the Dask event is set from a thread)."""
        if self.cancelled:
            return
        self.cancelled = True
        with contextlib.suppress(OSError):
            self.flag_path.touch()
        if self.dask_cancel is not None:
            threading.Thread(target=_quietly, args=(self.dask_cancel,), daemon=True).start()


def _quietly(fn: Callable[[], Any]) -> None:
    with contextlib.suppress(Exception):
        fn()


class _Deleted(Exception):
    """The job was deleted while it ran: its runner stops quietly."""


class _Interrupted(Exception):
    """The run cannot go on here for a reason that is not the job's (the Dask cluster went away,
    the database stayed unreachable): the job is given back to the queue."""


def _retrying(fn: Callable[..., Any], *args: Any) -> Any:
    """``fn(*args)``, tried again after :data:`DB_RETRIES` pauses when the database fails."""
    for pause in (*DB_RETRIES, None):
        try:
            return fn(*args)
        except SQLAlchemyError:
            if pause is None:
                raise
            log.warning("database call %s failed; trying again in %.1f s", getattr(fn, "__name__", fn), pause)
            time.sleep(pause)
    return None  # unreachable


class JobService:
    """The store, the job workers and the loops that run and watch jobs (one per app)."""

    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        self.data_dir = Path(os.path.expanduser(settings.data_dir)).resolve()
        self.store = Store(settings.database_url or sqlite_url(str(self.data_dir)))
        #: this service instance's lasting id (:meth:`_take_instance`) and this start's owner id
        self.instance = ""
        self.owner = ""
        self._instance_lock: Any = None
        self.flags = self.data_dir / "cancel"
        self._pool: WorkerPool | None = None
        self._pool_lock: asyncio.Lock | None = None
        self._dask: Any = None
        self._dask_lock = threading.Lock()
        self._dask_threads = ThreadPoolExecutor(max_workers=settings.running_jobs,
                                                thread_name_prefix="grasp-planner-dask")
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
        self._loops.append(asyncio.create_task(self._heartbeat(), name="grasp-planner-jobs-heartbeat"))
        self._loops.append(asyncio.create_task(self._purge(), name="grasp-planner-jobs-purge"))

    def _init(self) -> None:
        self.flags.mkdir(parents=True, exist_ok=True)
        self.store.init()
        self.instance = self.settings.instance_id or self._take_instance()
        self.owner = f"{self.instance}:{secrets.token_hex(4)}"
        for job_id, old in self.store.running_of(self.instance):
            # this instance ran it before it was killed: no other process can still be running it
            self.store.release(job_id, old)
            log.info("job taken back after a restart", extra={"fields": {
                "event": "job_reclaimed", "job": job_id, "previous_owner": old, "owner": self.owner}})

    def _take_instance(self) -> str:
        """The lasting id of this service instance: the host, the data directory and the first
        free slot ``n`` of that directory, held by an exclusive lock on ``instances/n.lock`` for
        the process's life. A process killed with -9 frees its slot; the next start on the same
        host and directory takes it and with it the runs the dead one owned, at once, instead of
        waiting ``GRASP_PLANNER_JOB_STALE_AFTER`` for them to look stale."""
        import fcntl
        import hashlib

        slots = self.data_dir / "instances"
        slots.mkdir(parents=True, exist_ok=True)
        where = hashlib.sha256(str(self.data_dir).encode()).hexdigest()[:8]
        for n in range(MAX_INSTANCES):
            handle = open(slots / f"{n}.lock", "a+")  # noqa: SIM115 - held open for the process's life
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                handle.close()
                continue
            self._instance_lock = handle
            return f"{socket.gethostname()[:64]}-{where}-{n}"
        raise RuntimeError(f"{MAX_INSTANCES} service processes hold {slots}: no instance slot is free")

    async def close(self) -> None:
        """Stop the loops and the running tasks; running jobs go back to the queue (the next
        start, of this or another process, resumes them at once)."""
        running = [run for run in self._runs.values() if not run.lost]
        for run in list(self._runs.values()):
            run.cancel()  # the tasks stop; the loops are cancelled before they can record it
        for task in self._loops:
            task.cancel()
        for task in self._loops:
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
        for run in running:
            with contextlib.suppress(SQLAlchemyError):
                await asyncio.to_thread(self.store.release, run.id, self.owner)
        if self._pool is not None:
            await self._pool.close()
        if self._dask is not None:
            with contextlib.suppress(Exception):
                await asyncio.to_thread(self._dask.close)
        self._dask_threads.shutdown(wait=False, cancel_futures=True)
        await asyncio.to_thread(self.store.close)

    @property
    def pool(self) -> WorkerPool | None:
        """The job workers, once the first job started them (None on a Dask cluster or before)."""
        return self._pool

    async def _job_pool(self) -> WorkerPool:
        """The job workers, started with the first job (an idle service does not hold them)."""
        assert self._pool_lock is not None
        async with self._pool_lock:
            if self._pool is None:
                from . import tasks

                n = self.settings.job_workers
                warmup = functools.partial(tasks.job_warmup, self.settings.job_memory_mb)
                pool = WorkerPool(n, n * self.settings.running_jobs, warmup=warmup, nice=JOB_WORKER_NICE,
                                  name="job-worker")
                await pool.start()
                self._pool = pool
            return self._pool

    # -- requests ------------------------------------------------------------------------------

    async def submit(self, kind: str, spec: dict[str, Any], name: str | None = None) -> dict[str, Any]:
        """A new queued job of the token name ``name`` (None: no tokens), its spec validated by its
        kind (pydantic's ValidationError, SpecError; QueueFull past the limit); its id is random
        (128 bits)."""
        entry = job_kind(kind)
        spec = entry.validate(spec, self.settings)
        try:
            work = await asyncio.to_thread(entry.work, spec)
        except ValueError as exc:
            raise SpecError(f"spec: {error_text(exc)}") from None
        job_id = secrets.token_urlsafe(16)
        try:
            job = await asyncio.to_thread(self.store.create, job_id, kind, spec, work.total, entry.unit,
                                          self.settings.max_queued_jobs, name,
                                          self.settings.max_queued_per_owner if name is not None else None)
        except NameFull as full:
            raise QueueFull(f"{self.settings.max_queued_per_owner} jobs of {full} are queued already "
                            "(GRASP_PLANNER_MAX_QUEUED_PER_OWNER)") from None
        if job is None:
            raise QueueFull(f"{self.settings.max_queued_jobs} jobs are queued already "
                            "(GRASP_PLANNER_MAX_QUEUED_JOBS)")
        if self._wake is not None:
            self._wake.set()
        return job

    async def get(self, job_id: str, name: str | None = None) -> dict[str, Any] | None:
        """A job's record; None if there is none (never was, deleted, expired, not an id) or it is
        not the token name ``name``'s (given when tokens are configured)."""
        job = await asyncio.to_thread(self.store.get, job_id) if JOB_ID.fullmatch(job_id) else None
        if job is None or (name is not None and (job["submitted_by"] or DEFAULT_NAME) != name):
            return None
        return job

    async def list(self, offset: int, limit: int, status: str | None,
                   name: str | None = None) -> tuple[list[dict[str, Any]], int]:
        """One page of the records (the token name ``name``'s only, when given), newest first, and
        how many there are."""
        return await asyncio.to_thread(self.store.list, offset, limit, status, name)

    async def plan_result(self, job_id: str) -> Any:
        """A done plan job's result."""
        return await asyncio.to_thread(self.store.result, job_id)

    async def rows(self, job_id: str, offset: int, limit: int) -> list[str]:
        """Rows ``offset ..`` of a done job's table (at most ``limit``), as JSON texts."""
        return await asyncio.to_thread(self.store.page, job_id, offset, limit)

    async def cancel(self, job_id: str) -> dict[str, Any] | None:
        job = await asyncio.to_thread(self.store.request_cancel, job_id)
        run = self._runs.get(job_id)
        if run is not None:
            run.cancel()
        return job

    async def delete(self, job_id: str) -> bool:
        if not JOB_ID.fullmatch(job_id):
            return False
        run = self._runs.get(job_id)
        if run is not None:
            run.lost = True
            run.cancel()
        return await asyncio.to_thread(self.store.delete, job_id)

    # -- loops ---------------------------------------------------------------------------------

    async def _consume(self) -> None:
        assert self._wake is not None
        while True:
            try:
                job = await asyncio.to_thread(self.store.claim, self.owner, self.settings.max_running_per_owner)
            except Exception:  # noqa: BLE001 - e.g. the database is briefly unavailable
                log.exception("claiming a job failed")
                job = None
            if job is None:
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(self._wake.wait(), HEARTBEAT_S)
                self._wake.clear()
                continue
            try:
                pause = await self._run(job)
            except Exception:  # noqa: BLE001 - this loop must outlive any one job
                log.exception("job %s: its run ended in an unexpected error", job["id"])
                pause = HEARTBEAT_S
            if pause:
                await asyncio.sleep(pause)

    async def _heartbeat(self) -> None:
        """Beat for this process's runs; stop those whose job is gone or taken over, or whose
        cancellation was requested elsewhere; queue jobs whose owner stopped beating."""
        while True:
            try:
                runs = dict(self._runs)
                states = await asyncio.to_thread(self.store.heartbeat, self.owner, list(runs))
                for job_id, run in runs.items():
                    if job_id not in states and self._runs.get(job_id) is run:
                        run.lost = True
                        run.cancel()
                    elif states.get(job_id):
                        run.cancel()
                if await asyncio.to_thread(self.store.requeue_stale, self.settings.job_stale_after):
                    assert self._wake is not None
                    self._wake.set()
            except Exception:  # noqa: BLE001 - the next round tries again
                log.exception("job heartbeat failed")
            await asyncio.sleep(HEARTBEAT_S)

    async def _purge(self) -> None:
        """Retention: finished jobs older than GRASP_PLANNER_JOB_TTL, a hundred at a time."""
        ttl = self.settings.job_ttl
        if ttl <= 0:
            return
        while True:
            try:
                while ids := await asyncio.to_thread(self.store.expired, ttl):
                    for job_id in ids:
                        log.info("job expired", extra={"fields": {"event": "job_expired", "job": job_id}})
                        await self.delete(job_id)
            except Exception:  # noqa: BLE001 - the next round tries again
                log.exception("job retention round failed")
            await asyncio.sleep(min(30.0, max(HEARTBEAT_S, ttl / 4)))

    # -- running -------------------------------------------------------------------------------

    async def _run(self, job: dict[str, Any]) -> float:
        """Run a claimed job to its end, or give it back; the pause before the next claim."""
        job_id, kind = job["id"], job["kind"]
        run = _Run(job_id, int(job["runs"]), self.flags)
        self._runs[job_id] = run
        t0 = time.monotonic()
        log.info("job started", extra={"fields": {"event": "job_started", "job": job_id, "kind": kind,
                                                  "run": run.number}})
        if job.get("cancel_requested"):
            run.cancel()
        pause = 0.0
        outcome = "ended"
        try:
            entry = job_kind(kind)
            work = entry.work(job["spec"])
            saved = await asyncio.to_thread(_retrying, self.store.part_weights, job_id)
            todo = [t for t in work.tasks if t.id not in saved]
            if self.settings.dask_scheduler:
                loop = asyncio.get_running_loop()
                await loop.run_in_executor(self._dask_threads, self._run_on_dask, run, kind, todo)
            else:
                await self._run_locally(run, todo, entry.plans)
            if run.lost:
                outcome = "lost"
            elif run.cancelled:
                await asyncio.to_thread(_retrying, self.store.end, job_id, self.owner, CANCELLED)
            else:
                parts = await asyncio.to_thread(_retrying, self.store.parts, job_id)
                if any(t.id not in parts for t in work.tasks) and await self._gone(job_id):
                    raise _Deleted  # its parts went with it
                result = await asyncio.to_thread(work.merge, [parts[t.id] for t in work.tasks])
                finish = self.store.finish_table if entry.table else self.store.finish_plan
                await asyncio.to_thread(_retrying, finish, job_id, self.owner, result)
        except _Deleted:
            outcome = "deleted while it ran"
        except batch.TaskFailed as exc:
            if not run.lost:
                status, error = (CANCELLED, None) if run.cancelled else (FAILED, str(exc))
                await asyncio.to_thread(_retrying, self.store.end, job_id, self.owner, status, error)
        except (_Interrupted, batch.ClusterLost) as exc:
            outcome, pause = f"given back to the queue: {exc}", 5.0
            log.warning("job %s %s", job_id, outcome)
            with contextlib.suppress(SQLAlchemyError):
                await asyncio.to_thread(self.store.release, job_id, self.owner)
        except SQLAlchemyError as exc:  # the store stayed unreachable: the stale check will queue it
            outcome, pause = f"left running (database: {exc})", 5.0
            log.error("job %s %s", job_id, outcome)
        except Exception as exc:  # noqa: BLE001 - a job's failure is the job's, not the service's
            if run.lost or await self._gone(job_id):  # deleted while it ran (on any process): one quiet line
                outcome = "deleted while it ran"
            else:
                log.exception("job %s failed", job_id)
                with contextlib.suppress(SQLAlchemyError):
                    await asyncio.to_thread(self.store.end, job_id, self.owner, FAILED, f"{type(exc).__name__}: {exc}")
        finally:
            if self._runs.get(job_id) is run:
                del self._runs[job_id]
            with contextlib.suppress(OSError):
                run.flag_path.unlink()
        log.info("job ended", extra={"fields": {"event": "job_ended", "job": job_id, "kind": kind,
                                                "outcome": outcome, "wall_time": round(time.monotonic() - t0, 3)}})
        return pause

    async def _gone(self, job_id: str) -> bool:
        """Whether the job was deleted (by a client, on this or another process)."""
        try:
            return await asyncio.to_thread(self.store.get, job_id) is None
        except SQLAlchemyError:
            return False

    async def _run_locally(self, run: _Run, todo: list[batch.Task], per_plan: bool) -> None:
        from .tasks import job_call  # the worker module (it imports the request models: not at the top)

        pool = await self._job_pool()
        flag = f"file:{run.flag_path}"
        slots = asyncio.Semaphore(pool.size)
        failure: list[BaseException] = []

        async def one(task: batch.Task) -> None:
            async with slots:
                if run.cancelled or failure:
                    return
                timeout = max(TASK_TIMEOUT_S, task.weight * (MAX_TIME_LIMIT_S + 5.0) if per_plan else 0.0)
                try:
                    rows = await pool.run(job_call, (task.target, task.args, flag), timeout)
                except TaskError as exc:
                    if not run.cancelled:
                        message = batch.last_line(exc.message)
                        if DIED.fullmatch(message):  # e.g. a C library that aborts when an allocation fails
                            message += (" (killed, or out of memory: this server's cap is "
                                        f"{self.settings.job_memory_mb} MiB per job worker, "
                                        "GRASP_PLANNER_JOB_MEMORY_MB)")
                        failure.append(batch.TaskFailed(task, message))
                        run.cancel()  # stop the others: the job has failed
                    return
                except Exception as exc:  # noqa: BLE001 - e.g. TaskTimeout
                    failure.append(batch.TaskFailed(task, str(exc), exc))
                    run.cancel()
                    return
            try:
                saved = await asyncio.to_thread(_retrying, self.store.save_part, run.id, self.owner, task.id,
                                                task.weight, rows)
            except SQLAlchemyError as exc:
                failure.append(_Interrupted(f"saving a part failed: {exc}"))
                run.cancel()
                return
            if not saved:
                run.cancel()  # deleted, cancelled elsewhere or taken over: stop spending on it

        await asyncio.gather(*(one(t) for t in todo))
        if failure:
            run.cancelled = False  # the flag was raised to stop the rest: the job failed (or was interrupted)
            raise failure[0]

    def _dask_client(self) -> Any:
        """The cluster's client (made again if the last one closed: a scheduler restart)."""
        from distributed import Client

        with self._dask_lock:
            if self._dask is None or self._dask.status not in ("running", "connecting", "newly-created"):
                if self._dask is not None:
                    with contextlib.suppress(Exception):
                        self._dask.close()
                self._dask = Client(self.settings.dask_scheduler, timeout="20s", set_as_default=False)
            return self._dask

    def _run_on_dask(self, run: _Run, kind: str, todo: list[batch.Task]) -> None:
        """In a thread: the tasks on the cluster (:func:`planner.batch.runner.run_on_dask`), each finished
        one saved as it arrives. Cancel sets the run's Dask event at once (tasks stop within half
        a second); the futures still queued are cancelled once the loop has left."""
        from distributed import Event

        try:
            client = self._dask_client()
            event = Event(run.dask_flag, client=client)
        except Exception as exc:  # noqa: BLE001 - no scheduler (yet): try again later
            raise _Interrupted(f"the Dask scheduler {self.settings.dask_scheduler} is unreachable ({exc})") from None
        run.dask_cancel = event.set
        if run.cancelled:
            _quietly(event.set)

        def save(task: batch.Task, rows: list[dict[str, Any]]) -> None:
            if not _retrying(self.store.save_part, run.id, self.owner, task.id, task.weight, rows):
                run.cancel()  # deleted, cancelled elsewhere or taken over: stop spending on it

        try:
            batch.run_on_dask(client, todo, run.dask_flag, f"{kind}-{run.id}", save, lambda: run.cancelled, poll=0.2)
        except SQLAlchemyError as exc:
            raise _Interrupted(f"saving a part failed: {exc}") from None
