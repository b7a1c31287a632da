#!/bin/bash
# `spheremorph param --solver nlopt` with its defaults on suzanne-440, fox-313, cactus-620,
# bunny-1839 and spot-2930 from the laplace and barycentric starts (issue 15): OUT/log.txt (exit
# code, wall time, load average before each run) and OUT/<mesh>-<init>-LABEL.json (the stats).
#   experiments/nlopt_defaults.sh BIN LABEL OUT_DIR [EXTRA_PARAM_ARGS...]
# Each run is bounded by `timeout 900` (the run killed: exit 124); OMP_WAIT_POLICY=passive.
set -u
BIN="$1"; LABEL="$2"; OUT="$3"; shift 3
M="${SM_MESHES:-$(dirname "$0")/../../shared/data/meshes}"
export OMP_WAIT_POLICY=passive
mkdir -p "$OUT"
for n in suzanne-440.obj fox-313.off cactus-620.off bunny-1839.obj spot-2930.obj; do
  for init in laplace barycentric; do
    b=${n%.*}-$init-$LABEL
    load=$(cut -d' ' -f1-3 /proc/loadavg)
    t0=$(date +%s.%N)
    timeout 900 "$BIN" param "$M/$n" -o "$OUT/$b.obj" --solver nlopt --init $init --stats "$OUT/$b.json" -q "$@"
    rc=$?
    t1=$(date +%s.%N)
    rm -f "$OUT/$b.obj"
    echo "${n%.*} $init $LABEL rc=$rc wall=$(echo "$t1 - $t0" | bc) load=[$load]" >> "$OUT/log.txt"
  done
done
