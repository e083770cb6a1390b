"""Start-up of the command line: building the parser imports no heavy library.

``magsea --help`` and every sub-command's ``--help`` must not wait for python-control,
SciPy, numba, NumPy or the web stack: the commands import what they need when they run.
Checked on the modules a fresh interpreter has loaded, not on time (which depends on the
machine; ``benchmarks/startup.py`` prints the time).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

#: Packages the parser must not import (top-level names, and scipy.signal by name).
HEAVY = (
    "control", "scipy", "numba", "numpy", "magpylib", "fastapi", "starlette", "uvicorn",
    "sqlalchemy", "alembic", "pydantic", "pydantic_settings", "plotly", "serial", "httpx",
    "build123d", "OCP",
)  # fmt: skip

_EVERY_HELP = """
import argparse, json, sys
from magsea.cli import build_parser

def helps(parser):
    yield parser.format_help()
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                yield from helps(sub)

texts = list(helps(build_parser()))
json.dump({"helps": len(texts), "modules": sorted(sys.modules)}, sys.stdout)
"""


def _heavy(modules: list[str]) -> list[str]:
    return sorted(m for m in modules if m.split(".")[0] in HEAVY)


def test_magsea_help_imports_no_heavy_library() -> None:
    # -X importtime lists every module the real `python -m magsea --help` imports.
    proc = subprocess.run(
        [sys.executable, "-X", "importtime", "-m", "magsea", "--help"],
        capture_output=True, text=True, timeout=60, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "serve" in proc.stdout and "simulate" in proc.stdout
    imported = [
        line.rsplit("|", 1)[1].strip()
        for line in proc.stderr.splitlines()
        if line.startswith("import time:") and "|" in line
    ]
    assert "magsea.cli" in imported  # the listing is real
    assert _heavy(imported) == []


def test_every_sub_command_help_imports_no_heavy_library() -> None:
    proc = subprocess.run(
        [sys.executable, "-c", _EVERY_HELP], capture_output=True, text=True, timeout=60,
        check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["helps"] >= 12  # magsea, its commands, and bench/db actions
    assert _heavy(out["modules"]) == []


def test_sweep_help_names_every_axis() -> None:
    # The --axis help states the axis names without importing the sweep module.
    from magsea.cli.element import _AXIS_NAMES
    from magsea.core.sweep import AXES

    assert tuple(AXES) == _AXIS_NAMES
    proc = subprocess.run(
        [sys.executable, "-m", "magsea", "sweep", "--help"], capture_output=True, text=True,
        timeout=60, check=False, env={**os.environ, "COLUMNS": "2000"},
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert f"Names: {', '.join(AXES)} (also" in proc.stdout


def test_simulating_does_not_import_python_control() -> None:
    # python-control (and through it SciPy's signal module and matplotlib) is imported by
    # the analyses that use it, so `magsea simulate` spends its time computing.
    code = (
        "import json, sys\n"
        "import magsea.cli.control, magsea.core.simulate, magsea.core.paper\n"
        "json.dump(sorted(sys.modules), sys.stdout)\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False
    )
    assert proc.returncode == 0, proc.stderr
    modules = json.loads(proc.stdout)
    assert "magsea.core.simulate" in modules and "numba" in modules
    assert [m for m in modules if m.split(".")[0] in ("control", "matplotlib")] == []
    assert "scipy.signal" not in modules
