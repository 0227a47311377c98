#!/bin/sh
# bench_sync_priority.sh OLD_DAEMON NEW_DAEMON [ROUNDS] — the latency of one synchronous
# POST /v1/predict (Fig. 7, 80 km/h) submitted right after two asynchronous 901-case sweeps
# (0.5-5 km/h with the analysis and radiation, ~15 ms a case) on --workers 2, for two
# railimpactd binaries alternated. The embedded engine puts synchronous requests ahead of the
# queued cases of asynchronous jobs (docs/server.md): the new figure is one case's wait, the
# old one the sweeps' whole queue. Prints figures; asserts nothing.
#   setsid sh -c 'echo -20 > /proc/self/autogroup; exec sh tests/bench/bench_sync_priority.sh \
#       /work/coord/base5/src/build-rel/server/railimpactd build-rel/server/railimpactd 2'
set -eu
old=$1
new=$2
rounds=${3:-2}
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
python3 -c "
import json
sp = [round(0.5 + 0.005 * i, 3) for i in range(901)]
j = {'joint': {'type': 'dipped', 'gap_mm': 7, 'height_difference_mm': 1, 'dip_depth_mm': 10,
               'dip_length_m': 0.5}, 'vehicle': {'speeds_kmh': sp}, 'analysis': {},
     'radiation': {}, 'output': {'history': False}}
print(json.dumps(j))" > "$dir/sweep.json"
printf '%s' '{"joint":{"type":"dipped","gap_mm":7,"height_difference_mm":1,"dip_depth_mm":10,"dip_length_m":0.5},"vehicle":{"speed_kmh":80},"output":{"history":false}}' > "$dir/fig7.json"

post() { # URL FILE: the body of the answer
    curl -s --noproxy '*' -X POST -H 'Content-Type: application/json' --data-binary "@$2" "$1"
}

one() { # TAG DAEMON
    "$2" --listen 127.0.0.1 --port 0 --workers 2 > "$dir/log" 2>&1 &
    pid=$!
    port=
    for _ in $(seq 100); do
        port=$(sed -n 's/.*listening on [^ ]*:\([0-9][0-9]*\).*/\1/p' "$dir/log" | head -1)
        [ -n "$port" ] && break
        sleep 0.05
    done
    u=http://127.0.0.1:$port
    post "$u/v1/predictions" "$dir/sweep.json" > /dev/null
    id=$(post "$u/v1/predictions" "$dir/sweep.json" | sed 's/.*"id":"\([0-9a-f]*\)".*/\1/')
    t=$(curl -s --noproxy '*' -o /dev/null -w '%{time_total}' -X POST \
        -H 'Content-Type: application/json' --data-binary "@$dir/fig7.json" "$u/v1/predict")
    st=$(curl -s --noproxy '*' "$u/v1/predictions/$id" | sed 's/.*"status":"\([a-z]*\)","progress":{"done":\([0-9]*\).*/\1 at \2/')
    printf '%-4s sync POST behind two 901-case sweeps: %8.4f s (the second sweep then %s of 901)\n' \
        "$1" "$t" "$st"
    kill "$pid"
    wait "$pid" 2> /dev/null || true
}

for _ in $(seq "$rounds"); do
    one old "$old"
    one new "$new"
done
