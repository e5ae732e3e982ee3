# One image for the ground station and the emulated fleet (docker-compose.yml runs both).
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    GCS_DATA_DIR=/data \
    GCS_WEB_DIR=/app/web

WORKDIR /app
COPY pyproject.toml README.md LICENSE ./
COPY gcs ./gcs
COPY sim_vehicle ./sim_vehicle
RUN pip install --upgrade pip && pip install .
COPY web ./web

RUN useradd --create-home --uid 1000 gcs && mkdir -p /data && chown gcs /data
USER gcs
VOLUME ["/data"]
# REST API + dashboard; MAVLink from the vehicles
EXPOSE 8000 14550/udp
CMD ["gcs", "serve", "--host", "0.0.0.0", "--port", "8000", "--link", "udpin:0.0.0.0:14550", "--data-dir", "/data"]
