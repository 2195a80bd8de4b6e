"""Every app and server the tests start keeps its job store in a temporary directory of its test
process (not the user's ``~/.local/share/grasp-planner``); a test that needs its own passes
``data_dir`` or sets GRASP_PLANNER_DATA_DIR. The hosts served include the TestClient's."""

import asyncio
import os
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

#: the viewer tests' server, browser and page fixtures (one server and browser per test process)
pytest_plugins = ("browser_harness",)

# This machine's environment sets PYTHONDONTWRITEBYTECODE=1, so every process the suite starts
# (servers, CLIs, Dask workers, pool workers' forkservers) would compile the project's sources
# afresh, about 0.8 s each: let them and this process keep bytecode in the clone's __pycache__
# folders (ignored by git).
os.environ.pop("PYTHONDONTWRITEBYTECODE", None)
sys.dont_write_bytecode = False

if "GRASP_PLANNER_DATA_DIR" not in os.environ or os.environ.get("PYTEST_XDIST_WORKER"):
    os.environ["GRASP_PLANNER_DATA_DIR"] = tempfile.mkdtemp(prefix="grasp-planner-test-data-")

# Starlette's TestClient sends "Host: testserver"; the servers the tests start are reached as
# 127.0.0.1 (in the default list). A test of the host rule passes allowed_hosts itself.
os.environ.setdefault("GRASP_PLANNER_ALLOWED_HOSTS", "localhost,127.0.0.1,testserver")
# a slow or busy machine must not turn a test's verify or render into a 503 (the limit's own
# tests set theirs)
os.environ.setdefault("GRASP_PLANNER_ANALYSIS_TIME_LIMIT", "120")

#: GRASP_PLANNER_DEEP_TESTS=1: the random cross-check families whole (tests/test_master.py,
#: tests/test_backends.py, tests/test_proofs.py); by default each runs a fixed half of them (the same half every run)
DEEP = os.environ.get("GRASP_PLANNER_DEEP_TESTS") == "1"


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """The long tests (marked ``slow``) first, so that the parallel run's workers share them from
    the start instead of one of them finishing alone with the last (the order is otherwise kept)."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)


# -- waiting: poll with a deadline, and fail when it passes (never a fixed sleep) -------------------


def until(predicate: Callable[[], Any], timeout: float = 60.0, what: str = "the condition", step: float = 0.05) -> Any:
    """Poll ``predicate`` until it returns something true (returned), failing the test after
    ``timeout`` seconds with ``what`` in the message."""
    deadline = time.monotonic() + timeout
    while not (value := predicate()):
        assert time.monotonic() < deadline, f"{what} did not happen within {timeout} s"
        time.sleep(step)
    return value


async def until_async(predicate: Callable[[], Any], timeout: float = 30.0, what: str = "the condition") -> Any:
    """:func:`until` inside an event loop (the loop runs while it waits)."""
    deadline = time.monotonic() + timeout
    while not (value := predicate()):
        assert time.monotonic() < deadline, f"{what} did not happen within {timeout} s"
        await asyncio.sleep(0.005)
    return value


# -- job stores: every jobs test runs on SQLite and on a real PostgreSQL server --------------------



@pytest.fixture(scope="session")
def postgres() -> Iterator[Any]:
    """One PostgreSQL server per test process (api.testing.PostgresServer), started on first use.
    Every jobs test runs on it too, so a machine without one fails them rather than skipping half."""
    from api.testing import PostgresServer

    if PostgresServer.find() is None:
        pytest.fail("no PostgreSQL server is installed (apt-get install postgresql): the jobs tests run on it too")
    server = PostgresServer()
    yield server
    server.close()


@dataclass
class Backend:
    """A job store to run a test on: ``sqlite`` (the data directory's file) or ``postgresql`` (a
    new database on the session's server for each data directory)."""

    name: str
    server: Any = None

    def url(self, data_dir: Path) -> str:
        from api.core.store import sqlite_url

        return sqlite_url(str(data_dir)) if self.server is None else self.server.database()

    def settings(self, data_dir: Path, **kw: Any) -> Any:
        from api.core.config import Settings

        url = None if self.server is None else self.url(data_dir)
        return Settings(data_dir=str(data_dir), database_url=url, **kw)

    def env(self, data_dir: Path) -> dict[str, str]:
        env = {"GRASP_PLANNER_DATA_DIR": str(data_dir)}
        if self.server is not None:
            env["GRASP_PLANNER_DATABASE_URL"] = self.url(data_dir)
        return env

    @staticmethod
    def store_url(settings_or_env: Any) -> str:
        """The store of a Settings or of a server environment made by this backend."""
        from api.core.store import sqlite_url

        if isinstance(settings_or_env, dict):
            env = settings_or_env
            return env.get("GRASP_PLANNER_DATABASE_URL") or sqlite_url(env["GRASP_PLANNER_DATA_DIR"])
        return settings_or_env.database_url or sqlite_url(settings_or_env.data_dir)

    @staticmethod
    def sql(url: str, query: str, **params: Any) -> list[tuple[Any, ...]]:
        """Rows of one portable SQL statement (``:name`` parameters) on the store, committed."""
        from sqlalchemy import create_engine, text

        engine = create_engine(url)
        try:
            with engine.begin() as conn:
                result = conn.execute(text(query), params)
                return [tuple(r) for r in result] if result.returns_rows else []
        finally:
            engine.dispose()


@pytest.fixture(scope="module", params=["sqlite", "postgresql"])
def backend(request: pytest.FixtureRequest) -> Backend:
    if request.param == "sqlite":
        return Backend("sqlite")
    return Backend("postgresql", request.getfixturevalue("postgres"))
