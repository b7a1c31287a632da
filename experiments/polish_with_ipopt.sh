#!/usr/bin/env bash
# Is newton's end point a local optimum of the same problem for Ipopt too? For each mesh: newton
# from the auto start (tolerance 1e-10), then Ipopt started from newton's map (`param --start`,
# tolerance 1e-10), and Ipopt from the auto start for reference. One stats JSON per run in OUT.
#   experiments/polish_with_ipopt.sh OUT MESH...      (build/cli/spheremorph must exist)
set -euo pipefail
out=$1; shift
cli="$(dirname "$0")/../build/cli/spheremorph"
mkdir -p "$out"
for mesh in "$@"; do
  name=$(basename "${mesh%.*}")
  "$cli" param "$mesh" -o "$out/$name.newton.obj" --solver newton --tol 1e-10 -q --stats "$out/$name.newton.json" || true
  "$cli" param "$mesh" -o "$out/$name.polish.obj" --solver ipopt --tol 1e-10 -q --time-limit 300 \
    --start "$out/$name.newton.obj" --stats "$out/$name.polish.json" || true
  "$cli" param "$mesh" -o "$out/$name.ipopt.obj" --solver ipopt --tol 1e-10 -q --time-limit 300 \
    --stats "$out/$name.ipopt.json" || true
  rm -f "$out/$name".*.obj
  python3 - "$out" "$name" <<'PY'
import json, sys
out, name = sys.argv[1], sys.argv[2]
r = {k: json.load(open(f"{out}/{name}.{k}.json")) for k in ("newton", "polish", "ipopt")}
n, p, i = (r[k]["objective"] for k in ("newton", "polish", "ipopt"))
print(f"{name:16s} newton {n:.9f} ({r['newton']['status']}, {r['newton']['time_solve_s']:.2f} s)  "
      f"ipopt from newton {p:.9f} ({r['polish']['status']}, {r['polish']['iterations']} it, rel. change {(p - n) / n:+.1e})  "
      f"ipopt from auto {i:.9f} ({r['ipopt']['status']}, {r['ipopt']['time_solve_s']:.1f} s, newton - ipopt {(n - i) / i:+.1e})")
PY
done
