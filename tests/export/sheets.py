"""The prototype's datasheet, built once per test process (it simulates for seconds) for
the export and the browser tests."""

from __future__ import annotations

import functools
from typing import Any

PHYSICS = "okken2021-prototype-physics"


@functools.cache
def prototype_sheet() -> tuple[dict[str, Any], str]:
    """``(datasheet_data(...), render_html(...))`` of the physics preset, hardware assumptions."""
    from magsea.core.presets import get_preset
    from magsea.export.datasheet import datasheet_data, render_html

    data = datasheet_data(get_preset(PHYSICS), name="Okken (2021) prototype", preset=PHYSICS)
    return data, render_html(data)
