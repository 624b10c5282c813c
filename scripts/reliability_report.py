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
import subprocess
import sys
import tempfile
from datetime import datetime, timezone
from pathlib import Path

from reliability_doc import DOC, FAULTS_BEGIN as BEGIN, FAULTS_END as END, ROOT, ensure_doc, machine, \
    made_from, replace_section

def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ").strip()


def fault_section(report: dict, returncode: int | None) -> str:
    cases = report.get("cases", [])
    passed = sum(1 for c in cases if c.get("outcome") == "passed")
    failed = [c for c in cases if c.get("outcome") != "passed"]
    groups = (("cli", "Command-line faults and bad parameter sets"),
              ("input", "Malformed messages on the input topics (shared realtime graph)"),
              ("kill", "kill -9 and restart during the realtime run"),
              ("params", "Bad runtime parameters: a bad value, a name the node does not have"),
              ("bags", "End of the run: clean stop, no bag lost"),
              ("lockstep", "A lockstep graph: garbage flow-control progress, /clock and /sprung/pitch, "
               "stray state batches, a stray road segment and a bad brake command"))
    L = [BEGIN, "## Fault cases", "",
         "Written by `scripts/reliability_report.py` from the fault suite's JSON; do not edit by hand.", "",
         f"- date: {datetime.now(timezone.utc).strftime('%Y-%m-%d %H:%M UTC')}",
         f"- machine: {machine()}",
         f"- {made_from()}",
         f"- result: **{passed} of {len(cases)} cases pass**"
         + (f", {len(failed)} fail" if failed else "")
         + (f" (pytest exit status {returncode})" if returncode is not None else "")
         + f"; wall time of the suite {report.get('wall_s', '?')} s", "",
         "| class | cases | pass | not passing |", "|---|---|---|---|"]
    for key, title in groups:  # the case count by class and result
        rows = [c for c in cases if c.get("group") == key]
        ok = sum(1 for c in rows if c.get("outcome") == "passed")
        if rows:
            L.append(f"| {title.split(':')[0]} | {len(rows)} | {ok} | {len(rows) - ok} |")
    L.append("")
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
