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

With ``--lockstep`` the recorder is a declared consumer of the vehicle (pitch-graph passes it in
every mode): it reports step 0 ("ready") once it has a matched subscription on every vehicle
topic it records (and on each ``--wait-for`` topic: pitch-graph names the writers it starts),
so the vehicle starts only then and the bag holds the run from step 0; then it
publishes ``ConsumerProgress`` with the last step it has written on every topic of the vehicle's,
so a lockstep vehicle never outruns it and no writer drops a sample the recorder has not got.
Each topic's ``offered_qos_profiles`` and ``topic_type_hash`` are those its matched publishers
announce (rclpy's get_publishers_info_by_topic), as rosbag2 records them.

Two DDS participants, each with a thread of its own: node ``recorder`` subscribes to the
vehicle's topics (contract/topics.py VEHICLE_TYPES) and reports the lockstep progress, node
``recorder_inputs`` (a second rclpy context, nodes/participants.py; with ``-r __node:=NAME``,
``NAME_inputs``) to every other topic, so that only the vehicle pushes into the port it
delivers to (why: nodes/participants.py). Both nodes write the one bag, under one lock.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import threading
import time
from pathlib import Path
from typing import Any, Callable, Sequence

import rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args

from pitch_sim_pkg import bags
from pitch_sim_pkg.contract import qos as qos_intents
from pitch_sim_pkg.contract.clock import step_of_stamped_cdr
from pitch_sim_pkg.contract.parameters import RECORD_DURATION_S
from pitch_sim_pkg.contract.schema import option_type
from pitch_sim_pkg.contract.topics import PROGRESS_TOPIC, PROGRESS_TYPE, VEHICLE_TOPIC_NAMES, VEHICLE_TYPES
from pitch_sim_pkg.nodes.flow_client import FlowClient
from pitch_sim_pkg.nodes.messages import message_class
from pitch_sim_pkg.nodes.participants import SideParticipant, on_vehicle_side
from pitch_sim_pkg.nodes.qos import is_durable, profile
from pitch_sim_pkg.nodes.ros_params import refuse_undeclared
from pitch_sim_pkg.nodes.runner import (
    StopRequest, WithMessageInfo, make_executor, raise_reader_dds_threads, use_project_dds_profile)
from pitch_sim_pkg.output import OneLineArgumentParser

# Never recorded by default: ROS infrastructure (the flow-control chatter is left out by type).
DEFAULT_EXCLUDED = ("/rosout", "/parameter_events")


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


def offered_profiles(infos: list[Any]) -> list[dict[str, Any]]:
    """Each matched publisher's QoS (rclpy TopicEndpointInfo.qos_profile) in metadata.yaml's
    form, as rosbag2 records offered_qos_profiles."""
    out = []
    for info in infos:
        q = info.qos_profile
        out.append(bags.qos_dict(
            q.history.name.lower(), q.depth, q.reliability.name.lower(), q.durability.name.lower(),
            q.deadline.nanoseconds, q.lifespan.nanoseconds, q.liveliness.name.lower(),
            q.liveliness_lease_duration.nanoseconds, q.avoid_ros_namespace_conventions))
    return out


def type_hash_of(infos: list[Any]) -> str | None:
    """The RIHS01 type hash the publishers announce ('RIHS01_<hex>'), None if they give none."""
    for info in infos:
        text = str(getattr(info, "topic_type_hash", "") or "")
        if text.startswith("RIHS01_"):
            return text
    return None


def step_reader(msgtype: str) -> Callable[[bytes], int] | None:
    """For a vehicle topic's type, a function: serialized message -> the step it ends at (from
    the stamp's 8 bytes, nothing deserialized); None for any other type (not in the progress)."""
    return step_of_stamped_cdr if msgtype in VEHICLE_TYPES else None


#: Node name of the recorder's second participant (every topic but the vehicle's); with
#: ``-r __node:=NAME``, NAME_inputs.
INPUTS_NODE = SideParticipant.node_name("recorder")


class Shared:
    """What the recorder's two participants share: the bag (``writer``, written under ``lock``:
    each participant has a thread of its own) and, per topic, its counts and subscription."""

    def __init__(self, writer: Any) -> None:
        self.writer = writer
        self.lock = threading.Lock()
        self.stats: dict[str, TopicStats] = {}
        self.subs: dict[str, Any] = {}

    def flush_if_due(self) -> None:
        with self.lock:
            self.writer.flush_if_due()


class Recorder(Node):
    """Subscribes to the graph's topics raw and writes every message into the bag.

    ``topics``: exactly these (None: every pitch_sim topic, discovered as they appear);
    ``lockstep``: report the progress as ``consumer`` (the last step written on every vehicle
    topic, contract/topics.py VEHICLE_TYPES). ``vehicle_side``: this node takes the vehicle's
    topics (and reports the progress), else every other one; ``shared``: the bag and the
    per-topic state it shares with the other side (a writer: its own); ``name``: the node's
    (default ``recorder``, or INPUTS_NODE for the other side).
    """

    def __init__(self, writer: Any, topics: list[str] | None, lockstep: bool,
                 consumer: str, discovery_period_s: float = 0.1,
                 wait_for: Sequence[str] = (), *, vehicle_side: bool = True,
                 shared: Shared | None = None, context: Any = None, name: str | None = None) -> None:
        super().__init__(name or ("recorder" if vehicle_side else INPUTS_NODE), context=context)
        refuse_undeclared(self)  # `ros2 param set` of a name it lacks: one line
        self.shared = shared if shared is not None else Shared(writer)
        self.writer = self.shared.writer
        self.vehicle_side = vehicle_side
        self.wanted = set(topics) if topics else None
        self.stats = self.shared.stats
        self.subs = self.shared.subs
        self.last_step: dict[str, int] = {}
        # ready for the start once it records every vehicle topic it wants and those of
        # ``wait_for`` (the graph's other writers), matched
        ready = [t for t in VEHICLE_TOPIC_NAMES if self.wanted is None or t in self.wanted]
        ready += [t for t in wait_for if t not in ready and (self.wanted is None or t in self.wanted)]
        self.flow = (FlowClient(self, consumer, ready=lambda: self._matched(ready))
                     if lockstep and vehicle_side else None)
        self.create_timer(discovery_period_s, self.discover)
        if vehicle_side:
            self.create_timer(0.1, self.shared.flush_if_due)
        self.discover()

    def _records(self, name: str, msgtype: str) -> bool:
        """Whether a discovered topic is recorded: exactly --topics if given, else pitch_sim's."""
        if self.wanted is not None:
            return name in self.wanted
        if name in DEFAULT_EXCLUDED or msgtype == PROGRESS_TYPE:
            return False
        return msgtype.startswith(bags.PITCH_PACKAGE + "/") or name in bags.PITCH_TOPICS

    def _matched(self, topics: list[str]) -> bool:
        """Whether every topic of ``topics`` has a subscription matched with a publisher (on
        either side)."""
        subs = self.subs
        return all(subs.get(t) is not None and subs[t].get_publisher_count() > 0 for t in topics)

    def discover(self) -> None:
        for name, types in self.get_topic_names_and_types():
            if name in self.subs or not types:
                continue
            msgtype = bags.normalize_type(types[0])
            if on_vehicle_side(msgtype) != self.vehicle_side or not self._records(name, msgtype):
                continue
            infos = self.get_publishers_info_by_topic(name)
            if not infos:
                continue  # a subscriber only so far: wait for a writer to learn its QoS
            # Latched topics (road, brake command): a transient-local reader gets what was
            # published before the recorder started; it matches transient-local writers only,
            # so it is used when every writer of the topic offers it (as rosbag2 does). The
            # deep queue: a lockstep vehicle may burst max_lead_steps ahead of our progress.
            durable = all(is_durable(i.qos_profile) for i in infos)
            reader = qos_intents.offered(durable, qos_intents.RECORDER_DEPTH)
            try:
                cls = message_class(msgtype)
                # As rosbag2: the QoS and type hash the matched publishers offer.
                with self.shared.lock:
                    self.writer.add_topic(name, msgtype, qos=offered_profiles(infos),
                                          type_hash=type_hash_of(infos))
            except (ImportError, AttributeError, bags.BagError) as exc:
                self.get_logger().warning(f"not recording {name} [{msgtype}]: {exc}")
                self.subs[name] = None
                continue
            self.stats[name] = TopicStats()
            self.subs[name] = self.create_subscription(
                cls, name, self._callback(name, msgtype), profile(reader), raw=True)
            print(f"pitch-record: recording {name} [{msgtype}]", flush=True)

    def _callback(self, topic: str, msgtype: str) -> WithMessageInfo:
        # The per-message path: a few bound methods, nothing looked up by name (at 10 k msg/s in
        # lockstep every Python operation here costs throughput).
        write = self.writer.writer_for(topic)
        lock = self.shared.lock  # the other side writes the same bag from its thread
        stats = self.stats[topic]
        note = stats.note
        time_ns = time.time_ns
        step_of = step_reader(msgtype) if self.flow is not None else None
        if step_of is None:
            def on_message(data: bytes, info: Any) -> None:
                with lock:
                    write(data, time_ns())
                note(info)
        else:
            flow, last = self.flow, self.last_step
            last[topic] = -1
            values = last.values

            def on_message(data: bytes, info: Any) -> None:
                with lock:
                    write(data, time_ns())
                note(info)
                step = step_of(data)
                if step > last[topic]:
                    last[topic] = step
                    # Everything up to the slowest vehicle topic's last step is in the bag.
                    low = min(values())
                    if low > flow.step:
                        flow.update(low)

        def first(data: bytes, info: Any) -> None:
            print(f"pitch-record: first message on {topic}", flush=True)
            cb.fn = on_message
            on_message(data, info)

        cb = WithMessageInfo(first)
        return cb

    def received_total(self) -> int:
        """Messages received so far, every topic."""
        return sum(st.received for st in self.stats.values())

    def summary(self) -> dict[str, dict[str, int | None]]:
        out = {}
        for name, st in sorted(self.stats.items()):
            pub = st.published()
            out[name] = {"received": st.received, "published": pub,
                         "lost": None if pub is None else pub - st.received,
                         "published_before_first": st.published_before_first()}
        return out


def _drain(executor, received: Callable[[], int], idle_s: float = 0.3, limit_s: float = 5.0) -> None:
    """Process what is still queued (the publishers stopped first): until no message arrived
    for ``idle_s`` (``received()``: messages so far) or ``limit_s`` passed. Idle is judged on
    messages, not callbacks: the recorder's own timers (flush, discovery) run every 0.1 s."""
    now = time.monotonic()
    end, quiet_since, seen = now + limit_s, now, received()
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
        count = received()
        if count != seen:
            seen, quiet_since = count, time.monotonic()
        elif time.monotonic() - quiet_since > idle_s:
            return


def record(args: argparse.Namespace) -> int:
    params = load_params_json(args.params_json)
    path = resolve_output(args.output)
    writer = bags.BagWriter(path, compression=args.compression, chunk_size=args.chunk_size,
                            flush_interval_s=args.flush_interval_s, params=params)
    # Our own handlers: on Ctrl-C/SIGTERM the context must stay up to drain the queues.
    stop = StopRequest().install()
    use_project_dds_profile()
    rclpy.init(args=args.ros_args, signal_handler_options=SignalHandlerOptions.NO)
    side = SideParticipant(args.ros_args, "record-inputs")  # the second participant (docstring)
    node = inputs = None
    shared = Shared(writer)
    try:
        node = Recorder(writer, args.topics, args.lockstep, args.consumer, wait_for=args.wait_for,
                        shared=shared)
        inputs = Recorder(writer, args.topics, False, args.consumer, vehicle_side=False,
                          shared=shared, context=side.context,
                          name=SideParticipant.node_name(node.get_name()))
        executor = make_executor()
        executor.add_node(node)
        said = raise_reader_dds_threads()
        print(f"pitch-record: bag {path}" + (f"; {said}" if said else ""), flush=True)
        side.start(inputs)
        deadline = time.monotonic() + args.duration_s if args.duration_s else None
        while not stop.requested and not side.failed and (deadline is None or time.monotonic() < deadline):
            executor.spin_once(timeout_sec=0.1)
        side.stop()  # before the second drain, which spins that executor from this thread
        side.check()
        _drain(executor, node.received_total)
        _drain(side.executor, node.received_total, idle_s=0.05)
        summary = node.summary()
    finally:
        side.stop()
        received = {k: v["received"] for k, v in (node.summary() if node else {}).items()}
        with shared.lock:  # a second thread that outlived its join must not write meanwhile
            writer.close(received=received, custom={"record_summary": json.dumps(
                node.summary() if node else {}, sort_keys=True)})
        for n in (inputs, node):
            if n is not None:
                n.destroy_node()
        side.shutdown()
        rclpy.try_shutdown()
    total = sum(v["received"] for v in summary.values())
    detail = ", ".join(f"{k} {v['received']}" + (f" (lost {v['lost']})" if v["lost"] else "")
                       for k, v in summary.items())
    print(f"pitch-record: wrote {path} ({total} messages: {detail or 'none'})", flush=True)
    return 0


def repair_cmd(bag: str) -> int:
    report = bags.repair(bag)
    if report.was_valid and not report.rewrote:
        print(f"pitch-record: {report.bag} is complete: nothing to repair "
              f"({report.messages} messages)")
    elif report.was_valid:
        print(f"pitch-record: {report.bag} was complete; rewrote only {', '.join(report.rewrote)} "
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
    chunk, flush = bags.WRITER_SPECS["chunk_size"], bags.WRITER_SPECS["flush_interval_s"]
    p.add_argument("--chunk-size", type=option_type(chunk), default=chunk.default,
                   help=f"{chunk.describe()} (default %(default)s)")
    p.add_argument("--flush-interval-s", type=option_type(flush), default=flush.default,
                   help=f"{flush.describe()} (default %(default)s s)")
    p.add_argument("--duration-s", type=option_type(RECORD_DURATION_S),
                   help=RECORD_DURATION_S.describe())
    p.add_argument("--lockstep", action="store_true",
                   help=f"be a declared consumer: publish ConsumerProgress on {PROGRESS_TOPIC} "
                   "(ready at the start, then lockstep flow control and the end-of-run drain)")
    p.add_argument("--consumer", default="recorder", help="consumer name in ConsumerProgress")
    p.add_argument("--wait-for", nargs="+", default=[], metavar="TOPIC",
                   help="with --lockstep: ready only once these topics too are recorded from a "
                   "matched publisher (pitch-graph names the writers it starts)")
    p.add_argument("--repair", metavar="BAG", help="recover a bag left by a killed recorder "
                   "and exit")
    return p


def main(argv: list[str] | None = None) -> int:
    raw = list(sys.argv if argv is None else ["pitch-record", *argv])
    ros_args = raw
    args = make_parser().parse_args(remove_ros_args(raw)[1:])
    args.ros_args = ros_args
    try:
        if args.repair:
            return repair_cmd(args.repair)
        return record(args)
    except bags.BagError as exc:
        print(f"pitch-record: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 0


if __name__ == "__main__":
    sys.exit(main())
