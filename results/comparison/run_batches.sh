#!/bin/sh
# Runs the given declarations one after the other (never two batches at once: timings), logging
# start/end time and load average of each to results/comparison/run_log.txt.
#   results/comparison/run_batches.sh build-exp experiments/tables/table1.json ...   [extra sm_experiment args via SM_EXP_ARGS]
set -u
B="$1"; shift
LOG=results/comparison/run_log.txt
for decl in "$@"; do
  echo "$(date -u +%FT%TZ) start $decl load $(cut -d' ' -f1-3 /proc/loadavg) args ${SM_EXP_ARGS:-}" >> "$LOG"
  OMP_WAIT_POLICY=passive "$B/experiments/sm_experiment" "$decl" ${SM_EXP_ARGS:-}
  echo "$(date -u +%FT%TZ) end   $decl rc $? load $(cut -d' ' -f1-3 /proc/loadavg)" >> "$LOG"
done
