"""Run the real service on a free loopback port, for integration tests (yours and ours).

    with serve({"GRASP_PLANNER_TOKEN": "s3cret"}) as server:
        PlannerClient(server.url, token="s3cret").health()

    cluster = DaskCluster(2)      # `dask scheduler` + 2 `dask worker` processes on 127.0.0.1
    ...; cluster.close()

    pg = PostgresServer()         # initdb + pg_ctl (Debian's postgresql package) on 127.0.0.1
    url = pg.database()           # a new, empty database: GRASP_PLANNER_DATABASE_URL
    ...; pg.close()

The server is a uvicorn subprocess (``python -m api.web.server``, as ``grasp-planner serve``), so it
has its own interpreter, event loop and worker pool, as in production.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import httpx


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class Server:
    url: str
    process: subprocess.Popen[bytes]
    log_path: Path

    def log_lines(self) -> list[str]:
        """What the server wrote to stdout and stderr so far."""
        return self.log_path.read_text(errors="replace").splitlines()


@contextmanager
def serve(env: Mapping[str, str] | None = None, *, command: list[str] | None = None,
          python: str = sys.executable, cwd: str | os.PathLike[str] | None = None,
          startup_timeout: float = 90.0) -> Iterator[Server]:
    """Start the service, wait until ``GET /health`` answers 200, yield it, stop it.

    ``command`` replaces the default ``python -m api.web.server ...`` (what ``grasp-planner serve``
    runs); ``{port}`` in it is filled in.
    """
    port = free_port()
    cmd = command or [python, "-m", "api.web.server", "--host", "127.0.0.1", "--port", "{port}"]
    cmd = [part.replace("{port}", str(port)) for part in cmd]
    url = f"http://127.0.0.1:{port}"
    with tempfile.TemporaryDirectory(prefix="grasp-planner-serve-") as tmp:
        log_path = Path(tmp) / "server.log"
        with open(log_path, "wb") as log:
            proc = subprocess.Popen(cmd, env={**os.environ, **(env or {})}, stdout=log, stderr=subprocess.STDOUT,
                                    cwd=cwd, stdin=subprocess.DEVNULL)
        server = Server(url, proc, log_path)
        try:
            deadline = time.monotonic() + startup_timeout
            while True:
                if proc.poll() is not None:
                    raise RuntimeError(f"the server exited with {proc.returncode}:\n" + "\n".join(server.log_lines()))
                try:
                    if httpx.get(f"{url}/health", timeout=1.0).status_code == 200:
                        break
                except httpx.HTTPError:
                    pass
                if time.monotonic() > deadline:
                    raise RuntimeError("the server did not answer /health in time:\n" + "\n".join(server.log_lines()))
                time.sleep(0.1)
            yield server
        finally:
            if proc.poll() is None:
                proc.terminate()
                try:
                    proc.wait(15)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait(5)


class DaskCluster:
    """A real Dask cluster on loopback: the ``dask scheduler`` and ``workers`` ``dask worker``
    processes (one thread each, no nanny: kill -9 one and it is gone), ready when built."""

    def __init__(self, workers: int = 2, port: int | None = None) -> None:
        self.port = port or free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        self._bin = Path(sys.executable).parent
        self._n = workers
        self.start()

    def start(self) -> None:
        """(Re)start the scheduler on its port and the workers; wait until they are connected."""
        env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parent.parent)}
        self.scheduler = subprocess.Popen([str(self._bin / "dask"), "scheduler", "--host", "127.0.0.1", "--port",
                                           str(self.port), "--no-dashboard"], env=env,
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self.workers = [self._worker(env) for _ in range(self._n)]
        from distributed import Client

        with Client(self.address, timeout="30s") as c:
            c.wait_for_workers(self._n, timeout=60)

    def _worker(self, env: Mapping[str, str]) -> subprocess.Popen[bytes]:
        return subprocess.Popen([str(self._bin / "dask"), "worker", self.address, "--nthreads", "1", "--nworkers",
                                 "1", "--no-dashboard", "--no-nanny", "--host", "127.0.0.1"], env=dict(env),
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    def close(self) -> None:
        for p in [*self.workers, self.scheduler]:
            if p.poll() is None:
                p.kill()
            p.wait(timeout=30)


class PostgresServer:
    """A throwaway PostgreSQL server on a free loopback port: ``initdb`` and ``pg_ctl`` of the
    installed server (Debian's ``postgresql`` package: ``/usr/lib/postgresql/<v>/bin``, or on the
    PATH), run as the ``postgres`` user when this process is root (the server refuses root), its
    data in a temporary directory, trust authentication on 127.0.0.1 only, no fsync (a test
    server). :meth:`database` makes a new empty database and returns its SQLAlchemy URL."""

    def __init__(self) -> None:
        self.bindir = self.find()
        if self.bindir is None:
            raise FileNotFoundError("no PostgreSQL server (initdb, pg_ctl) is installed: apt install postgresql")
        self.port = free_port()
        self.dir = Path(tempfile.mkdtemp(prefix="grasp-planner-pg-"))
        self._as = []
        if os.geteuid() == 0:  # initdb and postgres refuse to run as root
            import pwd

            user = pwd.getpwnam("postgres")
            os.chown(self.dir, user.pw_uid, user.pw_gid)
            self._as = ["runuser", "-u", "postgres", "--"]
        data = self.dir / "data"
        self._run("initdb", "-D", str(data), "-U", "postgres", "--auth=trust", "-E", "UTF8", "--no-sync")
        options = (f"-p {self.port} -k {self.dir} -c listen_addresses=127.0.0.1 -c fsync=off "
                   "-c synchronous_commit=off -c full_page_writes=off -c max_connections=200")
        self._run("pg_ctl", "-D", str(data), "-o", options, "-l", str(self.dir / "server.log"), "-w", "-t", "60",
                  "start")
        self._count = 0

    @staticmethod
    def find() -> Path | None:
        """The directory of ``initdb`` and ``pg_ctl`` (the newest installed version), or None."""
        versions = sorted(Path("/usr/lib/postgresql").glob("*/bin/pg_ctl"), key=lambda p: float(p.parts[-3]))
        if versions:
            return versions[-1].parent
        found = shutil.which("pg_ctl")
        return Path(found).resolve().parent if found else None

    def _run(self, tool: str, *args: str) -> None:
        done = subprocess.run([*self._as, str(self.bindir / tool), *args], capture_output=True, text=True,
                              timeout=120, cwd=self.dir)
        if done.returncode != 0:
            raise RuntimeError(f"{tool} failed ({done.returncode}):\n{done.stdout}\n{done.stderr}")

    def url(self, database: str = "postgres") -> str:
        return f"postgresql+psycopg://postgres@127.0.0.1:{self.port}/{database}"

    def database(self) -> str:
        """A new, empty database's URL."""
        import psycopg

        self._count += 1
        name = f"grasp_{os.getpid()}_{self._count}"
        with psycopg.connect(f"host=127.0.0.1 port={self.port} user=postgres dbname=postgres",
                             autocommit=True) as conn:
            conn.execute(f'CREATE DATABASE "{name}"')
        return self.url(name)

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self._run("pg_ctl", "-D", str(self.dir / "data"), "-m", "immediate", "-w", "stop")
        shutil.rmtree(self.dir, ignore_errors=True)
