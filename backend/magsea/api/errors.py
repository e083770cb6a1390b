"""The one place where errors become HTTP responses.

Every error leaves the API as ``{"error": {"code", "message", "field", "details"}}``:
core exceptions (``magsea.errors``), request validation, unknown routes, oversized
bodies and anything unexpected (a 500 without a traceback; the traceback goes to
the log only).
"""

from __future__ import annotations

import logging
import math
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from sqlalchemy.exc import DatabaseError, IntegrityError, OperationalError
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from magsea.errors import (
    ConflictError,
    ControlError,
    DataError,
    DesignError,
    DeviceError,
    InputError,
    JobCancelled,
    MagseaError,
    MissingExtraError,
    NotFoundError,
)

log = logging.getLogger("magsea.api")

#: (exception class, HTTP status, error code), most specific first.
ERROR_MAP: tuple[tuple[type[MagseaError], int, str], ...] = (
    (DesignError, 422, "design_error"),
    (DataError, 422, "data_error"),
    (ControlError, 422, "control_error"),
    (InputError, 422, "invalid_input"),
    (NotFoundError, 404, "not_found"),
    (ConflictError, 409, "conflict"),
    (DeviceError, 503, "device_error"),
    (MissingExtraError, 503, "missing_extra"),
    (JobCancelled, 409, "cancelled"),
)

_HTTP_CODES = {
    400: "bad_request",
    401: "unauthorized",
    403: "forbidden",
    404: "not_found",
    405: "method_not_allowed",
    409: "conflict",
    413: "payload_too_large",
    415: "unsupported_media_type",
    422: "invalid_input",
    503: "unavailable",
}


_BODY_PARSE_DETAIL = "There was an error parsing the body"


class PayloadTooLargeError(MagseaError):
    """A request body or upload exceeds the configured limit."""


class UnauthorizedError(MagseaError):
    """A request needs the API token and did not carry it."""


def error_body(
    code: str, message: str, field: str | None = None, details: Any = None
) -> dict[str, Any]:
    """Build the error document (text that UTF-8 cannot carry, e.g. a lone surrogate an
    input echoed back, is escaped)."""
    return {
        "error": {
            "code": code,
            "message": _utf8_safe(message),
            "field": _utf8_safe(field),
            "details": _utf8_safe(details),
        }
    }


def _utf8_safe(value: Any) -> Any:
    """``value`` with every string encodable as UTF-8 (lone surrogates as ``\\udXXX``)."""
    if isinstance(value, str):
        try:
            value.encode("utf-8")
        except UnicodeEncodeError:
            return value.encode("utf-8", "backslashreplace").decode("utf-8")
        return value
    if isinstance(value, dict):
        return {_utf8_safe(k): _utf8_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_utf8_safe(v) for v in value]
    return value


def _jsonable(value: Any) -> Any:
    """Turn a value into something JSON can carry (NaN and inf become strings)."""
    if value is None or isinstance(value, bool | int | str):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else repr(value)
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, bytes):
        return value[:200].decode("utf-8", "replace")
    return str(value)


def status_for(exc: MagseaError) -> tuple[int, str]:
    """Return the HTTP status and error code for a core exception."""
    if isinstance(exc, PayloadTooLargeError):
        return 413, "payload_too_large"
    if isinstance(exc, UnauthorizedError):
        return 401, "unauthorized"
    for cls, status, code in ERROR_MAP:
        if isinstance(exc, cls):
            return status, code
    return 400, "bad_request"


def magsea_error_response(exc: MagseaError) -> JSONResponse:
    """Render a core exception."""
    status, code = status_for(exc)
    details: dict[str, Any] = {}
    if exc.value is not None:
        details["value"] = _jsonable(exc.value)
    if exc.allowed is not None:
        details["allowed"] = exc.allowed
    if exc.details is not None:
        details["details"] = _jsonable(exc.details)
    headers = {"WWW-Authenticate": "Bearer"} if status == 401 else None
    return JSONResponse(
        error_body(code, exc.message, exc.field, details or None), status, headers=headers
    )


def _field_name(loc: tuple[Any, ...] | list[Any]) -> str | None:
    parts = [str(p) for p in loc]
    where = parts[0] if parts else None
    if parts and parts[0] in ("body", "query", "path", "header", "cookie", "form"):
        parts = parts[1:]
    # The whole body (wrong type, a cross-field check) is the field "body", not null.
    return ".".join(parts) or ("body" if where == "body" else None)


def _validation_message(field: str | None, err: dict[str, Any]) -> str:
    name = field or "body"
    kind = err.get("type", "")
    text = str(err.get("msg", "is invalid"))
    if kind == "missing":
        return f"Input {name} is required; it is missing."
    if kind in ("json_invalid", "json_type"):
        return f"The request body is not valid JSON ({text})."
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        # pydantic names the internal class ("instance of MagnetCreate"): say what is meant.
        shown = _jsonable(err.get("input"))
        got = "" if isinstance(shown, dict | list) else f"; instead received {shown!r}"
        return f"Input {name} must be a JSON object{got}."
    if text.startswith("Input should "):
        requirement = "must " + text[len("Input should ") :]
    elif text.startswith("Value error, "):
        return text[len("Value error, ") :]
    else:
        requirement = "is invalid: " + text[0].lower() + text[1:] if text else "is invalid"
    value = err.get("input")
    shown = _jsonable(value)
    if isinstance(shown, dict | list):
        return f"Input {name} {requirement}."
    return f"Input {name} {requirement}; instead received {shown!r}."


def validation_error_response(exc: RequestValidationError) -> JSONResponse:
    """Render a request validation error; the first problem is the message."""
    errors = list(exc.errors())
    details = [
        {
            "field": _field_name(e.get("loc", ())),
            "type": e.get("type"),
            "message": _validation_message(_field_name(e.get("loc", ())), e),
        }
        for e in errors
    ]
    first = errors[0] if errors else {}
    field = _field_name(first.get("loc", ()))
    message = _validation_message(field, first) if first else "The request is invalid."
    return JSONResponse(error_body("invalid_input", message, field, details), 422)


#: Seconds a client should wait before retrying when the database is busy.
RETRY_AFTER_S = 2


def _is_busy(exc: OperationalError) -> bool:
    text = str(exc.orig or exc).lower()
    return "database is locked" in text or "database table is locked" in text or "busy" in text


def database_error_response(request: Request | None, exc: DatabaseError) -> JSONResponse:
    """A database failure: 503 with a retry hint when busy, 503 naming a damaged file.

    The problem is remembered on the app context, so that ``/api/health`` reports
    "degraded" until a check finds the database intact again.
    """
    from magsea.db.session import database_reason

    reason = database_reason(exc)
    if isinstance(exc, IntegrityError):
        message = f"The request conflicts with stored data ({reason})."
        return JSONResponse(error_body("conflict", message), 409)
    if isinstance(exc, OperationalError) and _is_busy(exc):
        message = (
            f"The database is busy (another writer holds its lock); nothing was stored. "
            f"Retry in {RETRY_AFTER_S} s."
        )
        return JSONResponse(
            error_body("database_busy", message, None, {"retry_after_s": RETRY_AFTER_S}),
            503,
            headers={"Retry-After": str(RETRY_AFTER_S)},
        )
    log.error("database error: %s", reason)
    context = getattr(request.app.state, "magsea", None) if request is not None else None
    if context is not None:
        context.database_problem = reason
    message = (
        f"The database cannot be used ({reason}); nothing was stored. See /api/health; "
        "the server's administrator must restore the database from a backup."
    )
    return JSONResponse(error_body("database_error", message), 503)


def install_error_handlers(app: FastAPI) -> None:
    """Register every handler on ``app``."""

    @app.exception_handler(MagseaError)
    async def _magsea(_request: Request, exc: MagseaError) -> JSONResponse:
        return magsea_error_response(exc)

    @app.exception_handler(RequestValidationError)
    async def _validation(_request: Request, exc: RequestValidationError) -> JSONResponse:
        return validation_error_response(exc)

    @app.exception_handler(StarletteHTTPException)
    async def _http(_request: Request, exc: StarletteHTTPException) -> JSONResponse:
        if exc.status_code == 400 and exc.detail == _BODY_PARSE_DETAIL:
            # FastAPI's answer to a body it cannot decode: an invalid input like any other.
            message = "The request body cannot be decoded: it must be UTF-8 JSON (or a form)."
            return JSONResponse(error_body("invalid_input", message, "body"), 422)
        code = _HTTP_CODES.get(exc.status_code, "error")
        message = str(exc.detail) if exc.detail else code.replace("_", " ")
        if exc.status_code == 404 and message == "Not Found":
            message = "No such route or object."
        return JSONResponse(
            error_body(code, message), exc.status_code, headers=getattr(exc, "headers", None)
        )

    @app.exception_handler(DatabaseError)
    async def _database(request: Request, exc: DatabaseError) -> JSONResponse:
        return database_error_response(request, exc)

    @app.exception_handler(RecursionError)
    async def _recursion(_request: Request, exc: RecursionError) -> JSONResponse:
        # JSON nested thousands deep: the parser or the validator ran out of stack.
        message = "The request body is nested too deeply to be read."
        return JSONResponse(error_body("invalid_input", message, "body"), 422)

    @app.exception_handler(OverflowError)
    async def _overflow(_request: Request, exc: OverflowError) -> JSONResponse:
        # Numbers beyond what the database or the numerics hold come from the input.
        message = f"A number in the request is too large to process ({exc})."
        return JSONResponse(error_body("invalid_input", message), 422)


def internal_error_response(exc: BaseException) -> JSONResponse:
    """The 500 answer: the exception's class only, the traceback goes to the log."""
    return JSONResponse(
        error_body("internal", f"Internal error ({exc.__class__.__name__}); see the log."), 500
    )


class CatchUnexpected:
    """Answer an unexpected exception with the error shape, inside the CORS layer.

    Starlette's outermost error middleware re-raises after answering, which makes
    uvicorn drop the keep-alive connection, and it sits outside the CORS middleware,
    so the browser cannot read the answer. This middleware is added first (innermost
    of the app's middlewares) and ends the request normally.
    """

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        started = False

        async def tracking_send(message: Message) -> None:
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, receive, tracking_send)
        except Exception as exc:
            log.exception("unexpected error in %s %s", scope.get("method"), scope.get("path"))
            if started:
                # Part of the answer is out; uvicorn closes the connection.
                return
            await internal_error_response(exc)(scope, receive, send)
