#!/usr/bin/env python3
"""One-command reproduction of the paper's experiments into records, then report/ (issue 16).

Called by scripts/reproduce.sh (which builds first). Stages, in order:
  table1, table2          sm_experiment on experiments/tables/table{1,2}.json
  table3                  sm_experiment pairs experiments/tables/table3.json (feature pairs)
  comparison              every back-end x both starts on seven shared meshes
  scaling                 experiments/tables/scaling.json (levels of detail of two shapes)
  validity                every available mesh x starts x back-ends (a declaration generated here:
                          ../shared/data/meshes when present, else generated and Debian meshes)
  figures                 sm_figures (distortion-coloured sphere maps, feature regions and pairs) and
                          spheremorph morph frames with and without features
then scripts/report.py writes report/ from the records alone.

Every run writes one record atomically (sm_experiment / sm_figures write to a temporary name and
rename); with --skip-existing a run whose record exists and is a record of that run is not rerun,
and a file that does not parse or names another run counts as missing. Timing runs are sequential
(one process at a time); each record carries the load average before it. Before a timing stage
starts, the 1-minute load is compared with the core count and a warning printed when it is above.
"""
import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TABLES = ROOT / "experiments" / "tables"
SHARED = (ROOT / ".." / "shared" / "data" / "meshes").resolve()
MESH_EXT = (".obj", ".off", ".ply")

# The --quick subset: the mesh keys (as in the run keys) kept from each declaration.
QUICK = {
    "table1": {"suzanne-440", "suzanne-4502-lod429", "bunny-1839-lod440"},
    "table2": {"suzanne-4502-lod429", "suzanne-4502-lod703"},
    "comparison": {"fox-313", "bunny-502"},
    "scaling": {"suzanne-4502-lod429", "suzanne-4502-lod703", "frog-9555-lod1000"},
}
QUICK_VALIDITY_MAX_V = 700      # --quick: validity over the meshes up to this size
IPOPT_VALIDITY_MAX_V = 2000     # ipopt rows of the validity regression up to this size
VALIDITY_TIME_LIMIT_S = 60


def log(msg):
    print(msg, file=sys.stderr, flush=True)


def fmt_s(s):
    s = int(round(s))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


def usable_record(path, key):
    """A record of run `key` (what sm_experiment --skip-existing accepts): JSON with that run_key."""
    try:
        with open(path) as f:
            r = json.load(f)
        return isinstance(r, dict) and r.get("run_key") == key
    except (OSError, ValueError):
        return False


def count_vertices(path):
    """|V| from the header (OFF, PLY) or the 'v ' lines (OBJ); None when unreadable."""
    try:
        with open(path, "rb") as f:
            if path.suffix == ".obj":
                return sum(1 for line in f if line.startswith(b"v "))
            head = f.read(4096).decode("latin-1")
        if path.suffix == ".ply":
            m = re.search(r"element vertex (\d+)", head)
            return int(m.group(1)) if m else None
        words = [w for line in head.splitlines() if not line.strip().startswith("#") for w in line.split()]
        if words and words[0].endswith("OFF"):
            words = words[1:] if words[0] == "OFF" or len(words[0]) > 3 else words
            return int(words[0])
    except (OSError, ValueError, IndexError):
        return None
    return None


def mesh_key(m):
    """The mesh part of sm_experiment's run keys for a declared mesh (a string or an object)."""
    f = m if isinstance(m, str) else m["file"]
    stem = f if f.startswith("gen:") else Path(f).stem
    t = 0 if isinstance(m, str) else m.get("target_vertices", 0)
    k = f"{stem}-lod{t}" if t else stem
    return re.sub(r"[^A-Za-z0-9_.-]", "-", k)


def mesh_sizes(decl):
    """{mesh key: |V| (the level of detail's, or the file's; None when unknown)} of a declaration."""
    d = json.loads(Path(decl).read_text())
    dd = Path(d.get("data_dir", "../shared/data/meshes"))
    dd = dd if dd.is_absolute() else ROOT / dd
    out = {}
    for m in d["meshes"]:
        f = m if isinstance(m, str) else m["file"]
        t = 0 if isinstance(m, str) else m.get("target_vertices", 0)
        if t:
            out[mesh_key(m)] = t
        elif f.startswith("gen:"):
            level = int(f.split(":")[2])
            out[mesh_key(m)] = 10 * 4 ** level + 2 if "tube" not in f else 3 * level * level
        else:
            out[mesh_key(m)] = count_vertices(dd / f)
    return out


def debian_meshes(work):
    """hand.off and cow.off from Debian's libcgal-demo (as scripts/demo.sh), or []."""
    tar = Path("/usr/share/doc/libcgal-dev/data.tar.gz")
    out = work / "debian-meshes"
    names = ["hand", "cow"]
    if not all((out / f"{n}.off").exists() for n in names):
        if not tar.exists():
            return out, []
        out.mkdir(parents=True, exist_ok=True)
        r = subprocess.run(["tar", "-xzf", str(tar), "-C", str(out), "--strip-components=2"] +
                           [f"data/meshes/{n}.off" for n in names], capture_output=True, text=True)
        if r.returncode != 0:
            log(f"reproduce: cannot extract the Debian meshes from {tar}: {r.stderr.strip()}")
            return out, []
    return out, [f"{n}.off" for n in names]


def validity_declarations(work, quick):
    """The validity regression over every available mesh, as declarations written into work/."""
    work.mkdir(parents=True, exist_ok=True)
    if SHARED.is_dir():
        data_dir = SHARED
        files = sorted(p.name for p in SHARED.iterdir() if p.suffix in MESH_EXT)
        source = str(SHARED)
    else:
        data_dir, files = debian_meshes(work)
        source = "generated meshes" + (" + Debian libcgal-demo " + ", ".join(files) if files else "")
    sizes = {f: count_vertices(Path(data_dir) / f) for f in files}
    if quick:
        files = [f for f in files if sizes[f] is not None and sizes[f] <= QUICK_VALIDITY_MAX_V]
    meshes = list(files) + ([] if SHARED.is_dir() else ["gen:icosphere:3", "gen:bumpy:3", "gen:tube:8"])
    small = [m for m in meshes if m.startswith("gen:") or (sizes.get(m) or 1 << 30) <= IPOPT_VALIDITY_MAX_V]
    decls = []
    for name, ms, inits, solvers in (("validity", meshes, ["auto", "laplace", "barycentric"], ["newton"]),
                                     ("validity_ipopt", small, ["auto"], ["ipopt"])):
        if not ms:
            continue
        d = {"name": name,
             "description": f"validity regression ({source}): every mesh x start x back-end, certified; generated by "
                            "scripts/reproduce.py" + (" (--quick subset)" if quick else ""),
             "data_dir": str(data_dir), "meshes": ms, "inits": inits, "solvers": solvers,
             "time_limit_s": VALIDITY_TIME_LIMIT_S}
        p = work / f"{name}.json"
        text = json.dumps(d, indent=2) + "\n"
        if not p.exists() or p.read_text() != text:  # atomically: workflow jobs read it meanwhile
            tmp = work / f".{name}.json.{os.getpid()}"
            tmp.write_text(text)
            os.replace(tmp, p)
        decls.append(p)
    return decls


class Progress:
    def __init__(self, total):
        self.total, self.done, self.ran, self.t0 = total, 0, 0, time.monotonic()

    def tick(self, what, ran=True):
        self.done += 1
        self.ran += ran
        el = time.monotonic() - self.t0
        left = self.total - self.done
        eta = f"ETA {fmt_s(el / self.ran * left)}" if self.ran and left else ("done" if not left else "ETA ?")
        log(f"[{self.done}/{self.total}] {what}   elapsed {fmt_s(el)}, {eta}")


_warned = set()


def warn_if_loaded(stage):
    """Once per stage, before its first timing run."""
    load1, cores = os.getloadavg()[0], os.cpu_count() or 1
    if load1 > cores and stage not in _warned:
        _warned.add(stage)
        log(f"reproduce: WARNING: before timing '{stage}': the 1-minute load is {load1:.2f} on {cores} cores; "
            "times taken now are inflated (each record carries its load; the report marks rows measured at a load "
            "above the core count)")


class Reproduce:
    def __init__(self, a):
        self.a = a
        self.build = Path(a.build).resolve()
        self.records = Path(a.records).resolve()
        self.work = self.build / "reproduce"
        self.work.mkdir(parents=True, exist_ok=True)
        self.exp = self.build / "experiments" / "sm_experiment"
        self.fig = self.build / "experiments" / "sm_figures"
        self.cli = self.build / "cli" / "spheremorph"

    # ---- the plan: (stage, kind, spec, [keys]) with the record path of every key
    def keys_of(self, decl):
        r = subprocess.run([str(self.exp), str(decl), "--list"], capture_output=True, text=True)
        if r.returncode != 0:
            raise SystemExit(f"reproduce: {decl}: {r.stderr.strip()}")
        return [line.split()[1] for line in r.stdout.splitlines() if line.strip()]

    def plan(self):
        q = self.a.quick
        jobs = []
        for stage, decls in (("table1", ["table1"]), ("table2", ["table2"]), ("table3", None),
                             ("comparison", ["comparison"]), ("scaling", ["scaling"]), ("validity", None),
                             ("figures", None)):
            if self.a.stages and stage not in self.a.stages:
                continue
            if stage == "table3":
                if q:
                    continue  # its Head pairs take minutes (Ipopt's eqs. 12 + 13 on 55k rows)
                d = json.loads((TABLES / "table3.json").read_text())
                keys = [f"{p['name']}__{m}__r{r}" for p in d["pairs"] for m in d["modes"] for r in range(d.get("repeats", 1))]
                jobs.append(("table3", "pairs", TABLES / "table3.json", keys, self.records / "experiments" / "table3"))
                continue
            if stage == "validity":
                # --quick's declarations apart from the full run's (a run may be using those)
                for decl in validity_declarations(self.work / "quick" if q else self.work, q):
                    name = json.loads(decl.read_text())["name"]
                    jobs.append((stage, "exp", decl, self.keys_of(decl), self.records / "experiments" / name))
                continue
            if stage == "figures":
                jobs.append((stage, "figures", None, [f[0] for f in self.figures()], self.records / "figures"))
                continue
            for name in decls:
                decl = TABLES / f"{name}.json"
                keys = self.keys_of(decl)
                if q:
                    keep = QUICK[name]
                    keys = [k for k in keys if k.split("__")[0] in keep]
                jobs.append((stage, "exp", decl, keys, self.records / "experiments" / name))
        return jobs

    # ---- figures: (key, record file, argv); the record is written last by each program
    def figures(self):
        if SHARED.is_dir():
            m = lambda f: str(SHARED / f)
            dist = (m("suzanne-4502.obj"), ["--lod", "429"])
            feat, pair = m("cow-2904.off"), (m("blub-7106.obj"), m("spot-2930.obj"))
            morph = (m("hand-1197.off"), m("cow-2904.off"))
        else:
            ddir, files = debian_meshes(self.work)
            have = len(files) == 2
            dist = ("gen:bumpy:3", [])
            feat = str(ddir / "cow.off") if have else "gen:bumpy:3"
            pair = (str(ddir / "hand.off"), str(ddir / "cow.off")) if have else ("gen:bumpy:3", "gen:bumpy:4")
            morph = pair if have else ("gen:bumpy:3", "gen:tube:8")
        fd = self.records / "figures"
        out = []
        for init, solver in (("barycentric", "none"), ("laplace", "none"), ("laplace", "newton")):
            k = f"distortion__{init}__{solver}"
            out.append((k, fd / f"{k}.json", [str(self.fig), "distortion", dist[0], *dist[1], "--init", init,
                                               "--solver", solver, "-o", str(fd / k)]))
        out.append(("features", fd / "features.json", [str(self.fig), "features", feat, "-o", str(fd / "features")]))
        out.append(("feature_pairs", fd / "feature_pairs.json",
                    [str(self.fig), "features", pair[0], pair[1], "-o", str(fd / "feature_pairs")]))
        for feats in ("none", "auto"):
            k = f"morph__{feats}"
            out.append((k, fd / k / "stats.json", ("morph", morph, feats, fd / k)))
        return out

    def run_morph(self, meshes, feats, dest):
        """spheremorph morph into a work folder; its frames and stats.json are copied into the records
        (stats.json last, through a temporary name: its presence marks a complete figure)."""
        work = self.work / f"morph_{feats}"
        cmd = [str(self.cli), "morph", meshes[0], meshes[1], "-o", str(work), "--frames", "6", "--size", "256x256",
               "--no-gif", "--no-viewer", "--features", feats]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            log(f"reproduce: {' '.join(cmd)}: exit {r.returncode}: {r.stderr.strip()}")
            return False
        dest.mkdir(parents=True, exist_ok=True)
        for png in sorted((work / "frames").glob("frame_*.png")):
            shutil.copyfile(png, dest / png.name)
        stats = json.loads((work / "stats.json").read_text())
        rel = lambda a: os.path.relpath(a, ROOT) if os.path.isabs(a) else a
        stats["command"] = "spheremorph " + " ".join(rel(c) for c in cmd[1:])
        tmp = dest / ".stats.json.part"
        tmp.write_text(json.dumps(stats, indent=2) + "\n")
        os.replace(tmp, dest / "stats.json")
        return True

    def run(self):
        jobs = self.plan()
        todo = []
        total = skipped = 0
        for stage, kind, spec, keys, rec_dir in jobs:
            figs = {f[0]: f for f in self.figures()} if kind == "figures" else {}
            if self.a.keys:
                keys = [k for k in keys if k in self.a.keys]
            for k in keys:
                total += 1
                rec = figs[k][1] if kind == "figures" else rec_dir / f"{k}.json"
                done = rec.exists() if kind == "figures" else usable_record(rec, k)
                if self.a.skip_existing and done:
                    skipped += 1
                else:
                    todo.append((stage, kind, spec, k, figs.get(k)))
        log(f"reproduce: {total} run(s) in {len(jobs)} declaration(s){' (--quick)' if self.a.quick else ''}; "
            f"{skipped} already recorded (--skip-existing), {len(todo)} to run; records in {self.records}")
        if self.a.dry_run:
            for t in todo:
                log(f"  {t[0]}: {t[3]}")
            return 0
        prog = Progress(total)
        for _ in range(skipped):
            prog.done += 1
        failures = 0
        # One process per declaration with its keys (--only), so meshes load once; lines are read as
        # they come for the progress display.
        i = 0
        while i < len(todo):
            stage, kind, spec = todo[i][:3]
            group = []
            while i < len(todo) and todo[i][:3] == (stage, kind, spec):
                group.append(todo[i])
                i += 1
            if kind in ("exp", "pairs"):
                warn_if_loaded(stage)
                out = self.records / "experiments"
                cmd = [str(self.exp)] + (["pairs"] if kind == "pairs" else []) + [str(spec), "--out", str(out)]
                if kind == "exp":
                    for g in group:
                        cmd += ["--only", g[3]]
                cmd += ["--skip-existing"] if kind == "pairs" and self.a.skip_existing else []
                failures += self.stream(cmd, stage, len(group), prog)
            else:
                for stage, kind, spec, k, fig in group:
                    warn_if_loaded(stage) if k.startswith("morph") else None
                    (self.records / "figures").mkdir(parents=True, exist_ok=True)
                    if isinstance(fig[2], tuple):
                        ok = self.run_morph(*fig[2][1:])
                    else:
                        r = subprocess.run(fig[2], capture_output=True, text=True)
                        ok = r.returncode == 0
                        if not ok:
                            log(f"reproduce: {' '.join(fig[2])}: exit {r.returncode}: {r.stderr.strip()}")
                    failures += not ok
                    prog.tick(f"{stage} {k}" + ("" if ok else " FAILED"))
        log(f"reproduce: runs finished in {fmt_s(time.monotonic() - prog.t0)}"
            + (f"; {failures} failure(s)" if failures else ""))
        return 1 if failures else 0

    def stream(self, cmd, stage, expected, prog):
        """Runs one sm_experiment, ticking the progress at each record it reports."""
        ticks = 0
        p = subprocess.Popen(cmd, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
        for line in p.stderr:
            line = line.rstrip()
            m = re.match(r"sm_experiment: \[(\d+)/\d+\] (\S+): (.*)", line)
            mp = re.match(r"\[\d+/\d+\] (\S+__\S+): (.*)", line)  # sm_experiment pairs
            if mp and mp.group(2) == "exists, skipped" and ticks < expected:
                ticks += 1
                prog.tick(f"{stage} {mp.group(1)}: record exists", ran=False)
            elif m and ticks < expected:
                ticks += 1
                prog.tick(f"{stage} {m.group(2)}: {m.group(3)}")
            elif mp and ticks < expected:
                ticks += 1
                prog.tick(f"{stage} {mp.group(1)}: {mp.group(2)}")
            elif ("record exists, skipped" in line or line.endswith(": exists, skipped")) and ticks < expected:
                ticks += 1
                prog.tick(f"{stage} {line.split('] ')[-1]}", ran=False)
            elif not re.match(r"sm_experiment: .*run\(s\) written to", line):
                log("  " + line)
        rc = p.wait()
        while ticks < expected:  # runs the program did not report (pairs' lines, or a failure)
            ticks += 1
            prog.tick(f"{stage} (run {ticks} of this declaration)" + ("" if rc == 0 else " not run"), ran=rc == 0)
        if rc != 0:
            log(f"reproduce: {' '.join(cmd[:3])} ...: exit {rc}")
        return rc != 0


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="the small subset (a few minutes on 2 cores)")
    ap.add_argument("--skip-existing", action="store_true", help="leave runs whose record exists and is usable")
    ap.add_argument("--build", default=str(ROOT / "build"), help="the build folder (default build/)")
    ap.add_argument("--records", default=str(ROOT / "results"), help="records go to RECORDS/experiments/ and "
                    "RECORDS/figures/ (default results/)")
    ap.add_argument("--report", default=str(ROOT / "report"), help="the report folder (default report/)")
    ap.add_argument("--stage", dest="stages", action="append", help="run only this stage (repeatable): table1, "
                    "table2, table3, comparison, scaling, validity, figures")
    ap.add_argument("--key", dest="keys", action="append", help="run only the run of this key (repeatable; as "
                    "--dry-run lists them): one workflow job (workflow/Snakefile)")
    ap.add_argument("--no-runs", action="store_true", help="only write the report from the records")
    ap.add_argument("--no-report", action="store_true", help="only run; do not write the report")
    ap.add_argument("--dry-run", action="store_true", help="print what would run; run nothing")
    a = ap.parse_args()
    rc = 0
    if not a.no_runs:
        rc = Reproduce(a).run()
        if a.dry_run or a.no_report:
            return rc
    cmd = [sys.executable, str(ROOT / "scripts" / "report.py"), "--records", a.records, "--out", a.report]
    log("reproduce: " + " ".join(cmd))
    rrc = subprocess.run(cmd).returncode
    # The standalone viewer page (the build's viewer template, which opens .glb files) beside it.
    viewer = Path(a.build) / "viewer" / "viewer.html"
    if rrc == 0 and viewer.is_file() and viewer.stat().st_size > 0:
        tmp = Path(a.report) / ".viewer.html.part"
        shutil.copyfile(viewer, tmp)
        os.replace(tmp, Path(a.report) / "viewer.html")
    elif rrc == 0:
        log(f"reproduce: no {viewer} (the build has no viewer template: npm ci in viewer/); report/viewer.html not written")
    return rc or rrc


if __name__ == "__main__":
    sys.exit(main())
