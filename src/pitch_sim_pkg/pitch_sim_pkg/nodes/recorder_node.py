"""pitch-record: record pitch_sim topics into a rosbag2-compatible MCAP bag; repair crashed bags.

    pitch-record [--output DIR_OR_NAME] [--topics T ...] [--params-json FILE]
                 [--compression zstd|lz4|none] [--duration-s S] [--lockstep]
    pitch-record --repair BAG

The node subscribes with ``raw=True`` (the serialized CDR bytes go straight into the MCAP file,
about 100 µs of CPU per message in rclpy, ../shared/TOOLCHAIN.md), RELIABLE QoS, and discovers
topics as they appear: every topic carrying a pitch_msgs_pkg type and ``/clock`` by default, or
exactly the ``--topics`` given. Per topic it counts what it received and, from each publisher's
sequence numbers (rmw MessageInfo), what was published while it listened; both go into the bag's
metadata on a clean stop (SIGINT/SIGTERM or ``--duration-s``). A SIGKILL loses at most the last
flush interval (0.5 s): ``pitch-record --repair BAG`` then rewrites a valid bag.

In lockstep mode the recorder is a declared consumer of the vehicle: it publishes
``ConsumerProgress`` with the last step it has written on every topic of the vehicle's, so the
vehicle never outruns it and no writer drops a sample the recorder has not got.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import signal
import sys
import time
from pathlib import Path
from typing import Any, Callable

from pitch_sim_pkg import bags
from pitch_sim_pkg.cli.output import OneLineArgumentParser
from pitch_sim_pkg.nodes import conversions

# Flow-control topic of lockstep mode (shared with vehicle_node and metrics_node).
PROGRESS_TOPIC = conversions.PROGRESS_TOPIC
PROGRESS_TYPE = conversions.GRAPH_TOPICS[PROGRESS_TOPIC]
READER_DEPTH = 20_000  # messages per topic the reader may hold unread
# Never recorded by default: ROS infrastructure and the flow-control chatter itself.
DEFAULT_EXCLUDED = ("/rosout", "/parameter_events")
# The vehicle's topics: the recorder's lockstep progress is the last step written on all of
# them. Every one counts, the sampled ones too: a topic left out could run more than the lead
# ahead while its writer repairs a gap (a starved recorder's transport drops samples and the
# writer resends them from its history), and the writer would drop them first. The sampled
# topics hold the progress back by less than their period; the vehicle checks it fits the lead.
# Each message's stamp is the simulation time of its last step (a batch's: its last sample's).
VEHICLE_TYPES = ("pitch_msgs_pkg/msg/SprungPitch", "pitch_msgs_pkg/msg/VehicleStateBatch",
                 "pitch_msgs_pkg/msg/VehicleState", "rosgraph_msgs/msg/Clock")


def default_bag_dir() -> Path:
    """bags/ under the project root ($PITCH_SIM_ROOT), else under the working directory."""
    root = os.environ.get("PITCH_SIM_ROOT")
    return Path(root) / "bags" if root else Path("bags")


def resolve_output(output: str | None) -> Path:
    """--output: a path with a directory part is used as is; a bare name goes under bags/."""
    if not output:
        return default_bag_dir() / f"record_{bags.utc_stamp()}"
    path = Path(output)
    if path.is_absolute() or len(path.parts) > 1:
        return path
    return default_bag_dir() / path


def load_params_json(path: str | None) -> dict[str, Any]:
    if not path:
        return {}
    try:
        data = json.loads(Path(path).read_text())
    except OSError as exc:
        raise bags.BagError(f"--params-json {path}: {exc.strerror}") from None
    except json.JSONDecodeError as exc:
        raise bags.BagError(f"--params-json {path}: not JSON ({exc.msg} at line {exc.lineno})") from None
    if not isinstance(data, dict):
        raise bags.BagError(f"--params-json {path}: expected a JSON object, got {type(data).__name__}")
    return data


def message_class(msgtype: str):
    """The rclpy message class of 'pkg/msg/Name'."""
    pkg, kind, name = bags.normalize_type(msgtype).split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


class TopicStats:
    """Receive count and publisher sequence span of one topic."""

    __slots__ = ("received", "seq")

    def __init__(self) -> None:
        self.received = 0
        self.seq: dict[bytes, list[int]] = {}  # publisher gid -> [first, last] sequence number

    def note(self, info: Any) -> None:
        self.received += 1
        try:
            seq = info["publication_sequence_number"]
            gid = info["publisher_gid"]
        except (KeyError, TypeError):
            return
        if seq is None or gid is None:
            return
        key = bytes(gid["data"]) if isinstance(gid, dict) else bytes(gid)
        span = self.seq.get(key)
        if span is None:
            self.seq[key] = [seq, seq]
        elif seq > span[1]:
            span[1] = seq
        elif seq < span[0]:
            span[0] = seq

    def published(self) -> int | None:
        """Messages published from the first to the last one received (None if unknown)."""
        if not self.seq:
            return None
        return sum(last - first + 1 for first, last in self.seq.values())

    def published_before_first(self) -> int:
        """Messages the publishers had sent before the first one received."""
        return sum(first - 1 for first, _ in self.seq.values())


def step_reader(msgtype: str) -> Callable[[bytes], int] | None:
    """For a vehicle topic's type, a function: serialized message -> the step it ends at (from
    the stamp's 8 bytes, nothing deserialized); None for any other type (not in the progress)."""
    return conversions.step_of_stamped_cdr if msgtype in VEHICLE_TYPES else None


def build_node(writer: bags.BagWriter, topics: list[str] | None, lockstep: bool,
               consumer: str, discovery_period_s: float = 0.1):
    """The recorder Node (rclpy imported here so the module's helpers stay usable without ROS)."""
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    from pitch_sim_pkg.nodes.runner import WithMessageInfo

    # A deep reader queue: in lockstep the vehicle may burst max_lead_steps (2000) steps ahead
    # before it waits for our progress; a queue shorter than that would overwrite unread samples.
    qos = QoSProfile(depth=READER_DEPTH, history=HistoryPolicy.KEEP_LAST,
                     reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
    # Latched topics (road, brake command): a transient-local reader gets what was published
    # before the recorder started; it matches transient-local writers only, so it is used when
    # every writer of the topic offers it (as rosbag2 does).
    latched = QoSProfile(depth=READER_DEPTH, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)

    class Recorder(Node):
        """Subscribes to the graph's topics raw and writes every message into the bag."""

        def __init__(self) -> None:
            super().__init__("recorder")
            self.writer = writer
            self.wanted = set(topics) if topics else None
            self.stats: dict[str, TopicStats] = {}
            self.subs: dict[str, Any] = {}
            self.last_step: dict[str, int] = {}
            self.reported_step = -1
            self.consumer = consumer
            self.progress_pub = None
            if lockstep:
                from pitch_msgs_pkg.msg import ConsumerProgress

                self._progress_cls = ConsumerProgress
                self.progress_pub = self.create_publisher(ConsumerProgress, PROGRESS_TOPIC,
                                                          conversions.control_qos(100))
                # the flow-control contract (conversions): news at most every ~100 steps, and
                # the latest again every 0.1 s (the last steps of a run, an ack lost pre-match)
                self.create_timer(conversions.PROGRESS_RESEND_S,
                                  lambda: self.report_progress(resend=True))
            self.create_timer(discovery_period_s, self.discover)
            self.create_timer(0.1, self.writer.flush_if_due)
            self.discover()

        def discover(self) -> None:
            for name, types in self.get_topic_names_and_types():
                if name in self.subs or not types:
                    continue
                msgtype = bags.normalize_type(types[0])
                if self.wanted is not None:
                    if name not in self.wanted:
                        continue
                elif (name in DEFAULT_EXCLUDED or msgtype == PROGRESS_TYPE
                      or not (msgtype.startswith(bags.PITCH_PACKAGE + "/")
                              or name in bags.PITCH_TOPICS)):
                    continue
                infos = self.get_publishers_info_by_topic(name)
                if not infos:
                    continue  # a subscriber only so far: wait for a writer to learn its QoS
                durable = all(
                    i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
                offered = dict(bags.reliable_qos(),
                               durability="transient_local" if durable else "volatile")
                try:
                    cls = message_class(msgtype)
                    self.writer.add_topic(name, msgtype, qos=[offered])
                except (ImportError, AttributeError, bags.BagError) as exc:
                    self.get_logger().warning(f"not recording {name} [{msgtype}]: {exc}")
                    self.subs[name] = None
                    continue
                self.stats[name] = TopicStats()
                self.subs[name] = self.create_subscription(
                    cls, name, self._callback(name, msgtype), latched if durable else qos,
                    raw=True)
                print(f"pitch-record: recording {name} [{msgtype}]", flush=True)

        def _callback(self, topic: str, msgtype: str):
            write = self.writer.write
            stats = self.stats[topic]
            step_of = step_reader(msgtype) if self.progress_pub is not None else None

            def on_message(data: bytes, info: Any) -> None:
                write(topic, data, time.time_ns())
                if not stats.received:
                    print(f"pitch-record: first message on {topic}", flush=True)
                stats.note(info)
                if step_of is not None:
                    self.last_step[topic] = max(step_of(data), self.last_step.get(topic, -1))
                    self.report_progress()

            return WithMessageInfo(on_message)

        def report_progress(self, resend: bool = False) -> None:
            if not self.last_step:
                return
            # Everything up to the slowest vehicle topic's last step is in the bag.
            step = min(self.last_step.values())
            if step >= self.reported_step + conversions.PROGRESS_EVERY_STEPS or resend:
                self.reported_step = step
                msg = self._progress_cls()
                msg.header.stamp = self.get_clock().now().to_msg()
                msg.consumer = self.consumer
                msg.last_step = int(step)
                self.progress_pub.publish(msg)

        def summary(self) -> dict[str, dict[str, int | None]]:
            out = {}
            for name, st in sorted(self.stats.items()):
                pub = st.published()
                out[name] = {"received": st.received, "published": pub,
                             "lost": None if pub is None else pub - st.received,
                             "published_before_first": st.published_before_first()}
            return out

    return Recorder()


def _drain(executor, idle_s: float = 0.3, limit_s: float = 5.0) -> None:
    """Process what is still queued (the publishers stopped first): until idle or limit."""
    end = time.monotonic() + limit_s
    quiet_since = time.monotonic()
    while time.monotonic() < end:
        before = time.monotonic()
        executor.spin_once(timeout_sec=0.05)
        if time.monotonic() - before < 0.045:  # a callback ran
            quiet_since = time.monotonic()
        elif time.monotonic() - quiet_since > idle_s:
            return


def record(args: argparse.Namespace) -> int:
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from pitch_sim_pkg.nodes.runner import make_executor

    params = load_params_json(args.params_json)
    path = resolve_output(args.output)
    writer = bags.BagWriter(path, compression=args.compression, chunk_size=args.chunk_size,
                            flush_interval_s=args.flush_interval_s, params=params)
    stop = {"flag": False}

    def on_signal(signum, frame) -> None:
        stop["flag"] = True

    # Our own handlers: on Ctrl-C/SIGTERM the context must stay up to drain the queues.
    rclpy.init(args=args.ros_args, signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    node = None
    try:
        node = build_node(writer, args.topics, args.lockstep, args.consumer)
        executor = make_executor()
        executor.add_node(node)
        print(f"pitch-record: bag {path}", flush=True)
        deadline = time.monotonic() + args.duration_s if args.duration_s else None
        while not stop["flag"] and (deadline is None or time.monotonic() < deadline):
            executor.spin_once(timeout_sec=0.1)
        _drain(executor)
        summary = node.summary()
    finally:
        received = {k: v["received"] for k, v in (node.summary() if node else {}).items()}
        writer.close(received=received, custom={"record_summary": json.dumps(
            node.summary() if node else {}, sort_keys=True)})
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    total = sum(v["received"] for v in summary.values())
    detail = ", ".join(f"{k} {v['received']}" + (f" (lost {v['lost']})" if v["lost"] else "")
                       for k, v in summary.items())
    print(f"pitch-record: wrote {path} ({total} messages: {detail or 'none'})", flush=True)
    return 0


def repair_cmd(bag: str) -> int:
    report = bags.repair(bag)
    if report.was_valid:
        print(f"pitch-record: {report.bag} was complete; rewrote metadata.yaml "
              f"({report.messages} messages)")
    else:
        span = ((report.last_ns - report.first_ns) * 1e-9
                if report.first_ns is not None else 0.0)
        print(f"pitch-record: repaired {report.bag}: {report.messages} messages recovered "
              f"({span:.3f} s; read stopped at: {report.stopped_at})")
    return 0


def make_parser() -> argparse.ArgumentParser:
    p = OneLineArgumentParser(prog="pitch-record", description=__doc__.split("\n\n")[0])
    p.add_argument("--output", "-o", help="bag directory, or a bare name created under bags/")
    p.add_argument("--topics", nargs="+", help="record exactly these topics (default: all of "
                   "pitch_sim's, discovered as they appear)")
    p.add_argument("--params-json", help="JSON file of the run's parameters, stored in the bag")
    p.add_argument("--compression", choices=bags.COMPRESSIONS, default="zstd",
                   help="MCAP chunk compression (default zstd)")
    p.add_argument("--chunk-size", type=int, default=bags.DEFAULT_CHUNK_SIZE,
                   help="MCAP chunk size in bytes (default %(default)s)")
    p.add_argument("--flush-interval-s", type=float, default=bags.DEFAULT_FLUSH_INTERVAL_S,
                   help="close the open chunk at least this often: the most a crash loses "
                   "(default %(default)s s)")
    p.add_argument("--duration-s", type=float, help="stop by itself after this wall time")
    p.add_argument("--lockstep", action="store_true",
                   help=f"publish ConsumerProgress on {PROGRESS_TOPIC} (lockstep flow control)")
    p.add_argument("--consumer", default="recorder", help="consumer name in ConsumerProgress")
    p.add_argument("--repair", metavar="BAG", help="recover a bag left by a killed recorder "
                   "and exit")
    return p


def main(argv: list[str] | None = None) -> int:
    from rclpy.utilities import remove_ros_args

    raw = list(sys.argv if argv is None else ["pitch-record", *argv])
    ros_args = raw
    args = make_parser().parse_args(remove_ros_args(raw)[1:])
    args.ros_args = ros_args
    try:
        if args.repair:
            return repair_cmd(args.repair)
        if args.duration_s is not None and args.duration_s <= 0:
            raise bags.BagError(f"--duration-s {args.duration_s} must be > 0")
        if args.chunk_size <= 0:
            raise bags.BagError(f"--chunk-size {args.chunk_size} must be > 0 bytes")
        return record(args)
    except bags.BagError as exc:
        print(f"pitch-record: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 0


if __name__ == "__main__":
    sys.exit(main())
