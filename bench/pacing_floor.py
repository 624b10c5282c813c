"""The platform's floor for a 1 kHz loop: the vehicle node's pacer with nothing else to do.

The same Pacer and TimingStats as vehicle_node (nodes/pacing.py), no ROS, no publishing: what
this machine's scheduler (and, on a VM, its host) lets a Python thread do. bench_graph.py runs it
right before each realtime graph run, so a miss of the graph can be compared with the floor of
the same minute. Prints one JSON object (TimingStats.summary()).

    python bench/pacing_floor.py [--duration-s 20] [--mode fifo|isolated] [--impl python|c]

fifo: SCHED_FIFO 10, sleep until 200 us before each deadline, then spin (vehicle cpu = -1);
isolated: a CPU of its own, busy-waiting the whole period, nice -10 (vehicle cpu = -2).
--impl c: the same loop in C (bench/pacing_floor.c, built here with gcc on first use): what
the platform allows any program, so a Python miss can be told from the machine's.
"""

from __future__ import annotations

import argparse
import gc
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time

from pitch_sim_pkg.nodes.pacing import (CPU_AUTO, Pacer, TimingStats, isolate_calling_thread,
                                        resolve_cpu)


C_SOURCE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "pacing_floor.c")


def c_binary() -> str:
    """bench/pacing_floor.c built with gcc -O2, cached by the source's hash."""
    with open(C_SOURCE, "rb") as fh:
        digest = hashlib.sha256(fh.read()).hexdigest()[:12]
    exe = os.path.join(tempfile.gettempdir(), f"pitch_sim_pacing_floor_{digest}")
    if not os.path.exists(exe):
        tmp = f"{exe}.{os.getpid()}"
        subprocess.run(["gcc", "-O2", "-Wall", "-o", tmp, C_SOURCE], check=True)
        os.replace(tmp, exe)  # atomic: a concurrent build never runs a half-written binary
    return exe


def run_c(duration_s: float, spin_ns: int, fifo: int, cpu: int | None, nice: int) -> dict:
    p = subprocess.run([c_binary(), str(duration_s), str(spin_ns // 1000), str(fifo),
                        str(-1 if cpu is None else cpu), str(nice)],
                       capture_output=True, text=True, check=True)
    if p.stderr:
        print(p.stderr.strip(), file=sys.stderr)
    return json.loads(p.stdout)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration-s", type=float, default=20.0)
    ap.add_argument("--mode", choices=("fifo", "isolated"), default="fifo")
    ap.add_argument("--impl", choices=("python", "c"), default="python")
    a = ap.parse_args()
    cpu = resolve_cpu(CPU_AUTO) if a.mode == "isolated" else None
    # The vehicle's two set-ups (vehicle_node: fifo_priority 10, cpu -1 / -2).
    spin_ns, fifo, nice = (1_000_000, 0, -10) if cpu is not None else (200_000, 10, 0)
    if a.impl == "c":
        try:
            res = run_c(a.duration_s, spin_ns, fifo, cpu, nice)
        except (OSError, subprocess.CalledProcessError) as exc:
            print(f"pacing_floor: the C floor could not be built or run: {exc}", file=sys.stderr)
            return 1
        print(json.dumps(dict(res, mode=a.mode, cpu=cpu)))
        return 0
    try:
        if cpu is not None:
            isolate_calling_thread(cpu)
        if nice:
            os.setpriority(os.PRIO_PROCESS, 0, nice)
        if fifo:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(fifo))
    except OSError as exc:
        print(f"pacing_floor: could not set the scheduling: {exc}", file=sys.stderr)
    gc.collect()
    gc.freeze()
    gc.disable()
    pacer, timing, mono = Pacer(1_000_000, spin_ns), TimingStats(), time.monotonic_ns
    n = int(a.duration_s * 1000)
    pacer.restart(0)
    for k in range(1, n + 1):
        deadline = pacer.wait_until(k)
        woke = mono()
        timing.record(deadline, mono(), woke, pacer.slept_ns)
    print(json.dumps(dict(timing.summary(), impl="python", mode=a.mode, cpu=cpu)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
