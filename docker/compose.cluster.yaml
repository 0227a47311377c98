# The cluster: Redis (AOF on), three railimpactd replicas on the Redis Streams engine and
# HAProxy in front, published on the host's loopback port 8080.
#   docker compose -f docker/compose.cluster.yaml up --build
#   docker compose -f docker/compose.cluster.yaml up --scale railimpactd=5    (more replicas)
# See docs/cluster.md (persistence, sizing, adding a replica). Without containers:
# scripts/cluster.sh start.
services:
  redis:
    image: redis:7.0-bookworm
    # appendfsync everysec: an acknowledged job survives a Redis crash except for the last
    # second of writes; "always" loses nothing acknowledged, at a cost per submission
    # (docs/cluster.md). No RDB snapshots: the AOF is the store.
    command: ["redis-server", "--appendonly", "yes", "--appendfsync", "everysec",
              "--save", "", "--maxmemory-policy", "noeviction"]
    volumes:
      - redis-data:/data
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 2s
      timeout: 2s
      retries: 10
    restart: unless-stopped

  railimpactd:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: railimpactd:latest
    deploy:
      replicas: 3
      resources:
        limits:
          cpus: "2"
          memory: 1g
    environment:
      RAILIMPACTD_QUEUE: "redis://redis:6379/0"
      RAILIMPACTD_WORKERS: "2"
      RAILIMPACTD_DRAIN_TIMEOUT_S: "8"
      RAILIMPACTD_TOKEN: "${RAILIMPACTD_TOKEN:-}"
      RAILIMPACTD_CORS_ORIGIN: "${RAILIMPACTD_CORS_ORIGIN:-}"
    depends_on:
      redis:
        condition: service_healthy
    read_only: true
    cap_drop: [ALL]
    security_opt: ["no-new-privileges:true"]
    stop_signal: SIGTERM
    stop_grace_period: 15s
    restart: unless-stopped

  haproxy:
    image: haproxy:2.6-bookworm
    volumes:
      - ./haproxy.cfg:/usr/local/etc/haproxy/haproxy.cfg:ro
    environment:
      RAILIMPACTD_TOKEN: "${RAILIMPACTD_TOKEN:-}"
    ports:
      - "127.0.0.1:8080:8080"
    depends_on:
      - railimpactd
    restart: unless-stopped

volumes:
  redis-data:
