"""The job store: job records, the finished parts of running jobs and the rows of finished ones,
in a database through SQLAlchemy (Core; no ORM).

SQLite by default (``jobs.sqlite3`` in ``GRASP_PLANNER_DATA_DIR``, WAL journal, ``synchronous=NORMAL``,
a busy timeout), any SQLAlchemy URL otherwise (``GRASP_PLANNER_DATABASE_URL``; PostgreSQL with
``pip install ".[postgres]"`` and ``postgresql+psycopg://...``): only portable types and
statements are used.

Tables:

* ``jobs``: one row per job (id, kind, spec, status, progress, timestamps, error, the plan result,
  the token name that submitted it, the owner process that runs it and its heartbeat, a
  cancellation request);
* ``job_parts``: the rows of each finished task of a running job (zlib-compressed JSON), written
  in one transaction with the job's progress: a task's rows are there once or not at all;
* ``job_rows``: the merged table of a finished sweep or catalog, one row each, for paging;
* ``job_locks``: one row, the lock that makes a submission's and a claim's count-then-write atomic.

Every write that belongs to a running job names its owner (``WHERE status = 'running' AND owner = ?``):
once a job was taken over (its owner died and it was queued again) or deleted, the old owner's
writes change nothing. All methods are synchronous (the service calls them in a thread).
"""

from __future__ import annotations

import json
import os
import time
import zlib
from collections.abc import Iterable
from typing import Any

from sqlalchemy import (
    Boolean,
    Column,
    Float,
    Integer,
    LargeBinary,
    MetaData,
    String,
    Table,
    Text,
    and_,
    create_engine,
    delete,
    event,
    func,
    insert,
    inspect,
    select,
    true,
    update,
)
from sqlalchemy.engine import Engine
from sqlalchemy.exc import IntegrityError, SQLAlchemyError

from .config import DEFAULT_NAME

QUEUED, RUNNING, DONE, FAILED, CANCELLED = "queued", "running", "done", "failed", "cancelled"
FINISHED = (DONE, FAILED, CANCELLED)
STATUSES = (QUEUED, RUNNING, DONE, FAILED, CANCELLED)

metadata = MetaData()

jobs = Table(
    "jobs", metadata,
    Column("id", String(64), primary_key=True),
    Column("kind", String(16), nullable=False),
    Column("spec", Text, nullable=False),
    Column("status", String(16), nullable=False, index=True),
    Column("created_at", Float, nullable=False, index=True),
    Column("started_at", Float),
    Column("finished_at", Float),
    Column("done", Integer, nullable=False, default=0),
    Column("total", Integer, nullable=False),
    Column("unit", String(16), nullable=False),
    Column("error", Text),
    Column("result", Text),
    Column("row_count", Integer),
    Column("cancel_requested", Boolean, nullable=False, default=False),
    Column("owner", String(128)),
    Column("heartbeat_at", Float),
    Column("runs", Integer, nullable=False, default=0),
    # the token name that submitted it (None: no tokens were configured); not the owner process
    Column("submitted_by", String(128), index=True),
)
job_locks = Table(
    "job_locks", metadata,
    Column("name", String(32), primary_key=True),
    Column("n", Integer, nullable=False, default=0),
)
#: the lock row that serialises submissions and claims (:meth:`Store._lock`)
QUEUE_LOCK = "queue"

#: columns added after the first release, each with its DDL type: :meth:`Store.init` adds those missing
ADDED_COLUMNS = {"submitted_by": "VARCHAR(128)"}

job_parts = Table(
    "job_parts", metadata,
    Column("job_id", String(64), primary_key=True),
    Column("task_id", String(200), primary_key=True),
    Column("weight", Integer, nullable=False),
    Column("rows", LargeBinary, nullable=False),
)

job_rows = Table(
    "job_rows", metadata,
    Column("job_id", String(64), primary_key=True),
    Column("idx", Integer, primary_key=True),
    Column("row", Text, nullable=False),
)

_PUBLIC = ("id", "kind", "status", "created_at", "started_at", "finished_at", "done", "total", "unit", "error",
           "row_count", "cancel_requested", "runs", "submitted_by")
#: whose a job is, for the per-name rules: a job stored before names (or without tokens) is ``default``'s
_NAME = func.coalesce(jobs.c.submitted_by, DEFAULT_NAME)


class NameFull(Exception):
    """A token name has as many jobs queued as it may (:meth:`Store.create`)."""


def sqlite_url(data_dir: str) -> str:
    path = os.path.join(os.path.abspath(os.path.expanduser(data_dir)), "jobs.sqlite3")
    return f"sqlite:///{path}"


def _pack(rows: list[dict[str, Any]]) -> bytes:
    return zlib.compress(json.dumps(rows, allow_nan=False).encode(), 1)


def _unpack(blob: bytes) -> list[dict[str, Any]]:
    return json.loads(zlib.decompress(blob))


class Store:
    """The job tables behind ``url`` (created if missing)."""

    def __init__(self, url: str) -> None:
        self.url = url
        self.engine: Engine = self._engine(url)

    @staticmethod
    def _engine(url: str) -> Engine:
        if url.startswith("sqlite"):
            path = url.split("///", 1)[-1]
            if path and path != ":memory:":
                os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
            engine = create_engine(url, connect_args={"check_same_thread": False, "timeout": 10})

            @event.listens_for(engine, "connect")
            def _pragmas(conn: Any, _record: Any) -> None:
                cur = conn.cursor()
                cur.execute("PRAGMA journal_mode=WAL")
                cur.execute("PRAGMA synchronous=NORMAL")
                cur.execute("PRAGMA busy_timeout=10000")
                cur.close()

            return engine
        return create_engine(url, pool_pre_ping=True)

    def init(self) -> None:
        """Create the tables that are missing (two processes starting together may race: the
        loser finds them made)."""
        for attempt in range(3):
            try:
                metadata.create_all(self.engine)
                self._add_columns()
                self._add_lock_row()
                return
            except SQLAlchemyError:  # SQLite: "already exists"; PostgreSQL: a unique violation
                if attempt == 2:
                    raise
                time.sleep(0.2)

    def _add_lock_row(self) -> None:
        with self.engine.begin() as conn:
            if conn.execute(select(job_locks.c.name).where(job_locks.c.name == QUEUE_LOCK)).first() is None:
                conn.execute(insert(job_locks).values(name=QUEUE_LOCK, n=0))  # a racing init: IntegrityError, retried

    @staticmethod
    def _lock(conn: Any) -> None:
        """Take the queue's lock for the rest of the transaction, as its first statement: a write
        to one row (PostgreSQL: a row lock; SQLite: the database's write lock, taken before any
        read, so no stale snapshot). Submissions and claims then count and write one at a time:
        the queued-job limits and the per-name running limit hold under concurrent processes."""
        conn.execute(update(job_locks).where(job_locks.c.name == QUEUE_LOCK).values(n=job_locks.c.n + 1))

    def _add_columns(self) -> None:
        """Columns of :data:`ADDED_COLUMNS` missing from a store made by an older release (nullable:
        old rows read as None)."""
        have = {c["name"] for c in inspect(self.engine).get_columns("jobs")}
        for name, ddl in ADDED_COLUMNS.items():
            if name not in have:
                with self.engine.begin() as conn:
                    conn.exec_driver_sql(f"ALTER TABLE jobs ADD COLUMN {name} {ddl}")

    def describe(self) -> str:
        """The URL without its password (for the logs)."""
        return self.engine.url.render_as_string(hide_password=True)

    def journal_mode(self) -> str | None:
        if self.engine.dialect.name != "sqlite":
            return None
        with self.engine.connect() as conn:
            return str(conn.exec_driver_sql("PRAGMA journal_mode").scalar())

    def close(self) -> None:
        self.engine.dispose()

    # -- records -------------------------------------------------------------------------------

    def create(self, job_id: str, kind: str, spec: Any, total: int, unit: str, max_queued: int,
               submitted_by: str | None = None, max_queued_per_name: int | None = None) -> dict[str, Any] | None:
        """A queued job's record; None (nothing written) when ``max_queued`` jobs are queued already;
        :class:`NameFull` when ``max_queued_per_name`` of its token name's are."""
        record = {"id": job_id, "kind": kind, "status": QUEUED, "created_at": time.time(), "started_at": None,
                  "finished_at": None, "done": 0, "total": total, "unit": unit, "error": None, "row_count": None,
                  "cancel_requested": False, "runs": 0, "submitted_by": submitted_by}
        with self.engine.begin() as conn:
            self._lock(conn)
            queued = conn.execute(select(func.count()).select_from(jobs).where(jobs.c.status == QUEUED)).scalar_one()
            if queued >= max_queued:
                return None
            if max_queued_per_name is not None:
                name = submitted_by if submitted_by is not None else DEFAULT_NAME
                mine = conn.execute(select(func.count()).select_from(jobs)
                                    .where(and_(jobs.c.status == QUEUED, _NAME == name))).scalar_one()
                if mine >= max_queued_per_name:
                    raise NameFull(name)
            values = {k: v for k, v in record.items() if v is not None}
            conn.execute(insert(jobs).values(spec=json.dumps(spec), **values))
        return record

    def counts(self) -> dict[str, int]:
        """How many jobs are in each state."""
        with self.engine.connect() as conn:
            return {str(state): int(n) for state, n in
                    conn.execute(select(jobs.c.status, func.count()).group_by(jobs.c.status))}

    def get(self, job_id: str) -> dict[str, Any] | None:
        with self.engine.connect() as conn:
            row = conn.execute(select(*[jobs.c[n] for n in _PUBLIC]).where(jobs.c.id == job_id)).mappings().first()
        return dict(row) if row is not None else None

    def spec(self, job_id: str) -> Any:
        with self.engine.connect() as conn:
            text = conn.execute(select(jobs.c.spec).where(jobs.c.id == job_id)).scalar()
        return None if text is None else json.loads(text)

    def result(self, job_id: str) -> Any:
        with self.engine.connect() as conn:
            text = conn.execute(select(jobs.c.result).where(jobs.c.id == job_id)).scalar()
        return None if text is None else json.loads(text)

    def list(self, offset: int, limit: int, status: str | None = None,
             name: str | None = None) -> tuple[list[dict[str, Any]], int]:
        """Newest first; only the token name ``name``'s jobs when given."""
        where = and_(jobs.c.status == status if status else true(), _NAME == name if name is not None else true())
        with self.engine.connect() as conn:
            total = conn.execute(select(func.count()).select_from(jobs).where(where)).scalar_one()
            rows = conn.execute(select(*[jobs.c[n] for n in _PUBLIC]).where(where)
                                .order_by(jobs.c.created_at.desc(), jobs.c.id).offset(offset).limit(limit)).mappings()
            return [dict(r) for r in rows], int(total)

    def delete(self, job_id: str) -> bool:
        with self.engine.begin() as conn:
            gone = conn.execute(delete(jobs).where(jobs.c.id == job_id)).rowcount
            conn.execute(delete(job_parts).where(job_parts.c.job_id == job_id))
            conn.execute(delete(job_rows).where(job_rows.c.job_id == job_id))
        return bool(gone)

    def request_cancel(self, job_id: str) -> dict[str, Any] | None:
        """A queued job is cancelled at once; a running one gets the request (its owner stops it)."""
        now = time.time()
        with self.engine.begin() as conn:
            if conn.execute(update(jobs).where(and_(jobs.c.id == job_id, jobs.c.status == QUEUED))
                            .values(status=CANCELLED, finished_at=now, cancel_requested=True)).rowcount:
                conn.execute(delete(job_parts).where(job_parts.c.job_id == job_id))  # of an earlier run
            conn.execute(update(jobs).where(and_(jobs.c.id == job_id, jobs.c.status == RUNNING))
                         .values(cancel_requested=True))
        return self.get(job_id)

    # -- running -------------------------------------------------------------------------------

    def claim(self, owner: str, per_name: int = 1 << 30) -> dict[str, Any] | None:
        """The oldest queued job of a token name with fewer than ``per_name`` jobs running (on any
        process of the store), now running under ``owner``; None when there is none."""
        other = jobs.alias("running")
        running = (select(func.count()).select_from(other)
                   .where(and_(other.c.status == RUNNING,
                               func.coalesce(other.c.submitted_by, DEFAULT_NAME) == _NAME))
                   .scalar_subquery())
        room = running < per_name
        while True:
            with self.engine.connect() as conn:  # nothing queued (the usual answer): no lock taken
                if conn.execute(select(jobs.c.id).where(jobs.c.status == QUEUED).limit(1)).first() is None:
                    return None
            with self.engine.begin() as conn:
                self._lock(conn)
                job_id = conn.execute(select(jobs.c.id).where(and_(jobs.c.status == QUEUED, room))
                                      .order_by(jobs.c.created_at, jobs.c.id).limit(1)).scalar()
                if job_id is None:
                    return None
                now = time.time()
                taken = conn.execute(
                    update(jobs).where(and_(jobs.c.id == job_id, jobs.c.status == QUEUED, room))
                    .values(status=RUNNING, owner=owner, heartbeat_at=now, runs=jobs.c.runs + 1,
                            started_at=func.coalesce(jobs.c.started_at, now))).rowcount
            if taken:
                job = self.get(job_id)
                spec = self.spec(job_id) if job is not None else None
                if job is not None and spec is not None:  # else deleted since: claim the next one
                    job["spec"] = spec
                    return job

    def heartbeat(self, owner: str, ids: Iterable[str]) -> dict[str, bool]:
        """Mark the jobs ``ids`` that ``owner`` runs alive: {id: cancellation requested} for those
        still its own (an id missing was deleted, cancelled or taken over: its run must stop)."""
        ids = list(ids)
        if not ids:
            return {}
        mine = and_(jobs.c.owner == owner, jobs.c.status == RUNNING, jobs.c.id.in_(ids))
        with self.engine.begin() as conn:
            conn.execute(update(jobs).where(mine).values(heartbeat_at=time.time()))
            rows = conn.execute(select(jobs.c.id, jobs.c.cancel_requested).where(mine))
            return {str(i): bool(c) for i, c in rows}

    def requeue_stale(self, stale_after: float) -> list[str]:
        """Running jobs whose owner has not beaten for ``stale_after`` seconds (it died) go back
        to the queue, their saved parts kept; a cancellation requested meanwhile is honoured."""
        limit = time.time() - stale_after
        stale = and_(jobs.c.status == RUNNING, jobs.c.heartbeat_at < limit)
        with self.engine.begin() as conn:
            ids = list(conn.execute(select(jobs.c.id).where(stale)).scalars())
            if ids:
                gone = list(conn.execute(select(jobs.c.id).where(and_(stale, jobs.c.cancel_requested.is_(True))))
                            .scalars())
                if gone:
                    conn.execute(update(jobs).where(jobs.c.id.in_(gone))
                                 .values(status=CANCELLED, finished_at=time.time(), owner=None))
                    conn.execute(delete(job_parts).where(job_parts.c.job_id.in_(gone)))
                conn.execute(update(jobs).where(stale).values(status=QUEUED, owner=None))
        return ids

    def _mine(self, job_id: str, owner: str) -> Any:
        return and_(jobs.c.id == job_id, jobs.c.status == RUNNING, jobs.c.owner == owner)

    def part_weights(self, job_id: str) -> dict[str, int]:
        with self.engine.connect() as conn:
            rows = conn.execute(select(job_parts.c.task_id, job_parts.c.weight).where(job_parts.c.job_id == job_id))
            return {str(t): int(w) for t, w in rows}

    def save_part(self, job_id: str, owner: str, task_id: str, weight: int, rows: list[dict[str, Any]]) -> bool:
        """One finished task, with the job's progress, in one transaction; False when the job is
        no longer ``owner``'s (deleted, cancelled, taken over) or the part exists already."""
        blob = _pack(rows)
        try:
            with self.engine.begin() as conn:
                mine = conn.execute(update(jobs).where(self._mine(job_id, owner))
                                    .values(done=jobs.c.done + weight, heartbeat_at=time.time())).rowcount
                if not mine:
                    return False
                conn.execute(insert(job_parts).values(job_id=job_id, task_id=task_id, weight=weight, rows=blob))
        except IntegrityError:  # already saved: the transaction (progress included) was rolled back
            return False
        return True

    def parts(self, job_id: str) -> dict[str, list[dict[str, Any]]]:
        with self.engine.connect() as conn:
            rows = conn.execute(select(job_parts.c.task_id, job_parts.c.rows).where(job_parts.c.job_id == job_id))
            return {str(t): _unpack(b) for t, b in rows}

    #: rows written per transaction by :meth:`finish_table` (short write locks: heartbeats go on)
    ROW_BATCH = 5000

    def finish_table(self, job_id: str, owner: str, rows: Iterable[dict[str, Any]]) -> bool:
        """The merged rows, in batches of short transactions (rows a killed earlier run left are
        replaced first), then one transaction that makes the job done and drops its parts: a
        result is served only once it is whole."""
        texts = [json.dumps(r, allow_nan=False) for r in rows]
        # every transaction first checks that the job is still this owner's: after a delete (which
        # removes the rows in its own transaction) or a takeover nothing more is written here
        with self.engine.begin() as conn:
            if not self._still_mine(conn, job_id, owner):
                return False
            conn.execute(delete(job_rows).where(job_rows.c.job_id == job_id))
        for lo in range(0, len(texts), self.ROW_BATCH):
            with self.engine.begin() as conn:
                if not self._still_mine(conn, job_id, owner):
                    return False
                conn.execute(insert(job_rows), [{"job_id": job_id, "idx": lo + i, "row": t}
                                                for i, t in enumerate(texts[lo:lo + self.ROW_BATCH])])
        with self.engine.begin() as conn:
            mine = conn.execute(update(jobs).where(self._mine(job_id, owner))
                                .values(status=DONE, finished_at=time.time(), row_count=len(texts),
                                        done=jobs.c.total)).rowcount
            if mine:
                conn.execute(delete(job_parts).where(job_parts.c.job_id == job_id))
        return bool(mine)

    def _still_mine(self, conn: Any, job_id: str, owner: str) -> bool:
        """Beat the job's heartbeat (which also takes the write lock) if it is still ``owner``'s."""
        return bool(conn.execute(update(jobs).where(self._mine(job_id, owner)).values(heartbeat_at=time.time()))
                    .rowcount)

    def finish_plan(self, job_id: str, owner: str, result: dict[str, Any]) -> bool:
        with self.engine.begin() as conn:
            mine = conn.execute(update(jobs).where(self._mine(job_id, owner))
                                .values(status=DONE, finished_at=time.time(), done=1, row_count=None,
                                        result=json.dumps(result, allow_nan=False))).rowcount
            if mine:
                conn.execute(delete(job_parts).where(job_parts.c.job_id == job_id))
        return bool(mine)

    def end(self, job_id: str, owner: str, status: str, error: str | None = None) -> bool:
        """The job ends ``failed`` or ``cancelled`` (its parts are dropped)."""
        with self.engine.begin() as conn:
            mine = conn.execute(update(jobs).where(self._mine(job_id, owner))
                                .values(status=status, finished_at=time.time(), error=error)).rowcount
            if mine:
                conn.execute(delete(job_parts).where(job_parts.c.job_id == job_id))
        return bool(mine)

    def running_of(self, instance: str) -> list[tuple[str, str]]:
        """(job id, owner) of the running jobs whose owner is a run of ``instance`` (owners are
        ``instance:boot``): what an instance that restarted finds of its previous life."""
        prefix = f"{instance}:"
        with self.engine.connect() as conn:
            rows = conn.execute(select(jobs.c.id, jobs.c.owner).where(jobs.c.status == RUNNING))
            return [(str(i), str(o)) for i, o in rows if o is not None and str(o).startswith(prefix)]

    def release(self, job_id: str, owner: str) -> None:
        """Give a running job back to the queue (this process is shutting down, or its cluster
        went away); one whose cancellation was requested ends cancelled instead."""
        with self.engine.begin() as conn:
            if conn.execute(update(jobs).where(and_(self._mine(job_id, owner), jobs.c.cancel_requested.is_(True)))
                            .values(status=CANCELLED, finished_at=time.time(), owner=None)).rowcount:
                conn.execute(delete(job_parts).where(job_parts.c.job_id == job_id))
            conn.execute(update(jobs).where(self._mine(job_id, owner)).values(status=QUEUED, owner=None))

    # -- results and retention -----------------------------------------------------------------

    def page(self, job_id: str, offset: int, limit: int) -> list[str]:
        """Rows ``offset .. offset + limit - 1`` of a finished table, as JSON texts."""
        with self.engine.connect() as conn:
            return list(conn.execute(select(job_rows.c.row).where(and_(job_rows.c.job_id == job_id,
                                                                      job_rows.c.idx >= offset))
                                     .order_by(job_rows.c.idx).limit(limit)).scalars())

    def expired(self, ttl: float, limit: int = 100) -> list[str]:
        """Finished jobs older than ``ttl`` seconds (0: none), ``limit`` at a time."""
        if ttl <= 0:
            return []
        with self.engine.connect() as conn:
            return list(conn.execute(select(jobs.c.id).where(and_(jobs.c.status.in_(FINISHED),
                                                                 jobs.c.finished_at < time.time() - ttl))
                                     .limit(limit)).scalars())
