"""The smallest real pitch_sim graph: a SprungPitch publisher and a subscriber in two processes.

Kept as a toolchain check (messages generated, DDS between processes): the real nodes are
vehicle_node and friends.
"""

from __future__ import annotations

import math
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from pitch_msgs_pkg.msg import SprungPitch


class SmokeTalker(Node):
    """Publishes a slow sine as SprungPitch at 100 Hz once a subscriber matched; stops after
    `count` messages (0: until Ctrl-C). A reader can match a little after the writer sees it, so
    a test runs the talker until its listener has what it needs."""

    def __init__(self) -> None:
        super().__init__("smoke_talker")
        self.count = self.declare_parameter("count", 100).value
        self.pub = self.create_publisher(SprungPitch, "/sprung/pitch", 10)
        self.sent = 0
        self.timer = self.create_timer(0.01, self.on_timer)
        # start-up and first match logged: a test can time a window from them, not from a spawn
        self.get_logger().info("waiting for a subscriber")

    def on_timer(self) -> None:
        if self.pub.get_subscription_count() == 0:
            return  # wait for discovery, never publish into the void
        if self.sent == 0:
            self.get_logger().info("subscriber matched: publishing")
        msg = SprungPitch()
        msg.step = self.sent
        msg.pitch = 0.01 * math.sin(0.1 * self.sent)
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = "sprung_cg"
        self.pub.publish(msg)
        self.sent += 1
        if 0 < self.count <= self.sent:
            self.get_logger().info(f"sent {self.sent} SprungPitch messages")
            raise SystemExit(0)


class SmokeListener(Node):
    """Counts SprungPitch messages and exits after `count` of them."""

    def __init__(self) -> None:
        super().__init__("smoke_listener")
        self.count = self.declare_parameter("count", 100).value
        self.received = 0
        self.create_subscription(SprungPitch, "/sprung/pitch", self.on_msg, 10)
        self.get_logger().info("subscribed to /sprung/pitch")

    def on_msg(self, msg: SprungPitch) -> None:
        self.received += 1
        if self.received >= self.count:
            self.get_logger().info(
                f"received {self.received} SprungPitch messages, last step {msg.step}"
            )
            raise SystemExit(0)


def _spin(node_cls, args=None) -> int:
    try:
        with rclpy.init(args=args):
            node = node_cls()
            try:
                rclpy.spin(node)
            except SystemExit as done:
                return int(done.code or 0)
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    return 0


def talker_main(args=None) -> None:
    sys.exit(_spin(SmokeTalker, args))


def listener_main(args=None) -> None:
    sys.exit(_spin(SmokeListener, args))
