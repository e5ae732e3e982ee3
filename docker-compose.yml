# The ground station and an emulated fleet, from one image (Dockerfile).
#   docker compose up --build                 # 3 emulated vehicles
#   FLEET_COUNT=5 docker compose up --build   # more
# The dashboard is at http://127.0.0.1:8000/?token=$GCS_TOKEN (the token is printed at start
# when GCS_TOKEN is not set). The data (SQLite store, images) lives in the gcs-data volume.
services:
  gcs:
    build: .
    image: pv-gcs:latest
    command:
      - gcs
      - serve
      - --host
      - 0.0.0.0
      - --port
      - "8000"
      - --link
      - udpin:0.0.0.0:14550
      - --data-dir
      - /data
    environment:
      GCS_TOKEN: ${GCS_TOKEN:-}
    ports:
      - "127.0.0.1:8000:8000"
    volumes:
      - gcs-data:/data
    restart: unless-stopped

  fleet:
    image: pv-gcs:latest
    depends_on:
      - gcs
    command:
      - sim-vehicle
      - --count
      - ${FLEET_COUNT:-3}
      - --autopilot
      - ardupilot
      - --home
      - 50.83256,-0.60751,0
      - --connect
      - udpout:gcs:14550
      - --speedup
      - ${FLEET_SPEEDUP:-1}
    restart: unless-stopped

volumes:
  gcs-data:
