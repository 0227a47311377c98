#!/bin/sh
# run_inventory.sh CLI EXAMPLES_DIR — `railimpact inventory` black-box: the JSON inventory
# and the CSV files of examples/inventory give byte-identical tables; every output file is
# there and no temporary file is left; bad input exits 2 naming file, row and column and
# writes nothing (an existing result directory is left as it was); bad usage exits 2.
set -u
cli=$1
ex=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$cli" inventory --out "$tmp/json" "$ex/inventory.json" 2>"$tmp/err" || fail "JSON run: $(cat "$tmp/err")"
"$cli" inventory --out "$tmp/csv" --joints "$ex/joints.csv" --sections "$ex/sections.csv" \
    --traffic "$ex/traffic.csv" --options "$ex/options.json" 2>"$tmp/err" || fail "CSV run: $(cat "$tmp/err")"
for f in joints.csv sections.csv lw_railway.csv joints.geojson lw_railway.geojson summary.json; do
    [ -s "$tmp/json/$f" ] || fail "missing $f"
done
for f in joints.csv sections.csv lw_railway.csv joints.geojson lw_railway.geojson; do
    cmp -s "$tmp/json/$f" "$tmp/csv/$f" || fail "$f differs between the JSON and the CSV input"
done
[ -z "$(ls -A "$tmp/json" | grep '^\.')" ] || fail "temporary files left in the output directory"
head -1 "$tmp/json/lw_railway.csv" | grep -q '^ID_SECTION,THE_GEOM,DIR_ID,LWD50,LWD63,' || fail "LW_RAILWAY header"

# bad input: a decimal comma in joints.csv
sed 's/^J2,S1,400,400,0,dipped,7,1,4,0.5/J2,S1,400,400,0,dipped,"7,5",1,4,0.5/' "$ex/joints.csv" >"$tmp/bad.csv"
cp -r "$tmp/json" "$tmp/keep"
"$cli" inventory --out "$tmp/keep" --joints "$tmp/bad.csv" --sections "$ex/sections.csv" \
    --traffic "$ex/traffic.csv" 2>"$tmp/err" >"$tmp/out"
rc=$?
[ "$rc" -eq 2 ] || fail "bad input exit $rc (want 2)"
grep -q 'bad.csv row 3, column gap_mm' "$tmp/err" || fail "bad input message: $(cat "$tmp/err")"
[ ! -s "$tmp/out" ] || fail "stdout not empty on bad input"
cmp -s "$tmp/json/joints.csv" "$tmp/keep/joints.csv" || fail "bad input touched the existing results"
"$cli" inventory --out "$tmp/none" --joints "$tmp/bad.csv" --sections "$ex/sections.csv" \
    --traffic "$ex/traffic.csv" 2>/dev/null
[ ! -e "$tmp/none" ] || fail "bad input created the output directory"

# bad usage
"$cli" inventory --joints "$ex/joints.csv" 2>/dev/null
[ $? -eq 2 ] || fail "--joints without --sections: want exit 2"
"$cli" inventory --rank-by loudness "$ex/inventory.json" 2>/dev/null
[ $? -eq 2 ] || fail "unknown metric: want exit 2"
echo "ok"
