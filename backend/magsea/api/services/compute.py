"""The engine the server's sweeps and optimisations run on (Settings.engine)."""

from __future__ import annotations

from magsea.compute.engines import EngineConfig
from magsea.config import Settings
from magsea.errors import MagseaError


def compute_config(settings: Settings) -> EngineConfig:
    """The :class:`EngineConfig` of ``settings`` (``MAGSEA_ENGINE``,
    ``MAGSEA_DASK_SCHEDULER``, ``MAGSEA_DASK_WORKERS``).

    Dask settings under the local engine are an error, named after the variable, rather
    than silently ignored.
    """
    if settings.engine == "local":
        for name in ("dask_scheduler", "dask_workers"):
            if getattr(settings, name) is not None:
                msg = (
                    f"Setting MAGSEA_{name.upper()} needs MAGSEA_ENGINE=dask; instead "
                    "MAGSEA_ENGINE is local."
                )
                raise MagseaError(msg, field=name, value=getattr(settings, name))
        return EngineConfig("local")
    try:
        return EngineConfig(
            "dask", workers=settings.dask_workers, scheduler=settings.dask_scheduler
        )
    except MagseaError as exc:
        if exc.field not in ("workers", "scheduler"):
            raise
        # the engine's "Input scheduler must ..." names the variable the value came from
        name = f"dask_{exc.field}"
        msg = exc.message.replace(f"Input {exc.field} ", f"Setting MAGSEA_{name.upper()} ", 1)
        raise type(exc)(msg, field=name, value=exc.value, allowed=exc.allowed) from None
