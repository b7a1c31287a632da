#!/usr/bin/env python3
"""scripts/report.py on a small fixture of records (label unit): the tables carry the paper's numbers
and the ratios, the HTML makes no external reference and inlines every image, index.md's images
exist, a row measured under load is marked, and a folder without records is refused."""
import json
import re
import struct
import subprocess
import sys
import tempfile
import unittest
import zlib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
REPORT = ROOT / "scripts" / "report.py"


def tiny_png():
    def chunk(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)
    raw = b"".join(b"\x00" + b"\x80\x40\x20" * 2 for _ in range(2))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 2, 2, 8, 2, 0, 0, 0)) +
            chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def param(exp, model, init, solver, mode, V, it, t, paper=None, load="0.5 0.5 0.5", valid=True, obj=0.05, idx=0):
    key = f"{model}__{init}__{solver}__{mode}__r0"
    return {"experiment": exp, "run_key": key, "run_index": idx, "model": model, "mesh": model, "init_requested": init,
            "solver_label": solver, "constraint_mode": mode, "status": "converged" if valid else "invalid_start",
            "end_state": "final_iterate", "vertices": V, "faces": 2 * V - 4,
            "constraints": V + (3 if mode == "paper" else 1) * (2 * V - 4), "iterations": it, "init_iterations": 3,
            "time_total_s": t, "time_init_s": 0.01, "time_solve_s": t - 0.01, "objective": obj, "min_det": 1e-5,
            "valid": valid, "succeeded": valid, "paper": paper, "load_average_before": load,
            "identity": {"cpu": "Test CPU", "hardware_threads": 2, "revision": "abc1234", "date": "2026-12-18T00:00:00Z"}}


class ReportTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.dir = Path(self.tmp.name)
        rec = self.dir / "results"
        recs = [
            param("table1", "Suzanne", "laplace", "ipopt", "per-face", 429, 45, 0.5,
                  {"iterations": 36, "time_s": 10.9, "V": 429, "F": 854, "C": 2991}, idx=0),
            param("table1", "Suzanne", "barycentric", "ipopt", "per-face", 429, 90, 1.0,
                  {"iterations": 78, "time_s": 22.6, "V": 429, "F": 854, "C": 2991}, load="5.0 3.0 2.0", idx=1),
            param("table1", "Suzanne", "laplace", "ipopt", "paper", 429, 40, 0.8,
                  {"iterations": 36, "time_s": 10.9}, idx=2),
            param("comparison", "fox-313", "laplace", "newton", "per-face", 313, 30, 0.02, idx=0),
            param("comparison", "bunny-502", "laplace", "newton", "per-face", 502, 40, 0.05, idx=1),
            param("comparison", "hand-1197", "laplace", "newton", "per-face", 1197, 60, 0.2, idx=2),
            param("validity", "fox-313", "auto", "newton", "per-face", 313, 30, 0.02, idx=0),
            param("validity", "knight-502", "barycentric", "newton", "per-face", 502, 0, 0.001, valid=False, idx=1),
        ]
        for r in recs:
            d = rec / "experiments" / r["experiment"]
            d.mkdir(parents=True, exist_ok=True)
            (d / f"{r['run_key']}.json").write_text(json.dumps(r))
        fig = rec / "figures"
        (fig / "morph__none").mkdir(parents=True)
        png = tiny_png()
        for n in ("d.sphere.png", "d.mesh.png"):
            (fig / n).write_bytes(png)
        (fig / "distortion__laplace__newton.json").write_text(json.dumps({
            "kind": "figure_distortion", "mesh": "gen:bumpy:3", "lod": None, "vertices": 642, "init_requested": "laplace",
            "solver": "newton", "valid": True, "folded_faces": 0, "iterations": 12,
            "distortion": {"conformal_mean": 1.1, "conformal_max": 2.0, "area_log_mean": 0.2, "stretch_l2": 1.05},
            "images": ["d.sphere.png", "d.mesh.png"]}))
        for k in range(3):
            (fig / "morph__none" / f"frame_{k:04d}.png").write_bytes(png)
        (fig / "morph__none" / "stats.json").write_text(json.dumps({
            "command": "morph a.off b.off", "merged": {"vertices": 100, "faces": 196, "intersections": 40},
            "times_s": {"maps": 1.0, "overlay": 0.01}}))
        self.records, self.out = rec, self.dir / "report"

    def tearDown(self):
        self.tmp.cleanup()

    def run_report(self, records):
        return subprocess.run([sys.executable, str(REPORT), "--records", str(records), "--out", str(self.out)],
                              capture_output=True, text=True)

    def test_report_from_fixture(self):
        r = self.run_report(self.records)
        self.assertEqual(r.returncode, 0, r.stderr)
        md = (self.out / "index.md").read_text()
        page = (self.out / "index.html").read_text()
        # Table 1 beside the paper, with ratios ours / paper's: 45 / 36 = 1.25, 0.5 / 10.9 = 0.0459.
        row = next(l for l in md.splitlines() if l.startswith("| Suzanne | laplace | ipopt | per-face"))
        self.assertIn("| 45 | 36 | 1.25 |", row)
        self.assertIn("| 0.0459 |", row)
        # The row measured at load 5 on 2 cores is marked, the others are not.
        bary = next(l for l in md.splitlines() if l.startswith("| Suzanne | barycentric | ipopt"))
        self.assertIn("5.0 ‡", bary)
        self.assertNotIn("‡", row)
        # Claims: measured ones and "not measured" where no record supports them (no Table 3 here).
        self.assertIn("barycentric / laplace iterations 2.00-2.00", md)
        self.assertRegex(md, r"Eq\. 13 rigidity \| not measured")
        # Scaling fit over the three comparison meshes, and the validity table's invalid cell.
        self.assertRegex(md, r"\| newton \| laplace \| 3 \| 313-1197 \| [0-9.]+ \|")
        self.assertIn("**not valid**", md)
        # Self-contained HTML: no external reference, every image inline.
        self.assertNotRegex(page, r"(?i)(https?:)?//[a-z0-9.-]+\.[a-z]{2,}")
        self.assertNotRegex(page, r"(?i)<(link|script)\b")
        srcs = re.findall(r'<img[^>]*\bsrc="([^"]*)"', page)
        self.assertGreaterEqual(len(srcs), 5)  # 2 distortion pictures + 3 morph frames
        for s in srcs:
            self.assertTrue(s.startswith("data:image/png;base64,"), s[:40])
        self.assertNotIn("url(", page)
        # index.md's images are files beside it.
        for p in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md):
            self.assertTrue((self.out / p).is_file(), p)

    def test_no_records_refused(self):
        empty = self.dir / "empty"
        empty.mkdir()
        r = self.run_report(empty)
        self.assertEqual(r.returncode, 2)
        self.assertIn("no run records", r.stderr)
        self.assertFalse((self.out / "index.html").exists())


class ReproduceTest(unittest.TestCase):
    """The driver's resume rule and plan helpers (scripts/reproduce.py), without running anything."""

    def setUp(self):
        sys.path.insert(0, str(ROOT / "scripts"))
        import reproduce
        self.R = reproduce
        self.tmp = tempfile.TemporaryDirectory()
        self.dir = Path(self.tmp.name)

    def tearDown(self):
        self.tmp.cleanup()

    def test_only_a_whole_record_of_the_run_counts(self):
        p = self.dir / "k.json"
        full = json.dumps({"run_key": "fox-313__auto__newton__per-face__r0", "iterations": 3})
        p.write_text(full)
        self.assertTrue(self.R.usable_record(p, "fox-313__auto__newton__per-face__r0"))
        self.assertFalse(self.R.usable_record(p, "fox-313__laplace__newton__per-face__r0"))  # another run's
        p.write_text(full[: len(full) // 2])  # cut off mid-write
        self.assertFalse(self.R.usable_record(p, "fox-313__auto__newton__per-face__r0"))
        self.assertFalse(self.R.usable_record(self.dir / "missing.json", "x"))

    def test_mesh_keys_and_sizes(self):
        self.assertEqual(self.R.mesh_key("fox-313.off"), "fox-313")
        self.assertEqual(self.R.mesh_key({"file": "suzanne-4502.obj", "target_vertices": 429}), "suzanne-4502-lod429")
        self.assertEqual(self.R.mesh_key("gen:bumpy:3"), "gen-bumpy-3")
        off = self.dir / "t.off"
        off.write_text("OFF\n# a comment\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n")
        self.assertEqual(self.R.count_vertices(off), 4)
        obj = self.dir / "t.obj"
        obj.write_text("v 0 0 0\nv 1 0 0\nvt 0 0\nv 0 1 0\nf 1 2 3\n")
        self.assertEqual(self.R.count_vertices(obj), 3)


if __name__ == "__main__":
    unittest.main()
