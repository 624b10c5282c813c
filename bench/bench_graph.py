"""Benchmark of the node graph as users run it (pitch-graph: road, brake, metrics, vehicle and
the recorder), over DDS between real processes. Prints ONE Markdown section.

- realtime (ride scenario, 1 kHz, recording on) for --duration-s (default 60 s): RTF, % of the
  steps published within 1 ms of their deadline, lateness and publish-interval p50/p99/max
  (measured in the vehicle process), /sprung/pitch latency from the step's deadline (its stamp on
  the wall clock) to receipt in another process, CPU per node;
- lockstep (braking scenario, recording on, flow control): throughput as a multiple of real time,
  with the loss check (every sample reached the metrics node and the bag), side by side with the
  same run recording every topic but /sprung/pitch and with no recorder.

    python bench/bench_graph.py [--duration-s 60] [--lockstep-runs 2]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from pitch_sim_pkg.contract.topics import PITCH_TOPIC, RECORD_TOPICS
from pitch_sim_pkg.domain_lock import claim_domain
from pitch_sim_pkg.nodes.realtime import READER_DDS_FIFO

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LISTENER = os.path.join(ROOT, "tests", "graph_helpers.py")
FLOOR = os.path.join(ROOT, "bench", "pacing_floor.py")


def _env(domain: int) -> dict:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONUNBUFFERED="1")
    return env


def run_graph(args: list[str], env: dict, timeout_s: float) -> tuple[dict, str]:
    d = tempfile.mkdtemp(prefix="bench_graph_")
    summary = os.path.join(d, "summary.json")
    cmd = ["pitch-graph", *args, "--quiet", "--summary-json", summary, "--run-dir", d,
           "--bag-dir", os.path.join(d, "bags")]
    p = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout_s)
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {p.returncode}:\n{p.stdout[-3000:]}\n{p.stderr[-3000:]}")
    with open(summary, encoding="utf-8") as fh:
        return json.load(fh), p.stdout


def recorded_counts(res: dict) -> dict[str, int]:
    """Per-topic message counts in the run's bag (rosbag2 metadata.yaml); {} without a bag."""
    import yaml

    bag = res.get("bag")
    if not bag or not os.path.isfile(os.path.join(bag, "metadata.yaml")):
        return {}
    with open(os.path.join(bag, "metadata.yaml"), encoding="utf-8") as fh:
        info = yaml.safe_load(fh)["rosbag2_bagfile_information"]
    return {t["topic_metadata"]["name"]: int(t["message_count"]) for t in info["topics_with_message_count"]}


def pct(a, q):
    return float(np.percentile(a, q)) if len(a) else float("nan")


def floor(duration_s: float, mode: str, impl: str = "python") -> dict:
    """bench/pacing_floor.py: the vehicle's pacer alone (or the same loop in C), this minute."""
    p = subprocess.run([sys.executable, FLOOR, "--duration-s", str(duration_s), "--mode", mode,
                        "--impl", impl], capture_output=True, text=True, timeout=duration_s + 60)
    if p.returncode != 0:
        raise RuntimeError(f"pacing_floor.py --impl {impl} failed: {p.stderr.strip()}")
    return json.loads(p.stdout)


def _pids_named(comm: str) -> list[int]:
    pids = []
    for d in os.listdir("/proc"):
        try:
            if d.isdigit() and open(f"/proc/{d}/comm", encoding="utf-8").read().strip() == comm:
                pids.append(int(d))
        except OSError:
            pass  # a process that ended meanwhile
    return pids


def stepping_cpu() -> int | None:
    """The CPU pitch-graph gives the vehicle's stepping thread with ``cpu -2`` (the last one),
    None on a one-CPU machine."""
    cpus = sorted(os.sched_getaffinity(0))
    return cpus[-1] if len(cpus) >= 2 else None


def _off(cpu: int | None):
    """A preexec_fn keeping a process (and every thread it starts) off ``cpu``, or None."""
    if cpu is None:
        return None
    others = set(os.sched_getaffinity(0)) - {cpu}
    return lambda: os.sched_setaffinity(0, others)


def _listen(out: str, env: dict, duration_s: float, probe_fifo: int, off_cpu: int | None):
    """The latency probe: another process stamping each /sprung/pitch on receipt; its Fast DDS
    threads at SCHED_FIFO 1 as pitch_sim's own readers' (docs/NODES.md: a subscriber of the
    realtime vehicle), or at ``probe_fifo`` with the whole process."""
    return subprocess.Popen([sys.executable, LISTENER, "listen", "--out", out, "--qos", "default",
                             "--executor", "events", "--fifo", str(probe_fifo), "--dds-fifo",
                             str(probe_fifo or READER_DDS_FIFO),
                             "--duration-s", str(duration_s)], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            preexec_fn=_off(off_cpu))


def _stop(proc: subprocess.Popen, timeout_s: float = 30.0) -> None:
    proc.send_signal(2)
    try:
        proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def loaded_floor(duration_s: float, env: dict, mode: str = "isolated") -> dict | None:
    """The C loop while a graph runs: what the set-up could reach at best with the stepping loop
    in C, the graph's load (recording, the latency probe) and the host's answer to it staying;
    Python and the GIL go.

    ``isolated`` (set-up B): busy-waiting alone on the stepping CPU, the graph on the others
    (None on a one-CPU machine); ``fifo`` (set-up A): SCHED_FIFO 10, sleep + spin, the graph on
    every CPU. The graph's own vehicle runs unpinned at normal scheduling.
    """
    cpu = stepping_cpu() if mode == "isolated" else None
    if mode == "isolated" and cpu is None:
        return None
    d = tempfile.mkdtemp(prefix="bench_loaded_")
    graph = subprocess.Popen(
        ["pitch-graph", "ride", "--mode", "realtime", "--duration-s", str(duration_s + 60), "--quiet",
         "--run-dir", d, "--bag-dir", os.path.join(d, "bags"),
         "--set", "vehicle_node.cpu=-1", "--set", "vehicle_node.fifo_priority=0"],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, preexec_fn=_off(cpu))
    listener = _listen(os.path.join(d, "pitch.json"), env, duration_s + 90, 0, cpu)
    try:
        deadline = time.monotonic() + 30.0
        while not _pids_named("vehicle_node"):  # bounded: the graph is up once its vehicle is
            if graph.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError("loaded floor: the graph did not start its vehicle within 30 s")
            time.sleep(0.1)
        time.sleep(3.0)  # the vehicle's start-up (imports, discovery) is not the load we want
        return floor(duration_s, mode, "c")
    finally:
        _stop(graph)
        _stop(listener)


def realtime(duration_s: float, env: dict, extra: list[str] | None = None,
             probe_fifo: int = 0, off_cpu: int | None = None) -> dict:
    """A realtime ride run (recording on) with the latency probe; ``off_cpu``: a CPU the probe
    stays off (set-up B's stepping CPU, as on a machine that isolates it)."""
    d = tempfile.mkdtemp(prefix="bench_listen_")
    out = os.path.join(d, "pitch.json")
    listener = _listen(out, env, duration_s + 30, probe_fifo, off_cpu)
    try:
        res, stdout = run_graph(["ride", "--mode", "realtime", "--duration-s", str(duration_s), *(extra or [])], env,
                                timeout_s=duration_s + 120)
    finally:
        _stop(listener)
    vt = res["vehicle_timing"]
    with open(out, encoding="utf-8") as fh:
        r = json.load(fh)
    stamp = np.array(r["stamp_ns"], dtype=np.int64)
    recv = np.array(r["recv_ns"], dtype=np.int64)
    lat_us = (recv - (vt["t0_wall_ns"] + stamp)) / 1000.0
    counts = recorded_counts(res)
    return {"res": res, "vt": vt, "lat_us": lat_us, "received": len(stamp), "counts": counts}


class CBeside:
    """The C pacer (bench/pacing_floor.c) running beside something else, in set-up A's scheduling
    (SCHED_FIFO 10, sleep + 200 us spin, no pinning) until :meth:`stop`: the same minutes and
    the same load as the graph it runs beside, so a miss of one can be matched with the other's
    (bench_realtime_floor.same_minutes)."""

    def __init__(self, max_s: float) -> None:
        from pacing_floor import c_binary  # same directory: bench/

        self._proc = subprocess.Popen([c_binary(), str(max_s), "200", "10", "-1", "0"],
                                      stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    @property
    def pid(self) -> int:
        """Its process id, which is its one thread's id (a scheduler trace names it so)."""
        return self._proc.pid

    def stop(self) -> dict:
        """Stop it (SIGINT: it prints the steps run so far) and return its summary (misses_ns on
        time.monotonic_ns)."""
        self._proc.send_signal(2)
        out, err = self._proc.communicate(timeout=60)
        if self._proc.returncode != 0 or not out.strip():
            raise RuntimeError(f"the C pacer beside the graph failed: {err.strip()}")
        return json.loads(out)


def beside(duration_s: float, env: dict, extra: list[str] | None = None) -> dict:
    """A realtime run (:func:`realtime`) with the C pacer running beside it all along
    (:class:`CBeside`). Returns realtime()'s dict and ``floor``: the C loop's summary."""
    c = CBeside(duration_s + 600.0)  # longer than the run: stopped once the graph is done
    try:
        run = realtime(duration_s, env, extra)
    finally:
        c_summary = c.stop()
    return dict(run, floor=c_summary)


def lockstep(extra: list[str], env: dict) -> dict:
    res, stdout = run_graph(["braking", "--mode", "lockstep", *extra], env, timeout_s=300)
    return {"res": res, "vt": res["vehicle_timing"], "counts": recorded_counts(res)}


def fmt(v, spec=".3g"):
    return "n/a" if v is None or (isinstance(v, float) and not np.isfinite(v)) else format(v, spec)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration-s", type=float, default=60.0, help="realtime run length (s)")
    ap.add_argument("--lockstep-runs", type=int, default=2)
    ap.add_argument("--graph-arg", action="append", default=[], help="extra pitch-graph argument (realtime run)")
    a = ap.parse_args()
    domain, _lock = claim_domain()  # the tests' lock files: no other run shares the domain
    env = _env(domain)
    lines = ["## Node graph (bench/bench_graph.py)", ""]
    lines.append("The graph as `pitch-graph` runs it: road_profile_node, brake_node, metrics_node, "
                 "vehicle_node and pitch-record, one process each, Fast DDS on localhost, every node "
                 "but the vehicle on rclpy's EventsExecutor. Latency probe: another process "
                 "(tests/graph_helpers.py listen, EventsExecutor, default reliable QoS) that stamps "
                 "each /sprung/pitch on receipt. Shared 2-core VM: before each graph run, the "
                 "platform's floor: the vehicle's pacer alone with nothing to do, in Python and "
                 "in C (bench/pacing_floor.py, same scheduling), each for a third of the run's length.")
    lines.append("")
    # --- realtime: the two scheduling set-ups side by side, each after its floor ---
    variants = [("A: `cpu -1` (scenario default): SCHED_FIFO 10, sleep + 200 us spin", "fifo", ["--set", "vehicle_node.cpu=-1"]),
                ("B: `cpu -2`: a CPU of its own, busy-wait, nice -10", "isolated", ["--set", "vehicle_node.cpu=-2"])]
    runs = []
    for name, mode, extra in variants:
        fl = floor(a.duration_s / 3, mode)
        fl_c = floor(a.duration_s / 3, mode, "c")
        rt = realtime(a.duration_s, env, extra + a.graph_arg,
                      off_cpu=stepping_cpu() if mode == "isolated" else None)
        runs.append((name, (fl, fl_c), rt))
    loaded = loaded_floor(a.duration_s / 3, env)
    probe_rt = realtime(a.duration_s / 2, env, variants[0][2] + a.graph_arg, probe_fifo=5)

    def trio(d, key):
        return " / ".join(fmt(d[f"{key}_{q}_us"], ".0f") for q in ("p50", "p99", "max"))

    def lat3(lat):
        return (f"{fmt(pct(lat, 50), '.0f')} / {fmt(pct(lat, 99), '.0f')} / "
                f"{fmt(float(np.max(lat)) if lat.size else float('nan'), '.0f')}")

    lines += [f"### Realtime, ride scenario (Eq. 1, class B road, 70 km/h), {a.duration_s:g} s each, recording on", "",
              "| measure | " + " | ".join(n for n, _, _ in runs) + " | goal |",
              "|---|" + "---|" * len(runs) + "---|"]

    def row(label, cells, goal=""):
        lines.append(f"| {label} | " + " | ".join(cells) + f" | {goal} |")

    def floor_cell(fl: dict) -> str:
        return (f"{fmt(fl['within_deadline_pct'], '.3f')} % of {fl['published']}; {fl['woke_late']}; "
                f"{fmt(fl['wake_max_us'], '.0f')} us")

    row("floor, Python pacer alone: steps within 1 ms; woke > 1 ms late; wake max",
        [floor_cell(fl[0]) for _, fl, _ in runs])
    row("floor, the same loop in C alone: steps within 1 ms; woke > 1 ms late; wake max",
        [floor_cell(fl[1]) for _, fl, _ in runs])
    row("RTF (sim time / wall time)", [fmt(rt["vt"]["rtf"], ".6f") for _, _, rt in runs], "1")
    row("steps published within 1 ms of their deadline",
        [f"{fmt(rt['vt']['within_deadline_pct'], '.3f')} % ({rt['vt']['missed']} of {rt['vt']['published']} late)"
         for _, _, rt in runs], ">= 99.9 %")
    row("of those late: woken > 1 ms late (after the spin: catch-up steps and GIL waits too)",
        [str(rt["vt"].get("woke_late")) for _, _, rt in runs])
    row("sleeps that returned > 1 ms late (the OS / host; timed as the C floor times its wake-ups)",
        [str(rt["vt"].get("slept_late", "–")) for _, _, rt in runs])
    row("wake-up lateness p50 / p99 / max (us)", [trio(rt["vt"], "wake") for _, _, rt in runs])
    row("publish lateness p50 / p99 / max (us)", [trio(rt["vt"], "lateness") for _, _, rt in runs])
    row("publish interval p50 / p99 / max (us)", [trio(rt["vt"], "interval") for _, _, rt in runs], "p99 jitter <= 200 us")
    row("/sprung/pitch latency deadline -> receipt, probe at normal priority, p50 / p99 / max (us)",
        [f"{lat3(rt['lat_us'])} ({rt['received']} msgs)" for _, _, rt in runs], "p99 < 1000 us")
    row("/sprung/pitch recorded / steps",
        [f"{rt['counts'].get('/sprung/pitch')} / {rt['vt']['steps'] + 1}" for _, _, rt in runs])
    row("metrics: samples missed", [str(rt["res"]["metrics"].get("samples_missed")) for _, _, rt in runs], "0")
    row("CPU % of a core: vehicle / metrics / recorder / road / brake",
        [" / ".join(fmt(rt["res"]["cpu_percent"].get(k), ".1f") for k in
                    ("vehicle_node", "metrics_node", "recorder", "road_profile_node", "brake_node"))
         for _, _, rt in runs])
    lines.append("")
    if loaded is not None:
        lines.append(f"Loaded floor: the C loop busy-waiting alone on CPU {loaded['cpu']} (set-up B's "
                     f"placement, no Python, no GIL) while the graph runs on the other CPUs, "
                     f"{a.duration_s / 3:g} s: {floor_cell(loaded)} (steps within 1 ms; woke > 1 ms late; "
                     "wake max).")
        lines.append("")
    pv = probe_rt["vt"]
    lines.append(f"Latency with the probe at SCHED_FIFO 5 (as a latency-sensitive user node would run), "
                 f"set-up A, {a.duration_s / 2:g} s: p50 / p99 / max {lat3(probe_rt['lat_us'])} us "
                 f"({probe_rt['received']} messages); that run's steps within 1 ms: "
                 f"{fmt(pv['within_deadline_pct'], '.3f')} %.")
    lines.append("")
    # --- lockstep ---
    variants = [
        ("recording (default: every topic, /sprung/pitch included)", []),
        ("old default: every topic but /sprung/pitch (--record-topics)",
         ["--record-topics", *(t for t in RECORD_TOPICS if t != PITCH_TOPIC)]),
        ("no recorder", ["--no-record"]),
    ]
    lines += ["### Lockstep, braking scenario (Eq. 20, 100 km/h to V < 1 m/s), flow control", "",
              "| variant | throughput (x real time), runs | samples missed (metrics) | in the bag / steps | CPU % vehicle / metrics / recorder |",
              "|---|---|---|---|---|"]
    lossy = []  # (variant, what) of every run that lost samples
    for name, extra in variants:
        rtfs, missed, cnt, cpus = [], [], "", ""
        for _ in range(a.lockstep_runs):
            ls = lockstep(extra, env)
            rtfs.append(ls["vt"]["rtf"])
            missed.append(ls["res"]["metrics"].get("samples_missed"))
            c = ls["counts"]
            n_steps = ls["vt"]["steps"] + 1
            n_batches = -(-n_steps // 50)  # pitch-graph's lockstep batch_size
            if missed[-1] != 0:
                lossy.append((name, f"metrics missed {missed[-1]}"))
            if c and c.get("/vehicle/state_batch") != n_batches:
                lossy.append((name, f"bag has {c.get('/vehicle/state_batch')} of {n_batches} batches"))
            if c and PITCH_TOPIC in c and c[PITCH_TOPIC] != n_steps:
                lossy.append((name, f"bag has {c[PITCH_TOPIC]} of {n_steps} /sprung/pitch samples"))
            cnt = (f"/sprung/pitch {c.get('/sprung/pitch', 'not recorded')}; state batches "
                   f"{c.get('/vehicle/state_batch')} of {n_batches} ({n_steps} samples)" if c else "no bag")
            cp = ls["res"]["cpu_percent"]
            cpus = " / ".join(fmt(cp.get(k), ".0f") for k in ("vehicle_node", "metrics_node", "recorder"))
        lines.append(f"| {name} | {', '.join(fmt(r, '.2f') for r in rtfs)} | {missed} | {cnt} | {cpus} |")
    lines.append("")
    lines.append("Throughput is sim time / wall time of the vehicle's stepping loop (start-up excluded). "
                 + ("Every run: every step reached the metrics node (samples missed = 0) and the bag."
                    if not lossy else "Runs that lost samples: " + "; ".join(f"{n}: {w}" for n, w in lossy) + "."))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
