"""Captures (camera images the vehicles report) and findings (defects) of the store (issue 6)."""

from __future__ import annotations

from typing import Any

from sqlalchemy import delete, select
from sqlalchemy.orm import Session

from gcs.store.base import StoreBase
from gcs.store.models import CAPTURE_STATES, WRITABLE, Capture, Finding, utcnow
from gcs.store.rows import check_choice, clean_fields, to_dict


class PayloadRecords(StoreBase):
    """Captures and findings; :class:`gcs.store.Store` adds the mission and fleet tables."""

    # -- captures --------------------------------------------------------------------------

    def upsert_capture(
        self, mission_id: int, system: int, image_index: int, **fields: Any
    ) -> dict[str, Any]:
        """Create or update the capture (system, mission, image_index); new ones start
        ``reported``. ``fields``: uav, time_boot_ms, time_utc (µs), lat, lon (deg), alt (m AMSL),
        relative_alt (m), q, file_url, file_path, region, mission_item, state, error,
        footprint, analysis."""
        fields = clean_fields(Capture, "captures", fields, WRITABLE["captures"])
        keys = clean_fields(
            Capture,
            "captures",
            {"mission_id": mission_id, "system": system, "image_index": image_index},
        )
        mission_id, system, image_index = keys["mission_id"], keys["system"], keys["image_index"]
        if "state" in fields:
            check_choice("state", fields["state"], CAPTURE_STATES)

        def tx(s: Session) -> dict[str, Any]:
            self._mission(s, mission_id)
            row = s.scalars(
                select(Capture).where(
                    Capture.system == system,
                    Capture.mission_id == mission_id,
                    Capture.image_index == image_index,
                )
            ).one_or_none()
            if row is None:
                row = Capture(
                    mission_id=mission_id, system=system, image_index=image_index, state="reported"
                )
                s.add(row)
            for key, value in fields.items():
                setattr(row, key, value)
            row.updated_at = utcnow()
            return self._stored(s, row)

        return self._run(tx, write=True, retry=True)

    def get_capture(self, capture_id: int) -> dict[str, Any] | None:
        def tx(s: Session) -> dict[str, Any] | None:
            row = s.get(Capture, capture_id)
            return None if row is None else to_dict(row)

        return self._run(tx)

    def list_captures(self, mission_id: int, system: int | None = None) -> list[dict[str, Any]]:
        """The captures of a mission (optionally of one vehicle) by system, then image index."""

        def tx(s: Session) -> list[dict[str, Any]]:
            query = select(Capture).where(Capture.mission_id == mission_id)
            if system is not None:
                query = query.where(Capture.system == system)
            rows = s.scalars(query.order_by(Capture.system, Capture.image_index))
            return [to_dict(c) for c in rows]

        return self._run(tx)

    # -- findings --------------------------------------------------------------------------

    def replace_findings(
        self, mission_id: int, findings: list[dict[str, Any]]
    ) -> list[dict[str, Any]]:
        """Replace all findings of a mission; each finding a dict of kind (required), lat, lon,
        delta_t_k, area_m2, region, captures (ids), detail. The stored findings with ids."""
        cleaned = []
        for i, finding in enumerate(findings):
            if not isinstance(finding, dict):
                raise ValueError(f"findings[{i}]: expected a dict, got {finding!r:.60}")
            if not finding.get("kind"):
                raise ValueError(f"findings[{i}]: 'kind' is required")
            where = f"findings[{i}]"
            cleaned.append(clean_fields(Finding, where, finding, WRITABLE["findings"]))

        def tx(s: Session) -> list[dict[str, Any]]:
            self._mission(s, mission_id)
            s.execute(delete(Finding).where(Finding.mission_id == mission_id))
            rows = [Finding(mission_id=mission_id, **f) for f in cleaned]
            s.add_all(rows)
            return [self._stored(s, f) for f in rows]

        return self._run(tx, write=True)

    def list_findings(self, mission_id: int) -> list[dict[str, Any]]:
        def tx(s: Session) -> list[dict[str, Any]]:
            rows = s.scalars(
                select(Finding).where(Finding.mission_id == mission_id).order_by(Finding.id)
            )
            return [to_dict(f) for f in rows]

        return self._run(tx)
