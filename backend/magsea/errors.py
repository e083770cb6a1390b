"""The exception tree of magsea.

The core raises these; only ``magsea.api.errors`` turns them into HTTP responses
and the CLI into exit codes. Every error carries the offending field, value and,
where one exists, the allowed range, and its message follows one pattern::

    Input outer_radius_m must be larger than inner_radius_m (0.03); instead received 0.02.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any


class MagseaError(Exception):
    """Base of every error magsea raises on purpose."""

    def __init__(
        self,
        message: str,
        *,
        field: str | None = None,
        value: Any = None,
        allowed: str | None = None,
        details: Any = None,
    ) -> None:
        super().__init__(message)
        self.message = message
        self.field = field
        self.value = value
        self.allowed = allowed
        self.details = details

    def __reduce__(self) -> tuple[Any, ...]:
        # Keep field, value, allowed and details when the error crosses a process.
        return (_rebuild, (type(self), self.message, dict(self.__dict__)))


def _rebuild(cls: type[MagseaError], message: str, state: dict[str, Any]) -> MagseaError:
    error = cls.__new__(cls)
    Exception.__init__(error, message)
    error.__dict__.update(state)
    return error


class InputError(MagseaError, ValueError):
    """An input is outside its allowed range or malformed."""


class DesignError(InputError):
    """An element design violates its geometric constraints (Eq 1, Eq 2)."""


class DataError(InputError):
    """A dataset (force curve CSV, bench session CSV, ...) is malformed."""


class ControlError(InputError):
    """A controller or plant cannot be built from the given parameters."""


class NotFoundError(MagseaError, LookupError):
    """A named object (preset, dataset, design, session, ...) does not exist."""


class ConflictError(MagseaError):
    """The request conflicts with stored state (e.g. deleting a dataset in use)."""


class DeviceError(MagseaError, OSError):
    """A serial device cannot be opened, read or is not allowed."""


class MissingExtraError(MagseaError):
    """An optional part of magsea (an extra such as ``magsea[cad]``) is not installed."""


class JobCancelled(MagseaError):
    """A long computation (sweep, simulation) was cancelled by its caller.

    Not :class:`asyncio.CancelledError`, which cancels a coroutine; this one ends a job.
    """


def input_error(
    field: str,
    requirement: str,
    value: Any,
    *,
    allowed: str | None = None,
    cls: type[InputError] = InputError,
) -> InputError:
    """Build an error with the project's message pattern.

    Parameters
    ----------
    field : str
        Name of the offending input, with its unit (``outer_radius_m``).
    requirement : str
        What the input must satisfy, e.g. ``"be larger than inner_radius_m (0.03)"``.
    value : Any
        The value received.
    allowed : str, optional
        The allowed range in words, e.g. ``"(0.03, inf)"``.
    cls : type, optional
        The error class to build.

    Examples
    --------
    >>> str(input_error("n_arms", "be at least 1", 0))
    'Input n_arms must be at least 1; instead received 0.'
    """
    msg = f"Input {field} must {requirement}; instead received {value!r}."
    return cls(msg, field=field, value=value, allowed=allowed or requirement)


@contextmanager
def field_prefix(
    prefix: str, *, only: Callable[[str], bool] | None = None, bare: bool = False
) -> Iterator[None]:
    """Point the field of a :class:`MagseaError` raised inside at the request path.

    ``outer_radius_m`` becomes ``design.outer_radius_m``; a field that already starts with
    the prefix stays, with ``only`` just the fields it accepts are prefixed, and with
    ``bare`` an error without a field gets ``prefix`` as its field.

    Examples
    --------
    >>> try:
    ...     with field_prefix("design"):
    ...         raise input_error("outer_radius_m", "be positive", -1.0)
    ... except InputError as exc:
    ...     exc.field
    'design.outer_radius_m'
    """
    try:
        yield
    except MagseaError as exc:
        field = exc.field
        if not field:
            if bare:
                exc.field = prefix
        elif not field.startswith(f"{prefix}.") and (only is None or only(field)):
            exc.field = f"{prefix}.{field}"
        raise
