# railimpactd image: build on debian:bookworm, run on bookworm-slim as a non-root user.
#   docker build -f docker/Dockerfile -t railimpactd .      (from the repository root)
#   docker run --rm -p 127.0.0.1:8080:8080 railimpactd
# Inside the container the daemon listens on 0.0.0.0:8080 (RAILIMPACTD_LISTEN); every flag
# of docs/server.md can be given as RAILIMPACTD_<NAME> or appended to the command.

FROM debian:bookworm AS build
RUN apt-get update \
 && apt-get install -y --no-install-recommends build-essential cmake pkg-config \
      libmicrohttpd-dev libjansson-dev libfftw3-dev liblapacke-dev libhiredis-dev \
      libcurl4-openssl-dev libssl-dev libgfortran-12-dev nodejs npm ca-certificates \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
# dashboard_deps runs `npm ci` on the lock file (uPlot; playwright-core for the tests);
# railimpactd compiles the dashboard and uPlot's files in (server/embed.cmake), so the
# image needs no dashboard directory.
RUN cmake -S . -B /build -DCMAKE_BUILD_TYPE=Release -DRI_TESTS=OFF \
 && cmake --build /build -j"$(nproc)" --target railimpactd railimpact_cli

FROM debian:bookworm-slim
RUN apt-get update \
 && apt-get install -y --no-install-recommends libmicrohttpd12 libjansson4 libfftw3-double3 \
      liblapacke libhiredis0.14 libcurl4 libssl3 curl ca-certificates \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 10001 --no-create-home --shell /usr/sbin/nologin railimpact
COPY --from=build /build/server/railimpactd /usr/local/bin/railimpactd
COPY --from=build /build/api/railimpact /usr/local/bin/railimpact
ENV RAILIMPACTD_LISTEN=0.0.0.0 \
    RAILIMPACTD_PORT=8080 \
    RAILIMPACTD_DRAIN_TIMEOUT_S=8
USER 10001:10001
EXPOSE 8080
# SIGTERM drains for up to RAILIMPACTD_DRAIN_TIMEOUT_S (8 s < docker stop's 10 s).
STOPSIGNAL SIGTERM
HEALTHCHECK --interval=10s --timeout=3s --start-period=5s --retries=3 \
  CMD curl -fsS http://127.0.0.1:8080/healthz || exit 1
ENTRYPOINT ["/usr/local/bin/railimpactd"]
