"""The whole ride study (Tables 4-6: 225 cases x 125 s) through the node graph into bags, then
the tables from those bags, timed, and checked against the library.

Not part of `make bench` (bench/run_all): recording takes about half an hour on 2 cores.

    python bench/full_study_bags.py [--bag-dir DIR] [--jobs 2] [--reuse] [--tables-runs 2]

1. `pitch-study run --through-graph ride --jobs N --bag-dir DIR` (lockstep, the study's roads and
   5 s warm-up, 120 s recorded per case), timed; with --reuse an existing DIR of 225 bags is kept;
2. `pitch-tables DIR --format json`, timed (--tables-runs runs, process start included);
3. `pitch-study ride --method time --format json` (the library, same cases) compared row by row.
Writes docs/BENCHMARKS_STUDY_BAGS.md and prints it.
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import subprocess
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(ROOT, "docs", "BENCHMARKS_STUDY_BAGS.md")
KEY = ("config", "tuning", "road", "speed_kmh")


def timed(cmd: list[str]) -> tuple[float, str]:
    t0 = time.monotonic()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.monotonic() - t0
    if p.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} exited {p.returncode}: {p.stderr.strip()[-2000:]}")
    return wall, p.stdout


def du_mb(path: str) -> float:
    return sum(os.path.getsize(f) for f in glob.glob(os.path.join(path, "**", "*"), recursive=True)
               if os.path.isfile(f)) / 1e6


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--bag-dir", default="/tmp/pitch_sim_full_study_bags")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--reuse", action="store_true", help="keep an existing bag directory")
    ap.add_argument("--tables-runs", type=int, default=2)
    a = ap.parse_args()
    bags = sorted(glob.glob(os.path.join(a.bag_dir, "*", "metadata.yaml")))
    record_wall = record_span = None
    if not (a.reuse and len(bags) == 225):
        if os.path.isdir(a.bag_dir) and os.listdir(a.bag_dir):
            raise SystemExit(f"{a.bag_dir} is not empty: remove it or pass --reuse")
        record_wall, _ = timed(["pitch-study", "run", "--through-graph", "ride", "--jobs", str(a.jobs),
                                "--bag-dir", a.bag_dir, "--format", "json"])
        bags = sorted(glob.glob(os.path.join(a.bag_dir, "*", "metadata.yaml")))
    if record_wall is None and bags:
        # Reused: the recording's span from the bags themselves (start stamps in the names, UTC;
        # the last metadata.yaml written)
        import calendar
        import re

        starts = [calendar.timegm(time.strptime(m.group(1), "%Y%m%dT%H%M%SZ"))
                  for m in (re.search(r"_(\d{8}T\d{6}Z)$", os.path.basename(os.path.dirname(b))) for b in bags) if m]
        if starts:
            record_span = max(os.path.getmtime(b) for b in bags) - min(starts)
    walls, rows = [], None
    for _ in range(a.tables_runs):
        w, out = timed(["pitch-tables", a.bag_dir, "--format", "json"])
        walls.append(w)
        rows = json.loads(out)["ride"]
    lib_wall, out = timed(["pitch-study", "ride", "--method", "time", "--format", "json"])
    lib = {tuple(r[k] for k in KEY): r for r in json.loads(out)}
    worst, worst_at, n_cmp = 0.0, None, 0
    for r in rows:
        ref = lib[tuple(r[k] for k in KEY)]
        for f, v in r.items():
            if f in KEY or not isinstance(v, float):
                continue
            rel = abs(v - ref[f]) / max(abs(ref[f]), 1e-300)
            n_cmp += 1
            if rel > worst:
                worst, worst_at = rel, (tuple(r[k] for k in KEY), f)
    lines = ["## The full ride study from bags (bench/full_study_bags.py)", "",
             f"- date: {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; machine: {os.cpu_count()} cores; "
             f"git {subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], capture_output=True, text=True, cwd=ROOT).stdout.strip()}",
             f"- bags: {len(bags)} in {a.bag_dir}, {du_mb(a.bag_dir):.0f} MB (zstd), one per case, 125 s at 1 kHz each",
             ("- recording: `pitch-study run --through-graph ride --jobs "
              f"{a.jobs}` (lockstep graph, one pitch-graph per case) {record_wall / 60:.1f} min wall"
              if record_wall is not None else
              f"- recording: an earlier `pitch-study run --through-graph ride --jobs {a.jobs}` into this directory; "
              f"span from the first bag's start stamp to the last metadata.yaml: "
              f"{record_span / 60:.1f} min wall (other jobs ran on the machine meanwhile)" if record_span else
              "- recording: reused an existing bag directory (not timed)"),
             f"- `pitch-tables DIR` (reads all {len(bags)} bags, 225 rows, process start included): "
             f"{', '.join(f'{w:.1f}' for w in walls)} s over {len(walls)} run(s); p50 {float(np.median(walls)):.1f} s, "
             f"max {max(walls):.1f} s; {float(np.median(walls)) / max(len(bags), 1) * 1000:.0f} ms per bag",
             f"- rows from bags vs `pitch-study ride --method time` (the library, {lib_wall:.1f} s): {len(rows)} rows, "
             f"{n_cmp} values, largest relative difference {worst:.2e}"
             + (f" ({worst_at[1]} of {worst_at[0]})" if worst_at else ""), ""]
    text = "\n".join(lines)
    with open(OUT, "w", encoding="utf-8") as fh:
        fh.write("# Benchmark: the full study from bags\n\nWritten by `bench/full_study_bags.py`; do not edit by hand.\n\n" + text)
    print(text)
    return 0 if len(rows) == 225 and worst < 1e-9 else 1


if __name__ == "__main__":
    sys.exit(main())
