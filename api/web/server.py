"""Run the service: ``grasp-planner serve`` (or ``python -m api.web.server``) starts uvicorn with the
app and the connection limits of :class:`api.core.config.Settings`.

uvicorn times out idle keep-alive connections (``GRASP_PLANNER_KEEP_ALIVE``) and refuses requests
beyond ``--limit-concurrency`` (``GRASP_PLANNER_MAX_CONNECTIONS``: 503), but it waits for ever for
a request that is sent slowly, or not at all once the connection is open: 300 such connections
held 300 slots. :class:`TimedH11Protocol` closes a connection that has not delivered a whole
request, headers and body, ``GRASP_PLANNER_REQUEST_TIMEOUT`` seconds after it opened or after its
previous response. Plain ``uvicorn api.web.app:create_app --factory`` serves the same app without
this watch (docs/security.md).
"""

from __future__ import annotations

import argparse
import asyncio
import logging
import sys
from functools import cache
from typing import Any

import h11
import uvicorn
from uvicorn.protocols.http.h11_impl import H11Protocol

from ..core.config import Settings

log = logging.getLogger("grasp_planner.api")


@cache
def _request_timeout() -> float:
    """The setting, read once per process (uvicorn's worker processes read their environment)."""
    return Settings.from_env().request_timeout


class TimedH11Protocol(H11Protocol):
    """uvicorn's h11 protocol with a deadline for receiving each request: from the moment the
    server waits for one (connection opened, previous response sent) until its last body byte."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._deadline: asyncio.TimerHandle | None = None

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self._watch()

    def data_received(self, data: bytes) -> None:
        super().data_received(data)
        self._watch()

    def on_response_complete(self) -> None:
        super().on_response_complete()
        self._watch()

    def connection_lost(self, exc: Exception | None) -> None:
        self._unwatch()
        super().connection_lost(exc)

    def _receiving(self) -> bool:
        """A request is due or under way: not yet whole, and no response being sent."""
        if self.transport.is_closing():
            return False
        state = self.conn.their_state
        if state is h11.SEND_BODY:
            return True
        # idle: a request is due on a fresh connection, or after a response once bytes of the next
        # one came (a connection that is merely kept alive is uvicorn's keep-alive timer's)
        return state is h11.IDLE and (self.cycle is None or bool(self.conn.trailing_data[0]))

    def _watch(self) -> None:
        if not self._receiving():
            self._unwatch()
        elif self._deadline is None:
            self._deadline = self.loop.call_later(_request_timeout(), self._expired)

    def _unwatch(self) -> None:
        if self._deadline is not None:
            self._deadline.cancel()
            self._deadline = None

    def _expired(self) -> None:
        self._deadline = None
        if not self._receiving():
            return
        client = f"{self.client[0]}:{self.client[1]}" if self.client else None
        log.warning("request not received in time: connection closed",
                    extra={"fields": {"event": "request_timeout", "client": client,
                                      "timeout": _request_timeout()}})
        if self.cycle is not None and not self.cycle.response_complete:
            self.cycle.disconnected = True  # the app (reading the body) sees a disconnect
            self.cycle.message_event.set()
        self.transport.close()


def run(host: str = "127.0.0.1", port: int = 8000, workers: int = 1, settings: Settings | None = None) -> None:
    """Serve until stopped (SIGINT, SIGTERM); ``settings`` from the environment unless given."""
    settings = settings or Settings.from_env()
    # the app writes one JSON log line per request itself: no second access log
    config = uvicorn.Config("api.web.app:create_app", factory=True, host=host, port=port, workers=workers,
                            http=TimedH11Protocol, timeout_keep_alive=settings.keep_alive,  # type: ignore[arg-type]
                            limit_concurrency=settings.max_connections, log_level="info", access_log=False)
    # the port first: a busy one ends here with uvicorn's one error line, before the app starts
    # its pools and logs "ready" (uvicorn binds only after the app's start-up)
    sock = config.bind_socket()
    server = uvicorn.Server(config)
    if config.workers > 1:
        from uvicorn.supervisors import Multiprocess

        Multiprocess(config, target=server.run, sockets=[sock]).run()
    else:
        server.run(sockets=[sock])


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m api.web.server", description="Run the grasp-planner HTTP service.")
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=8000)
    p.add_argument("--workers", type=int, default=1, help="uvicorn processes")
    args = p.parse_args(argv)
    return serve_command(args.host, args.port, args.workers)


def serve_command(host: str, port: int, workers: int) -> int:
    """``grasp-planner serve``: a bad setting is one line naming the variable and exit code 2
    (not uvicorn's traceback of the app factory)."""
    try:
        settings = Settings.from_env()
    except ValueError as exc:
        print(f"grasp-planner serve: {exc}", file=sys.stderr)
        return 2
    run(host, port, workers, settings)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
