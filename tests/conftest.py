"""Suite-wide settings: property tests draw the same examples on every run (derandomised), so
CI results do not depend on luck; set HYPOTHESIS_PROFILE=explore to search with fresh seeds."""

from __future__ import annotations

import os

from hypothesis import HealthCheck, settings

settings.register_profile(
    "default",
    derandomize=True,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile("explore", deadline=None, max_examples=300)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))
