"""CAD export for the API: one model built at a time, the last few kept.

A build takes a second or two of OpenCascade booleans, so the routes are plain ``def``
routes (FastAPI runs them in its thread pool, off the event loop) and builds are
serialised by a lock, which also keeps the 2-core machines the studio runs on usable.
The preview and the download of the same design reuse one model.
"""

from __future__ import annotations

import hashlib
import json
import threading
from collections import OrderedDict
from typing import Any

from sqlalchemy.orm import Session

from magsea.api.schemas.cad import HubGeometryIn
from magsea.api.schemas.element import DesignSource
from magsea.api.services.designs import build_design
from magsea.core.hub_geometry import HubGeometry
from magsea.errors import field_prefix
from magsea.export import cad

_LOCK = threading.Lock()
_CACHE: OrderedDict[str, Any] = OrderedDict()
_CACHE_SIZE = 4


def hub_geometry(body: HubGeometryIn | None) -> HubGeometry:
    """The HubGeometry of a request (defaults for what it leaves out)."""
    fields = body.model_dump(exclude_none=True) if body is not None else {}
    with field_prefix("geometry"):
        return HubGeometry.from_dict(fields)


def cad_model(db: Session | None, source: DesignSource, geometry: HubGeometryIn | None) -> Any:
    """The CAD model of a request's design (built once per design and geometry)."""
    design = build_design(db, source)
    geo = hub_geometry(geometry)
    cad.require_cad()
    key = hashlib.sha256(
        json.dumps([design.to_dict(), geo.to_dict()], sort_keys=True, default=str).encode()
    ).hexdigest()
    with _LOCK:
        if key in _CACHE:
            _CACHE.move_to_end(key)
            return _CACHE[key]
        geometry_fields = set(HubGeometry.__dataclass_fields__)
        with (
            field_prefix("geometry", only=geometry_fields.__contains__),
            field_prefix("design", only=lambda name: name not in geometry_fields),
        ):
            model = cad.build_model(design, geo)
        _CACHE[key] = model
        while len(_CACHE) > _CACHE_SIZE:
            _CACHE.popitem(last=False)
        return model


def cad_zip(model: Any, checks: bool) -> bytes:
    """The zip of the model's files (and checks.json)."""
    with _LOCK:
        report = cad.run_checks(model) if checks else None
        return cad.cad_zip(model, report)


def preview(model: Any, tolerance_m: float) -> dict[str, Any]:
    """The preview meshes of a model."""
    with _LOCK:
        out = cad.preview_mesh(model, tolerance_m)
    out["geometry"] = model.geometry.to_dict()
    return out
