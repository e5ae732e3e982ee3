"""Suite-wide settings: property tests draw the same examples on every run (derandomised), so
CI results do not depend on luck; set HYPOTHESIS_PROFILE=explore to search with fresh seeds.
The suite starts some hundred ``python -m gcs`` and ``sim-vehicle`` subprocesses: they keep
their compiled bytecode (``__pycache__``, git-ignored) even where the environment says
PYTHONDONTWRITEBYTECODE, else each one compiles every module of gcs/ and sim_vehicle/ again."""

from __future__ import annotations

import os

from hypothesis import HealthCheck, settings

os.environ.pop("PYTHONDONTWRITEBYTECODE", None)  # for the subprocesses only: see above

settings.register_profile(
    "default",
    derandomize=True,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile("explore", deadline=None, max_examples=300)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))
