#!/bin/sh
# tests/install/docker_config.sh — what of docker/ can be checked without a Docker engine:
#   * docker/haproxy.cfg is a valid HAProxy configuration (`haproxy -c`; the replicas' names
#     are resolved at run time, init-addr none). scripts/cluster.sh runs this same file, made
#     local, under the cluster tests;
#   * every RAILIMPACTD_<NAME> the compose files and the Dockerfile set names an option of
#     this railimpactd (`--help` lists `--name`, NAME lower-cased with '-' for '_'), or the
#     callback secret's variable; a renamed or removed flag fails here, not in a container.
#   sh docker_config.sh SOURCE_DIR RAILIMPACTD
# Exit 77 (skipped) without haproxy.
set -eu
src=$1
daemon=$2
command -v haproxy >/dev/null || {
    echo "SKIP: needs haproxy (scripts/setup-deps.sh test installs it)"
    exit 77
}
haproxy -c -f "$src/docker/haproxy.cfg"
help=$("$daemon" --help 2>&1)
bad=0
names=$(cat "$src"/docker/compose*.yaml "$src/docker/Dockerfile" |
    grep -o 'RAILIMPACTD_[A-Z0-9_]*[:=]' | tr -d ':=' | sort -u)
[ -n "$names" ] || {
    echo "docker_config: no RAILIMPACTD_ variable found in $src/docker"
    exit 1
}
for v in $names; do
    [ "$v" = RAILIMPACTD_CALLBACK_SECRET ] && continue
    flag=--$(echo "${v#RAILIMPACTD_}" | tr 'A-Z_' 'a-z-')
    if echo "$help" | grep -q -- "^ *$flag "; then
        echo "ok: $v -> $flag"
    else
        echo "docker_config: $v is set in docker/ but railimpactd has no $flag"
        bad=1
    fi
done
exit $bad
