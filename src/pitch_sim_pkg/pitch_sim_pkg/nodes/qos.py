"""rclpy QoS profiles built from the graph's QoS intents (contract/qos.py)."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from pitch_sim_pkg.contract import qos as intents
from pitch_sim_pkg.contract.qos import CONTROL_DEPTH, STREAM_DEPTH, QosIntent

_DURABILITY = {intents.VOLATILE: DurabilityPolicy.VOLATILE,
               intents.TRANSIENT_LOCAL: DurabilityPolicy.TRANSIENT_LOCAL}


def profile(intent: QosIntent) -> QoSProfile:
    """The keep-last QoSProfile of an intent."""
    return QoSProfile(depth=intent.depth, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=_DURABILITY[intent.durability])


def stream_qos(depth: int = STREAM_DEPTH) -> QoSProfile:
    """Reliable, volatile, keep-last ``depth``: /clock, the flow-control progress, state readers.

    A reliable writer matches both reliable (rclpy's default) and best-effort (sensor-data)
    readers."""
    return profile(intents.stream(depth))


def latched_qos(depth: int = 1) -> QoSProfile:
    """Reliable, transient-local, keep-last ``depth``: the brake command and the road segments,
    so a node that starts late still gets the current program / road window."""
    return profile(intents.latched(depth))


def control_qos(depth: int = CONTROL_DEPTH) -> QoSProfile:
    """Reliable, volatile: flow-control progress reports."""
    return profile(intents.control(depth))


def is_durable(qos: QoSProfile) -> bool:
    """Whether a profile is transient local."""
    return qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
