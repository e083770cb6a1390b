"""Property-based run of schemathesis against the live server's /openapi.json (all routes).

Every operation gets a few generated requests (schema-valid ones and ones that break
it); the server must never answer 500 and every response must match its documented
status codes, content type and schema. Heavy job inputs are bounded by the schema
and by the server's limits (sweep size, simulation steps).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
import schemathesis
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis.errors import Unsatisfiable
from schemathesis.checks import (
    content_type_conformance,
    not_a_server_error,
    response_schema_conformance,
    status_code_conformance,
)

from magsea.api.server import ServerThread
from magsea.config import Settings

CHECKS = [
    not_a_server_error,
    status_code_conformance,
    content_type_conformance,
    response_schema_conformance,
]


@pytest.fixture(scope="module")
def live(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServerThread]:
    data = Path(tmp_path_factory.mktemp("schemathesis"))
    settings_ = Settings(
        data_dir=data,
        max_sweep_designs=200,
        max_optimisation_evaluations=200,
        max_simulation_steps=20_000,
        simulation_background_steps=5_000,
        job_workers=1,
        max_verify_cost_s=2.0,
    )
    with ServerThread(settings_) as server:
        yield server


# Operations that wait for the board's next readings (up to their timeout_s, a long poll
# by design); tests/bench drives them with the emulator.
WAITING = {("POST", "/api/bench/tare"), ("POST", "/api/sessions/{session_id}/capture")}
STUDIO_PATHS = (
    "/api/bench",
    "/api/sessions",
    "/api/health",
    "/api/magnets",
    "/api/element",
    "/api/designs",
    "/api/requirement-sets",
    "/api/sweeps",
    "/api/optimisations",
    "/api/control",
    "/api/simulations",
    "/api/paper",
    "/api/dynamic",
)
MODES = (schemathesis.GenerationMode.POSITIVE, schemathesis.GenerationMode.NEGATIVE)


def _exercise(operation: schemathesis.APIOperation, mode: schemathesis.GenerationMode) -> None:
    @given(case=operation.as_strategy(mode))
    @settings(
        max_examples=6,
        deadline=None,
        derandomize=True,
        database=None,
        suppress_health_check=list(HealthCheck),
        phases=[Phase.explicit, Phase.generate],
    )
    def run(case: schemathesis.Case) -> None:
        case.call_and_validate(checks=CHECKS, timeout=60)

    run()


def test_no_server_error_and_no_schema_violation(live: ServerThread) -> None:
    schema = schemathesis.openapi.from_url(f"{live.url}/openapi.json")
    failures: list[str] = []
    count = 0
    for result in schema.get_all_operations():
        operation = result.ok()
        if not operation.path.startswith(STUDIO_PATHS):
            continue
        if (operation.method.upper(), operation.path) in WAITING:
            continue
        count += 1
        for mode in MODES:
            name = f"{operation.method.upper()} {operation.path} [{mode.value}]"
            try:
                _exercise(operation, mode)
            except Unsatisfiable:
                # Nothing of this operation can be made invalid (no parameters, no body).
                assert mode is schemathesis.GenerationMode.NEGATIVE, name
            except (Exception, BaseExceptionGroup) as exc:  # collect every failure, then report
                failures.append(f"{name}: {exc}")
    assert count >= 55  # every operation but the two long polls
    assert failures == [], "\n\n".join(failures)
