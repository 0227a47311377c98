#!/bin/sh
# tests/bench/soak.sh — the soak of issue 12: a Release railimpactd on loopback, its capacity
# measured closed loop (bench_load --scenario mix, 256 clients, 20 s), then SECONDS of the same
# mix open loop at FRACTION of that capacity (256 connections); prints errors by kind, lost
# jobs, RSS every 10 s and the daemon's rejection counters. Not run by ctest (10 minutes).
#   sh tests/bench/soak.sh BUILD_DIR [FRACTION (0.8)] [SECONDS (600)] [PORT (18111)]
# Run as root it gives itself its own scheduler group at autogroup nice -20, so a shared
# machine's other sessions take little of the two cores (sched_autogroup: nice alone does not).
set -eu
b=${1:?usage: soak.sh BUILD_DIR [FRACTION] [SECONDS] [PORT]}
frac=${2:-0.8}
secs=${3:-600}
port=${4:-18111}
[ "$(id -u)" -eq 0 ] && echo -20 >/proc/self/autogroup 2>/dev/null || true
"$b/server/railimpactd" --port "$port" >/dev/null 2>&1 &
d=$!
trap 'kill -TERM $d 2>/dev/null; wait $d' EXIT
sleep 1
url=http://127.0.0.1:$port
cap=$("$b/tests/bench/bench_load" --url "$url" --scenario mix --duration 20 --concurrency 256 \
    --pid $d | tail -n 1 | tee /dev/stderr | sed -n 's/.* = \([0-9.]*\) \/s;.*/\1/p')
rate=$(awk -v c="$cap" -v f="$frac" 'BEGIN { printf "%.0f", c * f }')
echo "soak: capacity $cap /s, offered $rate /s for $secs s"
"$b/tests/bench/bench_load" --url "$url" --scenario mix --duration "$secs" --concurrency 256 \
    --rate "$rate" --pid $d
