"""Realtime against the platform's floor, measured side by side (issue 15). Prints ONE Markdown
section.

Each round runs, one after the other on the same minutes of this machine:

- set-up A (``cpu -1``, the default: SCHED_FIFO 10, sleep then spin): the C pacer alone in the
  same scheduling (bench/pacing_floor.c), the C pacer while a graph runs (the *loaded floor*),
  then the graph (ride, realtime, recording on);
- set-up B (``cpu -2``: a CPU of its own, busy-wait): the C pacer alone busy-waiting, the C
  pacer busy-waiting on the last CPU while a graph runs on the others (the *loaded floor*:
  what B could reach with the stepping loop in C), then the graph in set-up B. The load on the
  other CPUs is the same in both: the graph recording and the latency probe, kept off the
  stepping CPU as a machine that isolates it (``isolcpus``) keeps every other process off.

The measure is the ratio of missed deadlines (a step published more than 1 ms after its
deadline): the vehicle's share of late steps over the floor's. A floor without a miss counts as
one (the ratio is then a lower bound). Rounds are repeated (``--rounds``, default 3) and the
median ratio is quoted with every round's counts: one run of a noisy shared VM says little.
The rounds pooled (late steps summed) are quoted as well: the host's stalls come in bursts, and
a burst in one round is outvoted by the median but not by the pooled ratio.

    python bench/bench_realtime_floor.py [--duration-s 20] [--rounds 3]
"""

from __future__ import annotations

import argparse
import statistics

from bench_graph import _env, floor, loaded_floor, realtime, stepping_cpu  # same directory: bench/
from pitch_sim_pkg.domain_lock import claim_domain

SETUPS = {"A": ("fifo", ["--set", "vehicle_node.cpu=-1"]),
          "B": ("isolated", ["--set", "vehicle_node.cpu=-2"])}


def missed_share(summary: dict) -> tuple[int, int, float]:
    """(late steps, steps, share of late steps) of a TimingStats summary; a share of at least one
    step so that a floor without a miss still divides."""
    n, late = int(summary["published"]), int(summary["missed"])
    return late, n, max(late, 1) / n if n else float("nan")


def ratio(vehicle: dict, floor_summary: dict) -> float:
    """The vehicle's share of late steps over the floor's (the floor's: at least one miss)."""
    late, n, _ = missed_share(vehicle)
    return (late / n) / missed_share(floor_summary)[2] if n else float("nan")


def pooled(summaries: list[dict | None]) -> dict:
    """The rounds' runs as one: late steps and steps summed (a host stall lands in one round, so
    a median of three can hide it; the pooled ratio does not)."""
    got = [x for x in summaries if x is not None]
    return {"missed": sum(int(x["missed"]) for x in got), "published": sum(int(x["published"]) for x in got)}


def cell(summary: dict) -> str:
    late, n, _ = missed_share(summary)
    return f"{late} of {n}"


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration-s", type=float, default=20.0, help="each run's length (s)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--warmup-s", type=float, default=10.0,
                    help="a set-up B run first, not counted (0: none)")
    a = ap.parse_args()
    domain, _lock = claim_domain()
    env = _env(domain)
    # The first graph run after an idle spell stalled for ~2 s at its start here (1922 and 1597
    # late steps of 20 001, the next runs 4-413, 2026-12-23): the host waking the VM up, not the
    # set-up under test. A run not counted comes first.
    warmup = realtime(a.warmup_s, env, SETUPS["B"][1], off_cpu=stepping_cpu())["vt"] if a.warmup_s > 0 else None
    rows = []
    for k in range(a.rounds):
        r = {}
        mode, extra = SETUPS["A"]
        r["A_floor"] = floor(a.duration_s, mode, "c")
        r["A_loaded"] = loaded_floor(a.duration_s, env, "fifo")
        r["A"] = realtime(a.duration_s, env, extra)["vt"]
        mode, extra = SETUPS["B"]
        r["B_floor"] = floor(a.duration_s, mode, "c")
        r["B_loaded"] = loaded_floor(a.duration_s, env)
        r["B"] = realtime(a.duration_s, env, extra, off_cpu=stepping_cpu())["vt"]
        rows.append(r)
    lines = ["## Realtime against the C floor, side by side (bench/bench_realtime_floor.py)", "",
             f"{a.rounds} rounds; each run {a.duration_s:g} s (ride scenario, 1 kHz, recording on). Late: "
             "published more than 1 ms after the deadline. Ratio: the vehicle's share of late steps "
             "over the floor's (a floor without a miss counts as one: the ratio is then a lower bound). "
             "Set-up A's floor: the C pacer alone, SCHED_FIFO 10, sleep + spin, and (loaded) while a graph "
             "(recording, with the latency probe) runs; set-up B's: the C pacer "
             "busy-waiting alone on the last CPU while a graph (recording, with the latency probe) runs "
             "on the others (loaded), and with nothing else running (alone); set-up B's probe stays "
             "off the stepping CPU too, as on a machine that isolates it.", "",
             "| round | A: C floor alone | A: C floor loaded | A: vehicle late | A ratio (to alone) "
             "| A ratio (to loaded) | B: C floor alone | B: C floor loaded | B: vehicle late "
             "| B ratio (to loaded) | B ratio (to alone) |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    ratios = {"A": [], "A_loaded": [], "B": [], "B_alone": []}
    for k, r in enumerate(rows, 1):
        ra = ratio(r["A"], r["A_floor"])
        ra_loaded = ratio(r["A"], r["A_loaded"])
        ratios["A_loaded"].append(ra_loaded)
        rb = ratio(r["B"], r["B_loaded"]) if r["B_loaded"] is not None else float("nan")
        rb_alone = ratio(r["B"], r["B_floor"])
        ratios["A"].append(ra)
        ratios["B"].append(rb)
        ratios["B_alone"].append(rb_alone)
        loaded = cell(r["B_loaded"]) if r["B_loaded"] is not None else "n/a (one CPU)"
        lines.append(f"| {k} | {cell(r['A_floor'])} | {cell(r['A_loaded'])} | {cell(r['A'])} | {ra:.2f}× "
                     f"| {ra_loaded:.2f}× | {cell(r['B_floor'])} "
                     f"| {loaded} | {cell(r['B'])} | {rb:.2f}× | {rb_alone:.2f}× |")
    if warmup is not None:
        lines += ["", f"Warm-up (not counted): a {a.warmup_s:g} s set-up B run first, {cell(warmup)} late."]
    lines += ["", f"Median ratio: set-up A {statistics.median(ratios['A']):.2f}× the C floor's misses (goal ≤ 1.0×), "
              f"{statistics.median(ratios['A_loaded']):.2f}× the loaded C floor's; "
              f"set-up B {statistics.median(ratios['B']):.2f}× the loaded C floor's (goal ≤ 2×), "
              f"{statistics.median(ratios['B_alone']):.2f}× the C floor's alone."]
    pool = {key: pooled([r[key] for r in rows]) for key in rows[0]}
    lines += ["", f"Pooled over the rounds (late steps summed; one host stall weighs in full): set-up A "
              f"{cell(pool['A'])} against the C floor's {cell(pool['A_floor'])} alone "
              f"({ratio(pool['A'], pool['A_floor']):.2f}×) and {cell(pool['A_loaded'])} loaded "
              f"({ratio(pool['A'], pool['A_loaded']):.2f}×); set-up B {cell(pool['B'])} against the "
              f"loaded C floor's {cell(pool['B_loaded'])} ({ratio(pool['B'], pool['B_loaded']):.2f}×) "
              f"and {cell(pool['B_floor'])} alone ({ratio(pool['B'], pool['B_floor']):.2f}×)."]
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
