#!/usr/bin/env python3
"""Run the fault suite and rewrite the fault-table section of docs/RELIABILITY.md.

    python scripts/reliability_report.py [--json FILE] [--from-json FILE]

Runs ``pytest tests/test_faults.py`` with ``PITCH_SIM_FAULT_REPORT`` set, reads the JSON the
suite writes (id, description, expected message, observed outcome, pass/fail of every case) and
replaces the block between the fault markers of docs/RELIABILITY.md with a table of the cases,
the machine, the date and the git revision. The soak section (scripts/soak.py) and the
hand-written introduction are left as they are. ``--from-json`` skips the run and uses a JSON
written before. Exit status: pytest's. Needs `source setup.sh`.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
from datetime import datetime, timezone
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "RELIABILITY.md"
BEGIN, END = "<!-- faults:begin -->", "<!-- faults:end -->"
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
  sentence. Value checks of messages live beside the conversions (`nodes/conversions.py`), the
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
    if BEGIN not in text:
        text = text.rstrip("\n") + f"\n\n{BEGIN}\n## Fault cases\n\n(not run yet)\n{END}\n"
    if SOAK_BEGIN not in text:
        text = text.rstrip("\n") + f"\n\n{SOAK_BEGIN}\n## Soak run\n\n(not run yet)\n{SOAK_END}\n"
    return text


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ").strip()


def fault_section(report: dict, returncode: int | None) -> str:
    from soak import git_rev, machine

    cases = report.get("cases", [])
    passed = sum(1 for c in cases if c.get("outcome") == "passed")
    failed = [c for c in cases if c.get("outcome") != "passed"]
    groups = (("cli", "Command-line faults and bad parameter sets"),
              ("input", "Malformed messages on the input topics (shared realtime graph)"),
              ("kill", "kill -9 and restart during the realtime run"),
              ("params", "Bad runtime parameter"), ("bags", "End of the run: clean stop, no bag lost"))
    L = [BEGIN, "## Fault cases", "",
         "Written by `scripts/reliability_report.py` from the fault suite's JSON; do not edit by hand.", "",
         f"- date: {datetime.now(timezone.utc).strftime('%Y-%m-%d %H:%M UTC')}",
         f"- machine: {machine()}",
         f"- git: {git_rev()}",
         f"- result: **{passed} of {len(cases)} cases pass**"
         + (f", {len(failed)} fail" if failed else "")
         + (f" (pytest exit status {returncode})" if returncode is not None else "")
         + f"; wall time of the suite {report.get('wall_s', '?')} s", ""]
    for key, title in groups:
        rows = [c for c in cases if c.get("group") == key]
        if not rows:
            continue
        L += [f"### {title}", "", "| case | what is done | expected | observed | outcome |",
              "|---|---|---|---|---|"]
        for c in rows:
            outcome = "pass" if c.get("outcome") == "passed" else f"**{c.get('outcome', '?').upper()}**"
            obs = c.get("observed", "")
            if c.get("outcome") != "passed" and c.get("failure") and "FAILED" not in obs:
                obs = (obs + "; " if obs else "") + c["failure"]
            L.append(f"| `{c['id']}` | {_cell(c.get('description', ''))} | {_cell(c.get('expected', ''))} | "
                     f"{_cell(obs)} | {outcome} |")
        L.append("")
    other = [c for c in cases if c.get("group") not in {k for k, _ in groups}]
    if other:
        L += ["### Other", ""] + [f"- `{c['id']}`: {c.get('outcome')}" for c in other] + [""]
    L.append(END)
    return "\n".join(L)


def main(argv: list[str] | None = None) -> int:
    sys.path.insert(0, str(ROOT / "scripts"))
    from soak import replace_section

    p = argparse.ArgumentParser(prog="reliability_report.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--json", help="where the suite writes its JSON (default: a temporary file)")
    p.add_argument("--from-json", help="do not run the suite; use this JSON")
    p.add_argument("pytest_args", nargs="*", help="extra pytest arguments (after --)")
    a = p.parse_args(argv)
    rc = None
    if a.from_json:
        path = Path(a.from_json)
    else:
        path = Path(a.json) if a.json else Path(tempfile.mkstemp(prefix="faults_", suffix=".json")[1])
        env = dict(os.environ, PITCH_SIM_FAULT_REPORT=str(path))
        rc = subprocess.run([sys.executable, "-m", "pytest", "tests/test_faults.py", "-q", *a.pytest_args],
                            cwd=ROOT, env=env).returncode
    try:
        report = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        print(f"reliability_report.py: no fault report in {path}: {exc}", file=sys.stderr)
        return 2
    text = ensure_doc()
    DOC.write_text(replace_section(text, BEGIN, END, fault_section(report, rc)))
    cases = report.get("cases", [])
    bad = [c["id"] for c in cases if c.get("outcome") != "passed"]
    print(f"reliability_report.py: wrote {DOC} ({len(cases)} cases, {len(bad)} not passing"
          + (f": {', '.join(bad)}" if bad else "") + ")", file=sys.stderr)
    return rc if rc is not None else 0


if __name__ == "__main__":
    sys.exit(main())
