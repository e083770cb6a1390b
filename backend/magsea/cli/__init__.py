"""The ``magsea`` command line.

Each area registers its sub-commands from its own module (``element``, ``sheets``,
``control``, ``server``, ``bench``); this module only builds the parser and maps errors to exit
codes, so a bad input prints one line, never a traceback. Building the parser imports
no numerical or web library (the commands import them), so ``magsea --help`` is quick.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING, TypeGuard

from magsea import __version__
from magsea.cli import (
    bench,
    cad,
    control,
    dynamic,
    element,
    firmware,
    optimize,
    server,
    sheets,
    verify,
)
from magsea.errors import MagseaError

if TYPE_CHECKING:
    from pydantic import ValidationError

#: The modules that register sub-commands (``register(subparsers)``), in --help order.
COMMAND_MODULES = (
    element, verify, optimize, sheets, cad, control, firmware, server, bench, dynamic,
)  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser with every registered sub-command."""
    parser = argparse.ArgumentParser(
        prog="magsea",
        description="Design studio and test bench for magnetic NSEAs.",
    )
    parser.add_argument("--version", action="version", version=f"magsea {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for module in COMMAND_MODULES:
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except MagseaError as exc:
        print(f"magsea: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the reader went away (e.g. `| head`)
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        print("magsea: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        if not _is_settings_error(exc):
            raise
        for err in exc.errors():
            name = ".".join(str(p) for p in err["loc"]) or "settings"
            env = f"MAGSEA_{name.upper()}"
            print(
                f"magsea: error: setting {name} ({env}) {err['msg'].lower()}; "
                f"instead received {err.get('input')!r}.",
                file=sys.stderr,
            )
        return 2


def _is_settings_error(exc: Exception) -> TypeGuard[ValidationError]:
    """Whether ``exc`` is pydantic's error about a bad setting (MAGSEA_* variable or option).

    pydantic is imported here, on the error path, not when the parser is built.
    """
    from pydantic import ValidationError

    return isinstance(exc, ValidationError)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
