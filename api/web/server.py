"""Run the service: ``grasp-planner serve`` (or ``python -m api.web.server``) starts uvicorn with the
app and the connection limits of :class:`api.core.config.Settings`.

uvicorn times out idle keep-alive connections (``GRASP_PLANNER_KEEP_ALIVE``), but it waits for ever
for a request that is sent slowly, or not at all once the connection is open (300 such connections
held 300 slots), and its ``--limit-concurrency`` counts open connections, not requests: 520
sockets that never sent a byte made every request, ``/health`` included, get its plain-text 503
for 30 s. :class:`TimedH11Protocol` closes a connection that has not delivered a whole request
head ``GRASP_PLANNER_HEADER_TIMEOUT`` seconds (5), or a whole request, head and body,
``GRASP_PLANNER_REQUEST_TIMEOUT`` seconds (30), after it opened or after the first byte of its next
request; and it counts requests, not connections: beyond ``GRASP_PLANNER_MAX_CONNECTIONS``
requests being answered at once, the next gets the service's JSON 503 with ``Retry-After``
(uvicorn's own limit is off). Plain ``uvicorn api.web.app:create_app --factory`` serves the same app
without these (docs/security.md).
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

from ..contract.errors import NOSNIFF_VALUE, error_response
from ..contract.limits import RETRY_AFTER_S
from ..core.config import Settings

log = logging.getLogger("grasp_planner.api")


@cache
def _settings() -> Settings:
    """The settings, read once per process (uvicorn's worker processes read their environment)."""
    return Settings.from_env()


class TimedH11Protocol(H11Protocol):
    """uvicorn's h11 protocol with deadlines for receiving each request, from the moment the server
    waits for one (connection opened, first byte of the next request): its head within
    ``header_timeout``, its last body byte within ``request_timeout``; and a limit on the requests
    being answered at once (``max_connections``), which idle connections do not count."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._deadline: asyncio.TimerHandle | None = None
        self._head_deadline: asyncio.TimerHandle | None = None
        self._app = self.app
        self.app = self._admit  # what handle_events runs for each request

    async def _admit(self, scope: Any, receive: Any, send: Any) -> None:
        """The app, or the JSON 503 when more requests than the limit are being answered (this
        one's task is among ``self.tasks``: uvicorn adds it before it runs)."""
        limit = _settings().max_connections
        if len(self.tasks) <= limit:
            await self._app(scope, receive, send)
            return
        log.warning("over the request limit: 503", extra={"fields": {"event": "overloaded", "limit": limit}})
        response = error_response(503, f"more than {limit} requests are being answered "
                                  "(GRASP_PLANNER_MAX_CONNECTIONS): retry later",
                                  headers={"Retry-After": str(RETRY_AFTER_S), "X-Content-Type-Options": NOSNIFF_VALUE})
        await response(scope, receive, send)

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

    def _heading(self) -> bool:
        """A request head is due or under way (its request line and headers not all received)."""
        return self._receiving() and self.conn.their_state is h11.IDLE

    def _watch(self) -> None:
        if not self._receiving():
            self._unwatch()
            return
        if self._deadline is None:
            self._deadline = self.loop.call_later(_settings().request_timeout, self._expired, "request_timeout")
        if not self._heading():
            self._unwatch_head()
        elif self._head_deadline is None:
            self._head_deadline = self.loop.call_later(_settings().header_timeout, self._expired, "header_timeout")

    def _unwatch_head(self) -> None:
        if self._head_deadline is not None:
            self._head_deadline.cancel()
            self._head_deadline = None

    def _unwatch(self) -> None:
        self._unwatch_head()
        if self._deadline is not None:
            self._deadline.cancel()
            self._deadline = None

    def _expired(self, event: str) -> None:
        if event == "header_timeout":
            self._head_deadline = None
            if not self._heading():
                return
        else:
            self._deadline = None
            if not self._receiving():
                return
        self._unwatch()
        client = f"{self.client[0]}:{self.client[1]}" if self.client else None
        timeout = _settings().header_timeout if event == "header_timeout" else _settings().request_timeout
        log.warning("request not received in time: connection closed",
                    extra={"fields": {"event": event, "client": client, "timeout": timeout}})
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
                            log_level="info", access_log=False)  # the protocol limits requests, not uvicorn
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
