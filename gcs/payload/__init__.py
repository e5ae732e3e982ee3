"""Payload: camera models and survey spacing (camera), camera trigger mission items
(triggers), pixel <-> ground georeferencing (georef), inspected fraction and gaps of the regions
(inspected), and the capture pipeline (collector, detect, findings, report)."""
