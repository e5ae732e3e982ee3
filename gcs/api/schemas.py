"""Request bodies of the API (pydantic). Bounds keep every number in a range the planner and
the vehicles can use: metres, m/s, fractions 0..1. Planner-level checks (pattern names,
polygons) stay with the planner, whose PlanningError names the field."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from gcs.planning.settings import DEFAULTS
from gcs.service.fleet import COMMANDS

Command = Literal["arm", "disarm", "takeoff", "mode", "rtl", "land"]
assert set(COMMANDS) == set(Command.__args__)  # type: ignore[attr-defined]


class Overlap(BaseModel):
    """Fractions of the image. The upper bound (0.95) is checked with the camera
    (:func:`gcs.planning.camera.parse_overlap`), whose 422 tells a percentage from a fraction
    ("a percentage? use 0.3"), so it is not repeated here."""

    model_config = ConfigDict(extra="forbid")
    side: float | None = Field(
        None, ge=0.0, allow_inf_nan=False, description="side overlap, fraction (0..0.95)"
    )
    front: float | None = Field(
        None, ge=0.0, allow_inf_nan=False, description="front overlap, fraction (0..0.95)"
    )


class VehicleBody(BaseModel):
    """The vehicle profile (:class:`gcs.planning.vehicle.VehicleProfile`, which checks the
    ranges and names ``options.vehicle.<key>``); left-out fields keep their defaults."""

    model_config = ConfigDict(extra="forbid")
    speed: float | None = Field(None, allow_inf_nan=False, description="cruise, m/s")
    endurance_min: float | None = Field(
        None, allow_inf_nan=False, description="usable flight minutes at cruise"
    )
    reserve: float | None = Field(None, allow_inf_nan=False, description="0..0.9 kept at landing")
    max_items: int | None = Field(None, description="mission items the autopilot holds")
    swap_min: float | None = Field(None, allow_inf_nan=False, description="battery swap, min")
    climb_s: float | None = Field(None, allow_inf_nan=False, description="take off and climb, s")
    land_s: float | None = Field(None, allow_inf_nan=False, description="descend and land, s")
    accel: float | None = Field(
        None, allow_inf_nan=False, description="horizontal acceleration at turns, m/s²"
    )


class MissionOptionsBody(BaseModel):
    """A create request's options. None means "not given": the defaults are those of
    :data:`gcs.planning.settings.DEFAULTS` (``GET /api/defaults``), applied once, where the
    request is loaded (:func:`gcs.mission.request.load_request`)."""

    model_config = ConfigDict(extra="forbid")
    pattern: str | None = Field(None, max_length=40, description="spiral | boustrophedon")
    assigner: str | None = Field(None, max_length=40, description="binpat | exact")
    spiral_finish: str | None = Field(None, max_length=40, description="none | close | core")
    order: str | None = Field(None, max_length=40, description="christofides | exact")
    wp_spacing: float | None = Field(None, gt=0.0, le=1000.0, description="m")
    clearance: float | None = Field(
        None, ge=0.0, le=100.0, description="m kept from keep-out zones and the fence (2)"
    )
    lane_width: float | None = Field(None, gt=0.0, le=500.0, description="m")
    altitude: float | None = Field(
        None, gt=0.0, le=500.0, description=f"m above home, first UAV ({DEFAULTS.altitude:g})"
    )
    layer_step: float | None = Field(
        None, ge=0.0, le=100.0, description=f"m between UAV layers ({DEFAULTS.layer_step:g})"
    )
    speed: float | None = Field(None, gt=0.0, le=30.0, description=f"m/s ({DEFAULTS.speed:g})")
    camera: str | dict[str, Any] | None = Field(None, description="preset name or object")
    vehicle: VehicleBody | None = Field(
        None, description="one battery's and the autopilot's limits: the plan gets sorties"
    )
    overlap: Overlap | None = None

    def plain(self) -> dict[str, Any]:
        """The options given, as a dict without the ones left out."""
        return self.model_dump(exclude_none=True)


class MissionCreate(BaseModel):
    """The body of ``POST /api/missions``: exactly one of scenario or plant, with options."""

    model_config = ConfigDict(extra="forbid")
    name: str | None = Field(None, max_length=200)
    scenario: dict[str, Any] | None = Field(
        None,
        description="scenario JSON (local metres, with origin; optional fence {polygon} and "
        "keep_out [{id, polygon}]) or a GeoJSON FeatureCollection (Polygons with role fence / "
        "keep_out)",
    )
    plant: str | int | None = Field(None, description="bundled plant: name or 1-based index")
    uavs: int | None = Field(None, ge=1, le=20, description="UAVs for a plant (default 3)")
    layout: dict[str, Any] | None = Field(
        None,
        description="the plant's as-built module layout: GeoJSON FeatureCollection of "
        'Polygons with role "module" and region, row, table, index (gcs.payload.layout)',
    )
    options: MissionOptionsBody = Field(default_factory=MissionOptionsBody)


class UploadRequest(BaseModel):
    """Which vehicle flies which UAV (the rest are assigned automatically)."""

    model_config = ConfigDict(extra="forbid")
    assignments: dict[str, Annotated[int, Field(ge=1, le=255)]] | None = Field(
        None, description="uav id -> system id; the others are assigned automatically"
    )


class VehicleCommand(BaseModel):
    """One operator command to a vehicle."""

    model_config = ConfigDict(extra="forbid")
    command: Command
    altitude: float | None = Field(None, gt=0.0, le=500.0, description="takeoff, m above home")
    mode: str | None = Field(None, min_length=1, max_length=32, description="mode name")
    force: bool = False


def inline_schema(model: type[BaseModel]) -> dict[str, Any]:
    """The model's JSON schema with its ``$defs`` inlined (for an ``openapi_extra`` body)."""
    schema = model.model_json_schema()
    defs = schema.pop("$defs", {})

    def resolve(node: Any) -> Any:
        if isinstance(node, dict):
            ref = node.get("$ref")
            if isinstance(ref, str) and ref.startswith("#/$defs/"):
                return resolve(defs[ref.rsplit("/", 1)[1]])
            return {k: resolve(v) for k, v in node.items()}
        if isinstance(node, list):
            return [resolve(v) for v in node]
        return node

    return resolve(schema)
