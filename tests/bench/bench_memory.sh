#!/bin/sh
# bench_memory.sh — the memory a large history job costs the daemon (issue 10): a 450-case
# job with the 20 kHz history (25 speeds x 18 loads), its response size, the daemon's peak
# RSS (VmHWM) while it computes and is fetched, and its RSS after the job is evicted,
# against the idle RSS. Loopback only; the daemon is started and stopped here by PID.
#
#   tests/bench/bench_memory.sh [path/to/railimpactd]   (default build/server/railimpactd)
#
# EXTRA="..." adds daemon flags (default "--retain-min-seconds 0"; EXTRA= for a daemon
# older than that flag, to compare). "Idle" is measured after one small warm-up request
# (the workers' workspaces and the caches exist by then, as in any running daemon).
#
# Target (issue 10): peak RSS <= 2 x the response size; RSS after eviction within 20 % of
# idle. Not run by CI (figures depend on the machine and its load).
set -eu
DAEMON=${1:-build/server/railimpactd}
TMP=$(mktemp -d)
trap 'kill "$PID" 2>/dev/null || true; rm -rf "$TMP"' EXIT
# shellcheck disable=SC2086
"$DAEMON" --listen 127.0.0.1 --port 0 --retain-seconds 5 ${EXTRA---retain-min-seconds 0} \
    >"$TMP/out" 2>"$TMP/err" &
PID=$!
i=0
while ! grep -q listening "$TMP/out" 2>/dev/null; do
    i=$((i + 1)); [ $i -lt 100 ] || { echo "daemon did not start"; exit 1; }; sleep 0.1
done
PORT=$(sed 's/.*://' "$TMP/out")
URL=http://127.0.0.1:$PORT
kb() { awk -v k="$1:" '$1 == k { print $2 }' /proc/$PID/status; }
J='"joint":{"type":"dipped","gap_mm":7,"height_difference_mm":1,"dip_depth_mm":10,"dip_length_m":0.5}'
curl -s -o /dev/null -H 'Content-Type: application/json' \
    -d "{$J,\"vehicle\":{\"speeds_kmh\":[80,160]},\"output\":{\"history\":true}}" "$URL/v1/predict"
sleep 1
IDLE=$(kb VmRSS)
SPEEDS=$(seq -s, 40 7.5 220 | sed 's/,$//')
LOADS=$(seq -s, 50 5 135 | sed 's/,$//')
BODY="{$J,\"vehicle\":{\"speeds_kmh\":[$SPEEDS]},\"sweep\":{\"static_load_kn\":[$LOADS]},\"output\":{\"history\":true}}"
ID=$(curl -s -H 'Content-Type: application/json' -d "$BODY" "$URL/v1/predictions" |
    sed 's/.*"id":"\([0-9a-f]*\)".*/\1/')
T0=$(date +%s.%N)
while ! curl -s "$URL/v1/predictions/$ID" | head -c 200 | grep -q '"status":"done"'; do sleep 0.5; done
T1=$(date +%s.%N)
BYTES=$(curl -s "$URL/v1/predictions/$ID" | wc -c)
PEAK=$(kb VmHWM)
CASES=$(curl -s "$URL/v1/predictions/$ID" | head -c 300 | sed 's/.*"total":\([0-9]*\).*/\1/')
sleep 8 # --retain-seconds 5, the timer evicts and trims within a second
AFTER=$(kb VmRSS)
awk -v idle="$IDLE" -v peak="$PEAK" -v after="$AFTER" -v bytes="$BYTES" -v cases="$CASES" \
    -v t0="$T0" -v t1="$T1" 'BEGIN {
    printf "cases %d, computed in %.1f s, response %.1f MB\n", cases, t1 - t0, bytes / 1e6;
    printf "RSS idle %.1f MB, peak %.1f MB (%.2f x the response; target <= 2), after eviction %.1f MB (%+.0f %% of idle; target within 20 %%)\n",
        idle / 1024, peak / 1024, peak * 1024 / bytes, after / 1024, 100 * (after - idle) / idle }'
