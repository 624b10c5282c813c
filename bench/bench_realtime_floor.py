"""Realtime against the platform's floor, measured side by side (issue 15). Prints ONE Markdown
section.

Each round runs, one after the other on the same minutes of this machine:

- set-up A (``cpu -1``, the default: SCHED_FIFO 10, sleep then spin): the C pacer alone in the
  same scheduling (bench/pacing_floor.c), the C pacer while a graph runs (the *loaded floor*),
  then the graph (ride, realtime, recording on);
- set-up A beside the C pacer: the graph again, the C pacer running all along beside it in the
  same scheduling (the issue's "in the same run"): the same minutes and the same load, so each
  of the vehicle's misses can be matched with the C loop's. A miss is *shared* when the C loop
  missed in the same burst (within BURST_NS: the host, the VM, the kernel held both loops); the
  vehicle's others are its own (Python, DDS, the graph, or a stall of its vCPU alone);
- set-up B (``cpu -2``: a CPU of its own, busy-wait): the C pacer alone busy-waiting, the C
  pacer busy-waiting on the last CPU while a graph runs on the others (the *loaded floor*:
  what B could reach with the stepping loop in C), then the graph in set-up B. The load on the
  other CPUs is the same in both: the graph recording and the latency probe, kept off the
  stepping CPU as a machine that isolates it (``isolcpus``) keeps every other process off.

The measure is the ratio of missed deadlines (a step published more than 1 ms after its
deadline): the vehicle's share of late steps over the floor's. A floor without a miss counts as
one (the ratio is then a lower bound, printed "≥"); with no miss on either side there is no
ratio ("0 : 0") and the round is left out of the median, counted. Rounds are repeated
(``--rounds``, default 3) and the median ratio is quoted with every round's counts: one run of
a noisy shared VM says little.
The rounds pooled (late steps summed) are quoted as well: the host's stalls come in bursts, and
a burst in one round is outvoted by the median but not by the pooled ratio.

    python bench/bench_realtime_floor.py [--duration-s 20] [--rounds 3] [--beside-only]
"""

from __future__ import annotations

import argparse
import bisect
import json
import statistics

from bench_graph import _env, beside, floor, loaded_floor, realtime, stepping_cpu  # same directory: bench/
from pitch_sim_pkg.domain_lock import claim_domain

SETUPS = {"A": ("fifo", ["--set", "vehicle_node.cpu=-1"]),
          "B": ("isolated", ["--set", "vehicle_node.cpu=-2"])}


BESIDE_HEADING = "## Set-up A beside the C pacer, the same minutes (bench/bench_realtime_floor.py --beside-only)"


def missed_share(summary: dict) -> tuple[int, int, float]:
    """(late steps, steps, share of late steps) of a TimingStats summary; a share of at least one
    step so that a floor without a miss still divides."""
    n, late = int(summary["published"]), int(summary["missed"])
    return late, n, max(late, 1) / n if n else float("nan")


def ratio(vehicle: dict, floor_summary: dict) -> float:
    """The vehicle's share of late steps over the floor's (the floor's: at least one miss)."""
    late, n, _ = missed_share(vehicle)
    return (late / n) / missed_share(floor_summary)[2] if n else float("nan")


def ratio_text(vehicle: dict, floor_summary: dict) -> str:
    """:func:`ratio` as the tables print it. No miss on either side: no ratio, "0 : 0" (0.00×
    would read as a result; a floor without a miss says nothing of the vehicle's share). A floor
    without a miss and a vehicle with some: "≥" (the floor counted as one miss)."""
    late, floor_late = int(vehicle["missed"]), int(floor_summary["missed"])
    if late == 0 and floor_late == 0:
        return "0 : 0"
    return ("≥ " if floor_late == 0 else "") + f"{ratio(vehicle, floor_summary):.2f}×"


def median_text(pairs: list[tuple[dict, dict | None]], goal: str = "") -> str:
    """The median of :func:`ratio` over the rounds (vehicle, floor) with a miss on either side;
    the rounds with none on either side say nothing of the ratio and are left out, and counted.
    ``goal`` (e.g. "goal ≤ 1.0×") joins that count in one parenthesis."""
    got = [ratio(v, f) for v, f in pairs if f is not None and (int(v["missed"]) or int(f["missed"]))]
    empty = sum(f is not None and not (int(v["missed"]) or int(f["missed"])) for v, f in pairs)
    if not got:
        notes = [f"no miss on either side in {empty} of {len(pairs)} rounds", goal]
        value = "—"
    else:
        notes = [goal, f"{empty} of {len(pairs)} rounds with no miss on either side left out" if empty else ""]
        value = f"{statistics.median(got):.2f}×"
    notes = [n for n in notes if n]
    return value + (f" ({'; '.join(notes)})" if notes else "")


def pooled(summaries: list[dict | None]) -> dict:
    """The rounds' runs as one: late steps and steps summed (a host stall lands in one round, so
    a median of three can hide it; the pooled ratio does not)."""
    got = [x for x in summaries if x is not None]
    return {"missed": sum(int(x["missed"]) for x in got), "published": sum(int(x["published"]) for x in got)}


#: Two misses within this of each other fall in the same burst. The host's stalls come in bursts
#: of a few ms that hit both loops by turns, seldom in the same instants (a 60 s run here, both
#: loops missing 55-91 times: 0 of the vehicle's misses overlapped one of the C loop's, 53 were
#: within 10 ms of one, as many within 20 ms; with the C loop's misses moved by seconds, 0).
BURST_NS = 10_000_000
#: The chance level: the C loop's misses moved this far (round the window) before matching.
CONTROL_SHIFT_NS = 10_007_000_000


def within(x: int, sorted_times: list[int], w: int) -> bool:
    """Whether some instant of ``sorted_times`` lies within ``w`` of ``x``."""
    i = bisect.bisect_left(sorted_times, x - w)
    return i < len(sorted_times) and sorted_times[i] <= x + w


#: What the late-sleep counts are, in both the bench's sentence and the soak's row.
SLEPT_LATE_LABEL = ("sleeps that returned > 1 ms late (the OS or the host; timed alike in both "
                    "loops, a stall once)")


def woke_late(deadline_ns: int, woke_ns: int, period_ns: int = 1_000_000) -> bool:
    """Woken up (``woke_ns``; -1: no wait) more than a period after the deadline."""
    return woke_ns >= 0 and woke_ns - deadline_ns > period_ns


def same_minutes(vehicle: dict, c_loop: dict, period_ns: int = 1_000_000, burst_ns: int = BURST_NS) -> dict:
    """The C loop run beside the vehicle, cut to the vehicle's stepping window, and their misses
    matched (both summaries with ``t0_monotonic_ns`` and ``misses_ns``: [deadline, woken up or
    -1, published or seen], time.monotonic_ns).

    Returns the C loop's steps and misses inside the window (``floor``, a summary for
    :func:`ratio`); the vehicle's misses within ``burst_ns`` of one of the C loop's (``shared``:
    the same burst, the host or the kernel held both loops), its others (``own``;
    ``own_woke_late``: of those, woken up more than a period after the deadline); the C loop's
    misses with no vehicle miss in their burst (``floor_own``); the sleeps of each that returned
    more than a period late (``slept_late``: the vehicle's ``slept_late``, None in a summary
    without it; ``floor_slept_late``: the C loop's in the window); ``by_chance``: how many of the
    vehicle's misses would be shared with the C loop's moved by CONTROL_SHIFT_NS round the
    window (coincidences of unrelated misses); and whether either side kept fewer misses than
    it counted (``truncated``: the matching then covers the first ones only).
    """
    start = int(vehicle["t0_monotonic_ns"])
    end = start + (int(vehicle["published"]) - 1) * period_ns
    t0c, nc = int(c_loop["t0_monotonic_ns"]), int(c_loop["published"])
    # The C loop's step k (1..nc) is due at t0c + k * period: those due inside the window.
    k_lo = max(1, -(-(start - t0c) // period_ns))
    k_hi = min(nc, (end - t0c) // period_ns)
    c_times = sorted(int(d) for d, _, _ in c_loop["misses_ns"] if start <= d <= end)
    v_times = sorted(int(d) for d, _, _ in vehicle["misses_ns"])
    own = [m for m in vehicle["misses_ns"] if not within(int(m[0]), c_times, burst_ns)]
    span = max(end - start, 1)
    moved = sorted(start + (t - start + CONTROL_SHIFT_NS) % span for t in c_times)
    return {"floor": {"missed": len(c_times), "published": max(0, k_hi - k_lo + 1)},
            "shared": len(v_times) - len(own), "own": len(own),
            # woken up more than a period after the deadline: the kernel or the host woke it
            # late; the others woke on time and were held after (its own work, a lock, the GIL)
            "own_woke_late": sum(woke_late(d, w, period_ns) for d, w, _ in own),
            "floor_own": sum(not within(t, v_times, burst_ns) for t in c_times),
            # sleeps that returned more than a period late, timed alike in both loops (the
            # C loop's "woken up" is the vehicle's "slept"): how often the OS or the host held
            # each, a stall counted once (the catch-up steps after it do not sleep)
            "slept_late": vehicle.get("slept_late"),
            "floor_slept_late": sum(start <= d <= end and woke_late(d, w, period_ns)
                                    for d, w, _ in c_loop["misses_ns"]),
            "by_chance": sum(within(t, moved, burst_ns) for t in v_times),
            "truncated": (len(v_times) < int(vehicle["missed"])
                          or len(c_loop["misses_ns"]) < int(c_loop["missed"]))}


def slept_late_text(matched: list[dict]) -> str:
    """The sentence comparing both loops' late sleeps (``same_minutes`` of each round), "" when
    the vehicle's summaries do not count them."""
    if any(m["slept_late"] is None for m in matched):
        return ""
    return (f"{SLEPT_LATE_LABEL[:1].upper()}{SLEPT_LATE_LABEL[1:]}: the vehicle's "
            f"{sum(m['slept_late'] for m in matched)}, the C loop's "
            f"{sum(m['floor_slept_late'] for m in matched)}.")


def dump(path: str | None, rows: list[dict]) -> None:
    if path:
        with open(path, "w", encoding="utf-8") as fh:
            json.dump(rows, fh)


def cell(summary: dict) -> str:
    late, n, _ = missed_share(summary)
    return f"{late} of {n}"


def beside_lines(rows: list[dict]) -> list[str]:
    """The table of set-up A beside the C pacer (rows' ``A_beside``, ``A_beside_floor``)."""
    lines = ["Set-up A beside the C pacer, the same minutes: the C loop (SCHED_FIFO 10, sleep + 200 us "
             "spin) running all along beside the graph, cut to the vehicle's stepping window. Shared: "
             f"the vehicle's misses within {BURST_NS / 1e6:g} ms of one of the C loop's (the same burst: "
             "the host, the VM or the kernel held both loops); the vehicle's own: the others (Python, "
             "DDS, the graph, or a stall of its vCPU alone); the C loop's own: its misses with no "
             "vehicle miss in their burst; by chance: the vehicle's misses that would be shared with "
             f"the C loop's moved by {CONTROL_SHIFT_NS / 1e9:g} s (unrelated misses that fall together).", "",
             "| round | C loop late (same minutes) | vehicle late | ratio | vehicle's misses shared "
             "| vehicle's own (of them woken > 1 ms late) | C loop's own | by chance |",
             "|---|---|---|---|---|---|---|---|"]
    matched = []
    for k, r in enumerate(rows, 1):
        m = same_minutes(r["A_beside"], r["A_beside_floor"])
        matched.append(m)
        lines.append(f"| {k} | {cell(m['floor'])} | {cell(r['A_beside'])} "
                     f"| {ratio_text(r['A_beside'], m['floor'])} | {m['shared']} "
                     f"| {m['own']} ({m['own_woke_late']}) | {m['floor_own']}"
                     + (" (the first 1000 misses matched)" if m["truncated"] else "") + f" | {m['by_chance']} |")
    pool, floor_pool = pooled([r["A_beside"] for r in rows]), pooled([m["floor"] for m in matched])
    median = median_text([(r["A_beside"], m["floor"]) for r, m in zip(rows, matched)], "goal ≤ 1.0×")
    lines += ["", f"Beside the C pacer, median ratio {median}; pooled "
              f"{cell(pool)} against the C loop's {cell(floor_pool)} ({ratio_text(pool, floor_pool)}); of "
              f"the vehicle's misses {sum(m['shared'] for m in matched)} shared with the C loop, "
              f"{sum(m['own'] for m in matched)} its own ({sum(m['own_woke_late'] for m in matched)} of them "
              f"woken > 1 ms late); the C loop's own {sum(m['floor_own'] for m in matched)}; by chance "
              f"{sum(m['by_chance'] for m in matched)}. {slept_late_text(matched)}"]
    return lines


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration-s", type=float, default=20.0, help="each run's length (s)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--warmup-s", type=float, default=10.0,
                    help="a set-up B run first, not counted (0: none)")
    ap.add_argument("--json", help="also write every run's summaries here (misses included)")
    ap.add_argument("--beside-only", action="store_true",
                    help="only set-up A beside the C pacer (a section of its own), e.g. for longer runs")
    a = ap.parse_args()
    domain, _lock = claim_domain()
    env = _env(domain)
    # The first graph run after an idle spell stalled for ~2 s at its start here (1922 and 1597
    # late steps of 20 001, the next runs 4-413, 2026-12-23): the host waking the VM up, not the
    # set-up under test. A run not counted comes first.
    warmup = realtime(a.warmup_s, env, SETUPS["B"][1], off_cpu=stepping_cpu())["vt"] if a.warmup_s > 0 else None
    rows = []
    if a.beside_only:
        for _ in range(a.rounds):
            run = beside(a.duration_s, env, SETUPS["A"][1])
            rows.append({"A_beside": run["vt"], "A_beside_floor": run["floor"]})
        dump(a.json, rows)
        print("\n".join([BESIDE_HEADING, "", f"{a.rounds} runs of {a.duration_s:g} s (ride scenario, 1 kHz, "
                         "recording on); late: published more than 1 ms after the deadline.", ""]
                        + beside_lines(rows)))
        return 0
    for k in range(a.rounds):
        r = {}
        mode, extra = SETUPS["A"]
        r["A_floor"] = floor(a.duration_s, mode, "c")
        r["A_loaded"] = loaded_floor(a.duration_s, env, "fifo")
        r["A"] = realtime(a.duration_s, env, extra)["vt"]
        run = beside(a.duration_s, env, extra)
        r["A_beside"], r["A_beside_floor"] = run["vt"], run["floor"]
        mode, extra = SETUPS["B"]
        r["B_floor"] = floor(a.duration_s, mode, "c")
        r["B_loaded"] = loaded_floor(a.duration_s, env)
        r["B"] = realtime(a.duration_s, env, extra, off_cpu=stepping_cpu())["vt"]
        rows.append(r)
    dump(a.json, rows)
    lines = ["## Realtime against the C floor, side by side (bench/bench_realtime_floor.py)", "",
             f"{a.rounds} rounds; each run {a.duration_s:g} s (ride scenario, 1 kHz, recording on). Late: "
             "published more than 1 ms after the deadline. Ratio: the vehicle's share of late steps "
             "over the floor's (a floor without a miss counts as one: the ratio is then a lower bound, "
             "marked ≥; no miss on either side: 0 : 0, no ratio, and the round is left out of the median). "
             "Set-up A's floor: the C pacer alone, SCHED_FIFO 10, sleep + spin, and (loaded) while a graph "
             "(recording, with the latency probe) runs; set-up B's: the C pacer "
             "busy-waiting alone on the last CPU while a graph (recording, with the latency probe) runs "
             "on the others (loaded), and with nothing else running (alone); set-up B's probe stays "
             "off the stepping CPU too, as on a machine that isolates it.", "",
             "| round | A: C floor alone | A: C floor loaded | A: vehicle late | A ratio (to alone) "
             "| A ratio (to loaded) | B: C floor alone | B: C floor loaded | B: vehicle late "
             "| B ratio (to loaded) | B ratio (to alone) |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for k, r in enumerate(rows, 1):
        loaded = cell(r["B_loaded"]) if r["B_loaded"] is not None else "n/a (one CPU)"
        rb = ratio_text(r["B"], r["B_loaded"]) if r["B_loaded"] is not None else "n/a"
        lines.append(f"| {k} | {cell(r['A_floor'])} | {cell(r['A_loaded'])} | {cell(r['A'])} "
                     f"| {ratio_text(r['A'], r['A_floor'])} | {ratio_text(r['A'], r['A_loaded'])} "
                     f"| {cell(r['B_floor'])} | {loaded} | {cell(r['B'])} | {rb} "
                     f"| {ratio_text(r['B'], r['B_floor'])} |")
    if warmup is not None:
        lines += ["", f"Warm-up (not counted): a {a.warmup_s:g} s set-up B run first, {cell(warmup)} late."]
    def median(vehicle: str, floor_key: str, goal: str = "") -> str:
        return median_text([(r[vehicle], r[floor_key]) for r in rows], goal)
    lines += ["", f"Median ratio: set-up A to the C floor's misses {median('A', 'A_floor', 'goal ≤ 1.0×')}, "
              f"to the loaded C floor's {median('A', 'A_loaded')}; "
              f"set-up B to the loaded C floor's {median('B', 'B_loaded', 'goal ≤ 2×')}, "
              f"to the C floor's alone {median('B', 'B_floor')}."]
    pool = {key: pooled([r[key] for r in rows]) for key in ("A", "A_floor", "A_loaded", "B", "B_floor", "B_loaded")}
    lines += ["", f"Pooled over the rounds (late steps summed; one host stall weighs in full): set-up A "
              f"{cell(pool['A'])} against the C floor's {cell(pool['A_floor'])} alone "
              f"({ratio_text(pool['A'], pool['A_floor'])}) and {cell(pool['A_loaded'])} loaded "
              f"({ratio_text(pool['A'], pool['A_loaded'])}); set-up B {cell(pool['B'])} against the "
              f"loaded C floor's {cell(pool['B_loaded'])} ({ratio_text(pool['B'], pool['B_loaded'])}) "
              f"and {cell(pool['B_floor'])} alone ({ratio_text(pool['B'], pool['B_floor'])})."]
    lines += [""] + beside_lines(rows)
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
