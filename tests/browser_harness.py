"""The browser harness of the viewer's tests (tests/test_viewer.py, tests/test_viewer_object_form.py),
loaded by tests/conftest.py as a plugin: one real server and one headless Chromium per test
process, shared by both modules (each started on first use); a page per test. What the browser
needs is installed when missing (Chromium with ``apt-get`` as root, the ``playwright`` package
with pip); if that fails the test fails and says why, it never skips."""

from __future__ import annotations

import contextlib
import fcntl
import importlib
import os
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from api.testing import Server, serve

TOKEN = "viewer-token"
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync"]
INSTALL_LOCK = Path(tempfile.gettempdir()) / "grasp-planner-browser-install.lock"


# --------------------------------------------------------------------------------------------
# the browser: install what is missing, or fail saying so
# --------------------------------------------------------------------------------------------


@contextlib.contextmanager
def _install_lock() -> Iterator[None]:
    """One installer at a time (pytest-xdist workers may get here together)."""
    with open(INSTALL_LOCK, "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def _run(cmd: list[str], timeout: float) -> str:
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive", "PIP_DISABLE_PIP_VERSION_CHECK": "1"}
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env, stdin=subprocess.DEVNULL)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"{' '.join(cmd)}: {exc}"
    if done.returncode != 0:
        return f"{' '.join(cmd)} exited {done.returncode}:\n{(done.stdout + done.stderr)[-2000:]}"
    return ""


def _find_chromium() -> str | None:
    for name in ("chromium", "chromium-browser"):
        found = shutil.which(name)
        if found:
            return found
    return "/usr/bin/chromium" if os.access("/usr/bin/chromium", os.X_OK) else None


def ensure_chromium() -> str:
    """Debian's Chromium: found, or installed with apt-get when root; else the test fails."""
    found = _find_chromium()
    if found:
        return found
    with _install_lock():
        found = _find_chromium()
        if found:
            return found
        if os.geteuid() != 0 or shutil.which("apt-get") is None:
            pytest.fail("the browser test needs Chromium and cannot install it: not root or no apt-get "
                        "(install it: apt-get install -y chromium)")
        problems_seen = _run(["apt-get", "update", "-qq"], 600)
        problems_seen += _run(["apt-get", "install", "-y", "-qq", "--no-install-recommends", "chromium"], 900)
        found = _find_chromium()
    if not found:
        pytest.fail(f"the browser test needs Chromium, and installing it failed:\n{problems_seen}")
    return found


def ensure_playwright() -> Any:
    """``playwright.sync_api`` (the test extra has it; pip-installed here if missing)."""
    try:
        return importlib.import_module("playwright.sync_api")
    except ImportError:
        pass
    with _install_lock():
        error = _run([sys.executable, "-m", "pip", "install", "--quiet", "playwright>=1.40"], 600)
    importlib.invalidate_caches()
    try:
        return importlib.import_module("playwright.sync_api")
    except ImportError as exc:
        pytest.fail(f"the browser test needs the Python package playwright, and installing it failed: {exc}\n{error}")


@pytest.fixture(scope="session")
def server() -> Iterator[Server]:
    with serve({"GRASP_PLANNER_TOKEN": TOKEN, "GRASP_PLANNER_WORKERS": "1",
                "GRASP_PLANNER_MAX_TIME_LIMIT": "20"}) as s:
        yield s


@pytest.fixture(scope="session")
def browser() -> Iterator[Any]:
    executable = ensure_chromium()
    sync_api = ensure_playwright()
    with sync_api.sync_playwright() as pw:
        try:
            chromium = pw.chromium.launch(executable_path=executable, headless=True, args=CHROMIUM_FLAGS,
                                          timeout=60_000)
        except Exception as exc:  # noqa: BLE001 - any launch failure is the message we want
            pytest.fail(f"Chromium ({executable}) is installed but did not start under Playwright: {exc}")
        try:
            yield chromium
        finally:
            chromium.close()


@pytest.fixture()
def page(browser: Any, server: Server) -> Iterator[Any]:
    context = browser.new_context(viewport={"width": 1360, "height": 1000}, device_scale_factor=1)
    pg = context.new_page()
    pg.set_default_timeout(30_000)
    crashes: list[str] = []
    pg.on("pageerror", lambda exc: crashes.append(str(exc)))
    pg.goto(server.url + "/")
    yield pg
    context.close()
    assert not crashes, f"the page's script threw: {crashes}"
