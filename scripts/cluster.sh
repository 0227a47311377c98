#!/bin/sh
# cluster.sh — a local railimpactd cluster without containers: one redis-server (AOF on),
# N railimpactd replicas on the Redis Streams engine and HAProxy in front, all on loopback
# ports, every process recorded by PID in a state directory. Used by tests/cluster and by
# anyone who wants to try the cluster.
#
#   scripts/cluster.sh start [-n N] [-d DIR] [-b RAILIMPACTD] [-p HAPROXY_PORT] [-- DAEMON_ARGS...]
#   scripts/cluster.sh stop [-d DIR]              SIGTERM every process (replicas first), wait
#   scripts/cluster.sh redis-stop|redis-start [-d DIR]   stop / restart redis-server (same port, same AOF)
#   scripts/cluster.sh replica-start K [-d DIR]   (re)start replica K with the recorded arguments
#
# start prints shell assignments (RI_DIR, RI_HAPROXY_PORT, RI_REDIS_PORT, RI_REPLICA_PORTS) and
# writes them to DIR/env too. Ports: redis-server and haproxy are started on random free-looking
# ports and retried on a bind failure; replicas pick a free port themselves (--port 0).
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)

cmd=${1:-}
[ $# -gt 0 ] && shift
n=3
dir=${RI_CLUSTER_DIR:-}
bin=${RAILIMPACTD:-}
hport=""
replica=""
if [ "$cmd" = replica-start ]; then
    replica=${1:?replica number}
    shift
fi
while [ $# -gt 0 ]; do
    case $1 in
    -n) n=$2; shift 2 ;;
    -d) dir=$2; shift 2 ;;
    -b) bin=$2; shift 2 ;;
    -p) hport=$2; shift 2 ;;
    --) shift; break ;;
    *) echo "cluster.sh: unknown argument $1" >&2; exit 2 ;;
    esac
done

die() {
    echo "cluster.sh: $*" >&2
    exit 1
}

# Waits (up to $2 tenths of a second) until file $1 contains the text $3.
wait_for() {
    i=0
    while [ "$i" -lt "$2" ]; do
        grep -q "$3" "$1" 2>/dev/null && return 0
        sleep 0.1
        i=$((i + 1))
    done
    return 1
}

alive() {
    [ -n "$1" ] && kill -0 "$1" 2>/dev/null
}

# Sends SIGTERM to the PID in file $1 and waits up to $2 s for it to go.
stop_pid() {
    [ -f "$1" ] || return 0
    pid=$(cat "$1")
    if alive "$pid"; then
        kill -TERM "$pid" 2>/dev/null || true
        i=0
        while alive "$pid" && [ "$i" -lt $(($2 * 10)) ]; do
            sleep 0.1
            i=$((i + 1))
        done
        alive "$pid" && kill -KILL "$pid" 2>/dev/null
    fi
    rm -f "$1"
}

# A port below the kernel's ephemeral range (ip_local_port_range), so that no port-0 bind
# or outgoing connection of another program on this host is handed it while one of ours
# is restarted on it (a restarted replica or redis-server keeps its port): 20000 up to
# the range's start (32767 by default). od reads 2 random bytes, portable without $RANDOM.
random_port() {
    lo=$(cut -f1 /proc/sys/net/ipv4/ip_local_port_range 2>/dev/null || echo 32768)
    span=$((lo - 20000))
    [ "$span" -ge 1000 ] || span=40000
    r=$(od -An -N2 -tu2 /dev/urandom | tr -d ' ')
    echo $((20000 + r % span))
}

start_redis() {
    port=${1:-}
    tries=0
    while :; do
        [ -n "$port" ] || port=$(random_port)
        : >"$dir/redis.log"
        redis-server --port "$port" --bind 127.0.0.1 --dir "$dir" --appendonly yes \
            --appendfsync everysec --save "" --daemonize no --protected-mode yes \
            --logfile "$dir/redis.log" --pidfile "$dir/redis.pidfile" >/dev/null 2>&1 &
        echo $! >"$dir/redis.pid"
        if wait_for "$dir/redis.log" 100 "Ready to accept connections"; then
            echo "$port" >"$dir/redis.port"
            return 0
        fi
        stop_pid "$dir/redis.pid" 2
        tries=$((tries + 1))
        [ "$tries" -lt 5 ] && [ -z "${1:-}" ] || die "redis-server did not start (see $dir/redis.log)"
        port=""
    done
}

# Starts replica K on a port of random_port (a busy one is retried with another), or, when
# restarted, on its recorded port (HAProxy's configuration names it).
start_replica() {
    k=$1
    log="$dir/replica-$k.log"
    fixed=""
    [ -f "$dir/replica-$k.port" ] && fixed=$(cat "$dir/replica-$k.port")
    tries=0
    while :; do
        port=${fixed:-$(random_port)}
        : >"$log"
        rm -f "$dir/replica-$k.pid" "$dir/replica-$k.exit"
        # a subshell waits for the replica and records its exit status (replica-K.exit)
        (
            # shellcheck disable=SC2086 # the recorded arguments are words
            "$bin" --port "$port" --queue "redis://127.0.0.1:$(cat "$dir/redis.port")" \
                $(cat "$dir/daemon.args") >"$log" 2>&1 &
            echo $! >"$dir/replica-$k.pid"
            rc=0
            wait $! || rc=$?
            echo "$rc" >"$dir/replica-$k.exit"
        ) >/dev/null 2>&1 &
        i=0
        while [ "$i" -lt 200 ] && ! grep -q "listening on" "$log" && [ ! -f "$dir/replica-$k.exit" ]; do
            sleep 0.1
            i=$((i + 1))
        done
        grep -q "listening on" "$log" && break
        tries=$((tries + 1))
        [ -z "$fixed" ] && [ "$tries" -lt 5 ] && [ -f "$dir/replica-$k.exit" ] ||
            die "replica $k did not start (see $log)"
    done
    echo "$port" >"$dir/replica-$k.port"
}

# The shipped docker/haproxy.cfg, made local: the frontend binds loopback port $1, the Docker
# DNS resolver and the server template give way to one static server per replica, and the
# health checks run every 500 ms (1 s in containers). Every other directive -- retries,
# redispatch, no resend of a POST, the /readyz check -- is the shipped one, so the cluster
# tests exercise the file the compose cluster uses.
write_haproxy_cfg() {
    sed -e '/^resolvers docker/,/^$/d' \
        -e "s/^\( *bind \).*/\1127.0.0.1:$1/" \
        -e 's/ init-addr none resolvers docker//' -e 's/inter 1s/inter 500ms/' \
        -e '/^ *server-template /d' "$root/docker/haproxy.cfg" >"$dir/haproxy.cfg"
    k=1
    while [ "$k" -le "$n" ]; do
        echo "    server r$k 127.0.0.1:$(cat "$dir/replica-$k.port") check" >>"$dir/haproxy.cfg"
        k=$((k + 1))
    done
}

start_haproxy() {
    tries=0
    port=$hport
    while :; do
        [ -n "$port" ] || port=$(random_port)
        write_haproxy_cfg "$port"
        haproxy -db -f "$dir/haproxy.cfg" >"$dir/haproxy.log" 2>&1 &
        echo $! >"$dir/haproxy.pid"
        sleep 0.3
        if alive "$(cat "$dir/haproxy.pid")"; then
            echo "$port" >"$dir/haproxy.port"
            return 0
        fi
        tries=$((tries + 1))
        [ "$tries" -lt 5 ] && [ -z "$hport" ] || die "haproxy did not start (see $dir/haproxy.log)"
        port=""
    done
}

write_env() {
    ports=""
    k=1
    while [ "$k" -le "$(cat "$dir/replicas")" ]; do
        ports="$ports${ports:+ }$(cat "$dir/replica-$k.port")"
        k=$((k + 1))
    done
    {
        echo "RI_DIR='$dir'"
        echo "RI_REDIS_PORT=$(cat "$dir/redis.port")"
        echo "RI_HAPROXY_PORT=$(cat "$dir/haproxy.port")"
        echo "RI_REPLICA_PORTS='$ports'"
    } >"$dir/env"
    cat "$dir/env"
}

case $cmd in
start)
    command -v redis-server >/dev/null || die "redis-server not found (scripts/setup-deps.sh test)"
    command -v haproxy >/dev/null || die "haproxy not found (scripts/setup-deps.sh test)"
    if [ -z "$bin" ]; then
        bin="$root/build/server/railimpactd" # make build; else the release tree of the docs
        [ -x "$bin" ] || bin="$root/build-rel/server/railimpactd"
    fi
    [ -x "$bin" ] || die "no railimpactd at $bin (-b PATH or RAILIMPACTD=...)"
    [ -n "$dir" ] || dir=$(mktemp -d "${TMPDIR:-/tmp}/ri-cluster.XXXXXX")
    mkdir -p "$dir"
    echo "$bin" >"$dir/daemon.bin"
    echo "$*" >"$dir/daemon.args"
    echo "$n" >"$dir/replicas"
    start_redis ""
    k=1
    while [ "$k" -le "$n" ]; do
        start_replica "$k"
        k=$((k + 1))
    done
    start_haproxy
    write_env
    ;;
stop)
    [ -n "$dir" ] && [ -d "$dir" ] || die "stop needs -d DIR"
    stop_pid "$dir/haproxy.pid" 5
    for f in "$dir"/replica-*.pid; do
        [ -e "$f" ] && stop_pid "$f" 20
    done
    stop_pid "$dir/redis.pid" 10
    ;;
redis-stop)
    stop_pid "$dir/redis.pid" 10
    ;;
redis-start)
    start_redis "$(cat "$dir/redis.port")"
    ;;
replica-start)
    bin=$(cat "$dir/daemon.bin")
    n=$(cat "$dir/replicas")
    start_replica "$replica"
    ;;
*)
    sed -n '2,17p' "$0" | sed 's/^# \{0,1\}//'
    exit 2
    ;;
esac
