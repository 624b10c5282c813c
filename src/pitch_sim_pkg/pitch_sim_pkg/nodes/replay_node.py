"""pitch-replay: publish a pitch_sim bag's messages again, with their original timing.

    pitch-replay BAG [--rate R] [--loop] [--start S] [--topics T ...] [--no-clock]
                     [--wait-subscribers] [--wait-timeout-s S]

Messages are published in receive-time (log time) order, spaced as they were recorded divided by
``--rate``, starting ``--start`` seconds into the bag. The serialized bytes are published as they
were recorded (``publish(bytes)``), so nothing is converted on the way.

``/clock``: if ``/clock`` is among the replayed topics (the graph records the simulation time),
those messages are replayed like any other, so ``use_sim_time`` consumers see the recorded
simulation time. If not (not in the bag, or left out by ``--topics``), ``/clock`` is published
from the message stamps: the header stamp of every replayed message that has one (the
simulation time of the sample), whenever it advances (never backwards); ``--no-clock`` turns that off.

The bag is validated first: a path that is not a bag, an empty or truncated file, a bag of another
project (no pitch_msgs_pkg topics) or a graph topic of the wrong type give a one-line error and
exit status 2.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args
from rosgraph_msgs.msg import Clock

from pitch_sim_pkg import bags
from pitch_sim_pkg.contract import qos as qos_intents
from pitch_sim_pkg.contract.parameters import REPLAY_RATE, REPLAY_START_S, REPLAY_WAIT_TIMEOUT_S
from pitch_sim_pkg.contract.schema import option_type
from pitch_sim_pkg.contract.topics import CLOCK_TOPIC
from pitch_sim_pkg.nodes.messages import message_class
from pitch_sim_pkg.nodes.qos import profile
from pitch_sim_pkg.nodes.ros_params import refuse_undeclared
from pitch_sim_pkg.nodes.runner import StopRequest, use_project_dds_profile
from pitch_sim_pkg.output import OneLineArgumentParser


def qos_for(offered: list | None) -> QoSProfile:
    """The writer QoS of a replayed topic: transient local when every profile its recorder saw
    offered is (metadata.yaml), else volatile; reliable, keep-last REPLAY_DEPTH."""
    durable = bool(offered) and all(q.get("durability") == qos_intents.TRANSIENT_LOCAL
                                    for q in offered)
    return profile(qos_intents.offered(durable, qos_intents.REPLAY_DEPTH))


def _offered_qos(bag_info: bags.BagInfo) -> dict[str, list]:
    """Per topic, the offered QoS profiles recorded in metadata.yaml ({} if none)."""
    try:
        meta = bags.read_metadata_yaml(bag_info.path)
    except bags.BagError:
        return {}
    out = {}
    for entry in meta.get("topics_with_message_count", []):
        tm = entry.get("topic_metadata", {})
        q = tm.get("offered_qos_profiles")
        out[tm.get("name")] = q if isinstance(q, list) else []
    return out


class Replay(Node):
    """Publishes the chosen topics of a validated bag as recorded (serialized bytes, original
    spacing / ``rate``), and ``/clock`` from the message stamps when ``own_clock``."""

    def __init__(self, info: bags.BagInfo, topics: list[str], own_clock: bool) -> None:
        super().__init__("replay")
        refuse_undeclared(self)  # `ros2 param set` of a name it lacks: one line
        self.info = info
        self.topics = topics
        qos_of = _offered_qos(info)
        self.pubs: dict[str, Any] = {
            t: self.create_publisher(message_class(info.topics[t]), t, qos_for(qos_of.get(t)))
            for t in topics}
        self.clock_pub = self.create_publisher(Clock, CLOCK_TOPIC, qos_for(None)) if own_clock else None
        self.clock_msg = Clock()
        self.store = bags.typestore()
        self.has_stamp = {t: any(f[0] == "header" for f in self.store.fielddefs.get(
            info.topics[t], ([], []))[1]) for t in topics}
        self.published = 0

    def wait_subscribers(self, timeout_s: float, stop: StopRequest) -> None:
        """Spin until every replayed data topic has a subscriber, at most ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        data_pubs = [p for t, p in self.pubs.items() if t != CLOCK_TOPIC]
        while any(p.get_subscription_count() == 0 for p in data_pubs) and not stop.requested:
            if time.monotonic() > deadline:
                missing = [t for t, p in self.pubs.items() if p.get_subscription_count() == 0]
                self.get_logger().warning(f"no subscriber on {', '.join(missing)} after "
                                          f"{timeout_s} s; replaying anyway")
                return
            rclpy.spin_once(self, timeout_sec=0.05)

    def play(self, start_ns: int, rate: float, stop: StopRequest) -> None:
        """One pass over the bag from log time ``start_ns``, ``rate`` times as fast as recorded,
        until ``stop`` is requested (looked at every 0.1 s at the latest)."""
        t0_wall = time.monotonic()
        last_clock = None
        for topic, msgtype, log_ns, data in bags.iter_raw(self.info.path, self.topics):
            if log_ns < start_ns:
                continue
            due = t0_wall + (log_ns - start_ns) * 1e-9 / rate
            while (wait := due - time.monotonic()) > 0.002 and not stop.requested:
                time.sleep(min(wait - 0.001, 0.1))
            if stop.requested:
                return
            while time.monotonic() < due:
                pass  # the last millisecond: spin for timing
            if self.clock_pub is not None and self.has_stamp[topic]:
                stamp = self.store.deserialize_cdr(data, msgtype).header.stamp
                key = (stamp.sec, stamp.nanosec)
                if last_clock is None or key > last_clock:  # never backwards
                    self.clock_msg.clock.sec, self.clock_msg.clock.nanosec = key
                    self.clock_pub.publish(self.clock_msg)
                    last_clock = key
            self.pubs[topic].publish(data)
            self.published += 1

    def linger(self, seconds: float = 1.0) -> None:
        """Let reliable readers fetch the last samples before the publishers go away."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(self, timeout_sec=0.05)


def replay(args: argparse.Namespace) -> int:
    info = bags.validate(args.bag)
    topics = sorted(info.topics)
    if args.topics:
        unknown = [t for t in args.topics if t not in info.topics]
        if unknown:
            raise bags.BagError(f"{args.bag}: no topic {', '.join(unknown)} in the bag (has "
                                f"{', '.join(topics)})")
        topics = list(args.topics)
    duration = info.duration_s
    if args.start >= duration and duration > 0:
        raise bags.BagError(f"--start {args.start} s is past the end of the bag ({duration:.3f} s)")
    # Our own handlers (runner.StopRequest): Ctrl-C stops the loop, then the node and the
    # context go; rclpy's would shut the context down under a publishing loop.
    stop = StopRequest().install()
    use_project_dds_profile()
    rclpy.init(args=args.ros_args, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = Replay(info, topics, own_clock=not args.no_clock and CLOCK_TOPIC not in topics)
        if args.wait_subscribers:
            node.wait_subscribers(args.wait_timeout_s, stop)
        print(f"pitch-replay: {info.path}: {sum(info.counts[t] for t in topics)} messages on "
              f"{len(topics)} topics, {duration:.3f} s at rate {args.rate:g}", flush=True)
        start_ns = info.start_ns + int(args.start * 1e9)
        passes = 0
        while not stop.requested:
            node.play(start_ns, args.rate, stop)
            passes += 1
            if not args.loop:
                break
        if not stop.requested:
            node.linger()
        print(f"pitch-replay: published {node.published} messages ({passes} pass"
              f"{'es' if passes != 1 else ''})", flush=True)
        node.destroy_node()
    except ExternalShutdownException:
        pass
    finally:
        rclpy.try_shutdown()
    return 0


def make_parser() -> argparse.ArgumentParser:
    p = OneLineArgumentParser(prog="pitch-replay", description=__doc__.split("\n\n")[0])
    p.add_argument("bag", help="bag directory or .mcap file")
    p.add_argument("--rate", type=option_type(REPLAY_RATE), default=REPLAY_RATE.default,
                   help=REPLAY_RATE.describe())
    p.add_argument("--loop", action="store_true", help="start again at the end, until Ctrl-C")
    p.add_argument("--start", type=option_type(REPLAY_START_S), default=REPLAY_START_S.default,
                   help=REPLAY_START_S.describe())
    p.add_argument("--topics", nargs="+", help="replay only these topics")
    p.add_argument("--no-clock", action="store_true",
                   help="do not publish /clock from the message stamps")
    p.add_argument("--wait-subscribers", action="store_true",
                   help="wait until every replayed topic has a subscriber before starting")
    p.add_argument("--wait-timeout-s", type=option_type(REPLAY_WAIT_TIMEOUT_S),
                   default=REPLAY_WAIT_TIMEOUT_S.default,
                   help="longest wait for --wait-subscribers (default %(default)s s)")
    return p


def main(argv: list[str] | None = None) -> int:
    raw = list(sys.argv if argv is None else ["pitch-replay", *argv])
    args = make_parser().parse_args(remove_ros_args(raw)[1:])
    args.ros_args = raw
    try:
        return replay(args)
    except bags.BagError as exc:
        print(f"pitch-replay: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
