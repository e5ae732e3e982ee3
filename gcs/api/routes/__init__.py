"""One router per resource; :data:`gcs.api.app.ROUTERS` lists those the app includes."""
