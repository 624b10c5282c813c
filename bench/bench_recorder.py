"""Benchmark of recording: pitch-record's throughput and CPU, and pitch-tables on study bags.
Prints ONE Markdown section.

- recorder: pitch-record (raw subscriptions into zstd MCAP) against the test publisher
  (tests/recorder_pub.py) sending /sprung/pitch, /vehicle/state and /clock every step and a
  10-sample /vehicle/state_batch every 10 steps, at 1 kHz (3.1 k msg/s) and at 2 kHz and 3 kHz
  (to find where it stops keeping up), `--runs` runs each of `--duration-s`: messages/s, MB/s
  (serialized bytes received, and bytes on disk), CPU of the recorder process (% of one core),
  messages lost (published − recorded);
- pitch-tables: the time to compute the braking study's rows from its 15 bags, recorded through
  the real graph (pitch-study run --through-graph braking, lockstep), and per-bag time
  distribution; the time for one ride bag, with its cost per sample (the full 225-case ride
  study through the graph is not recorded here: see the note printed).

    python bench/bench_recorder.py [--duration-s 10] [--runs 3] [--quick]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
PUB = [sys.executable, str(ROOT / "tests" / "recorder_pub.py")]
TOPICS = ["/sprung/pitch", "/vehicle/state", "/vehicle/state_batch", "/clock"]
DOMAIN = 211  # outside the tests' 1..100 and run_cmd's 101..200


def _env() -> dict:
    return dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                PYTHONUNBUFFERED="1")


def _cpu_s(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as fh:
        fields = fh.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def record_once(rate_hz: float, duration_s: float) -> dict:
    from pitch_sim_pkg import bags

    d = Path(tempfile.mkdtemp(prefix="bench_rec_"))
    bag = d / "bench"
    env = _env()
    rec = subprocess.Popen(["pitch-record", "-o", str(bag), "--topics", *TOPICS], env=env,
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    steps = int(rate_hz * duration_s)
    pub = subprocess.Popen(PUB + ["--steps", str(steps), "--rate-hz", str(rate_hz)], env=env,
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    # CPU from the first published step to the end of the drain.
    assert pub.stdout is not None
    for line in pub.stdout:
        if line.startswith("matched"):
            break
    cpu0 = _cpu_s(rec.pid)
    out = pub.stdout.read()
    pub.wait(timeout=duration_s * 5 + 60)
    time.sleep(0.5)  # the drain after the last message
    cpu1 = _cpu_s(rec.pid)
    rec.send_signal(2)
    rec.communicate(timeout=60)
    published = {m.group(1): int(m.group(2)) for m in re.finditer(r"published (\S+) (\d+)", out)}
    info = bags.validate(bag)
    meta = bags.read_metadata_yaml(bag)
    total = sum(info.counts.values())
    raw_bytes = 0
    for _, _, _, data in bags.iter_raw(bag):
        raw_bytes += len(data)
    disk = bags.mcap_file_of(bag).stat().st_size
    # A publisher that could not finish (throttled past its timeout) reports fewer topics:
    # then the loss is unknown, not negative.
    lost = sum(published.values()) - total if len(published) == len(TOPICS) else None
    span = max(info.duration_s, 1e-3)  # first to last receive: the active window
    return {"rate_hz": rate_hz, "msgs": total, "msg_per_s": total / span,
            "mb_per_s": raw_bytes / span / 1e6, "disk_mb_per_s": disk / span / 1e6,
            "cpu_pct": (cpu1 - cpu0) / span * 100.0, "lost": lost,
            "published": sum(published.values()), "meta_count": meta["message_count"]}


def tables_timing(quick: bool) -> list[str]:
    from pitch_sim_pkg.cli import tables

    lines = []
    d = Path(tempfile.mkdtemp(prefix="bench_tables_"))
    sel = ["--config", "I", "--tuning", "S1", "S2"] if quick else []
    t0 = time.monotonic()
    done = subprocess.run([sys.executable, "-m", "pitch_sim_pkg.cli.run_cmd", "run",
                           "--through-graph", "braking", *sel, "--bag-dir", str(d / "braking"),
                           "--jobs", "2", "--format", "json"], env=dict(os.environ),
                          capture_output=True, text=True, timeout=3600)
    t_rec = time.monotonic() - t0
    if done.returncode != 0:
        return [f"- braking study through the graph FAILED: {done.stderr.strip()[-500:]}"]
    n_bags = len([p for p in (d / "braking").iterdir() if p.is_dir()])
    per_bag = []
    for bag in sorted(p for p in (d / "braking").iterdir() if p.is_dir()):
        t = time.perf_counter()
        tables.rows_from_bags([bag])
        per_bag.append(time.perf_counter() - t)
    t = time.perf_counter()
    p = subprocess.run(["pitch-tables", str(d / "braking"), "--format", "json"],
                       capture_output=True, text=True, timeout=600)
    t_cli = time.perf_counter() - t
    ok = p.returncode == 0 and len(json.loads(p.stdout)["braking"]) == n_bags
    size = sum(f.stat().st_size for f in (d / "braking").rglob("*.mcap")) / 1e6
    pb = np.array(per_bag)
    lines.append(f"- braking study ({n_bags} pairs): recorded through the graph (lockstep, 2 jobs) "
                 f"in {t_rec:.1f} s wall, {size:.1f} MB of bags; `pitch-tables DIR` "
                 f"{t_cli:.2f} s ({'ok' if ok else 'FAILED'}, process start included); per bag "
                 f"p50/p99/max {np.percentile(pb, 50):.3f} / {np.percentile(pb, 99):.3f} / "
                 f"{pb.max():.3f} s")
    # One ride bag (20 s at 1 kHz, the ride scenario's default) for the per-sample cost.
    env = _env()
    done = subprocess.run(["pitch-graph", "ride", "--mode", "lockstep", "--quiet", "--bag-dir",
                           str(d / "ride")], env=env, capture_output=True, text=True, timeout=600)
    if done.returncode != 0:
        lines.append(f"- ride bag: pitch-graph FAILED: {done.stderr.strip()[-300:]}")
        return lines
    (bag,) = [p for p in (d / "ride").iterdir() if p.is_dir()]
    times = []
    for _ in range(3):
        t = time.perf_counter()
        tables.rows_from_bags([bag])
        times.append(time.perf_counter() - t)
    from pitch_sim_pkg import bags

    n = bags.vehicle_states(bag).rows
    tr = float(np.median(times))
    lines.append(f"- one ride bag ({n} samples, {bags.mcap_file_of(bag).stat().st_size / 1e6:.1f} "
                 f"MB): rows in p50 {tr:.2f} s (max {max(times):.2f} s of 3), "
                 f"{tr / n * 1e6:.1f} µs per sample; the full ride study from its 225 bags is "
                 f"measured by bench/full_study_bags.py (docs/BENCHMARKS_STUDY_BAGS.md: about half "
                 f"an hour to record, not part of `make bench`)")
    return lines


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration-s", type=float, default=10.0)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="1 run of 3 s per rate, 2 braking bags")
    a = ap.parse_args()
    if a.quick:
        a.duration_s, a.runs = 3.0, 1
    print("## Recording (pitch-record) and tables from bags (pitch-tables)\n")
    print(f"pitch-record against tests/recorder_pub.py (4 topics: 3 messages every step + a "
          f"10-sample batch every 10 steps), {a.runs} run(s) of {a.duration_s:g} s per rate; "
          f"zstd chunks of 256 KiB, flushed every 0.5 s. CPU: % of one core, recorder process, its CPU time over the receive window (first to "
          f"last message); msg/s and MB/s over the same window.\n")
    print("| steps/s | msg/s p50 (max) | MB/s received p50 | MB/s on disk p50 | CPU % p50 / max "
          "| CPU µs per msg p50 | lost (all runs) |")
    print("|---|---|---|---|---|---|---|")
    for rate in (1000.0, 2000.0, 3000.0):
        runs = [record_once(rate, a.duration_s) for _ in range(a.runs)]
        m = np.array([r["msg_per_s"] for r in runs])
        cpu = np.array([r["cpu_pct"] for r in runs])
        known = [r for r in runs if r["lost"] is not None]
        lost = sum(r["lost"] for r in known)
        pub = sum(r["published"] for r in known)
        lost_text = f"{lost} of {pub}" if len(known) == len(runs) else (
            f"{lost} of {pub} in {len(known)} of {len(runs)} runs; the others' publisher "
            "did not report every topic")
        print(f"| {rate:.0f} | {np.median(m):.0f} ({m.max():.0f}) | "
              f"{np.median([r['mb_per_s'] for r in runs]):.2f} | "
              f"{np.median([r['disk_mb_per_s'] for r in runs]):.3f} | "
              f"{np.median(cpu):.0f} / {cpu.max():.0f} | "
              f"{np.median([r['cpu_pct'] * 1e4 / r['msg_per_s'] for r in runs]):.0f} | "
              f"{lost_text} |")
    print()
    for line in tables_timing(a.quick):
        print(line)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
