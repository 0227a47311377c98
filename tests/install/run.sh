#!/bin/sh
# tests/install/run.sh BUILD SRC CC [FLAGS] — ctest install_prefix (tests/install.cmake).
# Installs BUILD with `cmake --install --prefix` into a temporary prefix and uses only what
# got there, as a user of the installed package would:
#   * the files of packaging/CMakeLists.txt are there; librailimpact.so has its SONAME and
#     version links and exports only ri_* symbols;
#   * consumer.c builds with `pkg-config --cflags --libs railimpact` and with
#     find_package(railimpact) (consumer/CMakeLists.txt) and runs;
#   * the man pages name every option of `railimpactd --help`, and every command and option
#     of `railimpact --help`;
#   * the `railimpact predict -` example of docs/api.md, run as written, answers;
#   * the installed railimpactd, without --static-dir, serves /healthz and the dashboard at /.
# CC and FLAGS are the build's compiler and sanitizer flags (an ASan build's library needs
# an ASan program). Everything is removed at exit; the daemon is stopped by its PID.
set -eu
build=$1 src=$2 cc=$3 flags=${4:-}
work=$(mktemp -d "${TMPDIR:-/tmp}/ri-install.XXXXXX")
prefix=$work/prefix
daemon=""
cleanup() {
    [ -z "$daemon" ] || kill "$daemon" 2>/dev/null || true
    [ -z "$daemon" ] || wait "$daemon" 2>/dev/null || true
    rm -rf "$work"
}
trap cleanup EXIT
fail() {
    echo "install: FAIL: $*" >&2
    exit 1
}

cmake --install "$build" --prefix "$prefix" >"$work/install.log" || {
    cat "$work/install.log"
    fail "cmake --install"
}
libdir=$(dirname "$(find "$prefix" -name 'librailimpact.so' | head -n 1)")
[ -d "$libdir" ] || fail "no librailimpact.so installed"
version=$(sed -n 's/^project(railimpact VERSION \([0-9.]*\).*/\1/p' "$src/CMakeLists.txt")
major=${version%%.*}
for f in bin/railimpact bin/railimpactd include/railimpact/spectrum.h include/railimpact/sim.h \
    share/man/man1/railimpact.1 share/man/man8/railimpactd.8 \
    lib/systemd/system/railimpactd.service share/doc/railimpact/api.md; do
    [ -e "$prefix/$f" ] || fail "$f not installed"
done
for f in librailimpact.so.$version pkgconfig/railimpact.pc cmake/railimpact/railimpactConfig.cmake \
    cmake/railimpact/railimpactConfigVersion.cmake cmake/railimpact/railimpactTargets.cmake; do
    [ -e "$libdir/$f" ] || fail "$libdir/$f not installed"
done
[ "$(readlink "$libdir/librailimpact.so")" = "librailimpact.so.$major" ] || fail "librailimpact.so link"
[ "$(readlink "$libdir/librailimpact.so.$major")" = "librailimpact.so.$version" ] || fail "SONAME link"
readelf -d "$libdir/librailimpact.so.$version" | grep -q "SONAME.*\[librailimpact.so.$major\]" ||
    fail "SONAME is not librailimpact.so.$major"
others=$(nm -D --defined-only "$libdir/librailimpact.so.$version" | awk '$3 !~ /^ri_/ { print $3 }' |
    grep -v '^_init$\|^_fini$' || true)
[ -z "$others" ] || fail "symbols outside the ri_ API exported: $others"
echo "install: files, SONAME librailimpact.so.$major, only ri_* exported"

# a C program against the installed library, through pkg-config
export PKG_CONFIG_PATH="$libdir/pkgconfig"
[ "$(pkg-config --modversion railimpact)" = "$version" ] || fail "pkg-config --modversion"
# shellcheck disable=SC2086,SC2046
"$cc" $flags -o "$work/consumer-pc" "$src/tests/install/consumer.c" \
    $(pkg-config --cflags --libs railimpact) -Wl,-rpath,"$libdir" || fail "pkg-config build"
"$work/consumer-pc" || fail "the pkg-config consumer"
ldd "$work/consumer-pc" | grep -q "$libdir/librailimpact.so.$major" || fail "not linked to the installed library"

# and through find_package(railimpact)
if ! cmake -S "$src/tests/install/consumer" -B "$work/consumer" -DCMAKE_PREFIX_PATH="$prefix" \
    -DCMAKE_C_COMPILER="$cc" -DCMAKE_C_FLAGS="$flags" -DCMAKE_EXE_LINKER_FLAGS="$flags" \
    >"$work/consumer.log" 2>&1 || ! cmake --build "$work/consumer" >>"$work/consumer.log" 2>&1; then
    cat "$work/consumer.log"
    fail "find_package(railimpact) build"
fi
"$work/consumer/consumer" || fail "the find_package consumer"

# man pages: every option and command the programs list is documented (roff writes - as \-)
roff() { printf '%s' "$1" | sed 's/-/\\-/g'; }
for opt in $("$prefix/bin/railimpactd" --help | grep -o -- '--[a-z0-9-]*' | sort -u); do
    grep -qF -- "$(roff "$opt")" "$prefix/share/man/man8/railimpactd.8" || fail "railimpactd(8) lacks $opt"
done
cli_help=$("$prefix/bin/railimpact" --help)
for word in $(printf '%s\n' "$cli_help" | sed -n 's/^ *\(usage: \)*railimpact //p') \
    $(printf '%s\n' "$cli_help" | grep -o -- '--[a-z0-9-]*' | sort -u); do
    case "$word" in [a-z]* | --*) grep -qF -- "$(roff "$word")" "$prefix/share/man/man1/railimpact.1" ||
        fail "railimpact(1) lacks $word" ;;
    esac
done
grep -q "^ExecStart=.*/railimpactd$" "$prefix/lib/systemd/system/railimpactd.service" || fail "unit ExecStart"
echo "install: pkg-config and find_package consumers run; man pages cover --help"

# docs/api.md's `railimpact predict -` example, as written, with the installed CLI
example=$(awk '/^```sh$/ { inb = 1; b = ""; next }
    /^```$/ && inb { if (b ~ /railimpact predict -/) { printf "%s", b; exit } inb = 0; next }
    inb { b = b $0 "\n" }' "$src/docs/api.md")
[ -n "$example" ] || fail "no railimpact predict - example in docs/api.md"
PATH="$prefix/bin:$PATH" sh -c "$example" >"$work/example.json" || fail "the docs/api.md example"
grep -q '"peak_force_ratio":' "$work/example.json" || fail "the docs/api.md example answers no peak_force_ratio"
echo "install: the docs/api.md example runs with the installed railimpact"

# the installed daemon serves the dashboard it carries
"$prefix/bin/railimpactd" --port 0 --workers 1 >"$work/daemon.out" 2>"$work/daemon.err" &
daemon=$!
i=0
until grep -q "^listening on" "$work/daemon.out"; do
    i=$((i + 1))
    if [ "$i" -ge 300 ] || ! kill -0 "$daemon" 2>/dev/null; then
        cat "$work/daemon.err"
        fail "railimpactd did not start"
    fi
    sleep 0.1
done
base=http://$(sed -n 's/^listening on //p' "$work/daemon.out" | head -n 1)
curl -fsS -m 10 "$base/healthz" | grep -q '"ok"' || fail "/healthz"
curl -fsS -m 10 "$base/" | grep -q '<title>railimpact' || fail "GET / is not the dashboard"
kill "$daemon"
wait "$daemon" || fail "railimpactd exit status $? after SIGTERM"
daemon=""
echo "install: the installed railimpactd serves /healthz and the dashboard"
