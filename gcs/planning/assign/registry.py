"""Name -> assigner, for the planner options and the CLI (``PlanOptions.assigner``)."""

from __future__ import annotations

from gcs.errors import PlanningError
from gcs.planning.assign.base import Assigner
from gcs.planning.assign.binpat import binpat_nm
from gcs.planning.assign.exact import exact_split

ASSIGNERS: dict[str, Assigner] = {"binpat": binpat_nm, "exact": exact_split}


def get_assigner(name: str) -> Assigner:
    """The assigner registered as ``name``; PlanningError (field ``options.assigner``) if none."""
    try:
        return ASSIGNERS[name]
    except (KeyError, TypeError):
        known = ", ".join(sorted(ASSIGNERS))
        raise PlanningError(
            f"unknown assigner {name!r}; choose one of: {known}", field="options.assigner"
        ) from None
