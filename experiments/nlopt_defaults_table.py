#!/usr/bin/env python3
"""The records of experiments/nlopt_defaults.sh as one JSON and a Markdown table.
   experiments/nlopt_defaults_table.py OUT_DIR BEFORE_LABEL AFTER_LABEL RESULT.json > RESULT.md"""
import json
import re
import sys

out, before, after, result = sys.argv[1:5]
log = {}
for line in open(f"{out}/log.txt"):
    m = re.match(r"(\S+) (\S+) (\S+) rc=(\d+) wall=(\S+) load=\[(\S+) (\S+) (\S+)\]", line)
    if m:
        log[(m[1], m[2], m[3])] = {"exit": int(m[4]), "wall_s": float(m[5]), "load_1min": float(m[6])}
runs = []
for mesh in ["suzanne-440", "fox-313", "cactus-620", "bunny-1839", "spot-2930"]:
    for init in ["laplace", "barycentric"]:
        row = {"mesh": mesh, "init": init}
        for label in (before, after):
            try:
                j = json.load(open(f"{out}/{mesh}-{init}-{label}.json"))
            except OSError:
                continue
            row[label] = dict(log.get((mesh, init, label), {}), **{
                "status": j["status"], "solver_status": j["solver_status"], "iterations": j["iterations"],
                "objective_evaluations": j["evaluations"]["objective"], "time_solve_s": j["time_solve_s"],
                "objective": j["objective"], "valid": j["valid"], "succeeded": j["succeeded"],
                "end_state": j["end_state"], "limit": j.get("limit"),
                "solver_options": j["solver_options"], "revision": j["identity"]["revision"]})
        runs.append(row)
json.dump({"before": before, "after": after, "runs": runs}, open(result, "w"), indent=1)
print("| mesh | start | exit before / after | status before / after | iterations before / after | "
      "evaluations before / after | time_solve_s before / after | objective before / after | load (1 min) before / after |")
print("|---|---|---|---|---|---|---|---|---|")
for r in runs:
    b, a = r.get(before, {}), r.get(after, {})
    g = lambda d, k, f="{}": f.format(d[k]) if k in d else "-"
    print(f"| {r['mesh']} | {r['init']} | {g(b,'exit')} / {g(a,'exit')} | {g(b,'status')} / {g(a,'status')} | "
          f"{g(b,'iterations')} / {g(a,'iterations')} | {g(b,'objective_evaluations')} / {g(a,'objective_evaluations')} | "
          f"{g(b,'time_solve_s','{:.2f}')} / {g(a,'time_solve_s','{:.2f}')} | {g(b,'objective','{:.6g}')} / {g(a,'objective','{:.6g}')} | "
          f"{g(b,'load_1min')} / {g(a,'load_1min')} |")
