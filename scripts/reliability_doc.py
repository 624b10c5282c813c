"""docs/RELIABILITY.md, shared by its two writers: scripts/reliability_report.py (the fault
cases) and scripts/soak.py (the soak run). Each replaces its own block between its markers; the
introduction is kept as edited. Imported beside them (``python scripts/soak.py`` puts this
directory first on the module path).
"""

from __future__ import annotations

import math
import os
import platform
import re
from pathlib import Path

from pitch_sim_pkg.provenance import provenance

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "RELIABILITY.md"
FAULTS_BEGIN, FAULTS_END = "<!-- faults:begin -->", "<!-- faults:end -->"
SOAK_BEGIN, SOAK_END = "<!-- soak:begin -->", "<!-- soak:end -->"

INTRO = """# Reliability

What the system does when things go wrong, and the evidence: the fault suite
(`tests/test_faults.py`, part of `make test`) and the soak run (`scripts/soak.py`, not part of
`make test`). The two sections below are written by `scripts/reliability_report.py` and
`scripts/soak.py`; do not edit them by hand (edit this introduction freely).

## Policy

- **Reject and keep the old value.** A bad value (a parameter out of its range, a NaN, a
  message that contradicts the ones before it) is rejected as a whole, with ONE line naming the
  value and the allowed range; the node keeps its last good value (parameter, road, brake
  program, statistics) and goes on. Parameter checks are the core's (`ParameterError`), so the
  CLI, the YAML loader, `pitch-graph` and the live nodes reject the same values with the same
  sentence. Value checks of messages live in the graph contract (`contract/validate.py`), the
  nodes only report.
- **Hold and flag stale inputs.** A realtime vehicle never waits and never invents a zero: when
  its road runs out or its brake lease expires it holds the last value, sets the `stale_inputs`
  bit of every VehicleState, counts the steps (`stale_road_steps`, `stale_brake_steps`, also in
  RideMetrics and the launcher's summary) and warns once a second. A lockstep vehicle waits for
  the input instead (bounded warnings name what it waits for).
- **One-line errors.** Every command-line tool exits 2 with exactly one line on stderr, no
  traceback, for a bad argument, a bad parameter set or an unusable bag (missing, not MCAP,
  truncated, foreign); `pitch-graph` validates everything before it starts any process.
- **No bag lost.** The recorder flushes its chunk every 0.5 s; a killed recorder leaves a bag
  that `pitch-record --repair` makes readable again, losing at most the last flush interval.

## What the fault suite does

One shared realtime graph (road, brake, metrics and vehicle nodes and the recorder as separate
processes, started without the launcher so that one node can die without stopping the others), a
monitor in the test process subscribed to /sprung/pitch, /vehicle/state and /metrics/ride that
checks every received value is finite, then:

1. malformed messages on every input topic of every node (RoadProfile, BrakeCommand,
   ConsumerProgress, VehicleState for the road and brake nodes, VehicleStateBatch for the metrics
   node, the brake demand topic), each followed by: the expected line in the node's log, the
   specific recovery check (road still fresh, brake input fresh again, metrics finite and
   advancing), the vehicle still publishing, every process alive, nothing non-finite published;
2. kill -9 and restart of every node in turn (road, brake, metrics, recorder, vehicle);
3. a bad runtime parameter on the live vehicle; a clean stop (exit 0, no traceback) and every
   bag of the run (the killed recorder's one repaired) opened with rosbags AnyReader;
4. a lockstep graph (`pitch-graph braking --mode lockstep`, recording) held at a known step by a
   consumer in the test process: ConsumerProgress garbage from declared consumers (2**64-1, 2**63,
   a jump back) plus a recorder stopped for 1 s (the vehicle stays held, rejects and counts the
   garbage, the bag has every step), and /clock and /sprung/pitch garbage (NaN, inf, out of
   order) into the use_sim_time nodes and metrics with pitch_source = topic (every measure equal
   to a clean run's);

plus the command-line faults: bad arguments of every tool, bad parameter sets given to
`pitch-graph` (nothing may start: no banner, no bag, no run directory), truncated and foreign bags
given to `pitch-tables`, `pitch-replay` and `pitch-record --repair`.
"""


def ensure_doc() -> str:
    """The current doc text, created with the introduction and both markers when missing."""
    if DOC.exists():
        text = DOC.read_text()
    else:
        text = INTRO
    if FAULTS_BEGIN not in text:
        text = text.rstrip("\n") + f"\n\n{FAULTS_BEGIN}\n## Fault cases\n\n(not run yet)\n{FAULTS_END}\n"
    if SOAK_BEGIN not in text:
        text = text.rstrip("\n") + f"\n\n{SOAK_BEGIN}\n## Soak run\n\n(not run yet)\n{SOAK_END}\n"
    return text


def machine() -> str:
    try:
        model = next(ln.split(":", 1)[1].strip() for ln in open("/proc/cpuinfo") if ln.startswith("model name"))
    except (OSError, StopIteration):
        model = platform.processor() or "?"
    mem = next((int(ln.split()[1]) / 1048576 for ln in open("/proc/meminfo") if ln.startswith("MemTotal")), math.nan)
    return f"{os.cpu_count()} cores, {mem:.1f} GiB, {model}, {platform.system()} {platform.release()}"


def made_from() -> str:
    """The commit of the tree the doc is written from, "dirty" if it had uncommitted changes."""
    return provenance(ROOT).stamp()


def replace_section(text: str, begin: str, end: str, new: str) -> str:
    """``text`` with the block from ``begin`` to ``end`` replaced by ``new`` (appended if absent)."""
    rx = re.compile(re.escape(begin) + r".*?" + re.escape(end), re.S)
    if rx.search(text):
        return rx.sub(lambda _m: new, text)
    return text.rstrip("\n") + "\n\n" + new + "\n"
