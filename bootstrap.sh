#!/bin/sh
# bootstrap.sh — the README's two commands; they work as root on a bare Debian 12
# (a `debootstrap --variant=minbase bookworm` root with only this source tree: no make,
# no compiler, no cmake, no curl).
#
#   sh bootstrap.sh run    installs the build packages, builds in Release and starts
#                          railimpactd on 127.0.0.1:8080 (PORT=9090 sh bootstrap.sh run)
#   sh bootstrap.sh test   installs the build and test packages, builds with ASan/UBSan and
#                          runs the whole suite through ctest (what .ci/run does)
#
# scripts/setup-deps.sh installs what is missing with apt-get (the one list of packages);
# then the Makefile target of the same name does the rest, so `make run` / `make test` do
# the same once make is there. Further arguments go to make (e.g. JOBS=2).
set -eu
cd "$(dirname "$0")"
target=${1:-}
case "$target" in
run) sh scripts/setup-deps.sh build ;;
test) sh scripts/setup-deps.sh test ;;
*)
    echo "usage: sh bootstrap.sh run|test [make variables, e.g. PORT=9090]" >&2
    exit 2
    ;;
esac
shift
exec make "$target" "$@"
