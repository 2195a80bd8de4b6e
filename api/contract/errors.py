"""Error bodies and handlers: every 4xx/5xx is ``{"detail", "errors"}`` (:class:`ErrorResponse`)
with the field named, in the library's ``field.path: rule`` format."""

from collections.abc import Mapping, Sequence
from http import HTTPStatus
from typing import Any, cast

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel, ConfigDict, Field
from starlette.exceptions import HTTPException

from planner.model.schema import shown, validation_problems

from ..core.logging import configure

log = configure()


#: the value of the X-Content-Type-Options header on every answer (also a 500's, which is sent
#: from outside the app's middleware)
NOSNIFF_VALUE = "nosniff"


class _ErrorModel(BaseModel):
    model_config = ConfigDict(extra="ignore", populate_by_name=True)


class FieldError(_ErrorModel):
    field: str = Field(description='dotted path of the offending field, e.g. "hand.fingers.0.rho"')
    message: str


class ErrorResponse(_ErrorModel):
    """Every 4xx/5xx body: ``detail`` is one line per problem, ``field: rule``."""

    detail: str
    errors: list[FieldError] = Field(default_factory=list)


def error_response(status: int, detail: str, errors: Sequence[FieldError] = (),
                   headers: Mapping[str, str] | None = None) -> JSONResponse:
    body = ErrorResponse(detail=detail, errors=list(errors))
    return JSONResponse(body.model_dump(), status_code=status, headers=dict(headers or {}))


def field_errors(raw: Sequence[Any], prefix: tuple[str | int, ...] = ()) -> list[FieldError]:
    """Pydantic errors in the library's ``field.path: rule`` format
    (:func:`planner.model.schema.validation_problems`: ``body`` dropped, ``prefix`` put in front: a
    job's ``spec`` validated on its own reports ``spec.axes.0.field``)."""
    located = []
    for e in raw:
        loc = tuple(e.get("loc", ()))
        if loc[:1] == ("body",) and len(loc) > 1:
            loc = loc[1:]
        if e.get("type") == "json_invalid":
            reason = (e.get("ctx") or {}).get("error", "malformed")
            e = {**e, "msg": f"invalid JSON ({reason} at position {loc[-1] if loc else '?'})"}
            loc = ("body",)
        located.append({**e, "loc": loc})
    out = []
    for field, message in validation_problems(located):
        if prefix:
            field = ".".join(map(str, prefix)) + ("" if field == "(root)" else "." + field)
        out.append(FieldError(field=field, message=message))
    return out


def invalid(errors: list[FieldError]) -> JSONResponse:
    """A 422 with one ``field: rule`` line per error."""
    return error_response(422, "\n".join(f"{e.field}: {e.message}" for e in errors), errors)


class BadInput(Exception):
    """The input is unusable (a task's ValueError, a server limit): 422. The message is
    ``field.path: rule`` (or a bare rule, reported for ``body``)."""


async def _on_validation_error(_request: Request, exc: Exception) -> JSONResponse:
    return invalid(field_errors(cast(RequestValidationError, exc).errors()))


async def _on_http_error(request: Request, exc: Exception) -> JSONResponse:
    exc = cast(HTTPException, exc)
    if exc.status_code == 400:  # FastAPI's "error parsing the body" (e.g. not UTF-8): bad JSON is a 422
        return invalid([FieldError(field="body", message=f"invalid JSON ({exc.detail})")])
    detail = str(exc.detail)
    named = _named(detail) or _routing_error(request, exc)
    if named is not None and detail == HTTPStatus(exc.status_code).phrase:
        detail = f"{named.field}: {named.message}"
    return error_response(exc.status_code, detail, [named] if named else [], headers=exc.headers)


def _routing_error(request: Request, exc: HTTPException) -> FieldError | None:
    """The router's own 404 (no route has that path) and 405 (the path's routes take other
    methods), naming the path or the method."""
    if exc.status_code == 404:
        return FieldError(field="path", message=f"no endpoint at {shown(request.url.path, 200)} (GET /openapi.json "
                                                "lists them)")
    if exc.status_code == 405:
        allowed = (exc.headers or {}).get("Allow", "")
        return FieldError(field="method", message=f"{shown(request.method)} is not allowed here (allowed: {allowed})")
    return None


def _named(message: str) -> FieldError | None:
    """``field.path: rule`` as a FieldError; None when the message does not start with a field."""
    field, sep, rule = message.partition(": ")
    return FieldError(field=field, message=rule) if sep and field and " " not in field else None


async def _on_bad_input(_request: Request, exc: Exception) -> JSONResponse:
    message = str(exc)
    return invalid([_named(message) or FieldError(field="body", message=message)])


async def _on_unexpected(request: Request, exc: Exception) -> JSONResponse:
    log.error("unhandled error on %s", shown(request.url.path, 200), exc_info=exc)
    return error_response(500, "internal server error (logged)", headers={"X-Content-Type-Options": NOSNIFF_VALUE})


def install(app: FastAPI) -> None:
    app.add_exception_handler(RequestValidationError, _on_validation_error)
    app.add_exception_handler(HTTPException, _on_http_error)
    app.add_exception_handler(BadInput, _on_bad_input)
    app.add_exception_handler(Exception, _on_unexpected)


#: the error responses every /v1 operation documents
ERRORS: dict[int | str, dict[str, Any]] = {
    code: {"model": ErrorResponse, "description": text}
    for code, text in (
        (400, "the Host header is not host[:port], or names a host this server does not serve"),
        (413, "request body larger than the server limit"),
        (415, "a POST whose body is not Content-Type: application/json, also an empty one (a cross-site form "
              "cannot send that type without the browser asking first)"),
        (422, "invalid input: each line names the field and the rule"),
        (500, "server bug (never caused by input)"),
        (503, "over capacity: retry after the Retry-After header's seconds"),
    )
}
