"""Message types of a bag: the rosbags type store (ROS 2 Kilted + pitch_msgs_pkg), type names,
CDR (de)serialization, and the QoS form of metadata.yaml. Also BagError, the one error type."""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

from ament_index_python.packages import get_package_share_directory
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from pitch_sim_pkg.contract import qos as qos_intents
from pitch_sim_pkg.contract.topics import GRAPH_TOPICS, PITCH_PACKAGE

#: The graph's topics and their types (contract/topics.py, the one place they are defined). A
#: bag is "pitch_sim's" when it carries at least one pitch_msgs_pkg type; a topic listed here with
#: another type is an error.
PITCH_TOPICS: dict[str, str] = dict(GRAPH_TOPICS)


class BagError(ValueError):
    """A path that is not a usable pitch_sim bag; the message is one line saying what is wrong."""


def _msg_dir() -> Path:
    """Directory of pitch_msgs_pkg's .msg files: the source tree first (always current), else the
    installed share directory."""
    here = Path(__file__).resolve()
    for parent in here.parents:
        cand = parent / "pitch_msgs_pkg" / "msg"
        if cand.is_dir():
            return cand
        cand = parent / "src" / "pitch_msgs_pkg" / "msg"
        if cand.is_dir():
            return cand
    try:
        return Path(get_package_share_directory(PITCH_PACKAGE)) / "msg"
    except Exception as exc:  # pragma: no cover - only outside the workspace
        raise BagError(f"cannot find the {PITCH_PACKAGE} .msg files ({exc})") from None


@functools.lru_cache(maxsize=1)
def typestore() -> Any:
    """rosbags type store with the ROS 2 Kilted types and every pitch_msgs_pkg message."""
    store = get_typestore(Stores.ROS2_KILTED)
    types: dict = {}
    for path in sorted(_msg_dir().glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"{PITCH_PACKAGE}/msg/{path.stem}"))
    store.register(types)
    return store


def msgdef(msgtype: str) -> tuple[str, str]:
    """(definition text in the ROS 2 concatenated .msg format, RIHS01 type hash) of a type."""
    store = typestore()
    if msgtype not in store.types:
        raise BagError(f"unknown message type {msgtype!r}")
    text, _ = store.generate_msgdef(msgtype, ros_version=2)
    return text, store.hash_rihs01(msgtype)


def serialize(msg: Any, msgtype: str) -> bytes:
    """CDR bytes of a rosbags message object (tests and tools; nodes get raw bytes from rclpy)."""
    return bytes(typestore().serialize_cdr(msg, msgtype))


def deserialize(data: bytes, msgtype: str) -> Any:
    """rosbags message object from CDR bytes."""
    return typestore().deserialize_cdr(data, msgtype)


def _infinite() -> dict[str, int]:
    """rosbag2's "infinite" duration; a fresh dict each time (no YAML anchors)."""
    return {"sec": 2147483647, "nsec": 4294967295}


def offered_qos(intent: qos_intents.QosIntent) -> dict[str, Any]:
    """An offered QoS profile in metadata.yaml's (v9) form, from a QoS intent."""
    return {"history": "keep_last", "depth": intent.depth, "reliability": intent.reliability,
            "durability": intent.durability, "deadline": _infinite(), "lifespan": _infinite(),
            "liveliness": "automatic", "liveliness_lease_duration": _infinite(),
            "avoid_ros_namespace_conventions": False}


def reliable_qos(depth: int = 1000) -> dict[str, Any]:
    """The offered QoS profile of metadata.yaml (v9 form) for a reliable, volatile, keep-last topic."""
    return offered_qos(qos_intents.stream(depth))
