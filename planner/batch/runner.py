"""Batch jobs on Dask (docs/contract.md, batch work): independent tasks, parts written as they finish, resumable.

A job is a list of :class:`Task` (an id, a module-level function and its arguments) whose
results are lists of rows. :func:`run_job` runs them on ``dask.distributed``: by default on a
:class:`~distributed.LocalCluster` of ``workers`` processes on this machine (one thread each),
or on an existing cluster (``scheduler="tcp://host:port"``). Dask retries a task whose worker
died (``retries``), so a lost worker costs a re-run, not rows. Its submit loop,
:func:`run_on_dask`, is also the one the service's jobs (:mod:`api.work.jobs`) run on a cluster.

Loss-free and resumable: the client (this process, also with a remote scheduler) writes each
finished task's rows to ``OUT.parts/part-<task>.parquet`` atomically (a temporary file, then
``os.replace``), next to a manifest naming the job (its kind and the hash of its spec). With
``resume=True`` a task whose part exists is not run again; without it a previous parts
directory of the same output is cleared first, and one of another job is refused. When every
task is done, the parts are merged, in task order, into ``OUT`` (Parquet; CSV or JSON lines by
the extension ``.csv`` / ``.jsonl``) and the parts directory is removed.

Cancellation: ``Ctrl-C`` sets a Dask ``Event`` named after the job (the service's jobs, :mod:`api.work.jobs`,
use the same flag, or a file);
long tasks poll it through :class:`CancelFlag` (at most every half second) and stop, the
client cancels what is queued, and the finished parts stay for ``resume``.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import shutil
import signal
import sys
import threading
import time
import uuid
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

MANIFEST = "manifest.json"
FORMATS = {".parquet": "parquet", ".csv": "csv", ".jsonl": "jsonl", ".ndjson": "jsonl"}


@dataclass(frozen=True)
class Task:
    """One unit of work: ``target(*args, cancel=flag)`` returns rows. ``target`` is a module-level
    function (pickled by reference)."""

    id: str
    target: Callable[..., list[dict[str, Any]]]
    args: tuple[Any, ...]
    weight: int = 1  # what it counts for in the progress bar (points of a sweep)


def call(target: Callable[..., list[dict[str, Any]]], args: tuple[Any, ...],
         flag_name: str | None) -> list[dict[str, Any]]:
    """What a worker runs: the task's function, with the job's cancellation flag."""
    return target(*args, cancel=CancelFlag(flag_name) if flag_name else None)


class TaskFailed(Exception):
    """A task raised ``error`` (or failed in a worker pool with ``message``): the job fails."""

    def __init__(self, task: Task, message: str, error: BaseException | None = None) -> None:
        super().__init__(f"task {task.id}: {message}")
        self.task = task
        self.error = error


class ClusterLost(ConnectionError):
    """The Dask cluster dropped a task or went away: not the task's fault (run it again later)."""


def last_line(message: str) -> str:
    """The last non-blank line of an error message (of a traceback: the exception)."""
    lines = [line for line in message.strip().splitlines() if line.strip()]
    return lines[-1].strip() if lines else message


class CancelFlag:
    """A callable that says whether the job was cancelled, looked up at most every ``every``
    seconds so that polling costs nothing: a Dask ``Event`` named ``name``, or, for a name
    ``file:PATH`` (the service's own job workers, on one machine), whether ``PATH`` exists."""

    def __init__(self, name: str, every: float = 0.5) -> None:
        self.name = name
        self.every = every
        self._next = 0.0
        self._event: Any = None
        self._set = False
        self._parent = os.getppid()

    def __call__(self) -> bool:
        if self._set:
            return True
        now = time.monotonic()
        if now < self._next:
            return False
        self._next = now + self.every
        if self.name.startswith("file:"):  # an orphan (its server died) stops as well
            self._set = os.path.exists(self.name[5:]) or os.getppid() != self._parent
            return self._set
        try:
            if self._event is None:
                from distributed import Event

                self._event = Event(self.name)
            self._set = bool(self._event.is_set())
        except (ValueError, RuntimeError, OSError):
            return False  # no client here (run outside Dask): never cancelled
        return self._set


@dataclass
class Summary:
    """What a job did: for the CLI's last lines and the tests."""

    output: str
    rows: int
    tasks: int
    tasks_run: int
    tasks_resumed: int
    workers: int
    wall_time: float
    counts: dict[str, int] = field(default_factory=dict)
    cancelled: bool = False
    #: what else the user should read (a design's evaluations file, its regime note)
    notes: list[str] = field(default_factory=list)

    def lines(self) -> list[str]:
        by = ", ".join(f"{k}: {v}" for k, v in sorted(self.counts.items()))
        head = "cancelled" if self.cancelled else f"wrote {self.rows} rows to {self.output}"
        return [f"{head} in {self.wall_time:.1f} s on {self.workers} worker(s)",
                f"tasks: {self.tasks} ({self.tasks_run} run, {self.tasks_resumed} resumed from parts)",
                f"rows by status: {by}" if by else "rows by status: none", *self.notes]


def spec_hash(kind: str, spec: Any) -> str:
    return hashlib.sha256(json.dumps([kind, spec], sort_keys=True, default=str).encode()).hexdigest()[:16]


def parts_dir(output: str | os.PathLike[str]) -> Path:
    p = Path(output)
    return p.with_name(p.name + ".parts")


def _format(output: str | os.PathLike[str]) -> str:
    ext = Path(output).suffix.lower()
    if ext not in FORMATS:
        raise ValueError(f"output {str(output)!r}: the extension must be one of {', '.join(FORMATS)}")
    return FORMATS[ext]


#: the Parquet schema metadata key naming the columns written as JSON text (lists and objects)
JSON_COLUMNS_KEY = b"grasp_planner.json_columns"


def dumps(value: Any) -> str:
    """``json.dumps(value)``, with a fast path for a list of plain ints or of finite floats (the
    catalog's alphas and contacts: the same text, float.__repr__ being json's)."""
    if type(value) is list:
        if all(type(x) is int for x in value):
            return "[" + ", ".join(map(int.__repr__, value)) + "]"
        if all(type(x) is float and -math.inf < x < math.inf for x in value):
            return "[" + ", ".join(map(float.__repr__, value)) + "]"
    return json.dumps(value)


def flat_columns(rows: list[dict[str, Any]]) -> tuple[dict[str, list[Any]], list[str]]:
    """The rows as columns (every key of any row; a missing cell is None) for a format without
    nesting: every list or object cell as JSON text; and the columns that had one. A column
    whose values mix types (``[2, "x"]``) goes as JSON text too."""
    keys = list(dict.fromkeys(k for r in rows for k in r))
    columns: dict[str, list[Any]] = {}
    nested: list[str] = []
    for k in keys:
        col = [r.get(k) for r in rows]
        types = {float if t is int else t for t in set(map(type, col))} - {type(None)}
        if len(types) > 1 or any(issubclass(t, (list, dict)) for t in types):
            nested.append(k)
            col = [None if v is None else dumps(v) for v in col]
        columns[k] = col
    return columns, nested


def flat(rows: list[dict[str, Any]]) -> tuple[list[dict[str, Any]], list[str]]:
    """:func:`flat_columns` as rows (each row keeps its own keys)."""
    columns, nested = flat_columns(rows)
    if not nested:
        return rows, []
    return [{**r, **{k: columns[k][i] for k in nested if k in r}} for i, r in enumerate(rows)], nested


def parquet_table(rows: list[dict[str, Any]]) -> Any:
    """The rows as a pyarrow table: list and object cells (and mixed columns) as JSON text,
    named in the schema metadata (:data:`JSON_COLUMNS_KEY`), so :func:`read_rows` gives them
    back nested."""
    import pyarrow as pa

    columns, nested = flat_columns(rows)
    table = pa.table(columns) if rows else pa.table({})
    if nested:
        table = table.replace_schema_metadata({**(table.schema.metadata or {}),
                                               JSON_COLUMNS_KEY: json.dumps(nested).encode()})
    return table


def _write_rows(path: Path, rows: list[dict[str, Any]], fmt: str = "parquet") -> None:
    """Rows to a file, atomically (a temporary file beside it, then a rename). JSON lines keep
    list and object cells nested; Parquet and CSV hold them as JSON text (Parquet names those
    columns in its schema metadata, so :func:`read_rows` gives them back nested)."""
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}.tmp")
    if fmt == "parquet":
        import pyarrow.parquet as pq

        pq.write_table(parquet_table(rows), tmp)
    elif fmt == "csv":
        import csv

        out, _cols = flat(rows)
        cols = list(dict.fromkeys(k for r in out for k in r))  # every row's keys (a missing cell is empty)
        with open(tmp, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=cols)
            w.writeheader()
            for r in out:
                w.writerow({k: ("" if v is None else v) for k, v in r.items()})
    else:
        with open(tmp, "w") as fh:
            for r in rows:
                fh.write(json.dumps(r) + "\n")
    os.replace(tmp, path)


def read_rows(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The rows of a job output or part (Parquet, CSV or JSON lines); list and object cells
    nested, except in CSV (JSON text there)."""
    fmt = _format(path) if Path(path).suffix.lower() in FORMATS else "parquet"
    if fmt == "parquet":
        import pyarrow.parquet as pq

        table = pq.read_table(path)
        cols = json.loads((table.schema.metadata or {}).get(JSON_COLUMNS_KEY, b"[]"))
        rows = table.to_pylist()
        if cols:
            for r in rows:
                for k in cols:
                    if isinstance(r.get(k), str):
                        r[k] = json.loads(r[k])
        return rows
    if fmt == "jsonl":
        with open(path) as fh:
            return [json.loads(line) for line in fh if line.strip()]
    import csv

    with open(path, newline="") as fh:  # CSV has no null: an empty cell is None (as it was written)
        return [{k: (None if v == "" else v) for k, v in row.items()} for row in csv.DictReader(fh)]


def _part_path(pdir: Path, task: Task) -> Path:
    return pdir / f"part-{task.id}.parquet"


def _prepare(pdir: Path, kind: str, digest: str, resume: bool) -> None:
    man = pdir / MANIFEST
    if pdir.exists():
        try:
            old = json.loads(man.read_text())
        except (OSError, ValueError):
            old = {}
        if old.get("hash") not in (None, digest):
            raise ValueError(f"{pdir} holds the parts of another job ({old.get('kind')}, {old.get('hash')}); "
                             "remove it or choose another output")
        if not resume:
            shutil.rmtree(pdir)
    pdir.mkdir(parents=True, exist_ok=True)
    if not man.exists():
        man.write_text(json.dumps({"kind": kind, "hash": digest}))


def _client(workers: int | None, scheduler: str | None):
    import warnings

    from distributed import Client, LocalCluster

    # a worker whose default diagnostics port is taken picks another one; not the user's business
    warnings.filterwarnings("ignore", message="Port .* is already in use")
    import dask

    # the workers' statistical profiler samples every thread's stack every 10 ms: on pure-Python
    # tasks that costs ~25 % of the throughput (2500 K = 12 points, 1 worker: 11.5 s -> 9.0 s)
    dask.config.set({"distributed.worker.profile.enabled": False})

    if scheduler:
        return Client(scheduler, timeout="20s"), None
    n = max(1, int(workers or os.cpu_count() or 1))
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                           host="127.0.0.1", silence_logs=40)
    return Client(cluster), cluster


def _cluster_errors() -> tuple[type[BaseException], ...]:
    """What a future or the client raises when the cluster, not the task, failed (CommClosedError
    and TimeoutError are OSErrors)."""
    from distributed import CancelledError
    from distributed.client import ClosedClientError

    return (CancelledError, OSError, ClosedClientError)


def run_on_dask(client: Any, tasks: Sequence[Task], flag: str, key: str,
                on_part: Callable[[Task, list[dict[str, Any]]], None], stop: Callable[[], bool], *,
                retries: int = 3, poll: float = 0.05) -> None:
    """Run ``tasks`` on ``client``'s cluster (:func:`call` with the Dask ``Event`` named ``flag``,
    keys ``f"{key}-{task.id}"``) and pass each finished task's rows to ``on_part(task, rows)`` as
    it arrives, until all are done or ``stop()``, which also sets the event. Futures not finished
    are cancelled. Raises TaskFailed, or ClusterLost (a future cancelled, a connection error, the
    client no longer running)."""
    from distributed import Event

    lost = _cluster_errors()
    try:
        pending = {client.submit(call, t.target, t.args, flag, key=f"{key}-{t.id}", retries=retries,
                                 pure=False): t for t in tasks}
    except lost as exc:
        raise ClusterLost(f"submitting to the Dask scheduler failed ({exc})") from None
    try:
        while pending and not stop():
            finished = [f for f in pending if f.done()]  # local state: no round trip to the scheduler
            if not finished:
                if client.status not in ("running", "connecting"):
                    raise ClusterLost(f"the Dask client is {client.status} (scheduler lost?)")
                time.sleep(poll)
                continue
            for fut in finished:
                if stop():
                    break
                task = pending.pop(fut)
                try:
                    rows = fut.result(timeout=60)
                except Exception as exc:  # noqa: BLE001 - the task's error, or the cluster's
                    if stop():
                        break
                    if fut.status == "cancelled" or isinstance(exc, lost) or client.status != "running":
                        raise ClusterLost(f"the Dask cluster dropped task {task.id} ({last_line(str(exc))})") \
                            from None
                    raise TaskFailed(task, last_line(str(exc)), exc) from exc
                on_part(task, rows)
                fut.release()
        if stop():
            with contextlib.suppress(Exception):
                Event(flag, client=client).set()
    finally:
        if pending:
            with contextlib.suppress(Exception):
                client.cancel(list(pending))


def _row_label(row: dict[str, Any]) -> str:
    return str(row.get("status") or row.get("kind") or ("error" if row.get("error") else "none"))


class Runner:
    """One batch job's parts directory, progress bar and (started when first needed) Dask client,
    for jobs that run their tasks in several rounds (a design search asks its trials in batches);
    :func:`run_job` is one round. ``run(tasks)`` runs the tasks without a part and returns every
    task's rows; ``finish(rows)`` writes the output and removes the parts. Use it as a context
    manager: the client and the cluster close, the Ctrl-C handler is restored."""

    def __init__(self, kind: str, spec: Any, output: str | os.PathLike[str], *, workers: int | None = None,
                 scheduler: str | None = None, resume: bool = False, progress: bool | None = None,
                 retries: int = 3, unit: str = "task", total: int = 0,
                 on_part: Callable[[Task, list[dict[str, Any]]], None] | None = None) -> None:
        self.t0 = time.monotonic()
        self.kind = kind
        self.output = output
        self.fmt = _format(output)
        self.pdir = parts_dir(output)
        self.digest = spec_hash(kind, spec)
        _prepare(self.pdir, kind, self.digest, resume)
        self.workers, self.scheduler, self.retries, self.on_part = workers, scheduler, retries, on_part
        if progress is None:
            progress = sys.stderr.isatty()
        from tqdm import tqdm

        self.bar = tqdm(total=total, unit=unit, disable=not progress, file=sys.stderr, dynamic_ncols=True, desc=kind)
        self.tasks_seen: set[str] = set()
        self.tasks_run = 0
        self.tasks_resumed = 0
        self.workers_used = 0
        self.interrupted = threading.Event()
        self._previous: Any = None
        self.client: Any = None
        self.cluster: Any = None

    def __enter__(self) -> Runner:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def catch_interrupts(self) -> None:
        """From now on Ctrl-C sets a flag that :meth:`run` looks at (a KeyboardInterrupt raised
        wherever the main thread happens to be, inside distributed's own waits, could be
        swallowed there); :meth:`close` puts the previous handler back."""
        if self._previous is None and threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, lambda _sig, _frame: self.interrupted.set())

    def _start(self) -> None:
        self.catch_interrupts()
        self.client, self.cluster = _client(self.workers, self.scheduler)
        self.workers_used = len(self.client.scheduler_info().get("workers", {}))

    def close(self) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None
        if self.client is not None:
            self.client.close()
            self.client = None
        if self.cluster is not None:
            self.cluster.close()
            self.cluster = None
        self.bar.close()

    def run(self, tasks: Sequence[Task]) -> list[list[dict[str, Any]]]:
        """Run the tasks that have no part yet; every task's rows, in task order. Raises what a
        task raised, ClusterLost, or KeyboardInterrupt after a cancellation (the parts stay)."""
        if self.interrupted.is_set():
            raise KeyboardInterrupt(f"{self.kind} cancelled; finished parts are in {self.pdir} "
                                    "(run again with --resume)")
        new = [t for t in tasks if t.id not in self.tasks_seen]
        self.tasks_seen.update(t.id for t in new)
        done = {t.id for t in new if _part_path(self.pdir, t).exists()}
        todo = [t for t in new if t.id not in done]
        self.tasks_resumed += len(done)
        self.bar.update(sum(t.weight for t in new if t.id in done))
        if todo:
            if self.client is None:
                self._start()

            def save(task: Task, rows: list[dict[str, Any]]) -> None:
                _write_rows(_part_path(self.pdir, task), rows)
                if self.on_part is not None:
                    self.on_part(task, rows)
                self.bar.update(task.weight)

            try:
                run_on_dask(self.client, todo, f"grasp-planner-cancel-{self.digest}-{uuid.uuid4().hex[:8]}",
                            f"{self.kind}-{self.digest}", save, self.interrupted.is_set, retries=self.retries)
            except TaskFailed as exc:
                raise (exc.error or exc) from None  # what the task raised, as run in this process
            self.tasks_run += len(todo)
            self.workers_used = max(self.workers_used, len(self.client.scheduler_info().get("workers", {})))
            if self.interrupted.is_set():
                raise KeyboardInterrupt(f"{self.kind} cancelled; finished parts are in {self.pdir} "
                                        "(run again with --resume)")
        # every task's rows as its part holds them (run now or resumed: the same types and keys)
        return [read_rows(_part_path(self.pdir, t)) for t in tasks]

    def finish(self, rows: list[dict[str, Any]], label: Callable[[dict[str, Any]], str] | None = None) -> Summary:
        """Write the output, remove the parts; what the job did."""
        self.close()
        _write_rows(Path(self.output), rows, self.fmt)
        shutil.rmtree(self.pdir, ignore_errors=True)
        counts = Counter((label or _row_label)(r) for r in rows)
        return Summary(str(self.output), len(rows), len(self.tasks_seen), self.tasks_run, self.tasks_resumed,
                       self.workers_used, time.monotonic() - self.t0, dict(counts))


def run_job(kind: str, spec: Any, tasks: Sequence[Task], output: str | os.PathLike[str], *,
            merge: Callable[[list[list[dict[str, Any]]]], list[dict[str, Any]]],
            label: Callable[[dict[str, Any]], str] | None = None, **kw: Any) -> Summary:
    """Run ``tasks`` on Dask and write the merged rows to ``output`` (see the module docstring).

    ``merge`` turns the per-task row lists (in task order) into the final rows; ``label(row)``
    what the summary counts rows by (default: their status, or kind). ``kw``: :class:`Runner`'s
    (``workers``, ``scheduler``, ``resume``, ``progress``: a tqdm bar on stderr, default when
    stderr is a terminal, counting ``unit``s, the task weights; ``retries``, ``on_part``).
    Raises what a task raised, ClusterLost, or KeyboardInterrupt after a cancellation (the
    finished parts are kept)."""
    with Runner(kind, spec, output, total=sum(t.weight for t in tasks), **kw) as runner:
        return runner.finish(merge(runner.run(tasks)), label)
