"""GET /api/meta: limits, statuses, labels and the app version for the pages."""

from __future__ import annotations

from fastapi import APIRouter

from magsea.api.deps import ComputeDep, SettingsDep
from magsea.api.schemas.meta import Meta
from magsea.api.services.meta import meta

router = APIRouter(tags=["health"])


@router.get("/meta", summary="Constants the pages use: limits, job statuses, labels, version")
def get_meta(settings: SettingsDep, compute: ComputeDep) -> Meta:
    """The server's limits, the codes it answers with (each with its label) and the engine
    its sweeps run on."""
    return meta(settings, compute)
