"""The REST and WebSocket API of the GCS service (FastAPI): ``create_app(settings)``."""

from gcs.api.app import create_app

__all__ = ["create_app"]
