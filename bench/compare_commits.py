"""Side-by-side benchmark of two checkouts of pitch_sim, interleaved in one run.

Each checkout must be built (`make build` in it). Rounds alternate the checkouts (A B, B A, ...),
so a noisy minute of the shared machine hits both alike. Per round and checkout:

- braking step cost: ``simulate_stop`` of configuration I, S1 from 100 km/h (the library loop over
  the core stepper), the median of 5 repetitions, in microseconds per step;
- lockstep throughput: ``pitch-graph braking --mode lockstep`` (recording on, flow control), sim
  time / wall time of the vehicle's loop, and the samples the metrics node missed; each
  checkout's default topics (since issue 12 every bag holds /sprung/pitch, one message a step
  more), and the same work in both: the topics the pre-issue-12 default recorded (``SAME_TOPICS``),
  and without the recorder;
- realtime: ``pitch-graph ride --duration-s D`` (recording on): steps published within 1 ms of
  their deadline, and RTF.

Prints one Markdown section with every value and the medians.

    python bench/compare_commits.py --before DIR --after DIR [--rounds 3] [--realtime-s 20]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

from bench_graph import recorded_counts  # bench/ is this script's directory

from pitch_sim_pkg.contract.topics import PITCH_TOPIC
from pitch_sim_pkg.domain_lock import claim_domain
from pitch_sim_pkg.provenance import provenance

STEP_COST = r"""
import json, time
from pitch_sim_pkg.core import params as vp
from pitch_sim_pkg.core.braking_sim import simulate_stop
p = vp.vehicle("I", "S1")
simulate_stop(p)  # warm-up
runs = []
for _ in range(5):
    t0 = time.perf_counter()
    h = simulate_stop(p)
    runs.append((time.perf_counter() - t0) / (len(h.t) - 1))
runs.sort()
print(json.dumps({"us_per_step": runs[2] * 1e6}))
"""


def in_checkout(root: str, cmd: str, env: dict, timeout_s: float) -> str:
    """Run ``cmd`` (bash) in ``root``'s environment (its setup.sh); return stdout."""
    p = subprocess.run(["bash", "-c", f"source {root}/setup.sh >/dev/null && {cmd}"], cwd=root,
                       env=env, capture_output=True, text=True, timeout=timeout_s)
    if p.returncode != 0:
        raise RuntimeError(f"in {root}: {cmd} exited {p.returncode}:\n{p.stderr[-2000:]}")
    return p.stdout


def graph(root: str, args: str, env: dict, timeout_s: float) -> dict:
    d = tempfile.mkdtemp(prefix="compare_")
    summary = os.path.join(d, "summary.json")
    in_checkout(root, f"pitch-graph {args} --quiet --summary-json {summary} --run-dir {d} "
                f"--bag-dir {d}/bags", env, timeout_s)
    with open(summary, encoding="utf-8") as fh:
        return json.load(fh)


#: The topics a lockstep bag held by default before issue 12: every graph topic but
#: /sprung/pitch and the flow-control chatter. Both checkouts record exactly these.
SAME_TOPICS = ("/vehicle/state", "/vehicle/state_batch", "/road/profile", "/brake/command",
               "/metrics/ride", "/clock")


def lockstep_loss(res: dict) -> str:
    """'' when the bag holds every /sprung/pitch sample and every state batch of the run and the
    metrics node missed none, else what was lost."""
    c, n_steps = recorded_counts(res), res["vehicle_timing"]["steps"] + 1
    n_batches = -(-n_steps // 50)  # pitch-graph's lockstep batch_size
    lost = []
    if res["metrics"].get("samples_missed") != 0:
        lost.append(f"metrics missed {res['metrics'].get('samples_missed')}")
    if c.get(PITCH_TOPIC) != n_steps:
        lost.append(f"bag: {c.get(PITCH_TOPIC)} of {n_steps} {PITCH_TOPIC}")
    if c.get("/vehicle/state_batch") != n_batches:
        lost.append(f"bag: {c.get('/vehicle/state_batch')} of {n_batches} batches")
    return "; ".join(lost)


def measure_lockstep(root: str, env: dict) -> dict:
    """Lockstep braking with the default recording (every topic): throughput and loss."""
    ls = graph(root, "braking --mode lockstep", env, 300)
    return {"lockstep_x": ls["vehicle_timing"]["rtf"], "lockstep_loss": lockstep_loss(ls),
            "cpu": ls.get("cpu_percent", {})}


def measure(root: str, env: dict, realtime_s: float) -> dict:
    cost = json.loads(in_checkout(root, f"python -c '{STEP_COST}'", env, 300))["us_per_step"]
    ls = graph(root, "braking --mode lockstep", env, 300)
    same = graph(root, "braking --mode lockstep --record-topics " + " ".join(SAME_TOPICS), env, 300)
    bare = graph(root, "braking --mode lockstep --no-record", env, 300)
    rt = graph(root, f"ride --mode realtime --duration-s {realtime_s:g}", env, realtime_s + 120)
    return {"us_per_step": cost, "lockstep_x": ls["vehicle_timing"]["rtf"],
            "lockstep_missed": ls["metrics"].get("samples_missed"),
            "lockstep_same_x": same["vehicle_timing"]["rtf"],
            "lockstep_bare_x": bare["vehicle_timing"]["rtf"],
            "rt_within_pct": rt["vehicle_timing"]["within_deadline_pct"],
            "rt_rtf": rt["vehicle_timing"]["rtf"]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", required=True, help="checkout before the change (built)")
    ap.add_argument("--after", required=True, help="checkout after the change (built)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--realtime-s", type=float, default=20.0, help="realtime run length (s)")
    ap.add_argument("--lockstep-only", action="store_true",
                    help="only the lockstep braking run with every topic recorded, with its loss "
                    "check (more rounds in the same time)")
    a = ap.parse_args()
    domain, _lock = claim_domain()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONUNBUFFERED="1")
    names = {"before": a.before, "after": a.after}
    results: dict[str, list[dict]] = {"before": [], "after": []}
    for r in range(a.rounds):
        order = ("before", "after") if r % 2 == 0 else ("after", "before")
        for which in order:
            print(f"compare: round {r + 1}/{a.rounds}, {which}", file=sys.stderr)
            results[which].append(measure_lockstep(names[which], env) if a.lockstep_only
                                  else measure(names[which], env, a.realtime_s))
    if a.lockstep_only:
        print(lockstep_table(a, results))
        return 0
    keys = [("us_per_step", "braking step cost (us/step, simulate_stop)", ".2f"),
            ("lockstep_x", "lockstep throughput (x real time), braking, each one's default recording", ".2f"),
            ("lockstep_missed", "lockstep: samples missed (metrics)", ""),
            ("lockstep_same_x", "lockstep throughput (x), the same topics recorded (SAME_TOPICS)", ".2f"),
            ("lockstep_bare_x", "lockstep throughput (x), no recorder", ".2f"),
            ("rt_within_pct", f"realtime ride {a.realtime_s:g} s: steps within 1 ms (%)", ".3f"),
            ("rt_rtf", "realtime ride: RTF", ".6f")]
    lines = ["## Before / after, side by side (bench/compare_commits.py)", "",
             f"- before: {a.before}, {provenance(a.before).stamp()}",
             f"- after: {a.after}, {provenance(a.after).stamp()}",
             f"- {a.rounds} rounds, checkouts alternated (before first in odd rounds)", "",
             "| measure | before: runs (median) | after: runs (median) | after / before (medians) |",
             "|---|---|---|---|"]
    for key, label, spec in keys:
        cells = []
        meds = []
        for which in ("before", "after"):
            vals = [res[key] for res in results[which]]
            med = statistics.median(vals) if all(isinstance(v, (int, float)) for v in vals) else None
            meds.append(med)
            cells.append(", ".join(format(v, spec) for v in vals)
                         + (f" ({format(med, spec)})" if med is not None else ""))
        ratio = (f"{meds[1] / meds[0]:.3f}" if meds[0] not in (None, 0) and meds[1] is not None
                 else "n/a")
        lines.append(f"| {label} | {cells[0]} | {cells[1]} | {ratio} |")
    print("\n".join(lines))
    return 0


def _num(v: float | None) -> float:
    return float("nan") if v is None else float(v)


def lockstep_table(a: argparse.Namespace, results: dict[str, list[dict]]) -> str:
    lines = ["## Lockstep with every topic recorded, before / after (bench/compare_commits.py "
             "--lockstep-only)", "",
             f"- before: {a.before}, {provenance(a.before).stamp()}",
             f"- after: {a.after}, {provenance(a.after).stamp()}",
             f"- {a.rounds} rounds, checkouts alternated (before first in odd rounds); braking, "
             "`pitch-graph braking --mode lockstep` (every topic, /sprung/pitch included)", "",
             "| checkout | throughput (x real time), runs in order | p50 / min / max | runs with loss | "
             "CPU % vehicle / metrics / recorder (medians) |", "|---|---|---|---|---|"]
    meds = {}
    for which in ("before", "after"):
        xs = [r["lockstep_x"] for r in results[which]]
        meds[which] = statistics.median(xs)
        lossy = [f"run {i + 1}: {r['lockstep_loss']}" for i, r in enumerate(results[which])
                 if r["lockstep_loss"]]
        cpu = " / ".join(f"{statistics.median(_num(r['cpu'].get(k)) for r in results[which]):.0f}"
                         for k in ("vehicle_node", "metrics_node", "recorder"))
        lines.append(f"| {which} | {', '.join(f'{x:.2f}' for x in xs)} | {meds[which]:.2f} / "
                     f"{min(xs):.2f} / {max(xs):.2f} | {'; '.join(lossy) or 'none'} | {cpu} |")
    lines += ["", f"Median after / before: {meds['after'] / meds['before']:.3f}. Loss: the bag's "
              "/sprung/pitch count against the run's steps, its state batches against "
              "ceil(steps / 50), and the metrics node's missed samples."]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
