"""Benchmark of pitch-tables on ride bags: µs per sample before (rosbags deserialization, the
path bags.vehicle_states had) and after (cdr_arrays: numpy straight from the CDR bytes), side by
side in one run on the same bags. Prints ONE Markdown section.

The bags are made here by the real graph, as the ride study makes them (`pitch-graph ride
--mode lockstep --study-road`, 5 s warm-up, --record-s measured seconds, a different road seed
each), or taken from --bag-dir. Measured, per path: the CPU time of `bags.vehicle_states` (the
decoding) and of `cli.tables.rows_from_bags` (what pitch-tables does per bag: validate, decode,
the ride metrics), each the best of --repeats; then `pitch-tables DIR` as a command (wall, process
start included). The 225-bag study (225 x 125 s) is extrapolated from these, not measured.

    python bench/bench_tables.py [--bags 3] [--record-s 20] [--repeats 3] [--bag-dir DIR]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pitch_sim_pkg import bags
from pitch_sim_pkg.bags import cdr_arrays
from pitch_sim_pkg.cli import tables

DOMAIN = 212  # outside the tests' 1..100, run_cmd's 101..200 and bench_recorder's 211
STUDY_BAGS, STUDY_SAMPLES = 225, 225 * 125_000  # Tables 4-6: 225 cases x (5 + 120) s at 1 kHz


def make_bags(directory: Path, n: int, record_s: float) -> list[Path]:
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    for i in range(n):
        done = subprocess.run(["pitch-graph", "ride", "--mode", "lockstep", "--study-road",
                               "--record-s", str(record_s), "--seed", str(2008 + i),
                               "--bag-dir", str(directory), "--quiet"],
                              env=env, capture_output=True, text=True, timeout=600)
        if done.returncode != 0:
            raise SystemExit(f"pitch-graph failed: {done.stderr[-2000:]}")
    return bags.find_bags([directory])


def best_cpu_s(fn, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.process_time()
        fn()
        best = min(best, time.process_time() - t0)
    return best


def measure(paths: list[Path], repeats: int) -> dict[str, dict[str, float]]:
    fast = cdr_arrays.read_columns
    out: dict[str, dict[str, float]] = {}
    try:
        for label, reader in (("before (rosbags)", lambda *a: None), ("after (cdr_arrays)", fast)):
            cdr_arrays.read_columns = reader  # None: bags.vehicle_states falls back to rosbags
            out[label] = {
                "decode": best_cpu_s(lambda: [bags.vehicle_states(p) for p in paths], repeats),
                "tables": best_cpu_s(lambda: tables.rows_from_bags(paths), repeats),
            }
    finally:
        cdr_arrays.read_columns = fast
    return out


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--bags", type=int, default=3)
    ap.add_argument("--record-s", type=float, default=20.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--bag-dir", help="use the bags in this directory instead of recording")
    args = ap.parse_args()
    if args.bag_dir:
        paths = bags.find_bags([args.bag_dir])
        directory = Path(args.bag_dir)
    else:
        directory = Path(tempfile.mkdtemp(prefix="bench_tables_"))
        paths = make_bags(directory, args.bags, args.record_s)
    samples = sum(bags.vehicle_states(p).rows for p in paths)
    tables.rows_from_bags(paths)  # warm: imports, page cache
    m = measure(paths, args.repeats)
    t0 = time.monotonic()
    cmd = subprocess.run(["pitch-tables", str(directory), "--format", "json"],
                         capture_output=True, text=True, timeout=3600)
    cmd_wall = time.monotonic() - t0
    if cmd.returncode != 0:
        raise SystemExit(f"pitch-tables failed: {cmd.stderr[-2000:]}")
    before, after = m["before (rosbags)"], m["after (cdr_arrays)"]
    us = {k: {w: v[w] / samples * 1e6 for w in v} for k, v in m.items()}
    print("## pitch-tables from bags: before and after (bench/bench_tables.py)")
    print()
    print(f"{len(paths)} ride bags recorded by the graph (lockstep, `--study-road`, "
          f"{samples / len(paths) / 1000:.0f} s of samples each), {samples} samples of "
          f"/vehicle/state_batch; CPU time (best of {args.repeats}) per sample:")
    print()
    print("| path | decode (`bags.vehicle_states`) µs/sample | pitch-tables rows (`rows_from_bags`) µs/sample |")
    print("|---|---|---|")
    for k in m:
        print(f"| {k} | {us[k]['decode']:.2f} | {us[k]['tables']:.2f} |")
    print(f"| speed-up | {before['decode'] / after['decode']:.1f}× | "
          f"{before['tables'] / after['tables']:.1f}× |")
    print()
    per_bag_fixed = max(0.0, (cmd_wall - after["tables"]) / len(paths))
    est = STUDY_SAMPLES * us["after (cdr_arrays)"]["tables"] * 1e-6
    print(f"`pitch-tables {directory.name}` as a command: {cmd_wall:.2f} s wall for {len(paths)} "
          f"bags (process start and imports included).")
    print()
    print(f"Extrapolated, not measured: the 225-bag ride study ({STUDY_SAMPLES / 1e6:.1f} M "
          f"samples) at the 'after' cost: {est:.0f} s of CPU for the rows, plus the command's "
          f"start ({per_bag_fixed * len(paths):.1f} s here, once) and reading the study's 4.1 GB "
          f"of bags (docs/BENCHMARKS_STUDY_BAGS.md) from disk when not in the page cache; before: "
          f"{STUDY_SAMPLES * us['before (rosbags)']['tables'] * 1e-6:.0f} s.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
