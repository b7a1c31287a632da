#!/usr/bin/env bash
# Browser test of the report (label browser): writes the report from the records in results/ into
# WORK with scripts/report.py and opens it in headless Chromium (viewer/test/check_report.mjs):
# offline, no console error, every image inline and decoded, loaded within 2 s.
# Exit 77 (skipped) where Node.js, Chromium or viewer/node_modules are missing, except under CI=true.
set -euo pipefail
SRC=$1
WORK=$2
missing=""
command -v node >/dev/null || missing="Node.js (node)"
[ -x "${SM_CHROMIUM:-/usr/bin/chromium}" ] || missing="Chromium (${SM_CHROMIUM:-/usr/bin/chromium})"
[ -d "$SRC/viewer/node_modules/playwright-core" ] || missing="viewer/node_modules (npm ci in viewer/)"
if [ -n "$missing" ]; then
  echo "REPORT BROWSER TEST SKIPPED (it did not run): no $missing; scripts/setup.sh installs it"
  [ "${CI:-}" = true ] && exit 1
  exit 77
fi
rm -rf "$WORK"
python3 "$SRC/scripts/report.py" --records "$SRC/results" --out "$WORK"
node "$SRC/viewer/test/check_report.mjs" --page "$WORK/index.html"
