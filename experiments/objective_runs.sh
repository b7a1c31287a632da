#!/bin/bash
# The runs of results/objective/README.md (issue 17): `param` with --objective distortion and
# paper on shared meshes, one summary line per run (steps, times, peak RSS, objective, eq. 8 of the
# map, mean conformal and area distortion). Usage, from the repository root after a build:
#   experiments/objective_runs.sh OUTDIR OBJECTIVE MESH... [-- EXTRA PARAM ARGS]
# Every run's stats record is kept as OUTDIR/NAME-OBJECTIVE.json; the load average is printed
# before every run (the timings are taken beside other jobs). The maps are deleted unless KEEP_MAPS=1.
set -u
out=$1; obj=$2; shift 2
meshes=(); extra=()
while [ $# -gt 0 ]; do
  if [ "$1" = "--" ]; then shift; extra=("$@"); break; fi
  meshes+=("$1"); shift
done
mkdir -p "$out"
for m in "${meshes[@]}"; do
  n=$(basename "$m"); n=${n%.*}
  echo "load $(cut -d' ' -f1-3 /proc/loadavg)"
  /usr/bin/time -f "%e %M" -o "$out/$n-$obj.time" ./build/cli/spheremorph param "$m" -o "$out/$n-$obj.obj" \
    --stats "$out/$n-$obj.json" -q --objective "$obj" "${extra[@]}"
  rc=$?
  python3 - "$out" "$n" "$obj" "$rc" <<'PY'
import json, sys
out, n, tag, rc = sys.argv[1:5]
try:
    j = json.load(open(f'{out}/{n}-{tag}.json'))
except Exception:
    print(n, tag, 'rc', rc, 'no stats'); sys.exit()
t = open(f'{out}/{n}-{tag}.time').read().split('\n')[-2].split()
d = j.get('distortion', {})
print(f"{n} {tag} rc {rc} V {j['vertices']} {j['status']} steps {j['iterations']} init {j['init']} "
      f"init_steps {j['init_iterations']} t_init {j['time_init_s']:.2f} t_solve {j['time_solve_s']:.2f} wall {t[0]} "
      f"rss_MB {int(t[1]) // 1024} valid {j['valid']} obj {j['objective']:.6f} f8 {j['paper_objective']:.6f} "
      f"conf {d.get('conformal_mean', float('nan')):.4f} area {d.get('area_log_mean', float('nan')):.4f}")
PY
  rm -f "$out/$n-$obj.time"
  [ -n "${KEEP_MAPS:-}" ] || rm -f "$out/$n-$obj.obj"  # KEEP_MAPS=1 keeps the maps (e.g. for --start)
done
