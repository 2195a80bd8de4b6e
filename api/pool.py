"""A bounded pool of worker processes that can be killed one by one.

``await pool.run(fn, args, timeout)`` runs ``fn(*args)`` in a free worker and returns its value;
the event loop never blocks (each call waits on its worker's pipe in a thread). At most
``size`` calls compute and ``queue`` more wait; past that :class:`Overloaded` is raised at once
(the API answers 503). A call still running at its timeout gets :class:`TaskTimeout`: its worker
is killed and replaced in the background, so a run-away solve cannot hold the pool.

Workers fork from a fork server that has preloaded :mod:`api.tasks` (numpy, scipy, cvxpy), so a
replacement is ready in milliseconds.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import multiprocessing
import os
import time
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from multiprocessing.connection import Connection
from typing import Any

log = logging.getLogger("grasp_planner.api")

#: modules the fork server imports once (every worker inherits them)
PRELOAD = ["api.tasks", "planner.backends.milp"]
#: one numerical thread per worker: the pool is the parallelism (spinning BLAS threads of several
#: workers would starve each other and the event loop)
THREAD_LIMITS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS")
START_TIMEOUT_S = 120.0
#: CPU priority offset of the workers: a busy machine still answers /health at once
WORKER_NICE = 10


class Overloaded(Exception):
    """Every worker is busy and the queue is full."""


class TaskTimeout(Exception):
    """The call did not finish in time (its worker was killed and is being replaced)."""


class TaskError(Exception):
    """The task raised: ``kind`` is "value_error" (ValueError or ArithmeticError: bad input) or
    "error" (anything else: a server bug)."""

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(message)
        self.kind = kind
        self.message = message


def _worker_main(conn: Connection, warmup: Callable[[], Any] | None) -> None:
    with contextlib.suppress(OSError):  # solves yield the CPU to the event loop (health, admission)
        os.nice(WORKER_NICE)
    if warmup is not None:
        try:
            warmup()
        except Exception:  # noqa: BLE001 - a cold worker still works
            traceback.print_exc()
    conn.send(("ready", None))
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):  # the server went away
            return
        if msg is None:
            return
        fn, args = msg
        try:
            reply: tuple[str, Any] = ("ok", fn(*args))
        except ValueError as exc:
            reply = ("value_error", str(exc))
        except ArithmeticError as exc:  # e.g. an angle so small that pi / omega overflows
            reply = ("value_error", f"numerically out of range ({type(exc).__name__}: {exc})")
        except Exception:  # noqa: BLE001 - reported to the server, which logs it and answers 500
            reply = ("error", traceback.format_exc())
        try:
            conn.send(reply)
        except Exception:  # noqa: BLE001 - e.g. an unpicklable value
            conn.send(("error", traceback.format_exc()))


class _Worker:
    def __init__(self, ctx: Any, index: int, warmup: Callable[[], Any] | None) -> None:
        self.ctx = ctx
        self.index = index
        self.warmup = warmup
        self.process: Any = None
        self.conn: Connection | None = None

    @property
    def alive(self) -> bool:
        return self.conn is not None and self.process is not None and self.process.is_alive()

    def start(self) -> _Worker:
        parent, child = self.ctx.Pipe()
        proc = self.ctx.Process(target=_worker_main, args=(child, self.warmup),
                                name=f"grasp-planner-worker-{self.index}",
                                daemon=not multiprocessing.current_process().daemon)
        proc.start()
        child.close()
        self.process, self.conn = proc, parent
        if not parent.poll(START_TIMEOUT_S):
            self.kill()
            raise RuntimeError(f"worker {self.index} did not start within {START_TIMEOUT_S:.0f} s")
        parent.recv()
        return self

    def call(self, fn: Callable[..., Any], args: Sequence[Any], timeout: float) -> tuple[str, Any]:
        assert self.conn is not None
        try:
            self.conn.send((fn, tuple(args)))
            if self.conn.poll(max(timeout, 0.0)):
                return self.conn.recv()
        except (EOFError, OSError, BrokenPipeError):
            self.kill()
            return ("error", f"worker {self.index} died")
        self.kill()
        raise TaskTimeout(f"still running after {timeout:.3g} s: stopped")

    def kill(self) -> None:
        proc, conn = self.process, self.conn
        self.process = self.conn = None
        if proc is not None and proc.is_alive():
            proc.kill()
        if proc is not None:
            proc.join(5)
        if conn is not None:
            conn.close()

    def stop(self) -> None:
        if self.conn is not None:
            with contextlib.suppress(Exception):
                self.conn.send(None)
            if self.process is not None:
                self.process.join(2)
        self.kill()


class WorkerPool:
    """``size`` workers, ``queue`` waiting calls at most; each worker runs ``warmup()`` (a
    picklable function) before it takes calls, so first calls are as fast as later ones."""

    def __init__(self, size: int, queue: int, warmup: Callable[[], Any] | None = None) -> None:
        if size < 1 or queue < 0:
            raise ValueError("a pool needs size >= 1 and queue >= 0")
        self.size = size
        self.queue = queue
        self._ctx: Any = multiprocessing.get_context("forkserver")
        self._workers = [_Worker(self._ctx, i, warmup) for i in range(size)]
        self._calls = ThreadPoolExecutor(max_workers=size, thread_name_prefix="grasp-planner-call")
        self._restarts = ThreadPoolExecutor(max_workers=1, thread_name_prefix="grasp-planner-restart")
        self._idle: asyncio.Queue[_Worker] | None = None
        self._inflight = 0
        self._busy = 0

    @property
    def busy(self) -> int:
        """Calls being computed."""
        return self._busy

    @property
    def idle(self) -> int:
        """Workers ready for a call now."""
        return self._idle.qsize() if self._idle is not None else 0

    @property
    def waiting(self) -> int:
        """Calls waiting for a worker."""
        return self._inflight - self._busy

    async def start(self) -> None:
        """Start every worker (in parallel) and wait until they are ready."""
        for name in THREAD_LIMITS:  # read by the fork server when it starts and imports numpy
            os.environ.setdefault(name, "1")
        with contextlib.suppress(RuntimeError, ValueError):  # already started / not forkserver
            self._ctx.set_forkserver_preload(PRELOAD)  # type: ignore[attr-defined]
        loop = asyncio.get_running_loop()
        self._idle = asyncio.Queue()
        started = await asyncio.gather(*(loop.run_in_executor(None, w.start) for w in self._workers))
        for worker in started:
            self._idle.put_nowait(worker)

    async def close(self) -> None:
        loop = asyncio.get_running_loop()
        await asyncio.gather(*(loop.run_in_executor(None, w.stop) for w in self._workers))
        self._calls.shutdown(wait=False, cancel_futures=True)
        self._restarts.shutdown(wait=False, cancel_futures=True)

    async def run(self, fn: Callable[..., Any], args: Sequence[Any], timeout: float) -> Any:
        """``fn(*args)`` in a worker within ``timeout`` seconds (queueing included)."""
        if self._idle is None:
            raise RuntimeError("the pool is not started")
        if self._inflight >= self.size + self.queue:
            raise Overloaded(f"all {self.size} workers are busy and {self.queue} requests are waiting")
        deadline = time.monotonic() + timeout
        self._inflight += 1
        try:
            try:
                worker = await asyncio.wait_for(self._idle.get(), timeout)
            except TimeoutError:
                raise TaskTimeout(f"no worker became free within {timeout:.3g} s") from None
            self._busy += 1
            loop = asyncio.get_running_loop()
            call = loop.run_in_executor(self._calls, worker.call, fn, args, deadline - time.monotonic())
            call.add_done_callback(lambda _f: self._release(worker))
            kind, value = await asyncio.shield(call)
        finally:
            self._inflight -= 1
        if kind == "ok":
            return value
        raise TaskError(kind, value)

    def _release(self, worker: _Worker) -> None:
        """Give the worker back once its call is over (also when the request was cancelled)."""
        self._busy -= 1
        assert self._idle is not None
        if worker.alive:
            self._idle.put_nowait(worker)
            return
        log.warning("restarting worker %d", worker.index)
        idle = self._idle
        loop = asyncio.get_running_loop()

        def restarted(fut: asyncio.Future[Any]) -> None:
            if fut.cancelled():  # the pool is closing
                return
            if fut.exception() is not None:
                log.error("worker %d failed to restart: %s", worker.index, fut.exception())
            else:
                idle.put_nowait(worker)

        loop.run_in_executor(self._restarts, self._restart, worker).add_done_callback(restarted)

    @staticmethod
    def _restart(worker: _Worker) -> _Worker:
        for attempt in range(5):
            try:
                return worker.start()
            except RuntimeError:
                if attempt == 4:
                    raise
                time.sleep(1.0)
        return worker  # unreachable
