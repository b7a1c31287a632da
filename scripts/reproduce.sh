#!/usr/bin/env bash
# One command from a checkout to report/: builds what the runs need (Release, in build/ unless
# SM_BUILD_DIR says otherwise), runs the declared experiments (Tables 1-3, the back-end x start
# comparison, the scaling series, the validity regression over every available mesh, the figures)
# and writes report/ from the records. Options go to scripts/reproduce.py:
#   --quick            the small subset (measured: see docs/experiments.md)
#   --skip-existing    resume: a run whose record exists (and is a record of that run) is not rerun
#   --records DIR      where the records go (default results/); --report DIR (default report/)
#   --stage NAME       only this stage (repeatable); --dry-run; --no-runs (only the report)
# Timing runs one after the other; the driver warns before a timing stage when the 1-minute load is
# above the core count, and the report marks rows measured so.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${SM_BUILD_DIR:-build}
for a in "$@"; do
  case "$a" in --no-runs | -h | --help) exec python3 scripts/reproduce.py --build "$BUILD" "$@" ;; esac
done
if [ ! -f "$BUILD/build.ninja" ]; then
  cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
fi
# Up to date is a no-op; the timing runs start only after the build has finished.
cmake --build "$BUILD" -j "$(nproc)" --target sm_experiment sm_figures spheremorph
exec python3 scripts/reproduce.py --build "$BUILD" "$@"
