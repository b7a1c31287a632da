#!/bin/bash
# The default `spheremorph param` on every shared mesh (and any extra meshes), by two builds one
# after the other per mesh: OUT/log.txt (exit code, wall time, load average before each run),
# OUT/<mesh>-{before,after}.json (the stats records), and a Markdown table on stdout.
#   experiments/param_before_after.sh BEFORE_BIN AFTER_BIN OUT_DIR [EXTRA_MESH...] > table.md
# Each run is bounded by `timeout 900` (wall clock, the run killed: exit 124); OMP_WAIT_POLICY=passive.
# SM_TABLE_ONLY=1: no runs, only the table of the records already in OUT_DIR.
set -u
BEFORE="$1"; AFTER="$2"; OUT="$3"; shift 3
M="${SM_MESHES:-$(dirname "$0")/../../shared/data/meshes}"
export OMP_WAIT_POLICY=passive
mkdir -p "$OUT"
[ "${SM_TABLE_ONLY:-0}" = 1 ] || : > "$OUT/log.txt"
[ "${SM_TABLE_ONLY:-0}" = 1 ] || for f in $(ls "$M"/*.obj "$M"/*.off "$M"/*.ply "$M"/*.stl 2>/dev/null | sort) "$@"; do
  n=$(basename "$f"); n=${n%.*}
  for which in before after; do
    B=$BEFORE; [ $which = after ] && B=$AFTER
    load=$(cut -d' ' -f1-3 /proc/loadavg)
    t0=$(date +%s.%N)
    timeout 900 "$B" param "$f" -o "$OUT/$n-$which.obj" --stats "$OUT/$n-$which.json" -q
    rc=$?
    t1=$(date +%s.%N)
    rm -f "$OUT/$n-$which.obj"
    echo "$n $which rc=$rc wall=$(echo "$t1 - $t0" | bc) load=[$load]" >> "$OUT/log.txt"
  done
done
cd "$OUT"
echo "| mesh | V | exit before / after | start before / after (solved from) | status before / after | steps before / after | time_total_s before / after | objective before / after | valid, meets eps before / after | load (1 min) before the runs |"
echo "|---|---:|---|---|---|---|---|---|---|---|"
for j in *-before.json; do
  n=${j%-before.json}; a=$n-after.json
  rc() { grep "^$n $1 " log.txt | sed 's/.*rc=\([0-9]*\).*/\1/'; }
  f() { jq -r "$1" "$j"; }; g() { jq -r "$1" "$a" 2>/dev/null; }
  tried=$(g 'if .starts_tried then (.starts_tried | join(" > ")) else .init end')
  echo "| $n | $(f .vertices) | $(rc before) / $(rc after) | $(f .init) / $tried | $(f .status) / $(g .status) | $(f .iterations) / $(g .iterations) | $(printf %.2f "$(f .time_total_s)") / $(printf %.2f "$(g .time_total_s)") | $(printf %.6g "$(f .objective)") / $(printf %.6g "$(g .objective)") | $(f .valid), $(f .meets_eps) / $(g .valid), $(g .meets_eps) | $(grep "^$n before " log.txt | sed 's/.*load=\[\([^ ]*\) \([^ ]*\).*/\1/') / $(grep "^$n after " log.txt | sed 's/.*load=\[\([^ ]*\) \([^ ]*\).*/\1/') |"
done
