#!/bin/sh
# tests/install/docker_deps.sh — the runtime stage of docker/Dockerfile installs a Debian
# package for every shared library the daemon and the CLI of this build need (their
# DT_NEEDED entries, found with dpkg -S on this Debian host). No Docker engine is needed:
# a library added to the link (libcurl, libcrypto for the callbacks) without its package in
# the image's apt-get list fails here instead of at `docker run`.
#   sh docker_deps.sh DOCKERFILE BINARY...
# Exit 77 (skipped) without dpkg or readelf. Libraries of the sanitizer runtimes (this test
# runs in the ASan build; the image is a Release build) and of libc6 / libgcc-s1 (in every
# Debian image) are not asked for.
set -eu
dockerfile=$1
shift
command -v dpkg >/dev/null && command -v readelf >/dev/null || {
    echo "SKIP: needs dpkg and readelf"
    exit 77
}
# the packages of the last stage's apt-get install (from its FROM to the end)
want=$(awk '/^FROM /{s=""} {s=s" "$0} END{print s}' "$dockerfile" |
    sed 's/\\//g' | sed -n 's/.*apt-get install -y --no-install-recommends \([^&]*\)&&.*/\1/p')
[ -n "$want" ] || {
    echo "docker_deps: no apt-get install line in the last stage of $dockerfile"
    exit 1
}
echo "runtime packages: $want"
bad=0
for bin in "$@"; do
    for lib in $(readelf -d "$bin" | sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p'); do
        case "$lib" in libasan.* | libubsan.* | liblsan.* | libtsan.*) continue ;; esac
        pkg=$(dpkg -S "*/$lib" 2>/dev/null | grep -v -- '-i386:\|i386:' | head -n 1 | cut -d: -f1)
        case "$pkg" in
        libc6 | libgcc-s1) continue ;;
        "")
            echo "docker_deps: $(basename "$bin") needs $lib, which no installed package provides"
            bad=1
            continue
            ;;
        esac
        if ! echo " $want " | grep -q " $pkg "; then
            echo "docker_deps: $(basename "$bin") needs $lib (package $pkg), not installed by $dockerfile"
            bad=1
        else
            echo "ok: $(basename "$bin") $lib -> $pkg"
        fi
    done
done
exit $bad
