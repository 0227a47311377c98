#!/bin/sh
# tests/e2e/run-or-skip.sh FILE... -- COMMAND [ARG...]
# Runs COMMAND when every FILE exists and Chromium (RI_CHROMIUM, default /usr/bin/chromium)
# is there; otherwise says what is missing in one line and exits 77, ctest's
# SKIP_RETURN_CODE for dashboard_e2e (tests/e2e.cmake): without npm or the npm registry the
# browser test skips, it does not fail.
missing=""
while [ $# -gt 0 ] && [ "$1" != -- ]; do
    [ -e "$1" ] || missing="$missing $1"
    shift
done
[ $# -gt 0 ] && shift
chromium=${RI_CHROMIUM:-/usr/bin/chromium}
[ -x "$chromium" ] || missing="$missing $chromium"
if [ -n "$missing" ]; then
    echo "dashboard_e2e: SKIPPED: missing$missing (npm ci in dashboard/ did not run or failed: see dashboard/deps.cmake; Chromium: sh scripts/setup-deps.sh test)"
    exit 77
fi
exec "$@"
