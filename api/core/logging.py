"""Structured logs: one JSON object per line on stderr.

Every request gives one line (``"event": "request"``) with the client's address (as uvicorn
sees it: behind a proxy, the one ``--forwarded-allow-ips`` trusts), the endpoint (the route's
path template; an unrouted path cut to 200 characters), the HTTP method, the status code (null:
the client went away before an answer, e.g. a request not sent in time; a client that vanished
mid-answer, killed or reset, adds ``client_gone``: the error's name, and no traceback), the
token name (``null`` without tokens), the planner method used (``null`` when no solve ran) and
the wall time in seconds. Warnings and errors (a worker restarted, a 500) use the same format.
"""

from __future__ import annotations

import json
import logging
import sys
import time
from collections.abc import Callable
from datetime import UTC, datetime
from typing import Any

from starlette.requests import ClientDisconnect
from starlette.types import ASGIApp, Message, Receive, Scope, Send

LOGGER_NAME = "grasp_planner.api"
#: what sending to (or reading from) a client that went away raises: not a server error, so no
#: traceback and no 500, only the request's line with ``client_gone``
CLIENT_GONE = (BrokenPipeError, ConnectionResetError, ConnectionAbortedError, ClientDisconnect)
#: characters of an unrouted path, and of the client's address, logged at most
MAX_PATH = 200
MAX_CLIENT = 64
log = logging.getLogger(LOGGER_NAME)


class JsonFormatter(logging.Formatter):
    def format(self, record: logging.LogRecord) -> str:
        out: dict[str, Any] = {
            "ts": datetime.fromtimestamp(record.created, UTC).isoformat(timespec="milliseconds"),
            "level": record.levelname.lower(),
            "logger": record.name,
            "message": record.getMessage(),
        }
        out.update(getattr(record, "fields", {}))
        if record.exc_info:
            out["exception"] = self.formatException(record.exc_info)
        return json.dumps(out, default=str)


def configure() -> logging.Logger:
    """Give the API logger a JSON handler on stderr (once; a handler set up by the host is kept)."""
    if not log.handlers:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(JsonFormatter())
        log.addHandler(handler)
        log.propagate = False
    if log.level == logging.NOTSET:
        log.setLevel(logging.INFO)
    return log


class RequestLog:
    """ASGI middleware: one log line per HTTP request.

    The endpoint stores the planner method it used in ``request.state.planner_method``.
    """

    def __init__(self, app: ASGIApp, observe: Callable[..., None] | None = None) -> None:
        self.app = app
        #: ``observe(method, endpoint, status, seconds, state)`` per request (the metrics)
        self.observe = observe

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        t0 = time.monotonic()
        status: int | None = None  # stays None when the client went away before an answer

        async def send_status(message: Message) -> None:
            nonlocal status
            if message["type"] == "http.response.start":
                status = int(message["status"])
            await send(message)

        gone: str | None = None
        try:
            await self.app(scope, receive, send_status)
        except CLIENT_GONE as exc:  # the client vanished mid-answer (killed, reset): this line says so
            gone = type(exc).__name__
        except BaseException:
            status = status or 500  # the app died before answering: the server answers 500
            raise
        finally:
            route = scope.get("route")
            state = scope.get("state") or {}
            client = scope.get("client")
            seconds = time.monotonic() - t0
            if self.observe is not None:  # an unrouted path is one label, whatever was asked
                self.observe(scope.get("method"), _template(scope) if route is not None else "(unrouted)", status,
                             seconds, state)
            log.info("request", extra={"fields": {
                "event": "request",
                # what uvicorn took from X-Forwarded-For (a trusted proxy's header) is cut too
                "client": f"{client[0]}:{client[1]}"[:MAX_CLIENT] if client else None,
                "http_method": scope.get("method"),
                "endpoint": _template(scope) if route is not None else str(scope.get("path", ""))[:MAX_PATH],
                "status": status,
                "principal": state.get("principal"),
                "planner_method": state.get("planner_method"),
                "wall_time": round(seconds, 6),
                **({"client_gone": gone} if gone else {}),
            }})


def _template(scope: Scope) -> str:
    """The request's path with its path parameters named (``/v1/jobs/{job_id}``): the route's own
    path lacks the prefix of the router it was included with."""
    params = {str(v): k for k, v in (scope.get("path_params") or {}).items()}
    return "/".join(f"{{{params[p]}}}" if p in params else p for p in str(scope.get("path", "")).split("/"))
