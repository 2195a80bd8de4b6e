"""A bounded pool of worker processes that can be killed one by one.

``await pool.run(fn, args, timeout)`` runs ``fn(*args)`` in a free worker and returns its value.
The call is sent on the worker's pipe from the event loop and the answer is read there as it
arrives (``loop.add_reader`` on the pipe, whatever is readable, never more: the loop does not
block, and no thread takes part in a call; a trivial call round-trips in about 0.1 ms, against
0.35 ms when each call waited on its pipe in a thread). Idle workers are taken last in, first
out, so sequential calls reuse the worker whose caches are warm. At most
``size`` calls compute and ``queue`` more wait; past that :class:`Overloaded` is raised at once
(the API answers 503). A call still running at its timeout gets :class:`TaskTimeout`: its worker
is killed (SIGKILL, at once) and replaced in the background, so a run-away solve cannot hold the
pool.

Workers fork from a fork server that has preloaded :mod:`api.work.tasks` (numpy, scipy, cvxpy), so a
replacement is ready in milliseconds.
"""

from __future__ import annotations

import asyncio
import contextlib
import gc
import logging
import multiprocessing
import os
import pickle
import struct
import time
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from multiprocessing.connection import Connection
from multiprocessing.reduction import ForkingPickler
from typing import Any

log = logging.getLogger("grasp_planner.api")

#: modules the fork server imports once (every worker inherits them): the tasks and the solvers;
#: the service adds its own (:func:`preload`)
PRELOAD = ["api.work.tasks", "planner.solve.backends.milp"]


def preload(*modules: str) -> None:
    """Have the fork server import ``modules`` too (before it starts; later calls change
    nothing): a worker re-runs its parent's main module, whose imports are then already loaded
    (the service's: 0.8 s less a worker)."""
    PRELOAD.extend(m for m in modules if m not in PRELOAD)
#: one numerical thread per worker: the pool is the parallelism (spinning BLAS threads of several
#: workers would starve each other and the event loop)
THREAD_LIMITS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS")
START_TIMEOUT_S = 120.0
#: CPU priority offset of the workers: a busy machine still answers /health at once
WORKER_NICE = 10
#: ... of the heavy lane's plan workers (api.web.deps.Lanes): the light lane's run at WORKER_NICE and
#: get the CPU first (a light plan during two heavy ones: 33 s before the lanes, bench/lanes.py)
HEAVY_WORKER_NICE = 14
#: ... of the analysis workers (verify, render, kinematics, theory): a heavy check leaves the CPU
#: to plans first
ANALYSIS_WORKER_NICE = 12
#: ... and of the job workers (api.work.jobs): a running sweep leaves the CPU to requests first
JOB_WORKER_NICE = 15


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


def _worker_main(conn: Connection, warmup: Callable[[], Any] | None, nice: int = WORKER_NICE) -> None:
    with contextlib.suppress(OSError):  # solves yield the CPU to the event loop (health, admission)
        os.nice(nice)
    if warmup is not None:
        try:
            warmup()
        except Exception:  # noqa: BLE001 - a cold worker still works
            traceback.print_exc()
    # what the fork server preloaded and the warm-up loaded lives as long as the worker: out of
    # the collector's full passes (each would walk ~65,000 objects, and touch, hence copy, the
    # pages shared with the fork server)
    gc.collect()
    gc.freeze()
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


#: bytes asked of the pipe at a time while a reply arrives (a read returns what is there)
_READ_CHUNK = 1 << 18


class _Call:
    """One call in flight on a worker, driven by the event loop: the reply is read from the pipe
    as it becomes readable (``multiprocessing.Connection``'s framing: a 4-byte big-endian size,
    or -1 and an 8-byte size, then the pickle), so the loop never waits for a slow or stuck worker;
    at the timeout the worker is killed."""

    def __init__(self, worker: _Worker, loop: asyncio.AbstractEventLoop, timeout: float,
                 on_done: Callable[[], None]) -> None:
        assert worker.conn is not None
        self.worker = worker
        self.loop = loop
        self.fd = worker.conn.fileno()
        #: the caller's: cancelling it (the request went away) leaves the call running
        self.future: asyncio.Future[tuple[str, Any]] = loop.create_future()
        self.timeout = timeout
        self.on_done = on_done
        self._finished = False
        self._buf = bytearray()
        self._header = 0  # bytes of the size header once known
        self._size = -1  # bytes of the pickle once known
        loop.add_reader(self.fd, self._readable)
        self._timer = loop.call_later(timeout, self._expired)

    def _readable(self) -> None:
        try:
            chunk = os.read(self.fd, _READ_CHUNK)  # readable: returns what is there, does not wait
        except OSError:
            chunk = b""
        if not chunk:  # EOF: the worker died (killed from outside, out of memory, ...)
            self.worker.abort()
            self.finish(("error", f"worker {self.worker.index} died"))
            return
        self._buf += chunk
        if self._size < 0:
            if len(self._buf) < 4:
                return
            (size,) = struct.unpack("!i", self._buf[:4])
            if size == -1:
                if len(self._buf) < 12:
                    return
                (size,) = struct.unpack("!Q", self._buf[4:12])
                self._header = 12
            else:
                self._header = 4
            self._size = size
        if len(self._buf) < self._header + self._size:
            return
        try:
            reply = pickle.loads(memoryview(self._buf)[self._header:self._header + self._size])
        except Exception:  # noqa: BLE001 - e.g. a value whose class this process cannot import
            reply = ("error", f"worker {self.worker.index}: unreadable reply\n{traceback.format_exc()}")
        self.finish(reply)

    def _expired(self) -> None:
        self.worker.abort()
        self.finish(TaskTimeout(f"still running after {self.timeout:.3g} s: stopped"))

    def finish(self, outcome: tuple[str, Any] | BaseException) -> None:
        """Stop listening, give the worker back (``on_done``), then hand the outcome to the
        caller if it is still there (once)."""
        if self._finished:
            return
        self._finished = True
        self._timer.cancel()
        with contextlib.suppress(ValueError, OSError):  # the fd is already closed
            self.loop.remove_reader(self.fd)
        self._buf = bytearray()
        if self.worker.active is self:
            self.worker.active = None
        self.on_done()
        if self.future.done():  # cancelled
            return
        if isinstance(outcome, BaseException):
            self.future.set_exception(outcome)
        else:
            self.future.set_result(outcome)


class _Worker:
    def __init__(self, ctx: Any, index: int, warmup: Callable[[], Any] | None, nice: int = WORKER_NICE,
                 name: str = "worker") -> None:
        self.nice = nice
        self.name = name
        self.ctx = ctx
        self.index = index
        self.warmup = warmup
        self.process: Any = None
        self.conn: Connection | None = None
        self.failed = False  # killed or found dead: to be reaped and restarted
        self.active: _Call | None = None

    @property
    def alive(self) -> bool:
        return (not self.failed and self.conn is not None and self.process is not None
                and self.process.is_alive())

    def start(self) -> _Worker:
        """(Re)start the process and wait until it is ready (blocking: run it in a thread)."""
        self.kill()  # a previous process of this slot, if any
        parent, child = self.ctx.Pipe()
        proc = self.ctx.Process(target=_worker_main, args=(child, self.warmup, self.nice),
                                name=f"grasp-planner-{self.name}-{self.index}",
                                daemon=not multiprocessing.current_process().daemon)
        proc.start()
        child.close()
        self.process, self.conn, self.failed = proc, parent, False
        if not parent.poll(START_TIMEOUT_S):
            self.kill()
            raise RuntimeError(f"worker {self.index} did not start within {START_TIMEOUT_S:.0f} s")
        parent.recv()
        return self

    def submit(self, loop: asyncio.AbstractEventLoop, fn: Callable[..., Any], args: Sequence[Any],
               timeout: float, on_done: Callable[[], None]) -> asyncio.Future[tuple[str, Any]]:
        """Send ``fn(*args)``; the future gets the reply ``(kind, value)``, or TaskTimeout.
        ``on_done()`` runs when the worker is free again (or dead), before the future is set.
        An unpicklable call raises here, the worker untouched and ``on_done`` not called."""
        assert self.conn is not None and self.active is None
        payload = ForkingPickler.dumps((fn, tuple(args)))
        try:
            # the worker is idle, blocked in recv: the pipe drains as fast as this writes
            self.conn.send_bytes(payload)
        except OSError:  # BrokenPipeError, ConnectionResetError: it died while idle
            self.abort()
            on_done()
            future: asyncio.Future[tuple[str, Any]] = loop.create_future()
            future.set_result(("error", f"worker {self.index} died"))
            return future
        self.active = _Call(self, loop, max(timeout, 0.0), on_done)
        return self.active.future

    def abort(self) -> None:
        """SIGKILL now, without waiting (from the event loop); :meth:`kill` reaps it later."""
        self.failed = True
        if self.process is not None:
            with contextlib.suppress(Exception):
                self.process.kill()

    def kill(self) -> None:
        """Kill, reap and close (blocking for up to 5 s: run it in a thread)."""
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
    picklable function) before it takes calls, so first calls are as fast as later ones, at CPU
    priority offset ``nice`` (the job pool runs lower than the request pool)."""

    def __init__(self, size: int, queue: int, warmup: Callable[[], Any] | None = None,
                 nice: int = WORKER_NICE, name: str = "worker") -> None:
        if size < 1 or queue < 0:
            raise ValueError("a pool needs size >= 1 and queue >= 0")
        self.size = size
        self.queue = queue
        self._ctx: Any = multiprocessing.get_context("forkserver")
        self._workers = [_Worker(self._ctx, i, warmup, nice, name) for i in range(size)]
        self._restarts = ThreadPoolExecutor(max_workers=1, thread_name_prefix="grasp-planner-restart")
        #: last in, first out: sequential calls go to the same worker, whose caches are still warm
        #: (alternating workers made a plan of the primary problem 0.5-1.5 ms slower, bench/http.py)
        self._idle: asyncio.Queue[_Worker] | None = None
        self._inflight = 0
        self._busy = 0
        self._closing = False
        #: workers killed (a deadline, a crash) and started again since the pool started
        self.restarts = 0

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
        self._idle = asyncio.LifoQueue()
        started = await asyncio.gather(*(loop.run_in_executor(None, w.start) for w in self._workers))
        for worker in started:
            self._idle.put_nowait(worker)

    async def close(self) -> None:
        self._closing = True
        for worker in self._workers:  # calls in flight end now, as if their worker had died
            if worker.active is not None:
                worker.active.finish(("error", f"worker {worker.index} stopped: the server is shutting down"))
        loop = asyncio.get_running_loop()
        # a restart under way finishes first (pending ones are dropped), so that its new process
        # is stopped below rather than left behind
        self._restarts.shutdown(wait=False, cancel_futures=True)
        await loop.run_in_executor(None, self._restarts.shutdown, True)
        await asyncio.gather(*(loop.run_in_executor(None, w.stop) for w in self._workers))

    async def run(self, fn: Callable[..., Any], args: Sequence[Any], timeout: float) -> Any:
        """``fn(*args)`` in a worker within ``timeout`` seconds (queueing included)."""
        if self._idle is None:
            raise RuntimeError("the pool is not started")
        if self._inflight >= self.size + self.queue:
            raise Overloaded(f"all {self.size} workers are busy and {self.queue} requests are waiting")
        deadline = time.monotonic() + timeout
        queued = self._inflight - self._busy  # callers already waiting go first
        self._inflight += 1
        try:
            if not queued and not self._idle.empty():
                worker = self._idle.get_nowait()  # the common case: no task, no timer
            else:
                try:
                    worker = await asyncio.wait_for(self._idle.get(), timeout)
                except TimeoutError:
                    raise TaskTimeout(f"no worker became free within {timeout:.3g} s") from None
            left = deadline - time.monotonic()
            if left <= 0:  # the wait used it all: the worker is still good
                self._idle.put_nowait(worker)
                raise TaskTimeout(f"no worker became free within {timeout:.3g} s")
            self._busy += 1
            try:
                call = worker.submit(asyncio.get_running_loop(), fn, args, left, lambda: self._release(worker))
            except BaseException:
                self._release(worker)
                raise
            # cancelled (the client went away): the call runs on, its worker is given back when it ends
            kind, value = await call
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
        if self._closing:
            return
        log.warning("restarting worker %d", worker.index)
        self.restarts += 1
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
                return worker.start()  # reaps the killed process first
            except RuntimeError:
                if attempt == 4:
                    raise
                time.sleep(1.0)
        return worker  # unreachable
