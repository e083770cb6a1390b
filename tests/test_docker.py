"""The container set-up: compose services, volumes and ports, and the image's command."""

from __future__ import annotations

import re
import shlex
from pathlib import Path
from typing import Any

import pytest
import yaml

from magsea.config import Settings

ROOT = Path(__file__).resolve().parents[1]
DOCKER = ROOT / "docker"


@pytest.fixture(scope="module")
def compose() -> dict[str, Any]:
    return yaml.safe_load((DOCKER / "compose.yaml").read_text())


def _dockerfile() -> list[tuple[str, str]]:
    """(instruction, arguments) of the Dockerfile, continuation lines joined."""
    text = re.sub(r"\\\n", " ", (DOCKER / "Dockerfile").read_text())
    out = []
    for line in text.splitlines():
        line = line.strip()
        if line and not line.startswith("#"):
            word, _, rest = line.partition(" ")
            out.append((word.upper(), rest.strip()))
    return out


def test_app_service_builds_the_image_and_keeps_data_in_a_named_volume(
    compose: dict[str, Any],
) -> None:
    app = compose["services"]["magsea"]
    assert app["build"]["dockerfile"] == "docker/Dockerfile"
    assert (DOCKER / app["build"]["context"] / app["build"]["dockerfile"]).resolve() == (
        DOCKER / "Dockerfile"
    )
    assert "profiles" not in app  # starts by default
    mounts = [v.split(":") for v in app["volumes"]]
    data = [m for m in mounts if m[1] == app["environment"]["MAGSEA_DATA_DIR"]]
    assert data and data[0][0] in compose["volumes"]
    assert app["ports"] == ["127.0.0.1:8000:8000"]


def test_postgres_is_optional_under_a_profile(compose: dict[str, Any]) -> None:
    pg = compose["services"]["postgres"]
    assert pg["profiles"] == ["postgres"]
    assert pg["image"].startswith("postgres:")
    volume, path = pg["volumes"][0].split(":")
    assert volume in compose["volumes"] and path == "/var/lib/postgresql/data"
    env = pg["environment"]
    documented = (DOCKER / "compose.yaml").read_text()
    url = f"postgresql+psycopg://{env['POSTGRES_USER']}:{env['POSTGRES_PASSWORD']}@postgres"
    assert url in documented  # the comment's URL matches the service


def test_environment_names_real_settings(compose: dict[str, Any]) -> None:
    fields = set(Settings.model_fields)
    for name in compose["services"]["magsea"]["environment"]:
        assert name.startswith("MAGSEA_")
        assert name.removeprefix("MAGSEA_").lower() in fields, name
    for word, rest in _dockerfile():
        if word == "ENV":
            for name in re.findall(r"(MAGSEA_\w+)=", rest):
                assert name.removeprefix("MAGSEA_").lower() in fields, name


def test_dockerfile_runs_magsea_serve_on_the_published_port() -> None:
    instructions = _dockerfile()
    (cmd,) = [rest for word, rest in instructions if word == "CMD"]
    argv = yaml.safe_load(cmd)  # the JSON (exec) form
    assert argv[:2] == ["magsea", "serve"]
    assert argv[argv.index("--port") + 1] == "8000"
    assert ("EXPOSE", "8000") in instructions
    copied = " ".join(rest for word, rest in instructions if word == "COPY")
    for needed in ("backend", "alembic", "frontend", "pyproject.toml"):
        assert needed in copied
    users = [rest for word, rest in instructions if word == "USER"]
    assert users and users[-1] != "root"
    runs = [shlex.split(rest) for word, rest in instructions if word == "RUN"]
    assert any(r[:2] == ["pip", "install"] for r in runs)


def test_empty_environment_values_mean_unset(monkeypatch: pytest.MonkeyPatch) -> None:
    # compose passes ${MAGSEA_SERIAL_DEVICE:-} as an empty string when it is not set
    monkeypatch.setenv("MAGSEA_SERIAL_DEVICE", "")
    monkeypatch.setenv("MAGSEA_DATABASE_URL", "")
    monkeypatch.setenv("MAGSEA_API_TOKEN", "")
    settings = Settings(data_dir=Path("/data"))
    assert settings.serial_device is None and settings.use_emulator
    assert settings.resolved_database_url == "sqlite:////data/magsea.db"
    assert settings.api_token_value is None
