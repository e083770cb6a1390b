"""Suite-wide settings: deterministic hypothesis profile, no global state left behind."""

from __future__ import annotations

import os

from hypothesis import HealthCheck, settings

settings.register_profile(
    "magsea",
    max_examples=int(os.environ.get("MAGSEA_HYPOTHESIS_EXAMPLES", "60")),
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("magsea")
