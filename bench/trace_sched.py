"""Who holds the CPUs while the realtime graph runs: a kernel scheduler trace, summarised.

Starts ``pitch-graph ride --mode realtime`` (recording on), and in the middle of the run records
the kernel's ``sched_switch`` events for ``--trace-s`` seconds through tracefs (root; mounted at
/sys/kernel/tracing if it is not). Prints one Markdown table: per thread name (numbers stripped,
so the DDS threads of all processes add up), how often it ran, how long each run lasted (p50 /
p90 / max) and its share of one CPU; the rows sorted by the longest run. A run of a thread
other than the vehicle's stepping thread that lasts longer than the step is what a late step
or a late /sprung/pitch delivery waits for (docs/NODES.md, "Where the remaining misses and
latency come from"). Not part of bench/run_all: it needs root and changes the tracing state
(restored at the end).

    sudo python bench/trace_sched.py [--trace-s 2] [--duration-s 20] [--graph-arg=--set ...]
"""

from __future__ import annotations

import argparse
import collections
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

from pitch_sim_pkg.domain_lock import claim_domain

TRACEFS = "/sys/kernel/tracing"
SWITCH = re.compile(r"\s(\d+\.\d+): sched_switch: prev_comm=(.*?) prev_pid=(\d+) .*?"
                    r"==> next_comm=(.*?) next_pid=(\d+) ")
CPU = re.compile(r"\[(\d+)\]")


def _write(name: str, value: str) -> None:
    with open(os.path.join(TRACEFS, name), "w", encoding="utf-8") as fh:
        fh.write(value)


def record(trace_s: float) -> list[str]:
    """sched_switch events for trace_s seconds (tracefs); the tracing state is reset after."""
    if not os.path.exists(os.path.join(TRACEFS, "trace")):
        subprocess.run(["mount", "-t", "tracefs", "nodev", TRACEFS], check=True)
    with open(os.path.join(TRACEFS, "buffer_size_kb"), encoding="utf-8") as fh:
        buffer_kb = fh.read().split()[0]  # e.g. "1408" or "7 (expanded: 1408)"
    _write("tracing_on", "0")
    _write("trace", "")
    _write("buffer_size_kb", "20000")
    _write("set_event", "sched:sched_switch")
    try:
        _write("tracing_on", "1")
        time.sleep(trace_s)
        _write("tracing_on", "0")
        with open(os.path.join(TRACEFS, "trace"), encoding="utf-8") as fh:
            return [line for line in fh if not line.startswith("#")]
    finally:
        _write("tracing_on", "0")
        _write("set_event", "")
        _write("trace", "")
        _write("buffer_size_kb", buffer_kb)


def summarise(lines: list[str]) -> tuple[float, dict[str, list[float]]]:
    """(traced seconds, run lengths in µs per thread name without its numbers)."""
    runs: dict[str, list[float]] = collections.defaultdict(list)
    on_cpu: dict[int, tuple[str, float]] = {}
    t_first = t_last = None
    for line in lines:
        m, c = SWITCH.search(line), CPU.search(line)
        if not m or not c:
            continue
        t, cpu = float(m.group(1)), int(c.group(1))
        t_first = t if t_first is None else t_first
        t_last = t
        if cpu in on_cpu:
            name, since = on_cpu[cpu]
            runs[name].append((t - since) * 1e6)
        on_cpu[cpu] = (re.sub(r"[\d.]+$|/\d+$", "", m.group(4)) or m.group(4), t)
    return ((t_last - t_first) if t_first is not None else 0.0), runs


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--trace-s", type=float, default=2.0)
    ap.add_argument("--duration-s", type=float, default=20.0, help="realtime run length (s)")
    ap.add_argument("--graph-arg", action="append", default=[], help="extra pitch-graph argument")
    ap.add_argument("--rows", type=int, default=15)
    a = ap.parse_args()
    if os.geteuid() != 0:
        print("trace_sched: needs root (tracefs)", file=sys.stderr)
        return 1
    domain, _lock = claim_domain()  # a ROS domain no other run uses
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    bags = tempfile.mkdtemp(prefix="trace_sched_")
    graph = subprocess.Popen(["pitch-graph", "ride", "--mode", "realtime", "--duration-s",
                              str(a.duration_s), "--quiet", "--bag-dir", bags,
                              *a.graph_arg], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(max(0.0, (a.duration_s - a.trace_s) / 2 + 3.0))  # mid-run, after start-up
        if graph.poll() is not None:
            print(f"trace_sched: pitch-graph ended early (exit {graph.returncode})", file=sys.stderr)
            return 1
        lines = record(a.trace_s)
    finally:
        graph.wait(timeout=a.duration_s + 60)
        shutil.rmtree(bags, ignore_errors=True)
    span, runs = summarise(lines)
    print(f"## Scheduler trace of the realtime graph ({span:.2f} s, {len(lines)} events)\n")
    print("| thread | runs/s | run p50 / p90 / max (µs) | % of a CPU |")
    print("|---|---|---|---|")
    order = sorted(runs.items(), key=lambda kv: -max(kv[1]))
    for name, r in order[:a.rows]:
        v = np.array(r)
        print(f"| {name} | {len(v) / span:.0f} | {np.percentile(v, 50):.0f} / {np.percentile(v, 90):.0f} / "
              f"{v.max():.0f} | {100.0 * v.sum() / 1e6 / span:.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
