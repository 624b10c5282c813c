"""Message types of a bag: the rosbags type store (ROS 2 Kilted + pitch_msgs_pkg), type names,
CDR (de)serialization, and the QoS form of metadata.yaml. Also BagError, the one error type."""

from __future__ import annotations

import functools
import os
import re
from pathlib import Path
from typing import Any, Callable

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
from ament_index_python.resources import get_resource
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


# foxglove_bridge's (and rosbag2's) reading of a .msg file's field types (message_definition_
# cache.cpp): a type at the start of a line, an optional array suffix, then white space.
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_PRIMITIVES = frozenset({"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16",
                         "uint16", "int32", "uint32", "int64", "uint64", "string"})
_SEPARATOR = "=" * 80 + "\n"


def msg_file_text(package: str, name: str) -> str:
    """The text of ``package``'s ``name``.msg as installed (ament index: rosidl_interfaces)."""
    try:
        share = get_package_share_directory(package)
        index, _ = get_resource("rosidl_interfaces", package)
    except (PackageNotFoundError, LookupError):
        raise BagError(f"no message package {package!r} installed") from None
    for line in index.splitlines():
        if os.path.basename(line) == f"{name}.msg":
            with open(os.path.join(share, line), encoding="utf-8") as fh:
                return fh.read()
    raise BagError(f"{package} has no message {name}")


def ros2msg_schema(msgtype: str, read: Callable[[str, str], str] = msg_file_text) -> str:
    """The ``ros2msg`` schema of ``msgtype`` ('pkg/msg/Name') as rosbag2 and foxglove_bridge
    build it: the .msg text (comments and units kept), then every dependency once, depth first,
    in sorted order, each after a line of 80 '=' and ``MSG: pkg/Name``. ``read(package, name)``
    returns a .msg file's text."""
    seen: set[str] = set()

    def text_of(package: str, name: str) -> str:
        text = read(package, name)
        deps = set()
        for t in _FIELD_TYPE.findall(text):
            if t not in _PRIMITIVES:
                deps.add(t if "/" in t else f"{package}/{t}")
        for dep in sorted(deps):
            if dep not in seen:
                seen.add(dep)
                pkg, _, dep_name = dep.partition("/")
                text += "\n" + _SEPARATOR + f"MSG: {dep}\n" + text_of(pkg, dep_name.split("/")[-1])
        return text

    package, _, name = msgtype.partition("/msg/")
    return text_of(package, name)


@functools.lru_cache(maxsize=None)
def msgdef(msgtype: str) -> tuple[str, str]:
    """(schema text, RIHS01 type hash) of a type: the installed .msg files' text as rosbag2
    writes it (ros2msg_schema); outside a ROS environment (no ament index) the type store's
    generated text, without comments. The hash is rosbags' RIHS01 of the type (equal to the
    type support's: test_recorder checks it against the publishers')."""
    store = typestore()
    if msgtype not in store.types:
        raise BagError(f"unknown message type {msgtype!r}")
    try:
        text = ros2msg_schema(msgtype)
    except BagError:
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
    return qos_dict("keep_last", intent.depth, intent.reliability, intent.durability)


def _duration(ns: int) -> dict[str, int]:
    """A QoS duration (ns) in metadata.yaml's form; rmw's "infinite" (or 0: unset) as rosbag2
    writes it."""
    if ns <= 0 or ns >= 2147483647 * 10**9:
        return _infinite()
    return {"sec": ns // 10**9, "nsec": ns % 10**9}


def qos_dict(history: str, depth: int, reliability: str, durability: str,
             deadline_ns: int = 0, lifespan_ns: int = 0, liveliness: str = "automatic",
             lease_ns: int = 0, avoid_ros_namespace_conventions: bool = False) -> dict[str, Any]:
    """An offered QoS profile in metadata.yaml's (v9) form from its policies (lower-case names
    as rclpy's enums spell them, durations in ns), e.g. of a publisher the recorder matched."""
    return {"history": history, "depth": int(depth), "reliability": reliability,
            "durability": durability, "deadline": _duration(deadline_ns),
            "lifespan": _duration(lifespan_ns), "liveliness": liveliness,
            "liveliness_lease_duration": _duration(lease_ns),
            "avoid_ros_namespace_conventions": bool(avoid_ros_namespace_conventions)}


def reliable_qos(depth: int = 1000) -> dict[str, Any]:
    """The offered QoS profile of metadata.yaml (v9 form) for a reliable, volatile, keep-last topic."""
    return offered_qos(qos_intents.stream(depth))
