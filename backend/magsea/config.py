"""One settings object for the whole application.

Every value can come from the environment with the ``MAGSEA_`` prefix
(``MAGSEA_DATABASE_URL``, ``MAGSEA_API_TOKEN``, ``MAGSEA_CORS_ORIGINS='["http://x"]'``, ...);
tests and the command line build a :class:`Settings` explicitly instead.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field, SecretStr, field_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

from magsea.core.limits import MAX_STEPS

_PACKAGE_DIR = Path(__file__).resolve().parent
# In a source checkout the package lives in ``<repo>/backend/magsea``.
_REPO_DIR = _PACKAGE_DIR.parent.parent


def default_data_dir() -> Path:
    """Return the per-user data directory (``$XDG_DATA_HOME/magsea``)."""
    base = os.environ.get("XDG_DATA_HOME") or str(Path.home() / ".local" / "share")
    return Path(base) / "magsea"


class Settings(BaseSettings):
    """Settings of the magsea server, database and bench."""

    model_config = SettingsConfigDict(env_prefix="MAGSEA_", extra="ignore")

    # Where things live.
    data_dir: Path = Field(default_factory=default_data_dir, description="Data directory.")
    database_url: str | None = Field(
        default=None,
        description="SQLAlchemy URL; default is a SQLite file magsea.db in data_dir.",
    )
    migrations_dir: Path | None = Field(
        default=None, description="Alembic script directory; default is the checkout's alembic/."
    )
    frontend_dir: Path | None = Field(
        default=None, description="Static frontend directory; default is the checkout's frontend/."
    )

    # Bind address.
    host: str = "127.0.0.1"
    port: int = Field(default=8000, ge=0, le=65535)

    # Web security.
    cors_origins: Annotated[list[str], NoDecode] = Field(default_factory=list)
    trusted_origins: Annotated[list[str], NoDecode] = Field(
        default_factory=list,
        description="Origins besides the server's own (and cors_origins) whose pages may "
        "change state and open websockets (e.g. a reverse proxy's public address).",
    )
    api_token: SecretStr | None = None

    # Request limits.
    max_request_bytes: int = Field(default=2_000_000, gt=0)
    max_upload_bytes: int = Field(default=1_000_000, gt=0)
    max_sweep_designs: int = Field(default=20_000, gt=0)
    max_optimisation_evaluations: int = Field(
        default=20_000, gt=0, description="Largest budget (evaluations) of one optimisation."
    )
    max_simulation_steps: int = Field(default=MAX_STEPS, gt=0)
    simulation_background_steps: int = Field(
        default=500_000, ge=0, description="Simulations needing more steps run as jobs."
    )
    job_workers: int = Field(default=2, ge=1, le=32)
    max_verify_cost_s: float = Field(
        default=300.0, gt=0,
        description="Largest estimated single-core time of one 3-D verification, s.",
    )  # fmt: skip

    # Where sweeps and optimisations run, see the README's "the local or the Dask engine".
    engine: Literal["local", "dask"] = Field(
        default="local",
        description="local: this machine's processes; dask: a Dask cluster (magsea[dask]).",
    )
    dask_scheduler: str | None = Field(
        default=None,
        description="Dask: an existing cluster's scheduler (tcp://host:8786); default an "
        "embedded cluster of dask_workers processes, started with the first job.",
    )
    dask_workers: int | None = Field(
        default=None, ge=1, le=256, description="Dask: processes of the embedded cluster."
    )
    sweep_parquet_designs: int = Field(
        default=5000,
        ge=0,
        description="Sweeps of at least this many designs keep their rows in a Parquet file "
        "in data_dir/results (the database holds the job and a summary).",
    )

    # HTTP server limits (uvicorn), see the README's "Limits" section.
    http_keep_alive_timeout_s: int = Field(
        default=5, ge=1, le=600, description="Idle keep-alive connections close after this."
    )
    http_header_timeout_s: float = Field(
        default=10.0,
        gt=0,
        le=600,
        description="A connection that has not sent a complete request head in this time "
        "is closed (slow or half-open clients).",
    )
    http_max_concurrency: int = Field(
        default=256,
        ge=1,
        le=100_000,
        description="Open connections and tasks beyond this are answered 503.",
    )
    http_graceful_shutdown_s: int = Field(
        default=5, ge=0, le=600, description="Longest wait for open connections at shutdown."
    )
    page_size_max: int = Field(default=1000, gt=0)

    # Test bench (used by magsea.bench).
    serial_allow_list: Annotated[list[str], NoDecode] = Field(
        default_factory=lambda: ["/dev/ttyACM*", "/dev/ttyUSB*"]
    )
    serial_device: str | None = None
    serial_baud: int = Field(default=9600, gt=0)
    emulator: bool | None = Field(
        default=None, description="Use the built-in load-cell emulator; default: no device given."
    )
    emulator_mode: Literal["button", "stream"] = Field(
        default="button",
        description="button: one reading per (emulated) press, as the shipped firmware; "
        "stream: readings at emulator_rate_hz.",
    )
    emulator_rate_hz: float | None = Field(
        default=None, gt=0, le=10_000, description="Streaming rate; default the emulator's."
    )
    emulator_time_scale: float | None = Field(
        default=None, gt=0, le=1, description="Speed-up of the firmware's 10 x 100 ms averaging."
    )
    emulator_seed: int | None = Field(default=None, description="Seed of the emulator's noise.")

    @field_validator(
        "database_url",
        "migrations_dir",
        "frontend_dir",
        "serial_device",
        "api_token",
        "emulator",
        "emulator_rate_hz",
        "emulator_time_scale",
        "emulator_seed",
        "dask_scheduler",
        "dask_workers",
        mode="before",
    )
    @classmethod
    def _empty_is_unset(cls, value: object) -> object:
        """An empty environment variable (``MAGSEA_SERIAL_DEVICE=``) means "not set"."""
        if isinstance(value, str) and not value.strip():
            return None
        return value

    @field_validator("cors_origins", "trusted_origins", "serial_allow_list", mode="before")
    @classmethod
    def _split_list(cls, value: object) -> object:
        """Accept a JSON list or a comma-separated string from the environment."""
        if isinstance(value, str):
            text = value.strip()
            if text.startswith("["):
                import json

                return json.loads(text)
            return [part.strip() for part in text.split(",") if part.strip()]
        return value

    @property
    def resolved_database_url(self) -> str:
        """The database URL, defaulting to ``sqlite:///<data_dir>/magsea.db``."""
        if self.database_url:
            return self.database_url
        return f"sqlite:///{(Path(self.data_dir) / 'magsea.db').as_posix()}"

    @property
    def use_emulator(self) -> bool:
        """Whether the bench uses the emulator (the default when no device is given)."""
        if self.emulator is None:
            return self.serial_device is None
        return self.emulator

    @property
    def resolved_migrations_dir(self) -> Path:
        """The Alembic script directory."""
        return Path(self.migrations_dir) if self.migrations_dir else _REPO_DIR / "alembic"

    @property
    def resolved_frontend_dir(self) -> Path:
        """The static frontend directory."""
        return Path(self.frontend_dir) if self.frontend_dir else _REPO_DIR / "frontend"

    @property
    def api_token_value(self) -> str | None:
        """The API token as a plain string, or None when none is configured."""
        if self.api_token is None:
            return None
        value = self.api_token.get_secret_value()
        return value or None
