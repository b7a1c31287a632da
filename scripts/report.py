#!/usr/bin/env python3
"""Writes report/ (index.md, a self-contained index.html, img/) from the run records alone.

    python3 scripts/report.py [--records results] [--out report]

Reads RECORDS/experiments/<experiment>/*.json (sm_experiment's param and feature-pair records) and
RECORDS/figures/ (sm_figures' records and PNGs, morph frames with stats.json). Nothing else: every
number in the report comes from a record, and what no record supports is said to be "not measured".

The document is built once as a list of blocks (Heading, Para, Table, Figure) and written twice: as
Markdown (images as files in img/) and as HTML with inline CSS, every image inlined (PNG as a data
URI, plots as inline SVG from gnuplot), and no external reference, so the page opens offline.
Python 3 standard library and gnuplot (Debian gnuplot-nox). Exit codes: 0 done, 2 no records.
"""
import argparse
import base64
import html
import json
import math
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

# ---------------------------------------------------------------------------------------------
# Document model


@dataclass
class Heading:
    level: int
    text: str


@dataclass
class Para:
    text: str  # inline Markdown: `code`, **bold**, [text](relative link)


@dataclass
class Table:
    header: list
    rows: list
    align: str = ""  # one of l/r per column (default l)


@dataclass
class Image:
    name: str        # file name under img/
    data: bytes      # PNG bytes, or SVG text encoded
    caption: str = ""

    @property
    def svg(self):
        return self.name.endswith(".svg")


@dataclass
class Figure:
    images: list
    caption: str = ""


@dataclass
class Doc:
    title: str
    blocks: list = field(default_factory=list)

    def add(self, *b):
        self.blocks.extend(b)


def md_escape_cell(s):
    return str(s).replace("|", "\\|").replace("\n", " ")


def to_markdown(doc):
    out = [f"# {doc.title}", ""]
    for b in doc.blocks:
        if isinstance(b, Heading):
            out += ["#" * b.level + " " + b.text, ""]
        elif isinstance(b, Para):
            out += [b.text, ""]
        elif isinstance(b, Table):
            al = b.align or "l" * len(b.header)
            out.append("| " + " | ".join(md_escape_cell(h) for h in b.header) + " |")
            out.append("|" + "|".join("---:" if a == "r" else "---" for a in al) + "|")
            for r in b.rows:
                out.append("| " + " | ".join(md_escape_cell(c) for c in r) + " |")
            out.append("")
        elif isinstance(b, Figure):
            for im in b.images:
                out.append(f"![{im.caption or im.name}](img/{im.name})")
            out += ["", f"*{b.caption}*" if b.caption else "", ""]
    return "\n".join(out).rstrip() + "\n"


_INLINE = re.compile(r"`([^`]+)`|\*\*([^*]+)\*\*|\[([^\]]+)\]\(([^)\s]+)\)|\*([^*\s][^*]*)\*")


def inline_html(text):
    """The inline Markdown of Para/table cells as HTML (everything else escaped)."""
    out, pos = [], 0
    for m in _INLINE.finditer(text):
        out.append(html.escape(text[pos:m.start()]))
        if m.group(1) is not None:
            out.append(f"<code>{html.escape(m.group(1))}</code>")
        elif m.group(2) is not None:
            out.append(f"<strong>{html.escape(m.group(2))}</strong>")
        elif m.group(5) is not None:
            out.append(f"<em>{html.escape(m.group(5))}</em>")
        else:
            out.append(f'<a href="{html.escape(m.group(4))}">{html.escape(m.group(3))}</a>')
        pos = m.end()
    out.append(html.escape(text[pos:]))
    return "".join(out)


CSS = """
body{font:15px/1.45 system-ui,-apple-system,'DejaVu Sans',sans-serif;max-width:1180px;margin:24px auto;padding:0 16px;color:#1b1b1b}
h1{font-size:26px;border-bottom:2px solid #ccc;padding-bottom:6px}h2{font-size:21px;margin-top:34px;border-bottom:1px solid #ddd}
h3{font-size:17px}table{border-collapse:collapse;margin:10px 0 18px;font-size:13px}
th,td{border:1px solid #d0d0d0;padding:3px 7px}th{background:#f2f2f2}td.r{text-align:right;font-variant-numeric:tabular-nums}
tr:nth-child(even) td{background:#fafafa}code{background:#f3f3f3;padding:0 3px;border-radius:3px;font-size:13px}
figure{margin:12px 0 22px}figure .imgs{display:flex;flex-wrap:wrap;gap:8px;align-items:flex-end}
figure img,figure svg{max-width:100%;height:auto;border:1px solid #e3e3e3}figcaption{font-size:13px;color:#444;margin-top:4px}
.sub{font-size:12px;color:#555;text-align:center}
"""


def svg_inline(text):
    """gnuplot's SVG as an inline element: no XML prologue, no namespace URIs (HTML5 needs none)."""
    text = re.sub(r"<\?xml[^>]*\?>", "", text)
    text = re.sub(r"<!DOCTYPE[^>]*>", "", text, flags=re.S)
    text = re.sub(r'\s+xmlns(:\w+)?="[^"]*"', "", text)
    text = text.replace("xlink:href", "href")
    return text.strip()


def to_html(doc):
    out = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
           f"<title>{html.escape(doc.title)}</title>", f"<style>{CSS}</style></head><body>",
           f"<h1>{html.escape(doc.title)}</h1>"]
    for b in doc.blocks:
        if isinstance(b, Heading):
            anchor = re.sub(r"[^a-z0-9]+", "-", b.text.lower()).strip("-")
            out.append(f'<h{b.level} id="{anchor}">{inline_html(b.text)}</h{b.level}>')
        elif isinstance(b, Para):
            out.append(f"<p>{inline_html(b.text)}</p>")
        elif isinstance(b, Table):
            al = b.align or "l" * len(b.header)
            out.append("<table><thead><tr>" + "".join(f"<th>{inline_html(str(h))}</th>" for h in b.header) +
                       "</tr></thead><tbody>")
            for r in b.rows:
                out.append("<tr>" + "".join(f'<td class="{a}">{inline_html(str(c))}</td>' for a, c in zip(al, r)) + "</tr>")
            out.append("</tbody></table>")
        elif isinstance(b, Figure):
            out.append('<figure><div class="imgs">')
            for im in b.images:
                out.append("<div>")
                if im.svg:
                    out.append(svg_inline(im.data.decode()))
                else:
                    uri = "data:image/png;base64," + base64.b64encode(im.data).decode()
                    out.append(f'<img src="{uri}" alt="{html.escape(im.caption or im.name)}">')
                if im.caption:
                    out.append(f'<div class="sub">{html.escape(im.caption)}</div>')
                out.append("</div>")
            out.append("</div>" + (f"<figcaption>{inline_html(b.caption)}</figcaption>" if b.caption else "") +
                       "</figure>")
    out.append("</body></html>")
    return "\n".join(out) + "\n"


# ---------------------------------------------------------------------------------------------
# Records


def load_records(records):
    """{experiment: [record, ...]} from RECORDS/experiments/*/*.json (a record seen twice: once)."""
    exps = defaultdict(dict)
    base = records / "experiments"
    if not base.is_dir():
        return {}
    for p in sorted(base.glob("*/*.json")):
        try:
            r = json.loads(p.read_text())
        except (OSError, ValueError) as e:
            raise SystemExit(f"report: {p}: not a record: {e}")
        if isinstance(r, dict) and "run_key" in r and "experiment" in r:
            exps[r["experiment"]][r["run_key"]] = r
    return {k: list(v.values()) for k, v in exps.items()}


def load1(r):
    try:
        return float(str(r.get("load_average_before", "")).split()[0])
    except (ValueError, IndexError):
        return None


def cores(r):
    return (r.get("identity") or {}).get("hardware_threads") or 0


def loaded(r):
    """Measured at a 1-minute load above the machine's core count."""
    l, c = load1(r), cores(r)
    return l is not None and c > 0 and l > c


def load_cell(r):
    l = load1(r)
    return "" if l is None else f"{l:.1f}" + (" ‡" if loaded(r) else "")


def ratio(a, b):
    return a / b if a is not None and b not in (None, 0) and math.isfinite(a) and math.isfinite(b) else None


def f(v, spec=".3g"):
    return "" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)


def status_cell(r):
    s = r.get("status", "")
    if r.get("started_from_invalid"):
        s += " (folded start)"
    return s if r.get("valid") else s + " INVALID"


def fit_loglog(xs, ys):
    """Least squares log y = a + b log x: (b, r^2, n), or None for fewer than 2 distinct x."""
    pts = [(math.log(x), math.log(y)) for x, y in zip(xs, ys) if x > 0 and y > 0]
    if len(pts) < 2 or len({p[0] for p in pts}) < 2:
        return None
    mx = statistics.fmean(p[0] for p in pts)
    my = statistics.fmean(p[1] for p in pts)
    sxx = sum((p[0] - mx) ** 2 for p in pts)
    sxy = sum((p[0] - mx) * (p[1] - my) for p in pts)
    b = sxy / sxx
    syy = sum((p[1] - my) ** 2 for p in pts)
    r2 = 1.0 if syy == 0 else (sxy * sxy) / (sxx * syy)
    return b, r2, len(pts)


# ---------------------------------------------------------------------------------------------
# Plots (gnuplot, SVG)


def gnuplot_svg(series, title, ylabel, logy=True):
    """series: [(label, [(x, y)], filled)] -> SVG text, or None when gnuplot is missing or fails."""
    if not shutil.which("gnuplot") or not any(pts for _, pts, _ in series):
        return None
    colours = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#17becf",
               "#bcbd22"]
    with tempfile.TemporaryDirectory() as td:
        plots = []
        for i, (label, pts, filled) in enumerate(series):
            if not pts:
                continue
            dat = Path(td) / f"s{i}.dat"
            dat.write_text("".join(f"{x} {y}\n" for x, y in sorted(pts)))
            lbl = label.replace("'", "''")
            plots.append(f"'{dat}' using 1:2 with points pt {7 if filled else 6} ps 1.0 "
                         f"lc rgb '{colours[i // 2 % len(colours)]}' title '{lbl}'")
        script = (f"set terminal svg size 760,430 fixed font 'sans,11' noenhanced\nset output '{td}/out.svg'\n"
                  f"set logscale x\n{'set logscale y' if logy else ''}\nset grid\nset key outside right top\n"
                  f"set xlabel '|V|'\nset ylabel '{ylabel}'\nset title '{title.replace(chr(39), chr(39) * 2)}'\n"
                  "plot " + ", ".join(plots) + "\n")
        r = subprocess.run(["gnuplot"], input=script, capture_output=True, text=True)
        out = Path(td) / "out.svg"
        if r.returncode != 0 or not out.exists():
            print(f"report: gnuplot failed: {r.stderr.strip()}", file=sys.stderr)
            return None
        return out.read_text()


# ---------------------------------------------------------------------------------------------
# Sections


class Report:
    def __init__(self, records):
        self.records = records
        self.exps = load_records(records)
        self.doc = Doc("spheremorph: the paper reproduced")
        self.images = []

    def recs(self, *names):
        return [r for n in names for r in self.exps.get(n, [])]

    def param_recs(self, *names):
        return [r for r in self.recs(*names) if "vertices" in r and "solver_label" in r]

    def intro(self):
        all_param = [r for rs in self.exps.values() for r in rs if "run_key" in r]
        ids = [r.get("identity") or {} for r in all_param]
        cpus = sorted({f"{i.get('cpu', '?')} ({i.get('hardware_threads', '?')} hardware threads)" for i in ids if i})
        revs = sorted({i.get("revision", "?") for i in ids if i})
        dates = sorted(i.get("date", "") for i in ids if i.get("date"))
        n_loaded = sum(loaded(r) for r in all_param)
        self.doc.add(Para(
            "Athanasiadis, Fudos, Nikou, Stamati, *Feature-based 3D morphing based on geometrically constrained "
            "spherical parameterization* (CAGD 2012), reproduced by `scripts/reproduce.sh` and written by "
            "`scripts/report.py` from the run records under `results/experiments/` and `results/figures/` alone: "
            f"{len(all_param)} records of {len(self.exps)} experiments"
            + (f", taken {dates[0][:10]} to {dates[-1][:10]}" if dates else "") + "."))
        self.doc.add(Para(
            f"Machine: {', '.join(cpus) or 'not recorded'}; revisions {', '.join(revs[:8])}"
            f"{' ...' if len(revs) > 8 else ''}. Every timed record carries the load average before it; "
            f"**‡ marks a row measured at a 1-minute load above the core count** ({n_loaded} of {len(all_param)} "
            "records): its time is inflated, its iterations, objective and validity are not. The paper's machine: "
            "Core 2 Q6600 2.4 GHz (2008), Ipopt. The interactive morph viewer: [viewer.html](viewer.html)."))

    # Tables 1-2
    def paper_table(self, name, title):
        rs = sorted(self.param_recs(name), key=lambda r: r.get("run_index", 0))
        self.doc.add(Heading(2, title))
        if not rs:
            self.doc.add(Para(f"Not measured: no record of `{name}`."))
            return
        rows = []
        for r in rs:
            p = r.get("paper") or {}
            rows.append([r["model"], r["init_requested"], r["solver_label"], r["constraint_mode"],
                         f"{r['vertices']} / {r['faces']} / {r['constraints']}",
                         f"{f(p.get('V'), 'g')} / {f(p.get('F'), 'g')} / {f(p.get('C'), 'g')}" if p.get("V") else "",
                         r["iterations"], f(p.get("iterations"), "g"),
                         f(ratio(r["iterations"], p.get("iterations")), ".2f"),
                         f(r["time_total_s"], ".3f"), f(p.get("time_s"), "g"),
                         f(ratio(r["time_total_s"], p.get("time_s")), ".4f"),
                         "yes" if r["valid"] else "NO", status_cell(r), f(r["objective"], ".6g"), load_cell(r)])
        self.doc.add(Para("Ours beside the paper's row (ratios ours / paper's); time = initial map + solve, as the "
                          "paper's total time. `valid` is the exact certificate of the returned map."))
        self.doc.add(Table(["model", "start", "back-end", "constraints", "V / F / C", "paper V / F / C", "it",
                            "paper it", "it ratio", "time s", "paper s", "time ratio", "valid", "status", "objective",
                            "load"], rows, "llllllrrrrrrllrl"))

    def table3(self):
        rs = [r for r in self.recs("table3") if r.get("kind") == "feature_pair"]
        self.doc.add(Heading(2, "Table 3: the feature-guided step"))
        if not rs:
            self.doc.add(Para("Not measured: no record of `table3`."))
            return
        rows = []
        for r in sorted(rs, key=lambda r: r["run_key"]):
            p, s, res = r.get("paper") or {}, r.get("solve") or {}, r.get("residual_rad") or {}
            it = s.get("iterations", "closed form" if r.get("guided_mode") == "rotation" else "")
            t = r.get("times_s", {}).get("guided")
            rows.append([r["pair"], r.get("guided_mode", ""), r.get("num_pairs", ""), r["b"]["faces"],
                         s.get("constraints", "-"), it, f(t, ".4f"), p.get("FP", ""), p.get("F", ""), p.get("C", ""),
                         p.get("iterations", ""), p.get("time_s", ""),
                         f(ratio(t, p.get("time_s")), ".3g") if r.get("enabled") else "",
                         " -> ".join(f(res.get(k), ".3f") for k in ("before", "rotated", "after")) if r.get("enabled") else "",
                         ("" if r.get("enabled") else (r.get("note") or "skipped")) + (s.get("status", "") if s.get("status") not in (None, "converged") else ""),
                         load_cell(r)])
        self.doc.add(Para("|FP| feature pairs, F faces of B, |C| constraints, iterations and time of the guided "
                          "step; residual = mean angle between paired points before, after the best rotation, and "
                          "after the step (rad)."))
        self.doc.add(Table(["pair", "mode", "FP", "F", "C", "it", "time s", "paper FP", "paper F", "paper C",
                            "paper it", "paper s", "time ratio", "residual (rad)", "note", "load"], rows,
                           "llrrrrrrrrrrrlll"))

    # Claims
    def claims(self):
        t12 = self.param_recs("table1", "table2", "comparison", "scaling")
        self.doc.add(Heading(2, "The paper's claims, each with its measurement"))
        rows = []
        # 1. triplicated constraint rows
        by = defaultdict(dict)
        for r in self.param_recs("table1", "table2"):
            by[(r["model"], r["init_requested"], r["solver_label"])][r["constraint_mode"]] = r
        tr = [(k, v["per-face"], v["paper"]) for k, v in by.items() if "per-face" in v and "paper" in v
              and v["per-face"]["succeeded"] and v["paper"]["succeeded"]]
        if tr:
            rels = [abs(p["objective"] - q["objective"]) / max(abs(q["objective"]), 1e-300) for _, q, p in tr]
            same = sum(x <= 1e-3 for x in rels)
            tri = {s: [p["time_total_s"] / q["time_total_s"] for (m, i, sl), q, p in tr if sl == s and q["time_total_s"] > 0]
                   for s in sorted({k[2] for k, _, _ in tr})}
            cost = "; ".join(f"{s} time x{min(v):.2f}-{max(v):.2f}" for s, v in tri.items() if v)
            rows.append(["Three orientation rows per face (|C| = |V| + 3|F|)",
                         f"The three rows are one number, det(v0, v1, v2): with one row per face the same problem "
                         f"(C {tr[0][1]['constraints']} vs {tr[0][2]['constraints']} for {tr[0][0][0]}). Of {len(tr)} "
                         f"pairs of converged runs (same mesh, start, back-end) {same} end at the same objective "
                         f"(within 1e-3 relative), the others in another local optimum (at most {max(rels):.2g} "
                         f"apart); the triplicated rows cost {cost}.",
                         "Tables 1-2, constraints paper vs per-face"])
        else:
            rows.append(["Three orientation rows per face", "not measured", ""])
        # 2. the objective's sign
        conv = [r for r in t12 if r.get("succeeded") and r.get("solver_label") != "none" and r.get("vertices")]
        if conv:
            worst = max(conv, key=lambda r: r["objective"] / r["vertices"])
            rows.append(["Objective (eq. 8): the paper *minimises* sum v0 . v",
                         f"Minimised literally it sends every vertex to its antipode (objective 2|V|). We minimise "
                         f"sum (1 - v0 . v): over {len(conv)} converged runs the objective per vertex is at most "
                         f"{worst['objective'] / worst['vertices']:.3g} ({worst['model']}, {worst['solver_label']}), "
                         "i.e. the vertices stay near eq. 7's positions, as the paper's figures show: the intent is to "
                         "maximise sum v0 . v. (The literal sign was not run.)", "all param records"])
        else:
            rows.append(["Objective's sign", "not measured", ""])
        # 3. non-convexity: different optima from different starts
        by = defaultdict(dict)
        for r in t12:
            if r.get("succeeded") and r.get("solver_label") != "none":
                by[(r["model"], r["solver_label"], r["constraint_mode"])][r["init_requested"]] = r
        diff = [(k, v["laplace"]["objective"], v["barycentric"]["objective"]) for k, v in by.items()
                if "laplace" in v and "barycentric" in v]
        apart = [d for d in diff if abs(d[1] - d[2]) > 1e-4 * max(abs(d[1]), abs(d[2]))]
        if diff:
            ex = max(apart, key=lambda d: abs(d[1] - d[2]) / max(d[1], d[2])) if apart else None
            rows.append(["The problem is convex (Section 3.3)",
                         f"It is not (sphere equalities, cubic orientation rows): from the two starts the same "
                         f"back-end converges to different local optima in {len(apart)} of {len(diff)} cases "
                         + (f"(e.g. {ex[0][0]}, {ex[0][1]}: objective {ex[1]:.6g} from laplace, {ex[2]:.6g} from "
                            "barycentric)." if ex else "."), "Tables 1-2, comparison, scaling"])
        else:
            rows.append(["Convexity", "not measured", ""])
        # 4. eq. 13 rigidity
        t3 = [r for r in self.recs("table3") if r.get("kind") == "feature_pair" and r.get("enabled")]
        pm = {r["pair"]: r for r in t3 if r.get("guided_mode") == "paper"}
        rot = {r["pair"]: r for r in t3 if r.get("guided_mode") == "rotation"}
        el = {r["pair"]: r for r in t3 if r.get("guided_mode") == "elastic"}
        if pm and rot:
            parts = []
            for k in sorted(pm):
                if k in rot:
                    a, b = pm[k]["residual_rad"]["after"], rot[k]["residual_rad"]["after"]
                    rd = (pm[k].get("paper_check") or {}).get("rotation_disagreement_rad")
                    e = el.get(k, {}).get("residual_rad", {}).get("after")
                    st = (pm[k].get("solve") or {}).get("status", "")
                    parts.append(f"{k}: paper {a:.3f}" + ("" if st == "converged" else f" ({st}: not converged)") +
                                 f" vs rotation {b:.3f}" + (f" (its rotation within {rd:.2g} rad of "
                                 "the closed form)" if rd is not None and st == "converged" else "") + (f", elastic {e:.3f}" if e is not None else ""))
            rows.append(["Eq. 13 (every edge's dot product kept) leaves room to move feature points",
                         "It does not: fixed edge lengths make the sphere rigid, so eqs. 12 + 13 can only rotate B's "
                         "map; where it converges, the paper-exact step ends where the closed-form best rotation "
                         "does (mean residual, rad): "
                         + "; ".join(parts) + ". Only a relaxed (elastic) step moves points onto their partners.",
                         "Table 3"])
        else:
            rows.append(["Eq. 13 rigidity", "not measured", ""])
        # 5. Laplacian start ~2x fewer iterations
        by = defaultdict(dict)
        for r in self.param_recs("table1", "table2"):
            if r.get("succeeded"):
                by[(r["model"], r["solver_label"], r["constraint_mode"])][r["init_requested"]] = r
        rat = defaultdict(list)
        for (m, s, c), v in by.items():
            if "laplace" in v and "barycentric" in v and v["laplace"]["iterations"] > 0 and not v["barycentric"].get("started_from_invalid"):
                rat[s].append(v["barycentric"]["iterations"] / v["laplace"]["iterations"])
        pap = {}
        for r in self.param_recs("table1", "table2"):
            p = r.get("paper") or {}
            if p.get("iterations"):
                pap.setdefault(r["model"], {})[r["init_requested"]] = p["iterations"]
        pr = [v["barycentric"] / v["laplace"] for v in pap.values() if "laplace" in v and "barycentric" in v]
        if rat:
            txt = "; ".join(f"{s}: barycentric / laplace iterations {min(v):.2f}-{max(v):.2f} (median "
                            f"{statistics.median(v):.2f}, {len(v)} cells)" for s, v in sorted(rat.items()))
            rows.append(["The Laplacian start needs about half the iterations of the barycentric one",
                         txt + (f"; the paper's rows: {min(pr):.2f}-{max(pr):.2f}" if pr else "") +
                         ". Cells where both converged from valid starts.", "Tables 1-2"])
        else:
            rows.append(["Laplacian start ~2x fewer iterations", "not measured", ""])
        # 6. time ~ |V|^2 (ipopt, Table 2)
        t2 = [r for r in self.param_recs("table2") if r.get("succeeded") and r["solver_label"] == "ipopt"]
        fits = []
        for (i, c) in sorted({(r["init_requested"], r["constraint_mode"]) for r in t2}):
            g = [r for r in t2 if r["init_requested"] == i and r["constraint_mode"] == c]
            ft = fit_loglog([r["vertices"] for r in g], [r["time_total_s"] for r in g])
            if ft:
                fits.append(f"{i}/{c}: |V|^{ft[0]:.2f} (n={ft[2]})")
        rows.append(["Time grows about as O(|V|^2) (Ipopt, Table 2)",
                     ("ipopt over Suzanne's levels of detail: " + "; ".join(fits) + " (times under the recorded load)")
                     if fits else "not measured", "Table 2"])
        # 7. merge under 2.5 s
        ms = self.morph_stats()
        if ms:
            rows.append(["Merging takes under 2.5 s at the sizes of Tables 1-2",
                         "; ".join(f"{k}: overlay {s['times_s']['overlay']:.3f} s for merged |V| "
                                   f"{s['merged']['vertices']} (K = {s['merged']['intersections']})"
                                   for k, s in ms.items()), "morph figures"])
        else:
            rows.append(["Merge under 2.5 s", "not measured", ""])
        # 8. the barycentric start: valid? (Suzanne LOD1, Tables 1-2)
        folded = [r for r in self.param_recs("table1", "table2") if r.get("started_from_invalid")]
        stuck = [r for r in self.param_recs("table1", "table2") if r.get("status") == "invalid_start"
                 and r["init_requested"] == "barycentric"]
        if folded or stuck:
            ex = stuck[0] if stuck else None
            parts = [f"{r['model']} ({r['vertices']} V), {r['solver_label']}, {r['constraint_mode']}: {r['iterations']} "
                     f"iterations from the folded start (paper {f((r.get('paper') or {}).get('iterations'), 'g')}), "
                     f"{'certified valid' if r['valid'] else 'NOT valid'} at the end" for r in folded]
            rows.append(["The barycentric start (Figure 1a) is a valid start",
                         (f"Not always: ours folds {ex['model']} ({ex['vertices']} V; min det {ex['min_det']:.2g}), "
                          "so a back-end that needs a valid start cannot run (`invalid_start`). " if ex else "") +
                         ("Ipopt started from it as it is: " + "; ".join(parts) + ". So the paper's barycentric start "
                          "need not have been a valid map, and its runs must have relied on Ipopt taking a folded one."
                          if parts else ""), "Tables 1-2 (allow_invalid_start)"])
        allp = [r for rs in self.exps.values() for r in rs if "valid" in r and "vertices" in r]
        rows.append(["(ours) every map written is bijective",
                     f"{sum(1 for r in allp if r['valid'])} of {len(allp)} param records end on a map certified "
                     "valid by exact predicates; the others are starts no back-end was allowed to solve from or "
                     "runs that failed, and are reported as such, never written as maps.", "all param records"])
        self.doc.add(Table(["claim", "measurement", "records"], rows, "lll"))

    def morph_stats(self):
        out = {}
        for d in sorted((self.records / "figures").glob("morph__*/stats.json"), key=lambda p: p.parent.name != "morph__none"):
            try:
                out[d.parent.name] = json.loads(d.read_text())
            except (OSError, ValueError):
                pass
        return out

    # Scaling
    def scaling(self):
        rs = [r for r in self.param_recs("comparison", "table2", "scaling") if r["constraint_mode"] == "per-face"]
        self.doc.add(Heading(2, "Scaling: time and iterations against |V|"))
        if not rs:
            self.doc.add(Para("Not measured: no record of `comparison`, `table2` or `scaling`."))
            return
        cells = defaultdict(list)
        for r in rs:
            cells[(r["solver_label"], r["init_requested"], r["model"])].append(r)
        groups = defaultdict(list)
        for (s, i, m), g in cells.items():
            g.sort(key=lambda r: r["time_total_s"])
            groups[(s, i)].append(g[(len(g) - 1) // 2])
        rows, tseries, iseries = [], [], []
        for (s, i) in sorted(groups):
            g = [r for r in groups[(s, i)] if r.get("valid")]
            conv = [r for r in g if r.get("succeeded") and (r["iterations"] > 0 or s == "none")]
            stopped = [r for r in g if not r.get("succeeded")]
            ft = fit_loglog([r["vertices"] for r in conv], [r["time_total_s"] for r in conv])
            fi = None if s == "none" else fit_loglog([r["vertices"] for r in conv], [max(1, r["iterations"]) for r in conv])
            vs = [r["vertices"] for r in conv]
            rows.append([s, i, len(conv), f"{min(vs)}-{max(vs)}" if vs else "", f(ft[0], ".2f") if ft else "",
                         f(ft[1], ".2f") if ft else "", f(fi[0], ".2f") if fi else "", f(fi[1], ".2f") if fi else "",
                         ", ".join(sorted(f"{r['model']} ({r['status']})" for r in stopped)),
                         sum(loaded(r) for r in g)])
            lbl = f"{s}, {i}"
            tseries.append((lbl + (f" (b={ft[0]:.2f})" if ft else ""), [(r["vertices"], r["time_total_s"]) for r in conv], True))
            tseries.append((lbl + " stopped", [(r["vertices"], r["time_total_s"]) for r in stopped], False))
            if s != "none":
                iseries.append((lbl + (f" (b={fi[0]:.2f})" if fi else ""), [(r["vertices"], max(1, r["iterations"])) for r in conv], True))
                iseries.append((lbl + " stopped", [(r["vertices"], max(1, r["iterations"])) for r in stopped], False))
        self.doc.add(Para("Experiments `comparison` (shared meshes), `table2` (Suzanne's levels of detail, per-face rows) "
                          "and `scaling`; the median run of each (back-end, start, mesh). Exponents b of "
                          "c |V|^b by log-log least squares over the runs that converged (stopped runs are censored: "
                          "drawn open, listed, left out)."))
        self.doc.add(Table(["back-end", "start", "n", "|V|", "b time", "r^2", "b iterations", "r^2",
                            "stopped (left out)", "rows at load > cores"], rows, "llrlrrrrlr"))
        imgs = []
        for name, series, ylabel in (("time_vs_V.svg", tseries, "time (initial map + solve) [s]"),
                                     ("iterations_vs_V.svg", iseries, "iterations")):
            svg = gnuplot_svg(series, ylabel + " vs |V|", ylabel)
            if svg:
                imgs.append(Image(name, svg.encode(), ""))
        if imgs:
            self.doc.add(Figure(imgs, "Filled: converged; open: stopped at a limit with a valid map. Log-log."))
        else:
            self.doc.add(Para("(No plot: gnuplot is not installed.)"))

    # Validity regression
    def validity(self):
        rs = self.param_recs("validity", "validity_ipopt")
        self.doc.add(Heading(2, "Validity regression: every available mesh x back-end x start"))
        if not rs:
            self.doc.add(Para("Not measured: no record of `validity`."))
            return
        cols = sorted({(r["solver_label"], r["init_requested"]) for r in rs},
                      key=lambda c: (c[0] != "newton", c[0], ["auto", "laplace", "barycentric"].index(c[1])
                                     if c[1] in ("auto", "laplace", "barycentric") else 9))
        by = defaultdict(dict)
        for r in rs:
            by[(r["vertices"], r["model"])][(r["solver_label"], r["init_requested"])] = r
        rows = []
        for (v, m) in sorted(by):
            row = [m, v]
            for c in cols:
                r = by[(v, m)].get(c)
                if r is None:
                    row.append("")
                    continue
                mark = "valid" if r["valid"] else "**not valid**"
                st = "" if r.get("succeeded") else f", {r['status']}"
                row.append(f"{mark}{st}, {r['time_total_s']:.2f} s, {r['objective']:.4g}" + (" ‡" if loaded(r) else ""))
            rows.append(row)
        nv = sum(r["valid"] for r in rs)
        desc = (rs[0].get("declaration") or "")
        self.doc.add(Para(f"{len(by)} meshes, {len(rs)} runs ({nv} valid). Each cell: certificate, status when not "
                          "converged, time (s), objective. `auto` is the default start (laplace, then tutte, then "
                          "multilevel when the back-end cannot leave one); laplace and barycentric are not valid for "
                          "every mesh (a start that folds is `invalid_start`, and the back-end does not run)."))
        self.doc.add(Table(["mesh", "V"] + [f"{s} / {i}" for s, i in cols], rows, "lr" + "l" * len(cols)))

    # Pictures
    def png(self, path, caption=""):
        return Image(path.name, path.read_bytes(), caption)

    def figures(self):
        fd = self.records / "figures"
        self.doc.add(Heading(2, "Pictures (rendered headless by the shared shader)"))
        dist = []
        for k in ("distortion__barycentric__none", "distortion__laplace__none", "distortion__laplace__newton"):
            p = fd / f"{k}.json"
            if p.exists():
                dist.append(json.loads(p.read_text()))
        if dist:
            self.doc.add(Heading(3, "Sphere maps coloured by conformal distortion (paper Figure 1)"))
            imgs, rows = [], []
            for d in dist:
                what = f"{d['init_requested']} start" + ("" if d["solver"] == "none" else f" + {d['solver']}")
                for im in d["images"]:
                    imgs.append(self.png(fd / im, what + (" (sphere)" if ".sphere." in im else " (on the mesh)")))
                dd = d.get("distortion") or {}
                rows.append([what, d["vertices"], "yes" if d["valid"] else "NO", d["folded_faces"],
                             d.get("iterations", ""), f(dd.get("conformal_mean"), ".3f"), f(dd.get("conformal_max"), ".3g"),
                             f(dd.get("area_log_mean"), ".3f"), f(dd.get("stretch_l2"), ".3f")])
            self.doc.add(Figure(imgs, f"{dist[0]['mesh'].split('/')[-1]}"
                                      + (f" at {dist[0]['lod']['vertices']} V" if dist[0].get("lod") else "") +
                                "; face colour = sigma1/sigma2 of the map's Jacobian, from 1 (dark blue) through teal "
                                "and yellow to >= 4 (red), log scale; magenta: a face the map folds."))
            self.doc.add(Table(["map", "V", "valid", "folded faces", "iterations", "conformal mean", "conformal max",
                                "area |log| mean", "L2 stretch"], rows, "lrlrrrrrr"))
        for key, title, cap in (("features", "Feature regions and feature points (paper Figure 4)",
                                 "face colour = region; dark faces touch a feature point."),
                                ("feature_pairs", "Matched feature regions of two models (paper Figure 7)",
                                 "matched regions share a colour on A and B, unmatched ones are grey; dark faces touch "
                                 "a paired feature point.")):
            p = fd / f"{key}.json"
            if not p.exists():
                continue
            d = json.loads(p.read_text())
            self.doc.add(Heading(3, title))
            imgs = [self.png(fd / im, Path(d[s]["mesh"]).name) for im, s in zip(d["images"], ("a", "b"))]
            extra = (f" {d['matched_regions']} matched region pairs, {d['point_pairs']} point pairs "
                     f"({d['a']['regions']} / {d['b']['regions']} regions)." if "b" in d else
                     f" {d['a']['regions']} regions, {d['a']['feature_points']} feature points.")
            self.doc.add(Figure(imgs, cap + extra))
        ms = self.morph_stats()
        if ms:
            self.doc.add(Heading(3, "Morph sequences with and without features (paper Figures 9-16)"))
            for k, s in ms.items():
                frames = sorted((fd / k).glob("frame_*.png"))
                n = len(frames)
                imgs = [Image(f"{k}_{p.name}", p.read_bytes(), f"t = {i / max(1, n - 1):.2f}") for i, p in enumerate(frames)]
                fe = s.get("features") or {}
                self.doc.add(Figure(imgs, f"`{s.get('command', k)}`: merged |V| {s['merged']['vertices']}, |F| "
                                          f"{s['merged']['faces']}, K = {s['merged']['intersections']}; maps "
                                          f"{s['times_s']['maps']:.2f} s, overlay {s['times_s']['overlay']:.3f} s"
                                    + (f"; features: {fe.get('num_pairs', fe.get('pairs', ''))} pairs" if fe.get("enabled") else
                                       "; no feature stage")))
        if not dist and not ms:
            self.doc.add(Para("Not measured: no record under `results/figures/`."))

    def cost(self):
        """What each experiment's records took (the sum of their recorded times, not a wall time)."""
        rows = []
        for name in sorted(self.exps):
            rs = self.exps[name]
            t = sum(r.get("time_total_s", r.get("time_stage_s", 0)) or 0 for r in rs)
            rows.append([name, len(rs), f"{t / 60:.1f}", sum(loaded(r) for r in rs)])
        self.doc.add(Heading(2, "The records"))
        self.doc.add(Para("Runs per experiment and the sum of their recorded times (initial map + solve; for Table 3 "
                          "the feature stage), a lower bound of the wall time of rerunning them (mesh loading, "
                          "decimation and the certificate come on top)."))
        self.doc.add(Table(["experiment", "runs", "summed run time (min)", "at load > cores"], rows, "lrrr"))

    def build(self):
        if not self.exps:
            raise SystemExit(2)
        self.intro()
        self.paper_table("table1", "Table 1: Suzanne, Bunny, Frog")
        self.paper_table("table2", "Table 2: Suzanne at four levels of detail")
        self.table3()
        self.claims()
        self.scaling()
        self.validity()
        self.figures()
        self.cost()
        return self.doc


def collect_images(doc):
    return [im for b in doc.blocks if isinstance(b, Figure) for im in b.images]


def write_report(doc, out):
    """index.md + img/ + index.html, each through a temporary name; img/ replaced as a whole."""
    out.mkdir(parents=True, exist_ok=True)
    img_new = out / ".img.part"
    shutil.rmtree(img_new, ignore_errors=True)
    img_new.mkdir()
    for im in collect_images(doc):
        (img_new / im.name).write_bytes(im.data)
    for name, text in (("index.md", to_markdown(doc)), ("index.html", to_html(doc))):
        tmp = out / f".{name}.part"
        tmp.write_text(text)
        os.replace(tmp, out / name)
    old = out / "img"
    if old.exists():
        shutil.rmtree(old)
    os.replace(img_new, old)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    root = Path(__file__).resolve().parent.parent
    ap.add_argument("--records", default=str(root / "results"))
    ap.add_argument("--out", default=str(root / "report"))
    a = ap.parse_args()
    records = Path(a.records)
    rep = Report(records)
    if not rep.exps:
        print(f"report: no run records under {records / 'experiments'}", file=sys.stderr)
        return 2
    doc = rep.build()
    write_report(doc, Path(a.out))
    print(f"report: {Path(a.out) / 'index.html'} and index.md written "
          f"({len(collect_images(doc))} images)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
