"""The ground station's half of the wire: links, vehicles by system id, and the MAVLink
microservices as sans-IO state machines (``heartbeat``, ``mission``, ``command``, ``params``)
with their vehicle-side twins for emulators and tests."""

from gcs.comms.items import FENCE, MISSION, RALLY, MissionItem
from gcs.comms.link import Link
from gcs.comms.network import Event, Network
from gcs.comms.urls import LinkURL, parse_link_url
from gcs.comms.vehicle import UploadReport, Vehicle

__all__ = [
    "FENCE",
    "MISSION",
    "RALLY",
    "Event",
    "Link",
    "LinkURL",
    "MissionItem",
    "Network",
    "UploadReport",
    "Vehicle",
    "parse_link_url",
]
