"""Argument helpers shared by the sub-commands (no numerical imports: ``--help`` stays fast)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from magsea.errors import input_error


def name_value_pairs(
    items: list[str], option: str, *, form: str = "NAME=VALUE"
) -> list[tuple[str, str]]:
    """Split repeated ``NAME=VALUE`` options into stripped ``(name, value)`` pairs
    (``form`` is how the error message spells the expected shape).

    Examples
    --------
    >>> name_value_pairs(["k = 30", "r=2"], "--param")
    [('k', '30'), ('r', '2')]
    """
    pairs = []
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise input_error(option, f"look like {form}", item)
        pairs.append((name.strip(), value.strip()))
    return pairs


def number(name: str, text: str) -> float:
    """``float(text)``, or an error naming ``name``.

    Examples
    --------
    >>> number("k", "1e3")
    1000.0
    """
    try:
        return float(text)
    except ValueError:
        raise input_error(name, "be a number", text) from None


def integer(name: str, text: str, allowed: str) -> int:
    """An integer from ``text`` (also written as ``1e4``), or an error naming ``name`` and
    the ``allowed`` range (argparse's own says neither the range nor the field's name).

    Examples
    --------
    >>> integer("budget", "2e3", "[40, 200000]")
    2000
    """
    try:
        return int(text)
    except ValueError:
        pass
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or not value.is_integer():
        raise input_error(name, f"be an integer in {allowed}", text, allowed=allowed)
    return int(value)


def add_engine_arguments(p: argparse.ArgumentParser) -> None:
    """``--engine``, ``--workers`` and ``--scheduler`` (magsea.compute.engines)."""
    p.add_argument(
        "--engine", choices=("local", "dask"),
        help="where the designs are evaluated: local (this machine, the default) or dask "
        "(a Dask cluster: embedded, or --scheduler / MAGSEA_DASK_SCHEDULER)",
    )  # fmt: skip
    p.add_argument(
        "--workers", type=int, metavar="N",
        help="dask: worker processes of the embedded cluster (default: one per core)",
    )  # fmt: skip
    p.add_argument(
        "--scheduler", metavar="ADDRESS",
        help="dask: an existing cluster's scheduler, e.g. tcp://host:8786 (implies --engine "
        "dask; default MAGSEA_DASK_SCHEDULER with --engine dask)",
    )  # fmt: skip


def output_dir(text: str, option: str = "--out") -> Path:
    """The directory ``text`` names, created if need be, or an error naming ``option``
    (a file of that name, no permission).

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     output_dir(tmp + "/a/b").is_dir()
    True
    """
    path = Path(text)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise input_error(option, f"be a directory that can be written ({exc.strerror})",
                          text) from None  # fmt: skip
    return path
