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

With ``--per-miss`` it traces on the monotonic clock (``sched_switch`` and ``sched_waking``) and
takes the vehicle's misses from its timing summary (``misses_ns``: deadline, woken up, published
on time.monotonic_ns), and says miss by miss what the stepping thread was doing between the
deadline and the publication: off its CPU waiting (the GIL or a lock: who woke it), preempted
(by whom), or on its CPU all along with nothing else there (the vCPU itself, or slow code); and
which other threads ran on the stepping thread's CPU meanwhile. With ``--holds`` it explains
the publications held longer than 0.5 ms from the wake-up instead (``holds_ns``): far
more frequent than misses, so a short trace has enough of them.

    sudo python bench/trace_sched.py [--trace-s 2] [--duration-s 20] [--graph-arg=--set ...]
    sudo python bench/trace_sched.py --per-miss --trace-s 10 --duration-s 20 --graph-arg=--set \
        --graph-arg=vehicle_node.cpu=-2
    sudo python bench/trace_sched.py --per-miss --beside --trace-s 18 --duration-s 24

With ``--beside`` the C pacer runs beside the graph all along (bench_graph.CBeside) and its misses
in the trace are explained the same way; each miss says whether the other loop missed in the
same burst (bench_realtime_floor.BURST_NS).
"""

from __future__ import annotations

import argparse
import bisect
import collections
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

from bench_graph import CBeside, _pids_named  # same directory: bench/
from bench_realtime_floor import BURST_NS, within
from pitch_sim_pkg.domain_lock import claim_domain

TRACEFS = "/sys/kernel/tracing"
CPU = re.compile(r"\[(\d+)\]")
SWITCH_STATE = re.compile(r"\s(\d+\.\d+): sched_switch: prev_comm=(.*?) prev_pid=(\d+) prev_prio=\d+ "
                          r"prev_state=(\S+) ==> next_comm=(.*?) next_pid=(\d+) ")
# sched_waking is emitted by the waker (sched_wakeup, on the woken thread's CPU, names whoever
# runs there)
WAKEUP = re.compile(r"^\s*(.*?)-(\d+)\s+\[\d+\].*?\s(\d+\.\d+): sched_waking: comm=(.*?) pid=(\d+) ")


def _write(name: str, value: str) -> None:
    with open(os.path.join(TRACEFS, name), "w", encoding="utf-8") as fh:
        fh.write(value)


class Trace:
    """The kernel's sched_switch (and sched_waking) events through tracefs, on the monotonic
    clock. Set up on entry (the buffer allocated then, before the run to trace: a resize
    stalls the CPUs), switched on and off with :meth:`span`, read after the run
    (:meth:`lines`: formatting the text costs CPU); the tracing state restored on exit."""

    def __init__(self, wakeups: bool = False, trace_s: float = 18.0) -> None:
        self.wakeups = wakeups
        # ~20k events a second with the wake-ups (both CPUs), ~60 MB a CPU held 18 s here
        self.size_kb = max(20000, int(3500 * trace_s)) if wakeups else 20000

    def __enter__(self) -> "Trace":
        if not os.path.exists(os.path.join(TRACEFS, "trace")):
            subprocess.run(["mount", "-t", "tracefs", "nodev", TRACEFS], check=True)
        with open(os.path.join(TRACEFS, "buffer_size_kb"), encoding="utf-8") as fh:
            self.buffer_kb = fh.read().split()[0]  # e.g. "1408" or "7 (expanded: 1408)"
        with open(os.path.join(TRACEFS, "trace_clock"), encoding="utf-8") as fh:
            self.clock = re.search(r"\[(\w+)\]", fh.read()).group(1)  # "[local] global ... mono"
        _write("tracing_on", "0")
        _write("trace", "")
        _write("buffer_size_kb", str(self.size_kb))
        _write("trace_clock", "mono")  # time.monotonic_ns's clock: the misses' instants line up
        _write("set_event", "sched:sched_switch")
        if self.wakeups:  # (a write to set_event replaces the list: this one is enabled alone)
            _write("events/sched/sched_waking/enable", "1")
        return self

    def span(self, trace_s: float) -> None:
        """Record for trace_s seconds."""
        _write("tracing_on", "1")
        time.sleep(trace_s)
        _write("tracing_on", "0")

    def lines(self) -> list[str]:
        with open(os.path.join(TRACEFS, "trace"), encoding="utf-8") as fh:
            return [line for line in fh if not line.startswith("#")]

    def __exit__(self, *exc: object) -> None:
        _write("tracing_on", "0")
        _write("set_event", "")
        _write("trace", "")
        _write("buffer_size_kb", self.buffer_kb)
        _write("trace_clock", self.clock)


def summarise(lines: list[str]) -> tuple[float, dict[str, list[float]]]:
    """(traced seconds, run lengths in µs per thread name without its numbers)."""
    runs: dict[str, list[float]] = collections.defaultdict(list)
    on_cpu: dict[int, tuple[str, float]] = {}
    t_first = t_last = None
    for line in lines:
        m, c = SWITCH_STATE.search(line), CPU.search(line)
        if not m or not c:
            continue
        t, cpu = float(m.group(1)), int(c.group(1))
        t_first = t if t_first is None else t_first
        t_last = t
        if cpu in on_cpu:
            name, since = on_cpu[cpu]
            runs[name].append((t - since) * 1e6)
        on_cpu[cpu] = (re.sub(r"[\d.]+$|/\d+$", "", m.group(5)) or m.group(5), t)
    return ((t_last - t_first) if t_first is not None else 0.0), runs


def events(lines: list[str]) -> list[tuple]:
    """The trace as ("switch", t_ns, cpu, prev_pid, prev_state, next_comm, next_pid) and
    ("wakeup", t_ns, cpu, waker_comm, woken_pid, waker_pid), in order."""
    out = []
    for line in lines:
        c = CPU.search(line)
        if not c:
            continue
        m = SWITCH_STATE.search(line)
        if m:
            out.append(("switch", int(round(float(m.group(1)) * 1e9)), int(c.group(1)), int(m.group(3)),
                        m.group(4), m.group(5), int(m.group(6))))
            continue
        w = WAKEUP.search(line)
        if w:
            out.append(("wakeup", int(round(float(w.group(3)) * 1e9)), int(c.group(1)), w.group(1),
                        int(w.group(5)), int(w.group(2))))
    return out


def explain_miss(ev: list[tuple], times: list[int], tid: int, home: tuple[list[int], list[int]],
                 start_ns: int, end_ns: int, names: dict[int, str],
                 owners: dict[int, str] | None = None) -> dict:
    """What thread ``tid`` (the stepping thread) did in [start_ns, end_ns] (a miss: its deadline
    to its publication): its off-CPU spans (state, µs, who woke it) and the other threads that
    ran on its CPU meanwhile (name -> µs). ``times``: the events' instants; ``home``: where tid
    was switched (``cpu_changes``), for its CPU as the window opens; ``owners``: thread id ->
    its process's name, to say whose thread woke it. Each off-CPU span is (state, µs, waker's
    name, waker's thread id or None)."""
    owners = owners or {}
    i0 = bisect.bisect_left(times, start_ns - 50_000_000)  # 50 ms of history: who is on a CPU
    j = bisect.bisect_left(home[0], i0) - 1
    cpu = home[1][j] if j >= 0 else None
    since = None  # when tid left its CPU
    state = woken_by = ""
    waker: int | None = None
    off: list[tuple[str, float, str, int | None]] = []
    on_cpu: dict[int, tuple[int, str, int]] = {}  # cpu -> (pid, comm, since)
    others: dict[str, float] = collections.defaultdict(float)

    def count(c: int, t: int) -> None:
        if c in on_cpu and c == cpu:
            pid, comm, t_in = on_cpu[c]
            span = min(t, end_ns) - max(t_in, start_ns)
            if pid not in (tid, 0) and span > 0:
                others[names.get(pid, comm)] += span / 1e3

    for e in ev[i0:]:
        t = e[1]
        if t > end_ns:
            break
        if e[0] == "wakeup":
            if e[4] == tid:
                woken_by = f"{e[3]} ({owners[e[5]]})" if e[5] in owners else e[3]
                waker = e[5]
            continue
        _, t, c, prev, pstate, ncomm, nxt = e
        count(c, t)
        on_cpu[c] = (nxt, ncomm, t)
        if prev == tid:
            cpu, since, state, woken_by, waker = c, t, pstate, "", None
        if nxt == tid:
            cpu = c
            if since is not None and t > start_ns:
                off.append((state, (t - max(since, start_ns)) / 1e3, woken_by, waker))
            since = None
    if cpu is not None:
        count(cpu, end_ns)
    return {"off": off, "others": dict(others)}


def cpu_changes(ev: list[tuple], tid: int) -> tuple[list[int], list[int]]:
    """(event indices, CPUs): where thread ``tid`` was switched in or out, and on which CPU."""
    at, cpus = [], []
    for i, e in enumerate(ev):
        if e[0] == "switch" and tid in (e[3], e[6]):
            at.append(i)
            cpus.append(e[2])
    return at, cpus


def miss_kind(x: dict) -> str:
    """One phrase per miss: what the stepping thread lost most of its time to."""
    if x["off"]:
        state, _, waker, _ = max(x["off"], key=lambda o: o[1])
        if state.startswith("R"):
            return "preempted by " + (max(x["others"], key=x["others"].get) if x["others"] else "?")
        return f"waited ({state}), woken by {waker or '?'}"
    if x["others"]:
        return "others on its CPU: " + max(x["others"], key=x["others"].get)
    return "on its CPU all along, nothing else there (the vCPU, or slow code)"


def per_miss(a: argparse.Namespace, env: dict) -> int:
    """--per-miss: trace a realtime run, then explain each of its misses in the trace."""
    d = tempfile.mkdtemp(prefix="trace_sched_")
    summary = os.path.join(d, "summary.json")
    with Trace(wakeups=True, trace_s=a.trace_s) as trace:
        # Started after the trace buffer's allocation, which stalls the CPUs (a C loop started
        # before a 420 MB-a-CPU buffer missed 600 steps here); stopped after the graph.
        c_loop = CBeside(a.duration_s + 600.0) if a.beside else None
        graph = subprocess.Popen(["pitch-graph", "ride", "--mode", "realtime", "--duration-s",
                                  str(a.duration_s), "--quiet", "--bag-dir", os.path.join(d, "bags"),
                                  "--run-dir", d, "--summary-json", summary, *a.graph_arg],
                                 env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            if a.start_s is None:
                time.sleep(max(0.0, (a.duration_s - a.trace_s) / 2 + 3.0))  # mid-run, after start-up
            else:  # that long after the vehicle's process exists
                up_by = time.monotonic() + 60.0
                while _vehicle_pid() is None and graph.poll() is None and time.monotonic() < up_by:
                    time.sleep(0.05)
                time.sleep(a.start_s)
            if graph.poll() is not None:
                print(f"trace_sched: pitch-graph ended early (exit {graph.returncode})", file=sys.stderr)
                return 1
            vehicle = _vehicle_pid()
            names = {t: f"vehicle_node:{'stepping' if t == vehicle else 'other'}"
                     for t in _tasks(vehicle)} if vehicle else {}
            trace.span(a.trace_s)
            owners = _thread_owners()
        finally:
            graph.wait(timeout=a.duration_s + 60)
            c_summary = c_loop.stop() if c_loop is not None else None
        lines = trace.lines()
    with open(summary, encoding="utf-8") as fh:
        vt = json.load(fh)["vehicle_timing"]
    ev = events(lines)
    if not ev or vehicle is None:
        print("trace_sched: no trace, or no vehicle_node process", file=sys.stderr)
        return 1
    t0, t1 = ev[0][1], ev[-1][1]
    which = "holds_ns" if a.holds else "misses_ns"  # --holds: the publications held > 0.5 ms
    misses = [m for m in vt[which] if t0 <= m[0] and m[2] <= t1]
    kinds: collections.Counter = collections.Counter()
    times = [e[1] for e in ev]
    c_misses = [m for m in (c_summary or {}).get("misses_ns", []) if t0 <= m[0] and m[2] <= t1]
    c_times = sorted(m[0] for m in (c_summary or {}).get("misses_ns", []))
    v_times = sorted(m[0] for m in vt["misses_ns"])

    homes: dict[int, tuple[list[int], list[int]]] = {}

    def home_of(tid: int) -> tuple[list[int], list[int]]:
        if tid not in homes:
            homes[tid] = cpu_changes(ev, tid)
        return homes[tid]

    def waker_meanwhile(x: dict, start_ns: int, end_ns: int) -> str:
        """What the thread that ended the longest wait did in the same window (its own
        spans off its CPU, and the verdict): a lock holder that lost its CPU shows here."""
        waits = [o for o in x["off"] if o[3] is not None and not o[0].startswith("R")]
        if not waits:
            return "–"
        tid = max(waits, key=lambda o: o[1])[3]
        y = explain_miss(ev, times, tid, home_of(tid), start_ns, end_ns, names, owners)
        off = ", ".join(f"{st} {us:.0f}" for st, us, *_ in y["off"]) or "on its CPU"
        return f"{off}: {miss_kind(y)}"

    def explain_rows(tid, which, others_times, counter, step0_ns=None):
        out, home = [], home_of(tid)
        for deadline, woke, published in which:
            x = explain_miss(ev, times, tid, home, deadline, published, names, owners)
            kind = miss_kind(x)
            counter[kind] += 1
            others = ", ".join(f"{n} {us:.0f}" for n, us in sorted(x["others"].items(), key=lambda kv: -kv[1])[:3])
            off = ", ".join(f"{st} {us:.0f}" for st, us, *_ in x["off"]) or "none"
            burst = ((" | yes" if within(deadline, others_times, BURST_NS) else " | no")
                     if c_summary is not None else "")
            step = f"{(deadline - step0_ns) // 1_000_000 % 100}" if step0_ns is not None else "–"
            out.append(f"| {(deadline - t0) / 1e6:.1f} | {step} | {(published - deadline) / 1e3:.0f} | "
                       + (f"{(woke - deadline) / 1e3:.0f}" if woke >= 0 else "–")
                       + f" | {off} | {others or 'none'} | {kind}{burst} | "
                       + f"{waker_meanwhile(x, deadline, published)} |")
        return out

    def header() -> None:
        print(f"| ms | step % 100 | late (µs) | woke (µs) | off its CPU (state µs) | others on its "
              f"CPU (µs) | verdict{burst_col[0]} | the waker meanwhile |")
        print("|---|---|---|---|---|---|---|" + burst_col[1] + "---|")

    rows = explain_rows(vehicle, misses, c_times, kinds, vt["t0_monotonic_ns"])
    args = " ".join(a.graph_arg) or "(defaults)"
    print(f"## Scheduler trace, miss by miss{': ' + a.label if a.label else ''} (pitch-graph ride {args})\n")
    print(f"{(t1 - t0) / 1e9:.2f} s traced ({len(ev)} events) of a {a.duration_s:g} s run; "
          + (f"{len(misses)} of the run's {len(vt['holds_ns'])} held publications (woken up -> "
             f"published > 0.5 ms; {vt['missed']} misses) fall in it (of {vt['published']} steps). "
             if a.holds else
             f"{len(misses)} of the run's {vt['missed']} misses fall in it (of {vt['published']} steps). ")
          + "Per miss: when (ms into the trace), its step modulo 100 (the metrics node's cycle), how "
          "late it was published and woke up (µs after the deadline), the stepping thread's spans "
          "off its CPU between the deadline and the publication (state: S sleeping on a lock or the "
          "GIL, R preempted; µs), the other threads on its CPU meanwhile (µs), the verdict, and "
          "what the thread that ended its longest wait did meanwhile (its own spans and verdict).\n")
    burst_col = (f" | the other loop missed within {BURST_NS / 1e6:g} ms", "---|") if c_summary is not None else ("", "")
    header()
    for r in rows[:a.rows]:
        print(r)
    print("\nVerdicts: " + "; ".join(f"{n} × {k}" for k, n in kinds.most_common()) if kinds else "\nNo miss in the trace.")
    if c_summary is not None:
        c_kinds: collections.Counter = collections.Counter()
        c_rows = explain_rows(c_loop.pid, c_misses, v_times, c_kinds)
        print(f"\nThe C pacer beside the graph all along (SCHED_FIFO 10, sleep + 200 us spin, "
              f"bench_graph.CBeside): {len(c_misses)} of its {c_summary['missed']} misses fall in the "
              f"trace (of {c_summary['published']} steps); its thread's spans, the same way (woke: "
              "its sleep's end, – when it had no sleep).\n")
        header()
        for r in c_rows[:a.rows]:
            print(r)
        print("\nVerdicts: " + "; ".join(f"{n} × {k}" for k, n in c_kinds.most_common()) if c_kinds
              else "\nNo miss of the C pacer in the trace.")
    if vt["misses_ns"]:
        t_start = vt["t0_monotonic_ns"]  # step 0's deadline
        per_s = collections.Counter(int((m[0] - t_start) // 1_000_000_000) for m in vt["misses_ns"])
        print(f"\nThe run's misses per second of the run (the trace: seconds "
              f"{(t0 - t_start) / 1e9:.1f}-{(t1 - t_start) / 1e9:.1f}): "
              + ", ".join(f"{per_s[k]}" for k in range(max(per_s) + 1)))
    return 0


def _vehicle_pid() -> int | None:
    pids = _pids_named("vehicle_node")
    return pids[0] if pids else None


def _thread_owners() -> dict[int, str]:
    """Every thread id now -> its process's name (the waker of a miss: whose thread)."""
    out = {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                comm = open(f"/proc/{d}/comm", encoding="utf-8").read().strip()
            except OSError:
                continue  # a process that ended meanwhile
            out.update((t, comm) for t in _tasks(int(d)))
    return out


def _tasks(pid: int) -> list[int]:
    try:
        return [int(t) for t in os.listdir(f"/proc/{pid}/task")]
    except OSError:
        return []


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--trace-s", type=float, default=2.0)
    ap.add_argument("--duration-s", type=float, default=20.0, help="realtime run length (s)")
    ap.add_argument("--graph-arg", action="append", default=[], help="extra pitch-graph argument")
    ap.add_argument("--rows", type=int, default=15)
    ap.add_argument("--start-s", type=float, default=None,
                    help="--per-miss: start tracing this long after the vehicle's process starts "
                    "(default: mid-run)")
    ap.add_argument("--label", default="", help="--per-miss: words for the heading (e.g. before)")
    ap.add_argument("--beside", action="store_true",
                    help="--per-miss: the C pacer beside the graph all along, its misses explained too")
    ap.add_argument("--holds", action="store_true",
                    help="--per-miss: explain the vehicle's held publications (woken up -> published "
                    "> 0.5 ms, the timing summary's holds_ns) instead of its misses")
    ap.add_argument("--per-miss", action="store_true",
                    help="explain each of the vehicle's misses in the trace (see the docstring)")
    a = ap.parse_args()
    if os.geteuid() != 0:
        print("trace_sched: needs root (tracefs)", file=sys.stderr)
        return 1
    domain, _lock = claim_domain()  # a ROS domain no other run uses
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    if a.per_miss:
        return per_miss(a, env)
    bags = tempfile.mkdtemp(prefix="trace_sched_")
    graph = subprocess.Popen(["pitch-graph", "ride", "--mode", "realtime", "--duration-s",
                              str(a.duration_s), "--quiet", "--bag-dir", bags,
                              *a.graph_arg], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(max(0.0, (a.duration_s - a.trace_s) / 2 + 3.0))  # mid-run, after start-up
        if graph.poll() is not None:
            print(f"trace_sched: pitch-graph ended early (exit {graph.returncode})", file=sys.stderr)
            return 1
        with Trace() as trace:
            trace.span(a.trace_s)
            lines = trace.lines()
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
