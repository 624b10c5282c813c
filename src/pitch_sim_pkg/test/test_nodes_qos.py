"""nodes/qos.py: the rclpy profiles are the contract's intents."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy

from pitch_sim_pkg.contract import qos as intents
from pitch_sim_pkg.nodes import qos


def test_profiles_follow_the_intents():
    for intent in (intents.latched(3), intents.stream(), intents.control(), intents.offered(True, 9)):
        p = qos.profile(intent)
        assert p.depth == intent.depth and p.history == HistoryPolicy.KEEP_LAST
        assert p.reliability == ReliabilityPolicy.RELIABLE
        assert qos.is_durable(p) == (intent.durability == intents.TRANSIENT_LOCAL)


def test_role_helpers():
    assert qos.latched_qos(5).durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert qos.latched_qos(5).depth == 5
    assert qos.stream_qos().durability == DurabilityPolicy.VOLATILE
    assert qos.stream_qos().depth == intents.STREAM_DEPTH
    assert qos.control_qos().depth == intents.CONTROL_DEPTH
