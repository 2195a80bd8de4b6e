"""ASGI middleware that checks what can be checked before a body is parsed: the ``Host`` header,
the bearer token (and so the caller's name), the body size and that a /v1 body is JSON; and the
headers every response gets."""

import re
import secrets
from collections.abc import Mapping
from typing import Any

from starlette.routing import Match
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from ..contract.errors import NOSNIFF_VALUE, FieldError, error_response

#: headers on every response; the content-security policy by the response's media type: an SVG
#: is an image that runs nothing and loads nothing, a page of ours is never framed
NOSNIFF = (b"x-content-type-options", NOSNIFF_VALUE.encode())
CSP = {
    b"image/svg+xml": b"default-src 'none'; style-src 'unsafe-inline'; frame-ancestors 'none'",
    b"text/html": b"frame-ancestors 'none'",
}


class SecurityHeaders:
    """Adds ``X-Content-Type-Options: nosniff`` to every response and a ``Content-Security-Policy``
    to SVG drawings and to the HTML pages (the viewer, the docs)."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return

        async def send_with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                headers = list(message.get("headers") or [])
                media = next((v for k, v in headers if k.lower() == b"content-type"), b"").split(b";")[0].strip()
                headers.append(NOSNIFF)
                if media in CSP:
                    headers.append((b"content-security-policy", CSP[media]))
                message = {**message, "headers": headers}
            await send(message)

        await self.app(scope, receive, send_with_headers)


class TrustedHosts:
    """Serves only requests whose ``Host`` header names one of ``hosts`` (``*.example.org``: any
    subdomain; ``*``: any host), as Starlette's ``TrustedHostMiddleware`` does, with the error in
    the service's shape: a page of ours fetched through a rebound DNS name is refused (400).
    ``GET`` / ``HEAD /health`` is served to any host (liveness probes)."""

    def __init__(self, app: ASGIApp, hosts: list[str]) -> None:
        self.app = app
        self.any = "*" in hosts
        self.exact = {h.lower() for h in hosts if not h.startswith("*.")}
        self.suffixes = tuple(h[1:].lower() for h in hosts if h.startswith("*."))

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        host = _host(scope)
        if host is None:  # not a host name (``127.0.0.1:1@evil.com``): refused whatever is served
            rule = "not a host name with an optional port"
        elif (self.any or self.allowed(host)
                or (_route_path(scope) == "/health" and scope.get("method") in ("GET", "HEAD"))):
            # liveness probes ask by address (a pod IP, a load balancer): /health says only "ok"
            await self.app(scope, receive, send)
            return
        else:
            rule = "this server does not serve that host name (GRASP_PLANNER_ALLOWED_HOSTS)"
        await error_response(400, f"Host: {rule}", [FieldError(field="Host", message=rule)])(scope, receive, send)

    def allowed(self, host: str) -> bool:
        return host in self.exact or (bool(self.suffixes) and host.endswith(self.suffixes))


#: a ``Host`` header (RFC 9110 7.2: uri-host [":" port]): a name or IPv4 address, or an IPv6
#: address in brackets; no user info, path or spaces (empty: none sent, as HTTP/1.0 may)
_HOST = re.compile(r"(?:(?P<name>[a-z0-9_](?:[a-z0-9_.-]*[a-z0-9_])?\.?)|\[(?P<ip6>[0-9a-f:.]+)\])(?::[0-9]{0,5})?|",
                   re.ASCII)


def _host(scope: Scope) -> str | None:
    """The ``Host`` header's name, lower case, without the port (``[::1]:8000`` -> ``::1``); None
    when the header is not a host (``127.0.0.1:1@evil.com``)."""
    value = next((v for k, v in scope.get("headers") or [] if k == b"host"), b"").decode("latin-1").strip().lower()
    hit = _HOST.fullmatch(value)
    if hit is None:
        return None
    return hit.group("ip6") or (hit.group("name") or "").rstrip(".")


class Guard:
    """Checks what can be checked before the body is parsed: the token, the body size, then that a
    /v1 POST to an endpoint is JSON (415 naming ``Content-Type: application/json`` otherwise, also
    when empty: a cross-site form cannot send that type without the browser asking first; a
    method the path does not take is the router's 405).

    ``principals`` maps names to tokens (None: no authentication); the caller's name is put in
    ``scope["state"]["principal"]`` (``request.state.principal``; None without tokens). The body
    is read here, at most ``max_body`` bytes, and handed on; an unauthenticated request to
    ``/v1`` gets 401 whatever its body.
    """

    def __init__(self, app: ASGIApp, principals: Mapping[str, str] | None, max_body: int) -> None:
        self.app = app
        #: (token as UTF-8 bytes, name): a token is compared as the bytes a client sends
        self.tokens = [(token.encode("utf-8"), name) for name, token in (principals or {}).items()]
        self.max_body = max_body

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        path = _route_path(scope)
        if self.tokens and (path.startswith("/v1") or path == "/metrics"):
            principal = self._principal(scope)
            if principal is None:
                rule = "missing or wrong bearer token (send Authorization: Bearer <token>)"
                await error_response(401, f"Authorization: {rule}", [FieldError(field="Authorization", message=rule)],
                                     headers={"WWW-Authenticate": "Bearer"})(scope, receive, send)
                return
            scope.setdefault("state", {})["principal"] = principal
        headers = dict(scope.get("headers") or [])
        too_large = self._too_large
        try:
            declared = int(headers.get(b"content-length", b"0"))
        except ValueError:
            declared = 0
        if declared > self.max_body:
            await too_large(scope, receive, send)
            return
        chunks: list[bytes] = []
        size = 0
        more = True
        while more:
            message = await receive()
            if message["type"] == "http.disconnect":
                return
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > self.max_body:
                await too_large(scope, receive, send)
                return
            chunks.append(chunk)
            more = message.get("more_body", False)
        if scope.get("method") == "POST" and path.startswith("/v1") and _routed(scope):
            media = headers.get(b"content-type", b"").split(b";")[0].strip().lower()
            if media != b"application/json":
                got = media.decode("latin-1") or "none"
                rule = f"the body must be JSON: send Content-Type: application/json (got {got})"
                await error_response(415, f"Content-Type: {rule}",
                                     [FieldError(field="Content-Type", message=rule)])(scope, receive, send)
                return
        replayed = False

        async def replay() -> Message:
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": b"".join(chunks), "more_body": False}
            return await receive()

        await self.app(scope, replay, send)

    def _too_large(self, scope: Scope, receive: Receive, send: Send) -> Any:
        """The 413 answer (built only when needed: it is not free)."""
        limit = f"larger than the server limit of {self.max_body} bytes"
        return error_response(413, f"body: {limit}", [FieldError(field="body", message=limit)])(scope, receive, send)

    def _principal(self, scope: Scope) -> str | None:
        """The name whose token the request carries, or None. Every token is compared (in constant
        time each), so the answer's timing tells nothing about which one came close."""
        value = next((v for k, v in scope.get("headers") or [] if k == b"authorization"), None)
        if value is None:
            return None
        scheme, _, credentials = value.partition(b" ")
        if scheme.lower() != b"bearer":
            return None
        credentials = credentials.strip()
        found = None
        for token, name in self.tokens:
            if secrets.compare_digest(credentials, token):
                found = name
        return found


def _routed(scope: Scope) -> bool:
    """Whether a route of the app takes this path and method (else the router answers 404 or
    405, not this guard's 415)."""
    app = scope.get("app")
    routes = getattr(getattr(app, "router", None), "routes", ())
    return any(route.matches(scope)[0] == Match.FULL for route in routes)


def _route_path(scope: Scope) -> str:
    """The path the app routes on: without the ``root_path`` a proxy prefix adds (``uvicorn
    --root-path /grasp`` puts it in front of ``path``), so the token rule cannot be side-stepped."""
    path, root = str(scope.get("path", "")), str(scope.get("root_path") or "")
    return path[len(root):] if root and path.startswith(root) else path
