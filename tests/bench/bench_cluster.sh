#!/bin/sh
# bench_cluster.sh — the Redis Streams engine against the embedded one, side by side in one
# run (each figure is repeated; the machine is shared, so read them as noisy):
#   1. per-case overhead: one worker, a job of 1000 cheap cases (flat joint, no history) on
#      the embedded engine and on a one-replica cluster (direct, no HAProxy), alternated
#      ROUNDS times. Three figures per round: wall time per case of each; CPU time per case
#      (the daemon, plus redis-server for the cluster: less sensitive to the other loads of
#      a shared machine than wall time); and the time the replica's worker spent in Redis
#      calls per case (railimpactd_redis_worker_seconds_total, measured inside the engine);
#   2. single-case throughput: POST /v1/predict (Fig. 7 at 80 km/h) with bench_load through
#      HAProxy to 2 replicas (1 worker each), and to one embedded daemon with 2 workers;
#   3. 10 000 cases end to end: 10 jobs of 1000 cases submitted at once (the API caps a job
#      at 1000 cases), until the last is done; embedded (2 workers) vs 2 replicas x 1 worker;
#      wall time and CPU time (under a shared load, wall time favours the setup with more
#      runnable processes: read the CPU figures for the cost).
#   4. an inventory end to end (bench_inventory_http: the seeded synthetic network of
#      INV_JOINTS joints (default 5000) x 3 train types uploaded as CSV, computed, its ranked
#      joints and LW_RAILWAY downloaded): its own embedded daemon with 2 workers, then
#      through HAProxy to 2 replicas x 1 worker (chunks of cases on the stream; the tables
#      of the replica that did not complete it are built from Redis), wall and CPU.
# Usage: tests/bench/bench_cluster.sh [BUILD_DIR]   (default build-rel; needs bench_load and
# bench_inventory_http, i.e. a build with -DRI_BENCH=ON, for parts 2 and 4). PARTS=14 runs
# parts 1 and 4 only (default 1234). Not run by ctest.
set -eu
here=$(cd "$(dirname "$0")/../.." && pwd)
build=$(cd "${1:-$here/build-rel}" && pwd)
bin=$build/server/railimpactd
load=$build/tests/bench/bench_load
rounds=${ROUNDS:-3}
parts=${PARTS:-1234}
invb=$build/tests/bench/bench_inventory_http
inv_joints=${INV_JOINTS:-5000}
[ -x "$bin" ] || { echo "bench_cluster: no $bin" >&2; exit 1; }
work=$(mktemp -d "${TMPDIR:-/tmp}/ri-bench-cluster.XXXXXX")
mem_pid=""
cleanup() {
    [ -n "$mem_pid" ] && kill "$mem_pid" 2>/dev/null || true
    [ -f "$work/c/env" ] && sh "$here/scripts/cluster.sh" stop -d "$work/c" || true
    rm -rf "$work"
}
trap cleanup EXIT INT TERM

now() { date +%s.%N; }

# CPU seconds (user + system) used so far by the PIDs given.
cpu_s() {
    t=0
    for p in "$@"; do
        t=$(awk -v t="$t" -v hz="$(getconf CLK_TCK)" '{ print t + ($14 + $15) / hz }' "/proc/$p/stat")
    done
    echo "$t"
}

metric() {
    curl -sf "$1/metrics" | awk -v m="$2" '$1 == m { print $2 }'
}

# request bodies: N cases of the flat joint at distinct speeds (10..250 km/h)
body() {
    n=$1 off=$2
    awk -v n="$n" -v off="$off" 'BEGIN {
        printf "{\"joint\":{\"type\":\"flat\",\"gap_mm\":7,\"height_difference_mm\":2},"
        printf "\"vehicle\":{\"speeds_kmh\":["
        for (i = 0; i < n; i++) printf "%s%.4f", (i ? "," : ""), 10 + (i * 240.0 / n) + off
        printf "]},\"output\":{\"history\":false}}"
    }'
}

start_mem() {
    "$bin" --port 0 --workers "$1" --queue-capacity 64 >"$work/mem.log" 2>&1 &
    mem_pid=$!
    i=0
    until grep -q "listening on" "$work/mem.log" 2>/dev/null; do
        sleep 0.05
        i=$((i + 1))
        [ "$i" -lt 200 ] || { echo "bench_cluster: embedded daemon did not start" >&2; exit 1; }
    done
    mem_url=http://127.0.0.1:$(sed -n 's/^listening on .*:\([0-9]*\)$/\1/p' "$work/mem.log")
}

stop_mem() {
    kill "$mem_pid" 2>/dev/null || true
    wait "$mem_pid" 2>/dev/null || true
    mem_pid=""
}

start_cluster() {
    sh "$here/scripts/cluster.sh" start -n "$1" -d "$work/c" -b "$bin" -- --workers 1 >/dev/null
    . "$work/c/env"
    proxy_url=http://127.0.0.1:$RI_HAPROXY_PORT
    first_url=http://127.0.0.1:${RI_REPLICA_PORTS%% *}
    sleep 1.5 # HAProxy's first health checks
}

stop_cluster() {
    sh "$here/scripts/cluster.sh" stop -d "$work/c"
    rm -rf "$work/c"
}

# Submits every file given to $1 at once, then waits until each job is done; prints seconds.
run_jobs() {
    url=$1
    shift
    t0=$(now)
    ids=""
    for f in "$@"; do
        id=$(curl -sf -X POST -H 'Content-Type: application/json' --data-binary @"$f" \
            "$url/v1/predictions" | sed -n 's/.*"id":"\([0-9a-f]*\)".*/\1/p')
        [ -n "$id" ] || { echo "bench_cluster: submit refused at $url" >&2; exit 1; }
        ids="$ids $id"
    done
    for id in $ids; do
        until curl -sf "$url/v1/predictions/$id?wait_s=30" | grep -q '"status":"done"'; do :; done
    done
    echo "$(now) $t0" | awk '{ printf "%.3f", $1 - $2 }'
}

echo "bench_cluster: $(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg) (shared machine: figures are noisy)"

# ---- 1. per-case overhead --------------------------------------------------------------
case $parts in *1*) ;; *) rounds1=0 ;; esac
if [ "${rounds1:-1}" != 0 ]; then
body 1000 0 >"$work/j1000.json"
start_mem 1
start_cluster 1
run_jobs "$mem_url" "$work/j1000.json" >/dev/null # warm-up (page cache, presets)
run_jobs "$first_url" "$work/j1000.json" >/dev/null
echo "1. per case, 1 worker, job of 1000 cases (flat joint, no history); ms per case:"
rpid=$(cat "$work/c/replica-1.pid")
spid=$(cat "$work/c/redis.pid")
r=1
while [ "$r" -le "$rounds" ]; do
    c0=$(cpu_s "$mem_pid")
    tm=$(run_jobs "$mem_url" "$work/j1000.json")
    cm=$(echo "$(cpu_s "$mem_pid") $c0" | awk '{ print $1 - $2 }')
    c0=$(cpu_s "$rpid" "$spid")
    w0=$(metric "$first_url" railimpactd_redis_worker_seconds_total)
    tr=$(run_jobs "$first_url" "$work/j1000.json")
    cr=$(echo "$(cpu_s "$rpid" "$spid") $c0" | awk '{ print $1 - $2 }')
    w1=$(metric "$first_url" railimpactd_redis_worker_seconds_total)
    echo "$tm $tr $cm $cr $w0 $w1" | awk -v r="$r" '{
        printf "   round %d: wall embedded %.3f redis %.3f (diff %+.3f); CPU embedded %.3f redis+redis-server %.3f (diff %+.3f); worker time in Redis calls %.3f\n",
            r, $1, $2, $2 - $1, $3, $4, $4 - $3, $6 - $5 }'
    r=$((r + 1))
done
stop_cluster
stop_mem
fi

# ---- 2. single-case throughput -----------------------------------------------------------
case $parts in *2*) part2=1 ;; *) part2=0 ;; esac
if [ "$part2" = 0 ]; then
    :
elif [ -x "$load" ]; then
    start_mem 2
    start_cluster 2
    echo "2. POST /v1/predict (fig7), closed loop, 8 clients, 10 s:"
    r=1
    while [ "$r" -le "$rounds" ]; do
        printf "   round %d, embedded (2 workers):  " "$r"
        "$load" --url "$mem_url" --duration 10 --concurrency 8 --scenario fig7 | grep -m1 " ok, " | sed "s/^fig7 *requests //" || true
        printf "   round %d, HAProxy -> 2 replicas: " "$r"
        "$load" --url "$proxy_url" --duration 10 --concurrency 8 --scenario fig7 | grep -m1 " ok, " | sed "s/^fig7 *requests //" || true
        r=$((r + 1))
    done
    stop_cluster
    stop_mem
else
    echo "2. skipped: no $load (configure with -DRI_BENCH=ON)"
fi

# ---- 3. 10 000 cases end to end ------------------------------------------------------------
case $parts in *3*) ;; *) rounds3=0 ;; esac
if [ "${rounds3:-1}" != 0 ]; then
k=0
files=""
while [ "$k" -lt 10 ]; do
    body 1000 "0.00$k" >"$work/big$k.json"
    files="$files $work/big$k.json"
    k=$((k + 1))
done
start_mem 2
start_cluster 2
echo "3. 10 jobs x 1000 cases submitted at once, until all are done:"
r=1
while [ "$r" -le "$rounds" ]; do
    pids="$(cat "$work/c/replica-1.pid") $(cat "$work/c/replica-2.pid") $(cat "$work/c/redis.pid") $(cat "$work/c/haproxy.pid")"
    c0=$(cpu_s "$mem_pid")
    # shellcheck disable=SC2086 # the file list is words
    tm=$(run_jobs "$mem_url" $files)
    cm=$(echo "$(cpu_s "$mem_pid") $c0" | awk '{ print $1 - $2 }')
    # shellcheck disable=SC2086
    c0=$(cpu_s $pids)
    # shellcheck disable=SC2086
    tr=$(run_jobs "$proxy_url" $files)
    # shellcheck disable=SC2086
    cr=$(echo "$(cpu_s $pids) $c0" | awk '{ print $1 - $2 }')
    echo "   round $r: embedded (2 workers) ${tm} s wall, ${cm} s CPU; redis (2 replicas x 1 worker, via HAProxy) ${tr} s wall, ${cr} s CPU (replicas + redis-server + haproxy)"
    r=$((r + 1))
done
stop_cluster
stop_mem
fi

# ---- 4. an inventory end to end ------------------------------------------------------------
case $parts in *4*) ;; *) exit 0 ;; esac
[ -x "$invb" ] || { echo "4. skipped: no $invb (configure with -DRI_BENCH=ON)"; exit 0; }
echo "4. inventory of $inv_joints joints x 3 train types (seed 1), CSV upload to the tables:"
start_cluster 2
pids="$(cat "$work/c/replica-1.pid") $(cat "$work/c/replica-2.pid") $(cat "$work/c/redis.pid") $(cat "$work/c/haproxy.pid")"
r=1
while [ "$r" -le "$rounds" ]; do
    echo "   round $r, embedded (its own daemon, 2 workers):"
    "$invb" "$bin" "$inv_joints" 3 1 0 2 | sed 's/^/     /'
    echo "   round $r, HAProxy -> 2 replicas x 1 worker:"
    # shellcheck disable=SC2086 # the PID list is words
    c0=$(cpu_s $pids)
    "$invb" "$proxy_url" "$inv_joints" 3 1 0 | sed 's/^/     /'
    # shellcheck disable=SC2086
    echo "$(cpu_s $pids) $c0" | awk '{ printf "     cluster CPU (replicas + redis-server + haproxy) %.1f s\n", $1 - $2 }'
    r=$((r + 1))
done
stop_cluster
