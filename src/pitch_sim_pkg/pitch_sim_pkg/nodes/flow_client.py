"""The consumer side of lockstep flow control: one client for every declared consumer.

A node that the vehicle waits for (metrics_node with ``consumer_name``, pitch-record --lockstep,
the tests' listener) creates a FlowClient and calls :meth:`FlowClient.update` with the last step
it has fully processed; the client publishes ConsumerProgress when the protocol says so
(contract/flow.py): on news of ``every_steps`` steps, and again every PROGRESS_RESEND_S of wall
time.
"""

from __future__ import annotations

from typing import Callable

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from pitch_msgs_pkg.msg import ConsumerProgress

from pitch_sim_pkg.contract.clock import stamp_from_step
from pitch_sim_pkg.contract.flow import (PROGRESS_EVERY_STEPS, PROGRESS_RESEND_S, READY_HOLD_TICKS,
                                         report_due, resend_step)
from pitch_sim_pkg.contract.topics import PROGRESS_TOPIC, VEHICLE_TOPIC_NAMES
from pitch_sim_pkg.nodes.qos import control_qos


def inputs_matched(node: Node) -> bool:
    """Whether ``node`` subscribes to at least one vehicle topic (VEHICLE_TOPIC_NAMES) and every
    such subscription has a publisher matched."""
    subs = [s for s in node.subscriptions if s.topic_name in VEHICLE_TOPIC_NAMES]
    return bool(subs) and all(s.get_publisher_count() > 0 for s in subs)


class FlowClient:
    """Publishes ``node``'s progress as ``consumer`` on /flow/progress.

    The resend timer runs on the steady clock: it is about lost messages in wall time, and a
    ``use_sim_time`` node whose /clock stalls (a waiting vehicle) must still resend.
    """

    def __init__(self, node: Node, consumer: str, every_steps: int = PROGRESS_EVERY_STEPS,
                 resend_s: float = PROGRESS_RESEND_S,
                 ready: Callable[[], bool] | None = None) -> None:
        self.every_steps = int(every_steps)
        # Before its first sample: "ready" (step 0, flow.py) once ready() has said its inputs
        # are matched on READY_HOLD_TICKS resend ticks in a row; by default, once every
        # subscription of the node on a vehicle topic is.
        self.ready = ready if ready is not None else lambda: inputs_matched(node)
        self.ready_ticks = 0
        self.step = -1  # last step processed (-1: none yet)
        self.reported = -1  # last step reported (-1: none yet)
        self._msg = ConsumerProgress()
        self._msg.consumer = consumer
        self._pub = node.create_publisher(ConsumerProgress, PROGRESS_TOPIC, control_qos())
        self._timer = node.create_timer(resend_s, self.resend,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))

    def update(self, step: int, every_steps: int | None = None) -> None:
        """Everything up to ``step`` is processed; report it if it is news enough
        (``every_steps``: a new threshold, e.g. a parameter changed at run time)."""
        if every_steps is not None:
            self.every_steps = int(every_steps)
        self.step = step
        if report_due(step, self.reported, self.every_steps):
            self._publish(step)

    def resend(self) -> None:
        """The wall-time timer: the latest step again, news or not."""
        if self.step < 0:
            self.ready_ticks = self.ready_ticks + 1 if self.ready() else 0
        step = resend_step(self.step, self.ready_ticks >= READY_HOLD_TICKS)
        if step is not None:
            self._publish(step)

    def _publish(self, step: int) -> None:
        m = self._msg
        m.last_step = step
        m.header.stamp.sec, m.header.stamp.nanosec = stamp_from_step(step)
        self._pub.publish(m)
        self.reported = step
