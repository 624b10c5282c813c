"""Helpers of the fault suite (tests/test_faults.py): the live graph, the in-process monitor that
checks every published value is finite, message injection, test bags, CLI runs.

Every wait is bounded and waits for something observable (a log line, a message, a process
exit), never a fixed sleep.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

from pitch_msgs_pkg.msg import ConsumerProgress, VehicleStateBatch

from graph_helpers import InProcessNode
from procs import RosProcess
from pitch_sim_pkg.contract.clock import STEP_NS, stamp_from_step, stamp_to_s
from pitch_sim_pkg.contract.fields import vehicle_state_fields
from pitch_sim_pkg.contract.topics import (
    BRAKE_TOPIC, GRAPH_TOPICS, METRICS_TOPIC, PITCH_TOPIC, PROGRESS_TOPIC, ROAD_TOPIC, STATE_BATCH_TOPIC, STATE_TOPIC)
from pitch_sim_pkg.nodes.qos import control_qos, latched_qos, stream_qos
from pitch_sim_pkg.nodes.vehicle_wire import WireReader

#: header.frame_id of the VehicleState messages this process injects (the vehicle's is "sprung_cg"),
#: so the monitor can tell them from the graph's own.
INJECTED_FRAME = "fault_injection"

#: VehicleState fields documented as NaN when meaningful nothing exists (MODEL/VehicleState.msg).
STATE_NAN_ALLOWED = ("brake_demand_time",)

#: The shared realtime graph: 36 km/h on a class B road, a light brake demand at t = 0 (the
#: truck decelerates slowly, so the brake program is live all along), short road segments so
#: that a stuck road shows as stale within a second; metrics takes /sprung/pitch too (an input
#: of its own, with faults of its own).
GRAPH_PARAMS = """
vehicle_node:
  ros__parameters: {mode: realtime, model: eq20, initial_speed_kmh: 36.0, end: none, nice: 0}
road_profile_node:
  ros__parameters: {road: B, look_ahead_m: 12.0, segment_length_m: 2.0, length_m: 3000.0}
brake_node:
  ros__parameters: {demand_time_s: 0.0, reaction_lag_s: 0.1, target_pressure_kpa: 5.0, lease_s: 0.5}
metrics_node:
  ros__parameters: {publish_rate_hz: 20.0, window_s: 2.0, pitch_source: topic}
"""

#: Graph nodes in start order, with the log line that says each is up.
NODES = ("road_profile_node", "brake_node", "metrics_node", "vehicle_node")
READY = {"road_profile_node": r"road B", "brake_node": r"brake program:",
         "metrics_node": None, "vehicle_node": r"vehicle I S1",
         "recorder": r"pitch-record: bag "}


def traceback_in(text: str) -> bool:
    return "Traceback (most recent call last)" in text


# --- processes ----------------------------------------------------------------------------------
def wait_after(proc: RosProcess, mark: int, pattern: str, timeout_s: float) -> str | None:
    """The first output line after line ``mark`` matching ``pattern`` within ``timeout_s``
    (None on timeout); unlike RosProcess.wait_for it ignores what was printed before ``mark``."""
    rx = re.compile(pattern)
    deadline = time.monotonic() + timeout_s
    seen = mark
    with proc._cond:  # noqa: SLF001 - same test package
        while True:
            for line in proc._lines[seen:]:  # noqa: SLF001
                if rx.search(line):
                    return line
            seen = len(proc._lines)  # noqa: SLF001
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            proc._cond.wait(min(left, 0.1))  # noqa: SLF001


def mark(proc: RosProcess) -> int:
    with proc._cond:  # noqa: SLF001
        return len(proc._lines)  # noqa: SLF001


def lines_after(proc: RosProcess, start: int) -> list[str]:
    with proc._cond:  # noqa: SLF001
        return list(proc._lines[start:])  # noqa: SLF001


class LiveGraph:
    """road, brake, metrics, vehicle and the recorder as separate processes (no launcher: it
    would stop the whole graph when one node dies), each restartable."""

    def __init__(self, env: dict[str, str], workdir: Path) -> None:
        self.env = env
        self.dir = workdir
        self.params = workdir / "params.yaml"
        self.params.write_text(GRAPH_PARAMS)
        self.procs: dict[str, RosProcess] = {}
        self.dead: list[RosProcess] = []  # killed or stopped processes, for the final checks
        self.bags: list[Path] = []
        self.crashed_bags: list[Path] = []
        self.silent_bags: list[Path] = []  # of a recorder stopped because it received nothing

    def cmd(self, name: str) -> list[str]:
        if name == "recorder":
            bag = self.dir / f"bag{len(self.bags)}"
            self.bags.append(bag)
            return ["pitch-record", "-o", str(bag)]
        return [name, "--ros-args", "--params-file", str(self.params)]

    def start(self, name: str, timeout_s: float = 60.0, extra_env: dict[str, str] | None = None) -> RosProcess:
        proc = RosProcess(self.cmd(name), env={**self.env, **(extra_env or {})}, stop_timeout_s=20.0)
        self.procs[name] = proc
        if READY.get(name):
            proc.wait_for(READY[name], timeout_s)
        return proc

    def kill(self, name: str) -> None:
        proc = self.procs.pop(name)
        proc.kill()
        self.dead.append(proc)
        if name == "recorder":
            self.crashed_bags.append(self.bags[-1])

    def stop(self, name: str) -> int:
        """SIGINT one process; its exit code."""
        proc = self.procs.pop(name)
        self.dead.append(proc)
        return proc.stop()

    def alive(self) -> dict[str, bool]:
        return {n: p.proc.poll() is None for n, p in self.procs.items()}

    def stop_all(self) -> dict[str, int]:
        """SIGINT in the launcher's order (vehicle first, recorder last); exit codes."""
        codes = {}
        for name in ("vehicle_node", "brake_node", "road_profile_node", "metrics_node", "recorder"):
            p = self.procs.pop(name, None)
            if p is not None:
                codes[name] = p.stop()
                self.dead.append(p)
        return codes


# --- the monitor ---------------------------------------------------------------------------------
@dataclass
class Seen:
    count: int = 0
    nonfinite: list = field(default_factory=list)  # (what, field, value), the first few


class Monitor(InProcessNode):
    """The test process on the graph: subscribes to /sprung/pitch, /vehicle/state,
    /metrics/ride, /road/profile and /brake/command and checks that every value published by
    the graph is finite; publishes the malformed messages."""

    def __init__(self, name: str) -> None:
        # The EventsExecutor and /sprung/pitch read raw: this process took ~43 % of a core with
        # a SingleThreadedExecutor on the 1 kHz topics, the graph ~1.2 cores in all, more than a
        # slow 2-core host has to spare (a restarted metrics node then never caught up).
        super().__init__(name, events=True)
        self.wire = WireReader()

    def __enter__(self) -> "Monitor":
        super().__enter__()
        from pitch_msgs_pkg.msg import BrakeCommand, RideMetrics, RoadProfile, SprungPitch, VehicleState

        self.lock = threading.Lock()
        self.pitch = Seen()
        self.state = Seen()
        self.metrics = Seen()
        self.last_pitch: Any = None
        self.last_state: Any = None
        self.last_metrics: Any = None
        self.last_road: Any = None
        self.last_brake: Any = None
        self.state_fields = tuple(f for f in vehicle_state_fields() if f not in STATE_NAN_ALLOWED)
        n = self.node
        n.create_subscription(SprungPitch, PITCH_TOPIC, self._on_pitch_bytes, stream_qos(1000), raw=True)
        n.create_subscription(VehicleState, STATE_TOPIC, self._on_state, stream_qos(100))
        n.create_subscription(RideMetrics, METRICS_TOPIC, self._on_metrics, stream_qos(100))
        n.create_subscription(RoadProfile, ROAD_TOPIC, self._on_road, latched_qos(100))
        n.create_subscription(BrakeCommand, BRAKE_TOPIC, self._on_brake, latched_qos(1))
        self.publishers: list[Any] = []
        self.injecting: set[str] = set()  # topics this process publishes on now
        self.road_max_index = -1  # the highest segment index the road node published
        return self

    def _spin(self) -> None:
        # spin_once in a loop that survives an exception: destroying a publisher (its QoS event
        # handlers are waitables) while the executor waits can raise in this thread, and a dead
        # executor would look like a graph that stopped publishing.
        self.spin_errors: list[str] = []
        while self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.1)
            except Exception as exc:  # noqa: BLE001 - recorded, spinning goes on
                if not self.context.ok():
                    break
                if len(self.spin_errors) < 10:
                    self.spin_errors.append(f"{type(exc).__name__}: {exc}")

    # callbacks (executor thread)
    def _on_pitch_bytes(self, data: bytes) -> None:
        self._on_pitch(self.wire.pitch(data))

    def _on_pitch(self, m: Any) -> None:
        self.pitch.count += 1
        for f in ("pitch", "pitch_rate", "pitch_accel"):
            v = getattr(m, f)
            if not math.isfinite(v) and len(self.pitch.nonfinite) < 10:
                self.pitch.nonfinite.append(("/sprung/pitch", f, v, m.step))
        self.last_pitch = m

    def _on_state(self, m: Any) -> None:
        if m.header.frame_id == INJECTED_FRAME:
            return  # this process's own malformed message, not the graph's
        self.state.count += 1
        for f in self.state_fields:
            v = getattr(m, f)
            if isinstance(v, float) and not math.isfinite(v) and len(self.state.nonfinite) < 10:
                self.state.nonfinite.append(("/vehicle/state", f, v, m.step))
        self.last_state = m

    def _on_metrics(self, m: Any) -> None:
        self.metrics.count += 1
        c = m.cumulative
        if c.sample_count > 0:
            for f in ("rms_pitch_accel", "rms_vertical_accel", "dlc_front", "dlc_rear",
                      "rms_travel_front", "rms_travel_rear", "peak_pitch"):
                v = getattr(c, f)
                if not math.isfinite(v) and len(self.metrics.nonfinite) < 10:
                    self.metrics.nonfinite.append(("/metrics/ride", f"cumulative.{f}", v, c.sample_count))
        self.last_metrics = m

    def _on_road(self, m: Any) -> None:
        if ROAD_TOPIC not in self.injecting:
            self.road_max_index = max(self.road_max_index, m.segment_index)
        if self.publishers:
            return  # while this process injects, its own segments must not count as the road's
        if self.last_road is None or m.segment_index >= self.last_road.segment_index:
            self.last_road = m

    def _on_brake(self, m: Any) -> None:
        if not self.publishers:  # not while this process injects its own commands
            self.last_brake = m

    # queries
    def sim_time(self) -> float:
        s = self.last_state
        return -1.0 if s is None else stamp_to_s(s.header.stamp)

    def nonfinite(self) -> list:
        return self.pitch.nonfinite + self.state.nonfinite + self.metrics.nonfinite

    def wait_pitch(self, n: int, timeout_s: float) -> int:
        """Wait for ``n`` more /sprung/pitch messages; returns how many came."""
        start = self.pitch.count
        deadline = time.monotonic() + timeout_s
        while self.pitch.count - start < n and time.monotonic() < deadline:
            time.sleep(0.02)
        return self.pitch.count - start

    def wait_sim(self, dt_s: float, timeout_s: float) -> bool:
        """Wait until the vehicle's simulation time advanced by ``dt_s`` (from /vehicle/state)."""
        t0 = self.sim_time()
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            t = self.sim_time()
            if t0 >= 0 and t >= t0 + dt_s:
                return True
            if t0 < 0:
                t0 = t
            time.sleep(0.02)
        return False

    # injection
    def publish(self, msg_type: Any, topic: str, qos: Any,
                msgs: Sequence[Any] | Callable[[], Sequence[Any]],
                min_subscribers: int = 1, timeout_s: float = 15.0) -> Any:
        """Publish ``msgs`` on ``topic`` once matched with every subscriber the graph shows
        (at least ``min_subscribers`` besides this process's own); returns the publisher
        (keep it until the effect was seen: a reliable writer destroyed at once may drop).
        ``msgs`` may be a function giving them, called once matched (messages made from the
        graph's latest state)."""
        pub = self.node.create_publisher(msg_type, topic, qos)
        self.publishers.append(pub)
        self.injecting.add(topic)
        own = 1 if topic in (PITCH_TOPIC, STATE_TOPIC, METRICS_TOPIC,
                             ROAD_TOPIC, BRAKE_TOPIC) else 0
        self.wait_until(lambda: pub.get_subscription_count() >= max(
            min_subscribers + own, self.node.count_subscribers(topic)), timeout_s,
            f"subscribers of {topic}")
        if callable(msgs):
            msgs = msgs()
        for m in msgs:
            pub.publish(m)
        self.last_sent = (pub, list(msgs))
        return pub

    def resend(self) -> None:
        """Publish the last injected messages again (same publisher)."""
        pub, msgs = self.last_sent
        for m in msgs:
            pub.publish(m)

    def drop_publishers(self) -> None:
        for pub in self.publishers:
            self.node.destroy_publisher(pub)
        self.publishers.clear()
        self.injecting.clear()


def copy_msg(msg: Any) -> Any:
    """A field-by-field copy of a ROS message (nested messages and arrays copied)."""
    out = type(msg)()
    for name in msg.get_fields_and_field_types():
        v = getattr(msg, name)
        if hasattr(v, "get_fields_and_field_types"):
            v = copy_msg(v)
        elif isinstance(v, (list, tuple)) or hasattr(v, "tolist"):
            v = list(v.tolist() if hasattr(v, "tolist") else v)
        setattr(out, name, v)
    return out


# --- bags ------------------------------------------------------------------------------------------
def make_bag(path: Path, steps: int = 3000) -> Path:
    """A small valid pitch_sim bag (SprungPitch, VehicleState, VehicleStateBatch) written with the
    project's BagWriter and rclpy serialization; no DDS."""
    from rclpy.serialization import serialize_message

    from pitch_msgs_pkg.msg import SprungPitch, VehicleState, VehicleStateBatch
    from pitch_sim_pkg import bags

    with bags.BagWriter(path, compression="none", chunk_size=16 * 1024) as w:
        for topic in (PITCH_TOPIC, STATE_TOPIC, STATE_BATCH_TOPIC):
            w.add_topic(topic, GRAPH_TOPICS[topic])
        batch = VehicleStateBatch()
        for k in range(steps):
            t_ns = k * STEP_NS
            sec, nsec = stamp_from_step(k)
            p = SprungPitch(step=k, pitch=1e-3 * math.sin(k * 1e-2))
            p.header.stamp.sec, p.header.stamp.nanosec = sec, nsec
            w.write(PITCH_TOPIC, serialize_message(p), t_ns)
            s = VehicleState(step=k, speed=10.0, distance=0.01 * k, cg_to_front=1.0, cg_to_rear=2.0,
                             tire_load_static_front=5e4, tire_load_static_rear=1e5,
                             tire_load_front=5e4, tire_load_rear=1e5, brake_demand_time=math.nan)
            s.header.stamp.sec, s.header.stamp.nanosec = sec, nsec
            batch.samples.append(s)
            if len(batch.samples) == 10:
                batch.header.stamp = s.header.stamp
                w.write(STATE_BATCH_TOPIC, serialize_message(batch), t_ns)
                batch = VehicleStateBatch()
            if k % 20 == 0:
                w.write(STATE_TOPIC, serialize_message(s), t_ns)
    return path


def truncate_bag(src: Path, dst: Path, keep_metadata: bool) -> Path:
    """A copy of bag ``src`` with its .mcap cut at half its size (metadata.yaml kept or not)."""
    from pitch_sim_pkg import bags

    shutil.copytree(src, dst)
    mcap = bags.mcap_file_of(dst)
    src_mcap = bags.mcap_file_of(src)
    new = dst / mcap.name.replace(src.name, dst.name)
    mcap.rename(new) if mcap != new else None
    with open(new, "r+b") as fh:
        fh.truncate(new.stat().st_size // 2)
    meta = dst / "metadata.yaml"
    if keep_metadata:
        meta.write_text(meta.read_text().replace(src_mcap.name, new.name))
    else:
        meta.unlink()
    return dst


def foreign_bag(path: Path) -> Path:
    """A valid MCAP bag of a foreign type only (std_msgs/String on /chatter)."""
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    from pitch_sim_pkg import bags

    with bags.BagWriter(path, compression="none") as w:
        w.add_topic("/chatter", "std_msgs/msg/String")
        for k in range(10):
            w.write("/chatter", serialize_message(String(data=f"hello {k}")), k * 1_000_000)
    return path


def open_bag_count(bag: Path) -> dict[str, int]:
    """Messages per topic, read with rosbags AnyReader (raises if the bag does not open)."""
    from rosbags.highlevel import AnyReader

    counts: dict[str, int] = {}
    with AnyReader([bag]) as reader:
        for conn, _, raw in reader.messages():
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic == "/sprung/pitch" and counts[conn.topic] == 1:
                reader.deserialize(raw, conn.msgtype)
    return counts


# --- CLI runs ----------------------------------------------------------------------------------
@dataclass
class CliResult:
    argv: list[str]
    returncode: int
    stdout: str
    stderr: str
    wall_s: float


def run_cli(argv: Sequence[str], env: dict[str, str], timeout_s: float = 90.0,
            started: str | None = None) -> CliResult:
    """Run a command to its end (bounded). If ``started`` (a regex) appears on its stdout, the
    command started something it should not have: it is interrupted (SIGINT to its process
    group, SIGKILL after 10 s) and the result says so (returncode as it ended)."""
    import signal

    t0 = time.monotonic()
    proc = subprocess.Popen(list(argv), env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            stdin=subprocess.DEVNULL, text=True, start_new_session=True)
    out: list[str] = []
    err: list[str] = []
    seen = threading.Event()
    rx = re.compile(started) if started else None

    def pump(stream, sink, watch):
        for line in stream:
            sink.append(line)
            if watch and rx is not None and rx.search(line):
                seen.set()

    threads = [threading.Thread(target=pump, args=(proc.stdout, out, True), daemon=True),
               threading.Thread(target=pump, args=(proc.stderr, err, False), daemon=True)]
    for t in threads:
        t.start()
    deadline = t0 + timeout_s
    note = ""
    while proc.poll() is None:
        if seen.is_set() or time.monotonic() > deadline:
            note = "[interrupted by the test: it started]" if seen.is_set() else f"[timed out after {timeout_s} s]"
            for sig, wait_s in ((signal.SIGINT, 10.0), (signal.SIGKILL, 10.0)):
                try:
                    os.killpg(proc.pid, sig)
                except ProcessLookupError:
                    break
                try:
                    proc.wait(timeout=wait_s)
                    break
                except subprocess.TimeoutExpired:
                    continue
            break
        time.sleep(0.02)
    proc.wait(timeout=10)
    for t in threads:
        t.join(timeout=5)
    stdout = "".join(out) + (f"\n{note}\n" if note else "")
    return CliResult(list(argv), proc.returncode, stdout, "".join(err), time.monotonic() - t0)


def run_clis(argvs: dict[str, Sequence[str]], env: dict[str, str], workers: int = 3,
             started: str | None = None) -> dict[str, CliResult]:
    """Run independent CLI invocations a few at a time (each is mostly Python start-up)."""
    with ThreadPoolExecutor(max_workers=workers) as pool:
        futures = {k: pool.submit(run_cli, v, env, 90.0, started) for k, v in argvs.items()}
        return {k: f.result() for k, f in futures.items()}


def run_main(main: Callable[[list[str]], int | None], argv: Sequence[str]) -> CliResult:
    """A tool's ``main(argv[1:])`` in this process, seen as run_cli sees a process: the exit
    status (returned or SystemExit), stdout, stderr, and an uncaught exception's traceback on
    stderr with status 1. For argument checks that return at once: no Python start and imports
    per case (seconds each for pitch-study)."""
    import contextlib
    import io
    import traceback

    out, err = io.StringIO(), io.StringIO()
    t0 = time.monotonic()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code: object = main(list(argv[1:]))
        except SystemExit as exc:
            code = exc.code
        except Exception:  # noqa: BLE001 - what the interpreter would print, then exit 1
            traceback.print_exc()
            code = 1
        if isinstance(code, str):  # sys.exit("message"): printed, status 1
            print(code, file=sys.stderr)
            code = 1
    rc = 0 if code is None else int(code)  # type: ignore[call-overload]
    return CliResult(list(argv), rc, out.getvalue(), err.getvalue(), time.monotonic() - t0)


def nonempty_lines(text: str) -> list[str]:
    return [ln for ln in text.splitlines() if ln.strip()]


def which_all(names: Sequence[str]) -> dict[str, str | None]:
    return {n: shutil.which(n) for n in names}


def env_for_cli(env: dict[str, str]) -> dict[str, str]:
    out = dict(env)
    out.pop("PITCH_SIM_FAULT_REPORT", None)
    return out


Check = Callable[..., None]


# --- the lockstep graph ------------------------------------------------------------------------
#: The consumer name of the test process's gate (declared to the vehicle next to metrics_node and
#: the recorder), and the step the gate holds the vehicle at while the faults are injected.
GATE_CONSUMER = "fault_gate"
GATE_HOLD_STEP = 1000


class FlowGate(InProcessNode):
    """A declared lockstep consumer in the test process: it acks the last step it received on
    /vehicle/state_batch (every 0.05 s), but never more than ``hold`` while ``hold`` is set, so
    the vehicle stops ``max_lead_steps`` after it and the faults go in at a known step. It also
    injects messages (publishers kept until the gate closes: a reliable writer destroyed at once
    may drop what it sent)."""

    def __init__(self, domain_id: str, name: str = "fault_gate", hold: int | None = GATE_HOLD_STEP) -> None:
        super().__init__(name)
        self.domain_id = domain_id
        self.hold = hold
        self.last_step = -1
        self.batches = 0
        self.publishers: list[Any] = []

    def __enter__(self) -> "FlowGate":
        # InProcessNode's context takes its domain from the environment when it is initialized
        saved = os.environ.get("ROS_DOMAIN_ID")
        os.environ["ROS_DOMAIN_ID"] = self.domain_id
        try:
            super().__enter__()
        finally:
            if saved is None:
                os.environ.pop("ROS_DOMAIN_ID")
            else:
                os.environ["ROS_DOMAIN_ID"] = saved
        self.progress = ConsumerProgress(consumer=GATE_CONSUMER)
        self.pub = self.node.create_publisher(ConsumerProgress, PROGRESS_TOPIC, control_qos(10))
        # transient local: a gate that matches after the vehicle stopped for it still gets the
        # batches already sent (a volatile reader would wait for new ones forever)
        self.sub = self.node.create_subscription(VehicleStateBatch, STATE_BATCH_TOPIC,
                                                 self._on_batch, latched_qos(1000))
        self.node.create_timer(0.05, self._ack)
        return self

    def _on_batch(self, msg: Any) -> None:
        # the vehicle's own samples only: the test's injected strays must not move the gate
        if msg.samples and msg.samples[-1].header.frame_id != INJECTED_FRAME:
            self.last_step = max(self.last_step, msg.samples[-1].step)
            self.batches += 1

    def _ack(self) -> None:
        step = self.last_step if self.hold is None else min(self.last_step, self.hold)
        if step < 0 and self.sub.get_publisher_count() > 0:
            step = 0  # "ready" (contract/flow.py): the vehicle starts once every consumer is
        if step >= 0:
            self.progress.last_step = step
            self.pub.publish(self.progress)

    def inject(self, msg_type: Any, topic: str, qos: Any, msgs: Sequence[Any],
               min_subscribers: int, timeout_s: float = 15.0) -> None:
        """Publish ``msgs`` on ``topic`` once ``min_subscribers`` subscriptions matched."""
        pub = self.node.create_publisher(msg_type, topic, qos)
        self.publishers.append(pub)
        self.wait_until(lambda: pub.get_subscription_count() >= min_subscribers, timeout_s,
                        f"{min_subscribers} subscribers of {topic}")
        for m in msgs:
            pub.publish(m)


def lockstep_graph_cmd(workdir: Path, *sets: str) -> list[str]:
    """pitch-graph's lockstep braking run with the gate declared as a consumer, recording, its
    run summary in ``workdir/summary.json`` (``--set`` items added)."""
    cmd = ["pitch-graph", "braking", "--mode", "lockstep", "--bag-dir", str(workdir / "bags"),
           "--run-dir", str(workdir / "run"), "--summary-json", str(workdir / "summary.json"),
           "--set", f"vehicle_node.consumers=metrics_node,recorder,{GATE_CONSUMER}"]
    for s in sets:
        cmd += ["--set", s]
    return cmd


#: The vehicle's line while the gate holds it (lockstep flow control, docs/NODES.md).
HELD_LINE = rf"\[vehicle_node\].*lockstep: waiting at step (\d+) for .*{GATE_CONSUMER}"


def run_lockstep(workdir: Path, env: dict[str, str], inject: Callable[[FlowGate, RosProcess, int], None]
                 | None = None, *sets: str, timeout_s: float = 180.0) -> tuple[dict, RosProcess]:
    """One lockstep run through the gate: wait until the vehicle is held (``HELD_LINE``), call
    ``inject(gate, graph, held_step)``, release the gate, wait for the run's end (exit 0).
    Returns (pitch-graph's run summary, the finished graph process)."""
    workdir.mkdir(parents=True, exist_ok=True)
    with FlowGate(env["ROS_DOMAIN_ID"]) as gate, RosProcess(lockstep_graph_cmd(workdir, *sets), env=env,
                                        stop_timeout_s=30.0) as graph:
        held = int(graph.wait_for(HELD_LINE, 90).group(1))
        if inject is not None:
            inject(gate, graph, held)
        gate.hold = None
        rc = graph.wait(timeout_s)
        assert rc == 0, f"pitch-graph exit {rc}\n" + graph.output[-3000:]
    return json.loads((workdir / "summary.json").read_text()), graph
