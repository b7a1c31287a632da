#!/usr/bin/env bash
# Sets up a fresh Debian 12 machine, builds, and passes the tests: the unit tests, the viewer in
# headless Chromium (label browser; skipped, loudly, where Chromium or the viewer's npm packages are
# missing, and failed then under CI=true), the regression test over ../shared/data/meshes (skipped,
# loudly, when that folder is absent), the experiment workflow on Snakemake and a one-host Slurm
# cluster (label cluster; skipped, loudly, where Slurm cannot start), and the unit tests once more
# under AddressSanitizer + UndefinedBehaviorSanitizer.
#   SM_SKIP_SANITIZE=1  skip the sanitizer build    SM_JOBS=N  parallel build/test jobs
set -euo pipefail
cd "$(dirname "$0")/.."
JOBS=${SM_JOBS:-$(nproc)}

bash scripts/setup.sh

echo "== release build"
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j "$JOBS"

echo "== unit tests"
ctest --test-dir build -L unit -j "$JOBS" --output-on-failure --timeout 600

echo "== browser tests (the viewer page in headless Chromium)"
ctest --test-dir build -L browser -j 1 --output-on-failure --timeout 600
if grep -q "BROWSER TEST SKIPPED" build/Testing/Temporary/LastTest.log 2>/dev/null; then
  echo "== browser tests SKIPPED: $(grep -m1 -o 'BROWSER TEST SKIPPED.*' build/Testing/Temporary/LastTest.log)"
fi

echo "== cluster test (the experiment workflow on Snakemake, locally and on a one-host Slurm)"
ctest --test-dir build -L cluster -j 1 --output-on-failure --timeout 900
if grep -q "CLUSTER TEST SKIPPED" build/Testing/Temporary/LastTest.log 2>/dev/null; then
  echo "== cluster test SKIPPED: $(grep -m1 -o 'CLUSTER TEST SKIPPED.*' build/Testing/Temporary/LastTest.log)"
fi

echo "== regression tests (shared meshes)"
ctest --test-dir build -L regression -j "$JOBS" --output-on-failure --timeout 900

if [ "${SM_SKIP_SANITIZE:-0}" != "1" ]; then
  echo "== unit tests under ASan + UBSan"
  # -O1 -g1 (line tables for the reports' stack traces): AddressSanitizer's recommended level; it
  # halves the compile time of -O2 -g (test_overlay_cgal.cpp: 47 s of CPU against 88 s).
  cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSPHEREMORPH_SANITIZE=ON \
        -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" \
        -DSPHEREMORPH_BUILD_BENCHMARKS=OFF >/dev/null
  cmake --build build-asan -j "$JOBS"
  ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
    ctest --test-dir build-asan -L unit -j "$JOBS" --output-on-failure --timeout 1200
fi
echo "== all tests passed"
