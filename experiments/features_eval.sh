#!/usr/bin/env bash
# Evidence for the feature stage (paper Section 5): does `spheremorph morph --features auto` give a
# better correspondence and better intermediate shapes than `--features none`?
#
#   experiments/features_eval.sh BUILD_DIR OUT_DIR [WORK_DIR]
#
# BUILD_DIR: a CMake build with the targets spheremorph and sm_correspondence.
# OUT_DIR:   small results only (JSON per run, stats.json copies, summary, PNG strips, run.log).
# WORK_DIR:  the bulky files (deformed copies, truths, morph directories); default
#            ${TMPDIR:-/tmp}/features_eval_work. Not removed, so the morphs can be inspected.
# Environment: ONLY (regex on pair names), MESHES (default /work/shared/data/meshes), MORPH_TIMEOUT (s, default 300),
#              SECTIONS (default "deformed resolution quality frames summary"),
#              FEATURES (default "none auto").
#
# Sections (all sequential):
#  deformed:   sm_correspondence make-truth A -> B (seeded rotation, --deform 0.05, --remesh none or
#              decimate:N), morph A B with each --features value, `sm_correspondence error` and `quality`.
#  resolution: the same object at two resolutions; truth by closest point after normalising frames
#              (--align none when that leaves a small distance, else pca; both recorded), morph, error,
#              quality.
#  quality:    pairs of similar and dissimilar shapes, morph and `quality` (t = 0.25, 0.5, 0.75).
#  frames:     one similar pair rendered (5 frames, 256x256) with and without features; frames 0, 2, 4
#              joined into OUT_DIR/frames_<features>.png (ImageMagick).
#  pairs:      for the deformed copies, the truth error of every automatic feature pair.
#  summary:    OUT_DIR/summary.json and OUT_DIR/tables.md from the per-run JSON.
# A pair whose mesh file is missing is skipped (logged). A failing command is recorded (its exit code
# and stderr tail in the run's JSON) and the driver goes on.
set -euo pipefail

if [[ $# -lt 2 ]]; then
  echo "usage: $0 BUILD_DIR OUT_DIR [WORK_DIR]" >&2
  exit 1
fi
BUILD=$(cd "$1" && pwd)
mkdir -p "$2"
OUT=$(cd "$2" && pwd)
WORK=${3:-${TMPDIR:-/tmp}/features_eval_work}
mkdir -p "$WORK"
WORK=$(cd "$WORK" && pwd)
MESHES=${MESHES:-/work/shared/data/meshes}
MORPH_TIMEOUT=${MORPH_TIMEOUT:-300}
SECTIONS=${SECTIONS:-"deformed resolution quality frames pairs summary"}
# FEATURES: each entry VALUE or VALUE:MODE (auto:rotation = --features auto --feature-mode rotation,
# recorded as "auto-rotation"); plain VALUE uses the default mode (elastic). A suffix @OBJECTIVE
# maps both meshes with --objective OBJECTIVE (none@distortion, recorded as "none-distortion").
FEATURES=${FEATURES:-"none auto auto:rotation"}
ONLY=${ONLY:-}   # a regex: only pairs whose name matches (all when empty)

find_bin() {
  local p
  for p in "$BUILD/$1" "$BUILD/cli/$1" "$BUILD/experiments/$1"; do
    [[ -x $p && -f $p ]] && { echo "$p"; return 0; }
  done
  p=$(find "$BUILD" -maxdepth 3 -type f -name "$1" -perm -u+x | head -n 1)
  [[ -n $p ]] && { echo "$p"; return 0; }
  echo "$0: no $1 under $BUILD" >&2
  return 1
}
SM=$(find_bin spheremorph)
SC=$(find_bin sm_correspondence)
SRC=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
mkdir -p "$OUT/runs" "$WORK/copies" "$WORK/truth" "$WORK/morph"
LOG=$OUT/run.log

log() { echo "[$(date -u +%H:%M:%S)] $*" | tee -a "$LOG" >&2; }
section_on() { [[ " $SECTIONS " == *" $1 "* ]]; }
mesh() { echo "$MESHES/$1"; }
have() {
  local f
  for f in "$@"; do
    if [[ ! -f $f ]]; then
      log "skip: $f missing"
      return 1
    fi
  done
}

log "start: $0 $*"
log "revision: $(git -C "$SRC" rev-parse HEAD 2>/dev/null || echo unknown) ($(git -C "$SRC" status --porcelain 2>/dev/null | wc -l) paths modified or untracked in the tree)"
log "binaries: $SM, $SC"
log "uptime before: $(uptime)"
log "nproc: $(nproc)"

# run_cmd JSON_OUT -- CMD...: runs CMD, logs it, and writes (when the command failed or wrote no JSON
# of its own) a JSON recording the command, its exit code and the tail of its stderr.
run_cmd() {
  local json=$1
  shift 2
  local err=$WORK/last.stderr rc=0 t0 t1
  log "+ $*"
  t0=$(date +%s.%N)
  "$@" >"$WORK/last.stdout" 2>"$err" || rc=$?
  t1=$(date +%s.%N)
  tail -n 3 "$WORK/last.stdout" | sed 's/^/    /' | tee -a "$LOG" >&2
  if [[ $rc -ne 0 ]]; then
    log "  FAILED rc=$rc: $(tail -c 600 "$err" | tr '\n' ' ')"
    jq -n --arg cmd "$*" --argjson rc "$rc" --arg err "$(tail -c 2000 "$err")" \
      --argjson wall "$(echo "$t1 - $t0" | bc)" '{command: $cmd, rc: $rc, failed: true, wall_s: $wall, stderr_tail: $err}' >"$json"
  fi
  return 0
}

# morph NAME A B FEATURES [extra morph options...]: morphs into $WORK/morph/NAME.FEATURES and writes
# OUT/runs/NAME.FEATURES.morph.json (command, rc, wall time, stderr tail, stats.json's times and
# features) and OUT/runs/NAME.FEATURES.stats.json (a copy of stats.json).
# label SPEC: the name a FEATURES entry is recorded under (auto:rotation -> auto-rotation,
# none@distortion -> none-distortion).
label() {
  local s=${1/:/-}
  echo "${s/@/-}"
}

morph() {
  local name=$1 a=$2 b=$3 spec=$4
  shift 4
  if [[ -n $ONLY && ! $name =~ $ONLY ]]; then return 1; fi
  local base=${spec%%@*} objective=() feat
  feat=$(label "$spec")
  local value=${base%%:*} mode=()
  [[ $base == *:* ]] && mode=(--feature-mode "${base#*:}")
  [[ $spec == *@* ]] && objective=(--objective "${spec#*@}")
  local dir=$WORK/morph/$name.$feat rc=0 t0 t1 err=$WORK/morph/$name.$feat.stderr
  local rec=$OUT/runs/$name.$feat.morph.json
  rm -f "$OUT/runs/$name.$feat".*.json
  local cmd=(timeout "$MORPH_TIMEOUT" "$SM" morph "$a" "$b" -o "$dir" --features "$value" "${mode[@]}" "${objective[@]}" "$@")
  log "+ ${cmd[*]}"
  t0=$(date +%s.%N)
  "${cmd[@]}" 2>"$err" || rc=$?
  t1=$(date +%s.%N)
  local wall
  wall=$(echo "$t1 - $t0" | bc)
  if [[ $rc -eq 0 && -f $dir/stats.json ]]; then
    cp "$dir/stats.json" "$OUT/runs/$name.$feat.stats.json"
    jq --arg name "$name" --arg a "$a" --arg b "$b" --arg feat "$feat" --arg cmd "${cmd[*]}" --argjson wall "$wall" \
      '{name: $name, a: $a, b: $b, features_option: $feat, command: $cmd, rc: 0, wall_s: $wall,
        times_s: .times_s, warnings: .warnings, merged: .merged,
        features: (.features | del(.pairs))}' "$dir/stats.json" >"$rec"
    log "  ok ${wall}s: $(jq -c '{pairs: .features.num_pairs, res: .features.residual_rad, note: .features.note, t: .times_s.total}' "$rec")"
    return 0
  fi
  log "  MORPH FAILED rc=$rc after ${wall}s: $(tail -c 800 "$err" | tr '\n' ' ')"
  jq -n --arg name "$name" --arg a "$a" --arg b "$b" --arg feat "$feat" --arg cmd "${cmd[*]}" --argjson rc "$rc" \
    --argjson wall "$wall" --arg err "$(tail -c 2000 "$err")" \
    '{name: $name, a: $a, b: $b, features_option: $feat, command: $cmd, rc: $rc, failed: true, wall_s: $wall, stderr_tail: $err}' >"$rec"
  return 1
}

# measure NAME FEAT [A B TRUTH]: quality (and error when a truth is given) of a finished morph.
measure() {
  local name=$1 feat
  feat=$(label "$2")
  local dir=$WORK/morph/$name.$feat
  if [[ $# -ge 5 ]]; then
    run_cmd "$OUT/runs/$name.$feat.error.json" -- "$SC" error "$3" "$4" --truth "$5" --morph "$dir" \
      --json "$OUT/runs/$name.$feat.error.json"
  fi
  run_cmd "$OUT/runs/$name.$feat.quality.json" -- "$SC" quality --morph "$dir" --t 0.25,0.5,0.75 \
    --json "$OUT/runs/$name.$feat.quality.json"
}

# ------------------------------------------------------------------------------------------------
# a. deformed copies: truth by construction
# name  mesh  seed  rotate(deg)  remesh
DEFORMED=(
  "bunny-1839 bunny-1839.obj 1 30 none"
  "hand-1197 hand-1197.off 2 45 none"
  "cow-2904 cow-2904.off 3 60 decimate:2000"
  "triceratops-2832 triceratops-2832.off 4 75 none"
  "suzanne-4502 suzanne-4502.obj 5 90 decimate:3000"
  "spot-2930 spot-2930.obj 6 50 decimate:2000"
)
if section_on deformed; then
  for row in "${DEFORMED[@]}"; do
    read -r name file seed rot remesh <<<"$row"
    a=$(mesh "$file")
    have "$a" || continue
    b=$WORK/copies/$name.deformed.obj
    truth=$WORK/truth/$name.deformed.csv
    pname=deformed.$name
    if [[ -n $ONLY && ! $pname =~ $ONLY ]]; then continue; fi
    rm -f "$OUT/runs/$pname.make-truth.json"
    run_cmd "$OUT/runs/$pname.make-truth.json" -- "$SC" make-truth "$a" -o "$b" --truth "$truth" --seed "$seed" \
      --rotate "$rot" --deform 0.05 --remesh "$remesh" --json "$OUT/runs/$pname.make-truth.json"
    [[ -f $b && -f $truth ]] || continue
    for feat in $FEATURES; do
      morph "$pname" "$a" "$b" "$feat" --no-render && measure "$pname" "$feat" "$a" "$b" "$truth" || true
    done
  done
fi

# ------------------------------------------------------------------------------------------------
# b. resolution pairs: truth by closest point after normalising the frames
RESOLUTION=(
  "bunny-502_bunny-1839 bunny-502.obj bunny-1839.obj"
  "bunny-1839_bunny-3485 bunny-1839.obj bunny-3485.off"
  "suzanne-440_suzanne-4502 suzanne-440.obj suzanne-4502.obj"
)
# a closest-point distance (mean, sqrt(area) units) below this with --align none: the meshes share a frame
SAME_FRAME_MEAN=${SAME_FRAME_MEAN:-0.01}
if section_on resolution; then
  for row in "${RESOLUTION[@]}"; do
    read -r name fa fb <<<"$row"
    a=$(mesh "$fa") b=$(mesh "$fb")
    have "$a" "$b" || continue
    pname=resolution.$name
    if [[ -n $ONLY && ! $pname =~ $ONLY ]]; then continue; fi
    for align in none pca; do
      rm -f "$OUT/runs/$pname.truth-$align.json"
      run_cmd "$OUT/runs/$pname.truth-$align.json" -- "$SC" make-truth-closest "$a" "$b" \
        --truth "$WORK/truth/$name.$align.csv" --align "$align" --json "$OUT/runs/$pname.truth-$align.json"
    done
    m_none=$(jq -r '.closest_distance_mean_over_sqrt_area // 1e9' "$OUT/runs/$pname.truth-none.json")
    m_pca=$(jq -r '.closest_distance_mean_over_sqrt_area // 1e9' "$OUT/runs/$pname.truth-pca.json")
    if (( $(echo "$m_none < $SAME_FRAME_MEAN" | bc -l) )); then align=none; else align=pca; fi
    log "  $name: closest mean none $m_none, pca $m_pca -> align $align"
    jq -n --arg align "$align" --argjson none "$m_none" --argjson pca "$m_pca" --argjson lim "$SAME_FRAME_MEAN" \
      '{align: $align, mean_none: $none, mean_pca: $pca, same_frame_mean_limit: $lim}' >"$OUT/runs/$pname.align.json"
    truth=$WORK/truth/$name.$align.csv
    for feat in $FEATURES; do
      morph "$pname" "$a" "$b" "$feat" --no-render && measure "$pname" "$feat" "$a" "$b" "$truth" || true
    done
  done
fi

# ------------------------------------------------------------------------------------------------
# c. morph quality of similar and dissimilar pairs (no truth)
QUALITY=(
  "similar cow-2904_triceratops-2832 cow-2904.off triceratops-2832.off"
  "similar maxplanck-5272_suzanne-4502 maxplanck-5272.obj suzanne-4502.obj"
  "similar spot-2930_cow-2904 spot-2930.obj cow-2904.off"
  "dissimilar hand-1197_cow-2904 hand-1197.off cow-2904.off"
  "dissimilar spot-2930_bunny-1839 spot-2930.obj bunny-1839.obj"
  "dissimilar blub-7106_cow-2904 blub-7106.obj cow-2904.off"
)
if section_on quality; then
  for row in "${QUALITY[@]}"; do
    read -r kind name fa fb <<<"$row"
    a=$(mesh "$fa") b=$(mesh "$fb")
    have "$a" "$b" || continue
    pname=quality-$kind.$name
    for feat in $FEATURES; do
      morph "$pname" "$a" "$b" "$feat" --no-render && measure "$pname" "$feat" || true
    done
  done
fi

# ------------------------------------------------------------------------------------------------
# 3. one visual: a similar pair, frames 0, 2, 4 of 5 side by side
FRAME_A=${FRAME_A:-cow-2904.off}
FRAME_B=${FRAME_B:-triceratops-2832.off}
if section_on frames; then
  a=$(mesh "$FRAME_A") b=$(mesh "$FRAME_B")
  if have "$a" "$b"; then
    CONVERT=$(command -v convert || true)
    for feat in ${FRAME_FEATURES:-none auto}; do
      pname=frames.${FRAME_A%.*}_${FRAME_B%.*}
      if morph "$pname" "$a" "$b" "$feat" --frames 5 --size 256x256 --no-gif; then
        d=$WORK/morph/$pname.$(label "$feat")/frames
        if [[ -n $CONVERT ]]; then
          "$CONVERT" "$d/frame_0000.png" "$d/frame_0002.png" "$d/frame_0004.png" +append "$OUT/frames_$(label "$feat").png"
          log "  wrote $OUT/frames_$(label "$feat").png"
        else
          log "  no ImageMagick convert: frames left in $d"
        fi
      fi
    done
  fi
fi

log "uptime after: $(uptime)"

# ------------------------------------------------------------------------------------------------
# pairs: for the deformed copies (truth known), are the automatic feature pairs right? Per pair
# (a, b): |truth position of A's vertex a on B - B's vertex b| / sqrt(area B) -> runs/NAME.FEAT.pairs.json
if section_on pairs; then
  python3 - "$OUT" "$WORK" <<'PY'
import json, os, sys, glob, math
out, work = sys.argv[1], sys.argv[2]
runs = os.path.join(out, "runs")
def read_obj(p):
    V, F = [], []
    with open(p) as f:
        for line in f:
            if line.startswith("v "): V.append(tuple(map(float, line.split()[1:4])))
            elif line.startswith("f "): F.append(tuple(int(t.split("/")[0]) - 1 for t in line.split()[1:4]))
    return V, F
def area(V, F):
    s = 0
    for a, b, c in F:
        u = [V[b][k] - V[a][k] for k in range(3)]; w = [V[c][k] - V[a][k] for k in range(3)]
        x = (u[1]*w[2]-u[2]*w[1], u[2]*w[0]-u[0]*w[2], u[0]*w[1]-u[1]*w[0])
        s += 0.5 * math.sqrt(sum(t*t for t in x))
    return s
for st in sorted(glob.glob(os.path.join(runs, "deformed.*.stats.json"))):
    stem = os.path.basename(st)[:-len(".stats.json")]
    name, feat = stem.rsplit(".", 1)
    if feat == "none": continue
    mesh = name.split(".", 1)[1]
    bpath = os.path.join(work, "copies", mesh + ".deformed.obj"); tpath = os.path.join(work, "truth", mesh + ".deformed.csv")
    if not (os.path.exists(bpath) and os.path.exists(tpath)): continue
    pairs = json.load(open(st))["features"].get("pairs", [])
    V, F = read_obj(bpath)
    scale = math.sqrt(area(V, F))
    truth = {}
    with open(tpath) as f:
        next(f)
        for line in f:
            i, fc, u, v, w = line.strip().split(","); truth[int(i)] = (int(fc), float(u), float(v), float(w))
    errs = []
    for p in pairs:
        fc, u, v, w = truth[p["a"]]
        a, b, c = F[fc]
        pos = [u*V[a][k] + v*V[b][k] + w*V[c][k] for k in range(3)]
        errs.append(math.dist(pos, V[p["b"]]) / scale)
    res = {"pairs": len(errs), "pair_truth_error_over_sqrt_area": errs,
           "mean": sum(errs)/len(errs) if errs else None, "max": max(errs) if errs else None,
           "wrong_over_0.1": sum(e > 0.1 for e in errs),
           "definition": "per feature pair (a, b): |truth position of A's vertex a on B - B's vertex b| / sqrt(area B)"}
    json.dump(res, open(os.path.join(runs, stem + ".pairs.json"), "w"), indent=1)
    print(stem, len(errs), "pairs; truth error mean %.4f max %.4f; >0.1: %d" % (res["mean"] or 0, res["max"] or 0, res["wrong_over_0.1"]) if errs else "no pairs")
PY
fi

# ------------------------------------------------------------------------------------------------
# summary: one row per (pair, features) in summary.json, tables in tables.md
if section_on summary; then
  python3 - "$OUT" <<'PY'
import json, os, sys, glob
out = sys.argv[1]
runs = os.path.join(out, "runs")
def load(p):
    try:
        with open(p) as f: return json.load(f)
    except (OSError, ValueError): return None
rows = []
for rec_path in sorted(glob.glob(os.path.join(runs, "*.morph.json"))):
    stem = os.path.basename(rec_path)[:-len(".morph.json")]
    name, feat = stem.rsplit(".", 1)
    rec = load(rec_path) or {}
    row = {"pair": name, "features": feat, "rc": rec.get("rc"), "wall_s": rec.get("wall_s")}
    if rec.get("rc") == 0:
        f = rec.get("features", {})
        t = rec.get("times_s", {})
        row.update({"time_total_s": t.get("total"), "time_maps_s": t.get("maps"), "time_features_s": t.get("features"),
                    "num_pairs": f.get("num_pairs"), "feature_enabled": f.get("enabled"), "note": f.get("note"),
                    "alignment": f.get("alignment"), "residual_rad": f.get("residual_rad"),
                    "feature_times_s": f.get("times_s"), "solve": f.get("solve"),
                    "merged_vertices": rec.get("merged", {}).get("vertices"), "warnings": rec.get("warnings")})
    else:
        row["error"] = rec.get("stderr_tail", "")[-600:]
    e = load(os.path.join(runs, stem + ".error.json"))
    if e is not None:
        row["correspondence"] = e.get("error") if not e.get("failed") else {"failed": e.get("stderr_tail")}
    pj = load(os.path.join(runs, stem + ".pairs.json"))
    if pj is not None:
        row["pair_truth_error"] = {k: pj.get(k) for k in ("pairs", "mean", "max", "wrong_over_0.1")}
    q = load(os.path.join(runs, stem + ".quality.json"))
    if q is not None and not q.get("failed"):
        row["quality"] = {str(p["t"]): {"intersecting_pairs": p["self_intersections"].get("intersecting_pairs"),
                                        "intersecting_pairs_without_slivers": p["self_intersections"].get("intersecting_pairs_without_slivers"),
                                        "flipped_faces": p["flipped_faces"],
                                        "flipped_faces_without_slivers": p["flipped_faces_without_slivers"],
                                        "area_ratio": p["area_ratio"]} for p in q["per_t"]}
        row["quality_ends"] = {k: v["self_intersections"].get("intersecting_pairs") for k, v in q["ends"].items()}
    elif q is not None:
        row["quality"] = {"failed": q.get("stderr_tail")}
    rows.append(row)
with open(os.path.join(out, "summary.json"), "w") as f:
    json.dump(rows, f, indent=1)

def g(x, fmt="%.4f"):
    return "-" if x is None else (fmt % x if isinstance(x, (int, float)) else str(x))
lines = []
by = {}
for r in rows: by.setdefault(r["pair"], {})[r["features"]] = r
feats = sorted({r["features"] for r in rows}, key=lambda s: (s != "none", s))
lines.append("## Correspondence error / sqrt(area B) (mean, p90, max)\n")
lines.append("| pair | " + " | ".join(f"{f}: mean / p90 / max" for f in feats) + " |")
lines.append("|---|" + "---|" * len(feats))
for pair, d in by.items():
    if not any("correspondence" in r or (r.get("rc") not in (0, None) and not pair.startswith(("quality", "frames"))) for r in d.values()):
        continue
    cells = []
    for f in feats:
        r = d.get(f)
        if r is None: cells.append("-"); continue
        c = r.get("correspondence")
        if r.get("rc") != 0: cells.append(f"morph failed (rc {r.get('rc')})")
        elif not c or "mean" not in c: cells.append("error failed")
        else: cells.append(f"{c['mean']:.4f} / {c['p90']:.4f} / {c['max']:.4f}")
    lines.append(f"| {pair} | " + " | ".join(cells) + " |")
lines.append("\n## Intermediate shape at t = 0.5: self-intersecting face pairs (without slivers), flipped faces (without slivers), area ratio\n")
lines.append("| pair | " + " | ".join(f"{f}: pairs (ns) / flips (ns) / area" for f in feats) + " |")
lines.append("|---|" + "---|" * len(feats))
for pair, d in by.items():
    if pair.startswith("frames."): continue
    cells = []
    for f in feats:
        r = d.get(f)
        if r is None: cells.append("-"); continue
        q = (r.get("quality") or {}).get("0.5")
        if r.get("rc") != 0: cells.append(f"morph failed (rc {r.get('rc')})")
        elif not q: cells.append("-")
        else: cells.append(f"{q['intersecting_pairs']} ({q['intersecting_pairs_without_slivers']}) / {q['flipped_faces']} ({q['flipped_faces_without_slivers']}) / {q['area_ratio']:.3f}")
    lines.append(f"| {pair} | " + " | ".join(cells) + " |")
lines.append("\n## Self-intersecting pairs (without slivers) at t = 0.25 / 0.5 / 0.75\n")
lines.append("| pair | " + " | ".join(feats) + " |")
lines.append("|---|" + "---|" * len(feats))
for pair, d in by.items():
    if pair.startswith("frames."): continue
    cells = []
    for f in feats:
        q = (d.get(f) or {}).get("quality") or {}
        if "0.5" not in q: cells.append("-"); continue
        cells.append(" / ".join(f"{q[t]['intersecting_pairs_without_slivers']}" for t in ("0.25", "0.5", "0.75") if t in q))
    lines.append(f"| {pair} | " + " | ".join(cells) + " |")
lines.append("\n## Feature stage (auto): pairs, residual mean (rad) before / rotated / after, max after; morph time (s) none vs with features\n")
lines.append("| pair | features | pairs used | pair truth error mean / max (> 0.1) | alignment | residual before / rotated / after | max after | feature time (detect+match / guided) | morph total: none / features | note |")
lines.append("|---|---|---|---|---|---|---|---|---|---|")
for pair, d in by.items():
    for f in feats:
        if f == "none": continue
        r = d.get(f)
        if r is None: continue
        n = d.get("none", {})
        if r.get("rc") != 0:
            lines.append(f"| {pair} | {f} | - | - | - | - | - | - | {g(n.get('time_total_s'), '%.1f')} / failed after {g(r.get('wall_s'), '%.1f')} s | {r.get('error', '')[-200:].replace(chr(10), ' ').replace('|', '/')} |")
            continue
        res = r.get("residual_rad") or {}
        ft = r.get("feature_times_s") or {}
        rs = f"{g(res.get('before'))} / {g(res.get('rotated'))} / {g(res.get('after'))}" if res else "-"
        tt = f"{g((ft.get('detect') or 0) + (ft.get('match') or 0), '%.2f')} / {g(ft.get('guided'), '%.2f')}" if ft else "-"
        pt = r.get("pair_truth_error")
        ps = f"{g(pt.get('mean'))} / {g(pt.get('max'))} ({pt.get('wrong_over_0.1')})" if pt and pt.get("pairs") else "-"
        lines.append(f"| {pair} | {f} | {g(r.get('num_pairs'), '%d')} | {ps} | {r.get('alignment') or '-'} | {rs} | {g(res.get('after_max'))} | {tt} | "
                     f"{g(n.get('time_total_s'), '%.1f')} / {g(r.get('time_total_s'), '%.1f')} | {(r.get('note') or '').replace('|', '/')} |")
with open(os.path.join(out, "tables.md"), "w") as f:
    f.write("\n".join(lines) + "\n")
print("\n".join(lines))
PY
fi
log "done"
