#!/bin/sh
# tests/bench/compare_builds.sh — issue 10's figures for two Release builds side by side in one
# run: the per-case benchmarks of each build (bench_core, bench_predict, bench_parse,
# bench_history), then each build's railimpactd under wrk (-t2 -c16, the Fig. 7 single-case
# POST /v1/predict) with its CPU per request, then open loop at half of the throughput the
# build reached (bench_load --rate, of the NEW build, against each daemon). The builds run
# alternately, ROUNDS times, so that a change in the machine's load falls on both.
#   sh tests/bench/compare_builds.sh OLD_BUILD NEW_BUILD [ROUNDS (3)] [WRK_S (6)] [PORT (18121)]
# Both builds need -DRI_BENCH=ON (cmake -S . -B build-rel -DCMAKE_BUILD_TYPE=Release
# -DRI_BENCH=ON). Prints each run's table, then a summary: min–max over the rounds per build.
# Run as root it gives itself its own scheduler group at autogroup nice -20 (a shared machine's
# other sessions then take little of the two cores). Not run by ctest: it prints figures.
set -eu
old=${1:?usage: compare_builds.sh OLD_BUILD NEW_BUILD [ROUNDS] [WRK_S] [PORT]}
new=${2:?usage: compare_builds.sh OLD_BUILD NEW_BUILD [ROUNDS] [WRK_S] [PORT]}
rounds=${3:-3}
wrk_s=${4:-6}
port=${5:-18121}
[ "$(id -u)" -eq 0 ] && echo -20 >/proc/self/autogroup 2>/dev/null || true
here=$(cd "$(dirname "$0")" && pwd)
tmp=$(mktemp -d)
dpid=
trap 'if [ -n "$dpid" ]; then kill "$dpid" 2>/dev/null || true; fi; rm -rf "$tmp"' EXIT
tck=$(getconf CLK_TCK)
body='{"joint":{"type":"dipped","gap_mm":7,"height_difference_mm":1,"dip_depth_mm":10,"dip_length_m":0.5},"vehicle":{"speed_kmh":80},"output":{"history":false}}'
cat >"$tmp/post.lua" <<EOF
wrk.method = "POST"
wrk.headers["Content-Type"] = "application/json"
wrk.body = '$body'
EOF

# record NAME KEY VALUE: one figure of one round
record() { printf '%s\t%s\t%s\n' "$1" "$2" "$3" >>"$tmp/figures"; }

benches() { # NAME BUILD
    for b in bench_core bench_predict bench_parse bench_history; do
        [ -x "$2/tests/bench/$b" ] || continue
        echo "--- $1: $b"
        "$2/tests/bench/$b" | tee "$tmp/out"
        case $b in
        bench_core) # every row: case (up to "km/h" and a "(n)"), variant, ms/case, steps
            awk '/km\/h/ {c = ""; j = 0; for (i = 1; i <= NF; i++) {c = c (i > 1 ? " " : "") $i;
                if ($i ~ /km\/h/) {j = i; break}}
                if ($(j + 1) ~ /^\([0-9]+\)$/) {j++; c = c " " $j}
                v = ""; for (i = j + 1; i < NF; i++) {if ($i ~ /^[0-9]+\.[0-9]+$/ && $(i + 1) ~ /^[0-9]+$/)
                    {print c ", " v "\t" $i; break} v = v (v == "" ? "" : " ") $i}}' "$tmp/out" |
                while IFS='	' read -r k v; do record "$1" "time domain, $k (ms)" "$v"; done ;;
        bench_predict)
            awk '/km\/h/ {v = $(NF - 1); $NF = ""; $(NF - 1) = ""; sub(/ +$/, ""); print $0 "\t" v}' \
                "$tmp/out" | while IFS='	' read -r k v; do
                record "$1" "full prediction, $k (ms)" "$v"
            done ;;
        bench_parse)
            awk '/^(first parse|default request, repeated|a new joint)/ {v = $NF; $NF = "";
                sub(/ +$/, ""); print $0 "\t" v}' "$tmp/out" | while IFS='	' read -r k v; do
                record "$1" "parse, $k (ms)" "$v"
            done ;;
        bench_history)
            v=$(sed -n 's/.*(new) *\([0-9.]*\) ms.*/\1/p' "$tmp/out" | head -n 1)
            [ -n "$v" ] && record "$1" "history encode, 250 kB (ms)" "$v" ;;
        esac
    done
}

cpu_ticks() { awk '{print $14 + $15}' "/proc/$1/stat"; }

http() { # NAME BUILD
    command -v wrk >/dev/null 2>&1 || { echo "--- wrk not installed: no HTTP figures"; return; }
    "$2/server/railimpactd" --port "$port" >"$tmp/d.log" 2>&1 &
    dpid=$!
    sleep 1
    "$new/tests/bench/bench_load" --url "http://127.0.0.1:$port" --scenario fig7 \
        --duration 1 --concurrency 4 >/dev/null # warm the caches
    c0=$(cpu_ticks "$dpid")
    wrk -t2 -c16 -d"${wrk_s}s" -s "$tmp/post.lua" "http://127.0.0.1:$port/v1/predict" >"$tmp/w"
    c1=$(cpu_ticks "$dpid")
    n=$(awk '/requests in/ {print $1}' "$tmp/w")
    rps=$(awk '/Requests\/sec/ {print $2}' "$tmp/w")
    cpu=$(awk -v a="$c0" -v b="$c1" -v t="$tck" -v n="$n" 'BEGIN {printf "%.3f", (b - a) * 1e3 / t / n}')
    echo "--- $1: wrk -t2 -c16 -d${wrk_s}s: $n requests, $rps /s, daemon CPU $cpu ms/request"
    grep -q 'Non-2xx' "$tmp/w" && { echo "$1: wrk saw non-2xx answers"; cat "$tmp/w"; }
    record "$1" "HTTP wrk -c16 (requests/s)" "$rps"
    record "$1" "HTTP daemon CPU (ms/request)" "$cpu"
    half=$(awk -v r="$rps" 'BEGIN {printf "%.0f", r / 2}')
    "$new/tests/bench/bench_load" --url "http://127.0.0.1:$port" --scenario fig7 \
        --duration 10 --concurrency 64 --rate "$half" | tee "$tmp/l" | tail -n 1
    p99=$(sed -n 's/.* p99 \([0-9.]*\) .*/\1/p' "$tmp/l" | tail -n 1)
    [ -n "$p99" ] && record "$1" "HTTP open loop at half, p99 (ms)" "$p99"
    kill "$dpid"
    wait "$dpid" 2>/dev/null || true
    dpid=
}

: >"$tmp/figures"
r=1
while [ "$r" -le "$rounds" ]; do
    echo "=== round $r of $rounds ($(date -u +%H:%M:%S), load $(cut -d' ' -f1 /proc/loadavg))"
    if [ $((r % 2)) -eq 1 ]; then first=old; else first=new; fi
    for which in $first $([ $first = old ] && echo new || echo old); do
        eval "dir=\$$which"
        benches "$which" "$dir"
        http "$which" "$dir"
    done
    r=$((r + 1))
done

echo "=== summary: min-max over $rounds rounds (old = $old, new = $new)"
awk -F'\t' '{k = $2; v = $3 + 0; key[k] = 1; if (!((k, $1) in lo) || v < lo[k, $1]) lo[k, $1] = v;
    if (!((k, $1) in hi) || v > hi[k, $1]) hi[k, $1] = v; if (!(k in ord)) {ord[k] = n; keys[n++] = k}}
    END {printf "%-58s %-20s %-20s\n", "figure", "old", "new";
        for (i = 0; i < n; i++) {k = keys[i];
            o = ((k, "old") in lo) ? sprintf("%g-%g", lo[k, "old"], hi[k, "old"]) : "-";
            w = ((k, "new") in lo) ? sprintf("%g-%g", lo[k, "new"], hi[k, "new"]) : "-";
            printf "%-58s %-20s %-20s\n", k, o, w}}' "$tmp/figures"
