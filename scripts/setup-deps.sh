#!/bin/sh
# Installs the Debian 12 packages that railimpact needs to build, test and run,
# when any is missing. Idempotent: does nothing (and needs no network) when all are there.
# Usage: scripts/setup-deps.sh [build|test]
set -eu
what=${1:-build}
pkgs="build-essential cmake pkg-config libmicrohttpd-dev libjansson-dev libfftw3-dev liblapacke-dev"
# tests/bench/bench_load.c (make bench) is a libcurl client
pkgs="$pkgs libcurl4-openssl-dev"
# dashboard (npm ci in dashboard/): Debian's nodejs/npm only where no node/npm is on PATH
command -v node >/dev/null 2>&1 || pkgs="$pkgs nodejs"
command -v npm >/dev/null 2>&1 || pkgs="$pkgs npm"
if [ "$what" = test ]; then
    pkgs="$pkgs libcurl4-openssl-dev libcmocka-dev clang libclang-rt-14-dev curl"
    pkgs="$pkgs chromium fonts-dejavu-core" # dashboard e2e test (tests/e2e): headless Chromium
    pkgs="$pkgs clang-format clang-tidy"     # lint tests (tests/lint.cmake)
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
