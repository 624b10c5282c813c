"""nodes/flow_client.py: what a consumer publishes, with the publisher replaced by a list (an
rclpy node in this process, no other process and no waiting on DDS)."""

from __future__ import annotations

import rclpy
import pytest

from pitch_sim_pkg.contract.clock import stamp_from_step
from pitch_sim_pkg.contract.flow import READY_HOLD_TICKS
from pitch_sim_pkg.nodes.flow_client import FlowClient


class _Sent:
    def __init__(self) -> None:
        self.msgs: list[tuple[str, int, tuple[int, int]]] = []

    def publish(self, m) -> None:
        self.msgs.append((m.consumer, m.last_step, (m.header.stamp.sec, m.header.stamp.nanosec)))


@pytest.fixture
def client():
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("flow_client_test", context=context)
    c = FlowClient(node, "test_consumer", every_steps=100)
    c._pub = _Sent()
    yield c
    node.destroy_node()
    context.try_shutdown()


def test_reports_news_every_n_steps_stamped_with_the_step(client):
    for k in range(350):
        client.update(k)
    assert [m[1] for m in client._pub.msgs] == [99, 199, 299]
    assert client._pub.msgs[0] == ("test_consumer", 99, stamp_from_step(99))


def test_resend_repeats_the_latest_and_is_silent_before_any_step(client):
    client.resend()
    assert client._pub.msgs == []
    client.update(42)
    client.resend()
    client.resend()
    assert [m[1] for m in client._pub.msgs] == [42, 42]
    # a resend counts as a report: the next news report is 100 steps after it
    for k in range(43, 142):
        client.update(k)
    assert [m[1] for m in client._pub.msgs] == [42, 42]
    client.update(142)
    assert [m[1] for m in client._pub.msgs][-1] == 142


def test_threshold_can_change_at_run_time(client):
    client.update(10, every_steps=5)
    client.update(14)
    client.update(15)
    assert [m[1] for m in client._pub.msgs] == [10, 15]


def test_ready_once_matched_on_consecutive_ticks(client):
    """Step 0 ("ready") only after the inputs were matched READY_HOLD_TICKS resend ticks in a
    row; a tick unmatched starts the count again."""
    matched = iter([True, False] + [True] * READY_HOLD_TICKS)
    client.ready = lambda: next(matched)
    for _ in range(1 + READY_HOLD_TICKS):
        client.resend()
    assert client._pub.msgs == []
    client.resend()
    assert [m[1] for m in client._pub.msgs] == [0]
