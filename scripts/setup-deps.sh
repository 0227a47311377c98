#!/bin/sh
# Installs the Debian 12 packages that railimpact needs to build, test and run,
# when any is missing. Idempotent: does nothing (and needs no network) when all are there.
# Usage: scripts/setup-deps.sh [build|test]
set -eu
what=${1:-build}
# One package group per line, each with the reason it is needed: append, do not reflow.
# the build itself (bootstrap.sh runs this on a bare root: make and a compiler come from here)
pkgs="make build-essential cmake pkg-config"
pkgs="$pkgs libmicrohttpd-dev libjansson-dev libfftw3-dev liblapacke-dev"
# the Fortran runtime as a static archive: the programs link LAPACK statically (core/CMakeLists.txt)
pkgs="$pkgs libgfortran-12-dev"
# curl for the README's examples against the running daemon
pkgs="$pkgs curl"
# make deb: CPack's DEB generator runs dpkg-shlibdeps (dpkg-dev, in build-essential) and file
pkgs="$pkgs file"
# tests/bench/bench_load.c (make bench) is a libcurl client
pkgs="$pkgs libcurl4-openssl-dev"
# railimpactd's completion callbacks (server/src/callback.c): libcurl client, OpenSSL HMAC
pkgs="$pkgs libssl-dev"
# the Redis Streams job engine (--queue redis://...; server/src/engine_redis.c)
pkgs="$pkgs libhiredis-dev"
# dashboard (npm ci in dashboard/, optional: without it the daemon serves a page saying so):
# Debian's nodejs/npm only where no node/npm is on PATH; the registry is reached over https
pkgs="$pkgs ca-certificates"
command -v node >/dev/null 2>&1 || pkgs="$pkgs nodejs"
command -v npm >/dev/null 2>&1 || pkgs="$pkgs npm"
if [ "$what" = test ]; then
    pkgs="$pkgs libcmocka-dev clang libclang-rt-14-dev"
    pkgs="$pkgs chromium fonts-dejavu-core" # dashboard e2e test (tests/e2e): headless Chromium
    pkgs="$pkgs clang-format clang-tidy"     # lint tests (tests/lint.cmake)
    pkgs="$pkgs redis-server haproxy"        # cluster tests (tests/cluster, scripts/cluster.sh)
    # the generated CNOSSOS tables' check (tests/radiation.cmake); keep a python3 already on PATH
    command -v python3 >/dev/null 2>&1 || pkgs="$pkgs python3"
fi
missing=""
for p in $pkgs; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
[ -z "$missing" ] && exit 0
echo "setup-deps: installing$missing"
if [ "$(id -u)" -ne 0 ]; then
    echo "setup-deps: not root; install these packages first:$missing" >&2
    exit 1
fi
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
# shellcheck disable=SC2086
apt-get install -y -qq --no-install-recommends $missing
