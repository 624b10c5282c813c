"""pitch-foxglove: the graph's topics live in Foxglove, over the Foxglove WebSocket protocol.

The node subscribes to the graph's topics raw (``raw=True``: the serialized CDR bytes, nothing
deserialized) and serves them with ``foxglove-sdk``'s WebSocket server (subprotocol
``foxglove.websocket.v1``, default ``ws://127.0.0.1:8765``). Each topic is advertised as
foxglove_bridge advertises a ROS 2 topic: ``encoding: cdr``, schema name the type
(``pitch_msgs_pkg/msg/SprungPitch``), ``schemaEncoding: ros2msg`` and as schema the .msg file's
text followed by each dependency's (a line of 80 ``=``, ``MSG: pkg/Name``, its text), so Foxglove
decodes the bytes exactly as it does from foxglove_bridge, comments and units included.

A topic is subscribed once it has a publisher, with the durability its publishers offer (as
pitch-record does): a transient-local topic's history (the road, the brake program) reaches a
view started late. Only topics a client subscribed are forwarded. ``max_rate_hz`` > 0 thins the
per-step topics (/sprung/pitch, /vehicle/state, /vehicle/state_batch, /clock) to at most that
many messages per second of wall time each, for a browser; the event topics always pass.

Bad input (a port in use, a host that does not resolve, a topic that is not the graph's): one
line on stderr, exit 2.
"""

from __future__ import annotations

import sys
import time
from typing import Any, Callable

import foxglove
from rclpy.exceptions import InvalidParameterValueException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from pitch_sim_pkg.bags.schema import BagError, ros2msg_schema
from pitch_sim_pkg.core.params import ParameterError
from pitch_sim_pkg.nodes.messages import message_class
from pitch_sim_pkg.nodes.participants import SideParticipant, on_vehicle_side
from pitch_sim_pkg.nodes.ros_params import NodeParameters
from pitch_sim_pkg.nodes.runner import spin_node
from pitch_sim_pkg.contract.parameters import FOXGLOVE_NODE, foxglove_node_specs
from pitch_sim_pkg.contract.topics import (
    CLOCK_TOPIC, GRAPH_TOPICS, PITCH_TOPIC, STATE_BATCH_TOPIC, STATE_TOPIC)

NODE_NAME = FOXGLOVE_NODE
#: Topics published every step (or every few): the ones ``max_rate_hz`` thins.
STEP_TOPICS = (PITCH_TOPIC, STATE_TOPIC, STATE_BATCH_TOPIC, CLOCK_TOPIC)
#: Reader depth: a lockstep vehicle bursts up to max_lead_steps (2000) steps ahead.
READER_DEPTH = 2000
#: Wall-clock period of looking for publishers of the topics not subscribed yet (s).
DISCOVERY_PERIOD_S = 0.2


class Forwarder:
    """On ``node``: subscribes, raw, to each of ``channels``' topics once it has a publisher
    (with its publishers' durability) and logs every message into the topic's Foxglove channel;
    a step topic (STEP_TOPICS) at most once per ``min_period_ns()`` of wall time (0: all)."""

    def __init__(self, node: Node, channels: dict[str, foxglove.Channel],
                 min_period_ns: Callable[[], int]) -> None:
        self.node = node
        self.channels = channels
        self.min_period_ns = min_period_ns
        self.subs: dict[str, Any] = {}
        node.create_timer(DISCOVERY_PERIOD_S, self.discover)
        self.discover()

    def discover(self) -> None:
        """Subscribe to each served topic once it has a publisher, with its publishers' durability."""
        for topic, channel in self.channels.items():
            if topic in self.subs:
                continue
            infos = self.node.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            durable = all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                          for i in infos)
            qos = QoSProfile(depth=READER_DEPTH, history=HistoryPolicy.KEEP_LAST,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=(DurabilityPolicy.TRANSIENT_LOCAL if durable
                                         else DurabilityPolicy.VOLATILE))
            self.subs[topic] = self.node.create_subscription(
                message_class(GRAPH_TOPICS[topic]), topic,
                self._forwarder(channel, topic in STEP_TOPICS), qos, raw=True)

    def _forwarder(self, channel: foxglove.Channel, thinned: bool) -> Callable[[bytes], None]:
        log = channel.log
        has_sinks = channel.has_sinks
        min_period_ns = self.min_period_ns
        last_ns = [-(1 << 62)]

        def forward(data: bytes) -> None:
            if not has_sinks():  # no client subscribed: nothing to do
                return
            if thinned:
                period = min_period_ns()
                if period:
                    now = time.monotonic_ns()
                    if now - last_ns[0] < period:
                        return
                    last_ns[0] = now
            log(data)
        return forward


class FoxgloveNode(Node):
    """Forwards the graph's topics, raw, to Foxglove WebSocket clients; see the module docstring.

    The vehicle's topics are taken by this node, every other one by a second node in a DDS
    participant of its own (``pitch_foxglove_inputs``, nodes/participants.py), so that only the
    vehicle pushes into the shared-memory port it delivers to here, as in pitch-record.
    ``args``: the command line (sys.argv when None), for the second participant's ROS arguments."""

    def __init__(self, args: list[str] | None = None) -> None:
        super().__init__(NODE_NAME)
        try:
            self.prm = NodeParameters(self, foxglove_node_specs(), on_change=self._on_change)
        except InvalidParameterValueException as exc:  # a descriptor's range refused an override
            raise ParameterError(str(exc).partition("Reason: ")[2]) from None
        self.prm.check_all()
        v = self.prm.values
        self.period_ns = 0
        self._on_change(["max_rate_hz"])
        self.context_fg = foxglove.Context()
        self.channels: dict[str, foxglove.Channel] = {}
        for topic in v["topics"]:
            msgtype = GRAPH_TOPICS[topic]
            try:
                text = ros2msg_schema(msgtype)
            except BagError as exc:  # a message package not installed: one line, exit 2
                raise ParameterError(str(exc)) from None
            schema = foxglove.Schema(name=msgtype, encoding="ros2msg", data=text.encode("utf-8"))
            self.channels[topic] = foxglove.Channel(topic, schema=schema, message_encoding="cdr",
                                                    context=self.context_fg)
        try:
            self.server = foxglove.start_server(name="pitch_sim", host=v["host"], port=v["port"],
                                                context=self.context_fg)
        except RuntimeError as exc:
            reason = str(exc).removeprefix("FoxgloveError: ")
            raise ParameterError(f"cannot serve on {v['host']}:{v['port']}: {reason}") from None
        mine = {t: c for t, c in self.channels.items() if on_vehicle_side(GRAPH_TOPICS[t])}
        others = {t: c for t, c in self.channels.items() if t not in mine}
        self.side = SideParticipant(sys.argv if args is None else args, "foxglove-inputs")
        self.inputs = Node(SideParticipant.node_name(self.get_name()), context=self.side.context)
        self.forwarders = (Forwarder(self, mine, self.min_period),
                           Forwarder(self.inputs, others, self.min_period))
        self.side.start(self.inputs)
        # The second thread's failure is raised in this node's executor: the node stops as it
        # would have with one participant.
        self.create_timer(DISCOVERY_PERIOD_S, self.side.check)
        self.get_logger().info(f"serving {len(self.channels)} topics on "
                               f"ws://{v['host']}:{self.server.port}")

    def min_period(self) -> int:
        """The step topics' least wall-clock period between two forwarded messages (ns; 0: all)."""
        return self.period_ns

    def _on_change(self, names: list[str]) -> None:
        if "max_rate_hz" in names:
            rate = self.prm.values["max_rate_hz"]
            self.period_ns = int(round(1e9 / rate)) if rate > 0 else 0

    def stop(self) -> None:
        """Stop the WebSocket server (clients see the connection close) and the second
        participant."""
        self.server.stop()
        self.side.stop()
        self.inputs.destroy_node()
        self.side.shutdown()


def main(args: list[str] | None = None) -> None:
    """Entry point of ``pitch-foxglove`` and ``foxglove_node``."""
    spin_node(NODE_NAME, lambda: FoxgloveNode(args), args, on_exit=FoxgloveNode.stop)


if __name__ == "__main__":
    main()
