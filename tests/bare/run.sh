#!/bin/sh
# tests/bare/run.sh — the README's two commands on a bare Debian 12, as a new user meets them.
#
#   sudo sh tests/bare/run.sh [run|test|both]      (default both; needs root and debootstrap)
#
# Builds a `debootstrap --variant=minbase bookworm` root in a temporary directory, copies the
# source tree into /src (the files git tracks plus the untracked ones it does not ignore, so
# uncommitted work is what gets tested; without git, the tree minus build dirs and
# node_modules), and runs inside it via chroot:
#   run:  `sh bootstrap.sh run` in the background; waits for GET /healthz (200) and GET /
#         (the dashboard page) with the chroot's own curl, then stops the daemon (SIGTERM);
#   test: `sh bootstrap.sh test`, which must exit 0.
# Prints the time of each phase. Not part of ctest: it downloads a Debian system and every
# package, 10-30 minutes. The mounts (/proc, /sys, /dev, /dev/pts, /dev/shm) and every process
# left in the root are undone by a trap, also on failure or ^C; the directory is removed
# only once nothing is mounted below it (RI_BARE_KEEP=1 keeps it).
# Environment: RI_BARE_MIRROR (default http://deb.debian.org/debian), RI_BARE_PORT (default
# 18080: the chroot shares the host's network, so not 8080), RI_BARE_DIR (parent directory,
# default /var/tmp), RI_BARE_BUILD_TIMEOUT_S (default 3600, for the run command's build),
# RI_BARE_CA_FILES (CA certificates, PEM .crt, that a TLS-intercepting proxy on the way to the
# npm registry needs: copied to the root's /usr/local/share/ca-certificates, which the
# ca-certificates package picks up, and named in NODE_EXTRA_CA_CERTS; default none, so a
# machine behind such a proxy tests the build without npm).
set -eu
what=${1:-both}
case "$what" in run | test | both) ;; *)
    echo "usage: sh tests/bare/run.sh [run|test|both]" >&2
    exit 2
    ;;
esac
[ "$(id -u)" -eq 0 ] || {
    echo "bare: needs root (debootstrap, chroot, mount)" >&2
    exit 2
}
command -v debootstrap >/dev/null || {
    echo "bare: needs debootstrap (apt-get install debootstrap)" >&2
    exit 2
}
src=$(cd "$(dirname "$0")/../.." && pwd)
mirror=${RI_BARE_MIRROR:-http://deb.debian.org/debian}
port=${RI_BARE_PORT:-18080}
work=$(mktemp -d "${RI_BARE_DIR:-/var/tmp}/railimpact-bare.XXXXXX")
root=$work/root
t0=$(date +%s)
tphase=$t0

log() { echo "bare: $*"; }
phase() {
    now=$(date +%s)
    log "$1: $((now - tphase)) s (total $((now - t0)) s)"
    tphase=$now
}

# Processes whose root directory is the chroot: everything this script started in it.
chroot_pids() {
    for p in /proc/[0-9]*; do
        [ "$(readlink "$p/root" 2>/dev/null)" = "$root" ] && echo "${p#/proc/}"
    done
    return 0
}
stop_chroot_processes() {
    pids=$(chroot_pids)
    [ -n "$pids" ] || return 0
    # shellcheck disable=SC2086
    kill -TERM $pids 2>/dev/null || true
    sleep 2
    pids=$(chroot_pids)
    # shellcheck disable=SC2086
    [ -z "$pids" ] || kill -KILL $pids 2>/dev/null || true
}
mounted_below() { awk -v r="$root/" 'index($2, r) == 1 { print $2 }' /proc/mounts; }
cleanup() {
    rc=$?
    set +e
    stop_chroot_processes
    # deepest first
    for m in $(mounted_below | sort -r); do
        umount "$m" 2>/dev/null || umount -l "$m"
    done
    if [ -n "$(mounted_below)" ]; then
        log "still mounted below $root, not removing $work:"
        mounted_below
    elif [ "${RI_BARE_KEEP:-0}" = 1 ]; then
        log "kept $work"
    else
        rm -rf "$work"
    fi
    if [ "$rc" -eq 0 ]; then
        log "PASS ($what) in $(($(date +%s) - t0)) s"
    else
        log "FAIL ($what, exit $rc) after $(($(date +%s) - t0)) s"
    fi
    exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM HUP

log "debootstrap --variant=minbase bookworm $root ($mirror)"
debootstrap --variant=minbase bookworm "$root" "$mirror" >"$work/debootstrap.log" 2>&1 || {
    tail -n 20 "$work/debootstrap.log"
    exit 1
}
phase debootstrap

mkdir -p "$root/src"
if git -C "$src" rev-parse --git-dir >/dev/null 2>&1; then
    (cd "$src" && git ls-files -z --cached --others --exclude-standard |
        xargs -0 sh -c 'for f; do [ ! -e "$f" ] || printf "%s\n" "$f"; done' sh | # SC2016: sh's $f
        tar -c -T -) | tar -x -C "$root/src"
else
    (cd "$src" && tar -c --exclude='./build*' --exclude=node_modules .) | tar -x -C "$root/src"
fi
cp /etc/resolv.conf "$root/etc/resolv.conf"
node_ca=""
if [ -n "${RI_BARE_CA_FILES:-}" ]; then
    mkdir -p "$root/usr/local/share/ca-certificates"
    # shellcheck disable=SC2086
    cp $RI_BARE_CA_FILES "$root/usr/local/share/ca-certificates/"
    node_ca=NODE_EXTRA_CA_CERTS=/etc/ssl/certs/ca-certificates.crt
fi
mount -t proc proc "$root/proc"
mount -t sysfs sysfs "$root/sys"
mount --bind /dev "$root/dev"
mount -t devpts -o newinstance,ptmxmode=0666 devpts "$root/dev/pts"
mount -t tmpfs -o mode=1777 tmpfs "$root/dev/shm"
phase "copy and mounts"

# Runs a command as root inside the chroot, in /src, with a plain environment.
in_root() {
    # shellcheck disable=SC2086
    chroot "$root" /usr/bin/env -i HOME=/root PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
        LANG=C.UTF-8 $node_ca "$@"
}

check_run() {
    log "sh bootstrap.sh run (PORT=$port), log in $work/run.log"
    in_root PORT="$port" /bin/sh -c 'cd /src && exec sh bootstrap.sh run' >"$work/run.log" 2>&1 &
    runner=$!
    deadline=$(($(date +%s) + ${RI_BARE_BUILD_TIMEOUT_S:-3600}))
    until [ -x "$root/usr/bin/curl" ] &&
        in_root curl -fsS -m 5 "http://127.0.0.1:$port/healthz" >"$work/healthz" 2>/dev/null; do
        if ! kill -0 "$runner" 2>/dev/null || [ "$(date +%s)" -gt "$deadline" ]; then
            tail -n 40 "$work/run.log"
            log "the run command ended (or timed out) before /healthz answered"
            return 1
        fi
        sleep 5
    done
    phase "run: set-up, build, /healthz"
    log "/healthz: $(cat "$work/healthz")"
    in_root curl -fsS -m 5 "http://127.0.0.1:$port/" >"$work/index.html"
    grep -q '<title>railimpact' "$work/index.html" || {
        head -c 600 "$work/index.html"
        log "GET / is not the dashboard"
        return 1
    }
    if in_root curl -fsS -m 5 -o /dev/null "http://127.0.0.1:$port/node_modules/uplot/dist/uPlot.esm.js" 2>/dev/null; then
        log "GET / is the dashboard, with its plotting library"
    else
        log "GET / is the page saying the dashboard is missing; $(sed -n 's/^<p>Why: \(.*\)<\/p>$/\1/p' "$work/index.html")"
    fi
    stop_chroot_processes
    wait "$runner" 2>/dev/null || true
    phase "run: checks and stop"
}

check_test() {
    log "sh bootstrap.sh test, log in $work/test.log"
    if ! in_root /bin/sh -c 'cd /src && exec sh bootstrap.sh test' >"$work/test.log" 2>&1; then
        tail -n 60 "$work/test.log"
        log "the test command failed"
        return 1
    fi
    grep -E 'tests passed|Total Test time' "$work/test.log" | sed 's/^/bare: /'
    phase "test: set-up, build, ctest"
}

case "$what" in
run) check_run ;;
test) check_test ;;
both)
    check_run
    check_test
    ;;
esac
