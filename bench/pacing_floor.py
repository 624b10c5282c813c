"""The platform's floor for a 1 kHz loop: the vehicle node's pacer with nothing else to do.

The same Pacer and TimingStats as vehicle_node (nodes/pacing.py), no ROS, no publishing: what
this machine's scheduler (and, on a VM, its host) lets a Python thread do. bench_graph.py runs it
right before each realtime graph run, so a miss of the graph can be compared with the floor of
the same minute. Prints one JSON object (TimingStats.summary()).

    python bench/pacing_floor.py [--duration-s 20] [--mode fifo|isolated]

fifo: SCHED_FIFO 10, sleep until 200 us before each deadline, then spin (vehicle cpu = -1);
isolated: a CPU of its own, busy-waiting the whole period, nice -10 (vehicle cpu = -2).
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import sys
import time

from pitch_sim_pkg.nodes.pacing import (CPU_AUTO, Pacer, TimingStats, isolate_calling_thread,
                                        resolve_cpu)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration-s", type=float, default=20.0)
    ap.add_argument("--mode", choices=("fifo", "isolated"), default="fifo")
    a = ap.parse_args()
    spin_ns = 200_000
    try:
        cpu = resolve_cpu(CPU_AUTO) if a.mode == "isolated" else None
        if cpu is not None:
            isolate_calling_thread(cpu)
            spin_ns = 1_000_000
            os.setpriority(os.PRIO_PROCESS, 0, -10)
        else:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))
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
        timing.record(deadline, mono(), woke)
    print(json.dumps(dict(timing.summary(), mode=a.mode, cpu=cpu)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
