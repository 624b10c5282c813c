#!/usr/bin/env python3
"""Soak test of the realtime graph (not part of `make test`).

    python scripts/soak.py [--minutes 30] [--scenario ride] [--sample-s 60] [--beside] [--no-doc]

Runs ``pitch-graph SCENARIO --mode realtime`` with recording for the given (wall = simulated)
time, and every ``--sample-s`` seconds (one minute by default) samples

- the resident memory (VmRSS, /proc/PID/status) of every process of the graph,
- the simulation time (from /clock, subscribed by this script) against the wall clock: the drift.

Before and after the graph, the platform's floor in the same scheduling as the graph's default
set-up (``bench/pacing_floor.py --impl c --mode fifo``: the vehicle's pacer in C with nothing
else to do), ``--floor-min`` in all (half before, half after): the soak's deadline misses are
quoted as a ratio to the floor's share, as the benchmarks do. With ``--beside`` the C pacer also
runs beside the graph all along (bench_graph.CBeside): a ratio in the same minutes, and the
misses matched one by one (bench_realtime_floor.same_minutes). At the end it reads the vehicle's timing statistics and the launcher's summary JSON (deadline
misses, lateness, real-time factor, CPU per node) and the bag's metadata (messages published by
the vehicle vs received and written by the recorder, per topic), then rewrites the soak section of
docs/RELIABILITY.md (between the soak markers) with a table per sample and a summary; machine,
date and git revision included. Needs `source setup.sh`.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from datetime import datetime, timezone
from pathlib import Path

from pitch_sim_pkg.domain_lock import claim_domain
from reliability_doc import DOC, SOAK_BEGIN, SOAK_END, ensure_doc, machine, made_from, replace_section
from pitch_sim_pkg.contract.topics import CLOCK_TOPIC
from pitch_sim_pkg.nodes.qos import stream_qos

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "bench"))
from bench_graph import CBeside, floor  # noqa: E402 - bench/: the benchmarks' floor and ratio
from bench_realtime_floor import BURST_NS, SLEPT_LATE_LABEL, pooled, ratio, ratio_text, same_minutes  # noqa: E402

BEGIN, END = SOAK_BEGIN, SOAK_END


# --- the process tree -----------------------------------------------------------------------
def children(pid: int) -> list[int]:
    out = []
    try:
        for tid in os.listdir(f"/proc/{pid}/task"):
            try:
                out += [int(c) for c in open(f"/proc/{pid}/task/{tid}/children").read().split()]
            except OSError:
                pass
    except OSError:
        pass
    return out


def tree(pid: int) -> list[int]:
    todo, seen = [pid], []
    while todo:
        p = todo.pop()
        seen.append(p)
        todo += children(p)
    return seen


def proc_name(pid: int) -> str:
    try:
        argv = open(f"/proc/{pid}/cmdline", "rb").read().split(b"\0")
    except OSError:
        return "?"
    names = [os.path.basename(a.decode(errors="replace")) for a in argv if a]
    for n in names:
        if n.endswith("_node"):
            return n
        if n == "pitch-record":
            return "recorder"
        if n == "pitch-graph":
            return "launcher"
    return names[0] if names else "?"


def rss_kib(pid: int) -> int | None:
    try:
        for line in open(f"/proc/{pid}/status"):
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        return None
    return None


def rss_by_name(root_pid: int) -> dict[str, float]:
    """MiB per process name (summed over processes of the same name) of the graph's tree."""
    out: dict[str, float] = {}
    for p in tree(root_pid):
        r = rss_kib(p)
        if r is None:
            continue
        n = proc_name(p)
        out[n] = out.get(n, 0.0) + r / 1024.0
    return out


# --- the simulation clock ----------------------------------------------------------------------
class ClockWatch:
    """/clock subscriber in a background thread: the latest simulation time and when it came."""

    REF_S = 10.0

    def __init__(self) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rosgraph_msgs.msg import Clock


        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("soak_clock", context=self.context)
        self.latest: tuple[float, float] | None = None  # (sim s, wall monotonic s)
        self.first: tuple[float, float] | None = None
        # The reference of the drift: of the messages in the first REF_S of simulated time, the
        # one received soonest after its time (the least delayed): the first one may come late
        # (a start-up stall, a late match), and its delay is no drift.
        self.ref: tuple[float, float] | None = None
        self.count = 0

        def on_clock(m) -> None:
            sample = (m.clock.sec + m.clock.nanosec * 1e-9, time.monotonic())
            if self.first is None or sample[0] < self.first[0]:
                self.first = self.ref = sample  # (re)start of the vehicle's clock
            elif sample[0] - self.first[0] <= self.REF_S and \
                    sample[1] - sample[0] < self.ref[1] - self.ref[0]:
                self.ref = sample
            self.latest = sample
            self.count += 1

        self.node.create_subscription(Clock, CLOCK_TOPIC, on_clock, stream_qos(100))
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        try:
            self.executor.spin()
        except Exception:  # noqa: BLE001 - shutdown
            pass

    def drift_ms(self) -> float:
        """(sim elapsed) - (wall elapsed) since the reference message (``ref``), ms; NaN before."""
        if self.ref is None or self.latest is None:
            return math.nan
        (s0, w0), (s1, w1) = self.ref, self.latest
        return ((s1 - s0) - (w1 - w0)) * 1e3

    def first_delay_ms(self) -> float:
        """How much later than the reference message the first one came (ms; its start-up
        delay, no drift)."""
        if self.ref is None or self.first is None:
            return math.nan
        return ((self.first[1] - self.first[0]) - (self.ref[1] - self.ref[0])) * 1e3

    def sim_s(self) -> float:
        return math.nan if self.latest is None else self.latest[0]

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=2.0)
        self.node.destroy_node()
        self.context.try_shutdown()
        self.thread.join(timeout=5.0)


# --- the run -------------------------------------------------------------------------------------
def floor_run(minutes: float) -> dict:
    """The C floor (set-up A's scheduling) for ``minutes``: its TimingStats summary."""
    print(f"soak: the C floor for {minutes * 60.0:g} s", file=sys.stderr, flush=True)
    return floor(minutes * 60.0, "fifo", "c")


def floor_ratio(vehicle: dict, floors: list[dict]) -> tuple[int, int, float]:
    """(the floors' late steps, their steps, the vehicle's share of late steps over theirs:
    bench_realtime_floor.ratio of the floors pooled)."""
    pool = pooled(floors)
    if vehicle.get("missed") is None or not pool["published"]:
        return pool["missed"], pool["published"], math.nan
    return pool["missed"], pool["published"], ratio(vehicle, pool)


def run_soak(minutes: float, scenario: str, sample_s: float, workdir: Path, beside: bool = False) -> dict:
    domain, lock = claim_domain()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONUNBUFFERED="1", RCUTILS_COLORIZED_OUTPUT="0")
    os.environ.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    duration = minutes * 60.0
    summary_json = workdir / "summary.json"
    cmd = ["pitch-graph", scenario, "--mode", "realtime", "--duration-s", f"{duration:g}",
           "--summary-json", str(summary_json), "--run-dir", str(workdir / "run"),
           "--bag-dir", str(workdir / "bags"), "--quiet"]
    if scenario == "braking":
        cmd += ["--set", "vehicle_node.end=duration"]  # a soak runs for its time, not to a stop
    print("soak: " + " ".join(cmd), file=sys.stderr, flush=True)
    clock = ClockWatch()
    c_loop = CBeside(duration + 600.0) if beside else None  # stopped once the graph is done
    log = open(workdir / "pitch-graph.log", "w")
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)
    samples = []
    next_t = t0 + sample_s
    limit = t0 + duration + 120.0  # start-up, end of run, stop of the nodes
    interrupted = False
    try:
        while proc.poll() is None:
            now = time.monotonic()
            if now >= next_t:
                rss = rss_by_name(proc.pid)
                samples.append({"t_wall_s": round(now - t0, 1), "sim_s": clock.sim_s(),
                                "drift_ms": clock.drift_ms(), "rss_mib": rss})
                print(f"soak: {now - t0:7.1f} s  sim {clock.sim_s():9.3f} s  drift "
                      f"{clock.drift_ms():8.2f} ms  rss " + ", ".join(
                          f"{k} {v:.0f}" for k, v in sorted(rss.items())) + " MiB",
                      file=sys.stderr, flush=True)
                next_t += sample_s
            if now > limit:
                print("soak: the graph did not end by itself; interrupting it", file=sys.stderr)
                os.killpg(proc.pid, signal.SIGINT)
                proc.wait(timeout=60)
                break
            time.sleep(0.2)
    except KeyboardInterrupt:
        interrupted = True
        os.killpg(proc.pid, signal.SIGINT)
        proc.wait(timeout=60)
    finally:
        final_drift = clock.drift_ms()
        first_delay = clock.first_delay_ms()
        clock_count = clock.count
        clock.close()
        log.close()
        lock.close()
        c_summary = c_loop.stop() if c_loop is not None else None
    wall = time.monotonic() - t0
    out = (workdir / "pitch-graph.log").read_text()
    try:
        summary = json.loads(summary_json.read_text())
    except (OSError, ValueError):
        summary = {}
    return {"cmd": cmd, "minutes": minutes, "scenario": scenario, "sample_s": sample_s,
            "returncode": proc.returncode,
            "interrupted": interrupted, "wall_s": wall, "samples": samples,
            "final_drift_ms": final_drift, "first_clock_delay_ms": first_delay,
            "clock_messages": clock_count, "summary": summary, "beside": c_summary,
            "log_tail": out.splitlines()[-15:], "traceback": "Traceback (most recent" in out,
            "recording": recording_stats(summary.get("bag"))}


def recording_stats(bag: str | None) -> dict:
    """Per topic: messages the publishers sent while the recorder listened, received, written."""
    if not bag:
        return {"error": "no bag in the summary"}
    from pitch_sim_pkg import bags

    try:
        meta = bags.read_metadata_yaml(bag)
    except bags.BagError as exc:
        return {"error": str(exc)}
    written = {t["topic_metadata"]["name"]: t["message_count"] for t in meta.get("topics_with_message_count", [])}
    custom = meta.get("custom_data") or {}
    rec = {}
    key = next((k for k in custom if k.endswith("record_summary")), None)
    try:
        rec = json.loads(custom[key]) if key else {}
    except ValueError:
        pass
    topics = {}
    for name in sorted(set(written) | set(rec)):
        r = rec.get(name, {})
        topics[name] = {"published": r.get("published"), "received": r.get("received"),
                        "written": written.get(name), "lost": r.get("lost"),
                        "published_before_first": r.get("published_before_first")}
    return {"bag": bag, "topics": topics}


# --- the doc -------------------------------------------------------------------------------------
def fmt(v, nd: int = 1) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    if isinstance(v, float):
        return f"{v:.{nd}f}"
    return str(v)


def floor_rows(r: dict, vt: dict) -> list[tuple[str, str]]:
    """The floor's rows of the summary table (none if no floor was run)."""
    floors = r.get("floors") or []
    if not floors:
        return []
    late, n, share = floor_ratio(vt, floors)
    return [(f"the C floor's misses ({r['floor_min']:g} min, half before and half after, set-up "
             "A's scheduling)", f"{late} of {n} ({fmt(100.0 * (n - late) / n if n else math.nan, 3)} % within)"),
            ("ratio to the floor (the soak's share of late steps over the floor's)",
             f"{fmt(share, 2)}×" if math.isnan(share) else ratio_text(vt, pooled(floors)))]


def beside_rows(r: dict, vt: dict) -> list[tuple[str, str]]:
    """The rows of the C pacer run beside the graph (``--beside``; none without it)."""
    c = r.get("beside")
    if not c or vt.get("t0_monotonic_ns") is None:
        return []
    m = same_minutes(vt, c)
    late, n = m["floor"]["missed"], m["floor"]["published"]
    return [("the C pacer beside the graph, the same minutes (set-up A's scheduling, all along)",
             f"{late} of {n} late ({fmt(100.0 * (n - late) / n if n else math.nan, 3)} % within)"),
            ("ratio to the C pacer beside it", ratio_text(vt, m["floor"])),
            (f"misses matched (within {BURST_NS / 1e6:g} ms of one of the other's: the same burst)",
             f"{m['shared']} of the vehicle's shared with the C loop, {m['own']} its own ({m['own_woke_late']} "
             f"of them woken > 1 ms late); the C loop's "
             f"own {m['floor_own']}; by chance (the C loop's misses moved by seconds) {m['by_chance']}"
             + (" (the first 1000 of each side only)" if m["truncated"] else "")),
            *([(SLEPT_LATE_LABEL, f"the vehicle's {m['slept_late']}, the C loop's {m['floor_slept_late']}")]
              if m["slept_late"] is not None else []),
            ("the C loop's misses over time (from its start, a few seconds before the vehicle's)", miss_spread(c))]


def miss_spread(vt: dict) -> str:
    """How the misses spread over the run (of the first ones the vehicle kept, ``misses_ns``):
    the host's stalls come in bursts, so a few minutes can hold most of them and a floor measured
    in other minutes compares little."""
    misses, t0 = vt.get("misses_ns") or [], vt.get("t0_monotonic_ns")
    if not misses or t0 is None:
        return "–"
    secs = [(m[0] - t0) // 1_000_000_000 for m in misses]
    per_min = Counter(x // 60 for x in secs)
    (worst, most), = per_min.most_common(1)
    minutes = sorted(per_min[k] for k in range(max(per_min) + 1))  # with the minutes of none; lower median
    return (f"{len(set(secs))} seconds of the run hold {len(secs)} misses; the worst minute "
            f"(minute {worst + 1}) {most}, the median minute {minutes[(len(minutes) - 1) // 2]}"
            + ("" if len(secs) >= int(vt.get("missed") or 0) else " (the first ones only)"))


def section(r: dict) -> str:
    s = r["summary"]
    vt = s.get("vehicle_timing") or {}
    m = s.get("metrics") or {}
    names = sorted({n for smp in r["samples"] for n in smp["rss_mib"]})
    L = [BEGIN, "## Soak run", "",
         "Written by `scripts/soak.py`; do not edit by hand.", "",
         f"- run: `python scripts/soak.py --minutes {r['minutes']:g} --scenario {r['scenario']}"
         + (f" --sample-s {r['sample_s']:g}" if r.get("sample_s", 60.0) != 60.0 else "")
         + (f" --floor-min {r['floor_min']:g}" if r.get("floor_min", 6.0) != 6.0 else "")
         + (" --beside" if r.get("beside") else "") + "` "
         f"(**{r['minutes']:g} min** of realtime graph with recording; wall time of the whole run "
         f"{r['wall_s']:.0f} s incl. start-up and stop)",
         f"- date: {datetime.now(timezone.utc).strftime('%Y-%m-%d %H:%M UTC')}",
         f"- machine: {machine()} (shared with other work: numbers are of a loaded machine)",
         f"- {r.get('ran_from') or made_from()}"
         + ("" if r.get("ran_from") in (None, made_from()) else
            f" (the tree changed during the run: now {made_from()})"),
         f"- pitch-graph exit status {r['returncode']}"
         + ("; interrupted by Ctrl-C" if r["interrupted"] else "")
         + ("; **a traceback was printed**" if r["traceback"] else "; no traceback"), ""]
    if r["minutes"] < 30:
        L += [f"This is a SHORT run ({r['minutes']:g} min), made to check the script. The 30-minute "
              "soak (`python scripts/soak.py --minutes 30`) has not been run yet.", ""]
    L += ["### Per sample", "",
          "| wall (s) | sim time (s) | drift sim − wall (ms) | "
          + " | ".join(f"RSS {n} (MiB)" for n in names) + " |",
          "|---:|---:|---:|" + "---:|" * len(names)]
    for smp in r["samples"]:
        L.append(f"| {smp['t_wall_s']:.0f} | {fmt(smp['sim_s'], 3)} | {fmt(smp['drift_ms'], 2)} | "
                 + " | ".join(fmt(smp["rss_mib"].get(n)) for n in names) + " |")
    if not r["samples"]:
        L.append("| (no sample: the run was shorter than one sampling period) |")
    L += ["", "### Summary", ""]
    def growth(first: dict, last: dict) -> list[str]:
        a, b = first["rss_mib"], last["rss_mib"]
        span_min = (last["t_wall_s"] - first["t_wall_s"]) / 60.0
        return [f"{n} {b[n] - a[n]:+.1f} MiB ({(b[n] - a[n]) / span_min:+.2f} MiB/min)"
                for n in names if n in a and n in b and span_min > 0]

    smp = r["samples"]
    whole = growth(smp[0], smp[-1]) if len(smp) >= 2 else []
    # the second half apart: start-up growth (buffers filling) is not a leak
    late = growth(smp[len(smp) // 2], smp[-1]) if len(smp) >= 3 else []
    rows = [
        ("simulated time", fmt(vt.get("sim_time_s"), 3) + " s"),
        ("wall time of the vehicle loop", fmt(vt.get("wall_time_s"), 3) + " s"),
        ("real-time factor (vehicle)", fmt(vt.get("rtf"), 6)),
        ("clock drift at the end (sim − wall, from /clock; from the least delayed of the first "
         f"{ClockWatch.REF_S:g} s of messages)", fmt(r["final_drift_ms"], 2) + " ms"),
        ("the first /clock message's delay over that one (start-up, not drift)",
         fmt(r.get("first_clock_delay_ms"), 2) + " ms"),
        ("steps published", fmt(vt.get("published"))),
        ("deadline misses (published > 1 ms after the deadline)",
         f"{fmt(vt.get('missed'))} ({fmt(vt.get('within_deadline_pct'), 3)} % within)"),
        *floor_rows(r, vt),
        ("the misses over time", miss_spread(vt)),
        *beside_rows(r, vt),
        ("lateness p50 / p99 / max", f"{fmt(vt.get('lateness_p50_us'), 0)} / {fmt(vt.get('lateness_p99_us'), 0)} / "
                                      f"{fmt(vt.get('lateness_max_us'), 0)} µs"),
        ("samples missed by the metrics node", fmt(m.get("samples_missed"))),
        ("stale road / brake steps", f"{fmt(m.get('stale_road_steps'))} / {fmt(m.get('stale_brake_steps'))}"),
        ("RSS change first → last sample", ", ".join(whole) or "–"),
        ("RSS change over the second half of the samples", ", ".join(late) or "–"),
        ("CPU (% of a core)", ", ".join(f"{k} {fmt(v, 0)}" for k, v in (s.get("cpu_percent") or {}).items()) or "–"),
    ]
    L += ["| measure | value |", "|---|---|"] + [f"| {a} | {b} |" for a, b in rows]
    rec = r["recording"]
    L += ["", "### Messages published vs recorded", ""]
    if "error" in rec:
        L.append(f"Not available: {rec['error']}")
    else:
        L += [f"Bag `{Path(rec['bag']).name}`. *published*: the publishers' sequence numbers from the "
              "first to the last message the recorder received (rmw message info); *lost* = published "
              "− received; *before first*: published before the recorder's subscription matched.", "",
              "| topic | published | received | written | lost | before first |",
              "|---|---:|---:|---:|---:|---:|"]
        for t, v in rec["topics"].items():
            L.append(f"| {t} | {fmt(v['published'])} | {fmt(v['received'])} | {fmt(v['written'])} | "
                     f"{fmt(v['lost'])} | {fmt(v['published_before_first'])} |")
    L += ["", END]
    return "\n".join(L)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="soak.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--minutes", type=float, default=30.0, help="length of the run (default 30)")
    p.add_argument("--scenario", default="ride", choices=("ride", "braking"), help="default ride")
    p.add_argument("--sample-s", type=float, default=60.0, help="sampling period (default 60 s)")
    p.add_argument("--workdir", help="keep the run here (default: a new temporary directory)")
    p.add_argument("--json", help="also write the raw results here")
    p.add_argument("--no-doc", action="store_true", help="do not rewrite docs/RELIABILITY.md")
    p.add_argument("--floor-min", type=float, default=6.0,
                   help="the C floor's total length, half before and half after (default 6; 0: none)")
    p.add_argument("--beside", action="store_true",
                   help="also run the C pacer beside the graph all along (set-up A's scheduling): "
                        "its misses in the same minutes, matched with the vehicle's")
    a = p.parse_args(argv)
    if not (a.minutes > 0 and math.isfinite(a.minutes)):
        print(f"soak.py: --minutes {a.minutes:g} must be > 0", file=sys.stderr)
        return 2
    if not (a.sample_s > 0 and math.isfinite(a.sample_s)):
        print(f"soak.py: --sample-s {a.sample_s:g} must be > 0", file=sys.stderr)
        return 2
    workdir = Path(a.workdir) if a.workdir else Path(tempfile.mkdtemp(prefix="pitch_soak_"))
    workdir.mkdir(parents=True, exist_ok=True)
    if not (a.floor_min >= 0 and math.isfinite(a.floor_min)):
        print(f"soak.py: --floor-min {a.floor_min:g} must be >= 0", file=sys.stderr)
        return 2
    ran_from = made_from()  # the tree that runs; said again at the end if it changed meanwhile
    floors = [floor_run(a.floor_min / 2)] if a.floor_min > 0 else []
    r = run_soak(a.minutes, a.scenario, a.sample_s, workdir, a.beside)
    if a.floor_min > 0:
        floors.append(floor_run(a.floor_min / 2))
    r.update(floors=floors, floor_min=a.floor_min, ran_from=ran_from)
    if a.json:
        Path(a.json).write_text(json.dumps(r, indent=1, default=str))
    text = section(r)
    print(text)
    if not a.no_doc:
        DOC.write_text(replace_section(ensure_doc(), BEGIN, END, text))
        print(f"soak: wrote the soak section of {DOC}", file=sys.stderr)
    print(f"soak: run directory {workdir}", file=sys.stderr)
    return 0 if r["returncode"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
