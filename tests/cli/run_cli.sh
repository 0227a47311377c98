#!/bin/sh
# run_cli.sh CLI EXPECTED_EXIT [ARGS...] — runs the railimpact CLI with ARGS and checks the
# contract of its streams: exit status EXPECTED_EXIT; on 0 a single JSON object line on
# stdout and nothing on stderr; otherwise nothing on stdout and a problem JSON object
# ({"type": ...}) on stderr. (test_api_cli checks that stdout parses and equals
# ri_api_predict's output.) Usage errors (no ARGS) expect the usage text on stderr.
set -u
cli=$1
want=$2
shift 2
out=$(mktemp) err=$(mktemp)
trap 'rm -f "$out" "$err"' EXIT
"$cli" "$@" >"$out" 2>"$err"
got=$?
fail() { echo "run_cli: $*" >&2; echo "--- stdout:" >&2; head -c 400 "$out" >&2; echo "--- stderr:" >&2; head -c 400 "$err" >&2; exit 1; }
[ "$got" -eq "$want" ] || fail "exit status $got, want $want ($*)"
case "$1" in
--help | --version)
    [ -s "$out" ] || fail "$1 printed nothing"
    exit 0 ;;
predict) ;;
*)
    [ -s "$out" ] && fail "stdout not empty on a usage error"
    grep -q "usage:" "$err" || fail "no usage text on stderr"
    exit 0 ;;
esac
if [ "$want" -eq 0 ]; then
    [ -s "$err" ] && fail "stderr not empty on success"
    [ "$(wc -l <"$out")" -eq 1 ] || fail "stdout is not exactly one line"
    [ "$(head -c 9 "$out")" = '{"model":' ] || fail "stdout does not start with {\"model\":"
else
    [ -s "$out" ] && fail "stdout not empty on failure"
    [ "$(head -c 9 "$err")" = '{"type":"' ] || fail "stderr is not a problem JSON object"
fi
exit 0
