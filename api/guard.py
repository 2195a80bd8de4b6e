"""ASGI middleware that checks what can be checked before a body is parsed: the bearer token, the
body size and that a /v1 body is JSON."""

import secrets
from typing import Any

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from .errors import error_response
from .models import FieldError

#: headers on every response; the content-security policy by the response's media type: an SVG
#: is an image that runs nothing and loads nothing, a page of ours is never framed
NOSNIFF = (b"x-content-type-options", b"nosniff")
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


class Guard:
    """Checks what can be checked before the body is parsed: the token, the body size, then that a
    /v1 body is JSON (415 naming ``Content-Type: application/json`` otherwise).

    The body is read here, at most ``max_body`` bytes, and handed on; an unauthenticated
    request to ``/v1`` gets 401 whatever its body.
    """

    def __init__(self, app: ASGIApp, token: str | None, max_body: int) -> None:
        self.app = app
        self.token = token
        self.max_body = max_body

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        if self.token is not None and _route_path(scope).startswith("/v1") and not self._authorized(scope):
            await error_response(401, "missing or wrong bearer token (Authorization: Bearer <token>)",
                                 headers={"WWW-Authenticate": "Bearer"})(scope, receive, send)
            return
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
        if size and scope.get("method") in ("POST", "PUT", "PATCH") and _route_path(scope).startswith("/v1"):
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

    def _authorized(self, scope: Scope) -> bool:
        assert self.token is not None
        for name, value in scope.get("headers") or []:
            if name == b"authorization":
                scheme, _, credentials = value.decode("latin-1").partition(" ")
                return scheme.lower() == "bearer" and secrets.compare_digest(
                    credentials.strip().encode(), self.token.encode())
        return False


def _route_path(scope: Scope) -> str:
    """The path the app routes on: without the ``root_path`` a proxy prefix adds (``uvicorn
    --root-path /grasp`` puts it in front of ``path``), so the token rule cannot be side-stepped."""
    path, root = str(scope.get("path", "")), str(scope.get("root_path") or "")
    return path[len(root):] if root and path.startswith(root) else path
