# docker compose -f docker/compose.yaml up --build
# The service is published on the host's loopback only; set RAILIMPACTD_TOKEN to require a
# bearer token, RAILIMPACTD_CORS_ORIGIN to allow a browser origin.
services:
  railimpactd:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: railimpactd:latest
    ports:
      - "127.0.0.1:8080:8080"
    environment:
      RAILIMPACTD_WORKERS: "2"
      RAILIMPACTD_TOKEN: "${RAILIMPACTD_TOKEN:-}"
      RAILIMPACTD_CORS_ORIGIN: "${RAILIMPACTD_CORS_ORIGIN:-}"
    read_only: true
    cap_drop: [ALL]
    security_opt: ["no-new-privileges:true"]
    stop_signal: SIGTERM
    stop_grace_period: 15s
    restart: unless-stopped
    deploy:
      resources:
        limits:
          cpus: "2"
          memory: 1g
