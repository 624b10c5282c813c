"""pitch_sim bags: rosbag2-compatible MCAP recording, repair, validation and offline reading.

No rclpy here (the offline tools and the unit tests run without ROS): the MCAP container is written
by ``mcap``'s writer, message definitions and CDR decoding come from ``rosbags``' type store, so no
MCAP or CDR byte is handled by hand.

A bag is a directory (rosbag2 layout)::

    NAME/
      metadata.yaml      rosbag2 "bagfile information" (version 9): topics, types, counts, custom_data
      NAME_0.mcap        profile "ros2", schemas "ros2msg" (nested definitions concatenated in the
                         ROS 2 format, so any MCAP reader decodes the custom types), channels "cdr"

What a crash costs: messages go into zstd/lz4 chunks of at most ``chunk_size`` bytes and the
writer also closes the open chunk every ``flush_interval_s`` of wall time and hands it to the OS,
so a SIGKILL loses at most the last ``flush_interval_s`` (0.5 s by default) plus one callback.
The file then has no summary and ``metadata.yaml`` is missing; :func:`repair` rewrites a valid
file from every complete record and regenerates ``metadata.yaml``.

The run's parameters (whatever produced the bag) are stored twice: as an MCAP metadata record
named ``pitch_sim`` written before the first chunk (so it survives a crash) and in
``metadata.yaml``'s ``custom_data`` (key ``pitch_sim.params``, JSON).
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import functools
import io
import json
import os
import re
import struct
import time
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping, Sequence

import numpy as np
import yaml

from pitch_sim_pkg import cdr_arrays
from pitch_sim_pkg.nodes import conversions

PITCH_PACKAGE = "pitch_msgs_pkg"
#: MCAP metadata record holding the run's parameters and (on clean close) the receive counts.
META_RECORD = "pitch_sim"
#: rosbag2 stores its own copy of metadata.yaml in an MCAP metadata record of this name.
ROSBAG2_RECORD = "rosbag2"
BAG_VERSION = 9  # rosbag2 metadata.yaml version written by Jazzy/Kilted
DEFAULT_CHUNK_SIZE = 256 * 1024  # bytes
DEFAULT_FLUSH_INTERVAL_S = 0.5  # a crash loses at most this much wall time of messages
COMPRESSIONS = ("zstd", "lz4", "none")
MCAP_MAGIC = b"\x89MCAP0\r\n"

#: The graph's topics and their types (nodes/conversions.py, the one place they are defined). A
#: bag is "pitch_sim's" when it carries at least one pitch_msgs_pkg type; a topic listed here with
#: another type is an error.
PITCH_TOPICS: dict[str, str] = dict(conversions.GRAPH_TOPICS)
STATE_TYPES = ("pitch_msgs_pkg/msg/VehicleState", "pitch_msgs_pkg/msg/VehicleStateBatch")


class BagError(ValueError):
    """A path that is not a usable pitch_sim bag; the message is one line saying what is wrong."""


# --------------------------------------------------------------------------------------------
# Types: the ROS 2 Kilted standard types plus pitch_msgs_pkg, from the .msg files.
# --------------------------------------------------------------------------------------------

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
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory(PITCH_PACKAGE)) / "msg"
    except Exception as exc:  # pragma: no cover - only outside the workspace
        raise BagError(f"cannot find the {PITCH_PACKAGE} .msg files ({exc})") from None


@functools.lru_cache(maxsize=1)
def typestore():
    """rosbags type store with the ROS 2 Kilted types and every pitch_msgs_pkg message."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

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


def normalize_type(msgtype: str) -> str:
    """'pkg/Name' or 'pkg/msg/Name' -> 'pkg/msg/Name'."""
    parts = msgtype.split("/")
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    return msgtype


def serialize(msg: Any, msgtype: str) -> bytes:
    """CDR bytes of a rosbags message object (tests and tools; nodes get raw bytes from rclpy)."""
    return bytes(typestore().serialize_cdr(msg, msgtype))


def deserialize(data: bytes, msgtype: str) -> Any:
    """rosbags message object from CDR bytes."""
    return typestore().deserialize_cdr(data, msgtype)


def reliable_qos(depth: int = 1000) -> dict[str, Any]:
    """The offered QoS profile of metadata.yaml (v9 form) for a reliable, volatile, keep-last topic."""
    def inf() -> dict[str, int]:  # rosbag2's "infinite" duration; a fresh dict (no YAML anchors)
        return {"sec": 2147483647, "nsec": 4294967295}

    return {"history": "keep_last", "depth": depth, "reliability": "reliable",
            "durability": "volatile", "deadline": inf(), "lifespan": inf(),
            "liveliness": "automatic", "liveliness_lease_duration": inf(),
            "avoid_ros_namespace_conventions": False}


# --------------------------------------------------------------------------------------------
# Names and paths
# --------------------------------------------------------------------------------------------

def utc_stamp(now: float | None = None) -> str:
    """UTC timestamp for bag names, e.g. 20261214T013000Z."""
    t = _dt.datetime.fromtimestamp(time.time() if now is None else now, tz=_dt.timezone.utc)
    return t.strftime("%Y%m%dT%H%M%S") + f"{t.microsecond // 1000:03d}Z"


def bag_name(scenario: str, config: str, tuning: str, road: str, speed_kmh: float,
             stamp: str | None = None) -> str:
    """Bag directory name from what produced it: scenario_config_tuning_road_speed_timestamp."""
    speed = f"{speed_kmh:g}kmh"
    parts = [scenario, config, tuning, road, speed, stamp or utc_stamp()]
    return "_".join(re.sub(r"[^A-Za-z0-9.+-]", "-", str(p)) for p in parts)


def mcap_file_of(bag: str | os.PathLike) -> Path:
    """The .mcap file of a bag directory (or the path itself if it is a file)."""
    path = Path(bag)
    if path.is_file():
        return path
    files = sorted(path.glob("*.mcap"))
    if not files:
        raise BagError(f"{path}: not a bag: no .mcap file in the directory")
    if len(files) > 1:
        raise BagError(f"{path}: {len(files)} .mcap files; pitch_sim bags have one")
    return files[0]


# --------------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------------

@dataclasses.dataclass
class _Topic:
    name: str
    msgtype: str
    channel_id: int
    rihs01: str
    qos: list
    count: int = 0


class BagWriter:
    """Write a rosbag2 directory with one MCAP file, chunked and flushed for crash safety.

    Parameters
    ----------
    path : bag directory to create (must not exist, or be empty)
    compression : "zstd", "lz4" or "none" (chunk compression)
    chunk_size : a chunk is closed when it exceeds this many bytes (uncompressed)
    flush_interval_s : the open chunk is also closed and handed to the OS when this much wall
        time passed since the last flush (bounds the loss on a crash)
    params : the run's parameters (JSON-serializable), stored in the bag
    """

    def __init__(self, path: str | os.PathLike, compression: str = "zstd",
                 chunk_size: int = DEFAULT_CHUNK_SIZE,
                 flush_interval_s: float = DEFAULT_FLUSH_INTERVAL_S,
                 params: Mapping[str, Any] | None = None) -> None:
        from mcap.writer import CompressionType, Writer

        if compression not in COMPRESSIONS:
            raise BagError(f"compression {compression!r} is not one of {', '.join(COMPRESSIONS)}")
        if chunk_size <= 0:
            raise BagError(f"chunk_size {chunk_size} must be > 0 bytes")
        if flush_interval_s <= 0:
            raise BagError(f"flush_interval_s {flush_interval_s} must be > 0 s")
        self.path = Path(path)
        if self.path.exists() and (not self.path.is_dir() or any(self.path.iterdir())):
            raise BagError(f"{self.path}: already exists; choose another bag name")
        self.path.mkdir(parents=True, exist_ok=True)
        self.mcap_path = self.path / f"{self.path.name}_0.mcap"
        self.compression = compression
        self.flush_interval_s = float(flush_interval_s)
        self.params = dict(params or {})
        self._file = open(self.mcap_path, "wb")
        ctype = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                 "none": CompressionType.NONE}[compression]
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=ctype)
        self._writer.start(profile="ros2", library="pitch_sim bags.py (mcap python)")
        # Before any chunk, so that a crashed bag still says what produced it.
        self._writer.add_metadata(META_RECORD, {"params": json.dumps(self.params, sort_keys=True),
                                                "created_utc": utc_stamp()})
        self._file.flush()
        self._schemas: dict[str, int] = {}
        self.topics: dict[str, _Topic] = {}
        self.first_ns: int | None = None
        self.last_ns: int | None = None
        self._last_flush = time.monotonic()
        self.closed = False

    def add_topic(self, topic: str, msgtype: str, qos: Sequence[Mapping] | None = None) -> int:
        """Register a topic (idempotent); returns its MCAP channel id."""
        msgtype = normalize_type(msgtype)
        if topic in self.topics:
            known = self.topics[topic]
            if known.msgtype != msgtype:
                raise BagError(f"topic {topic} already recorded as {known.msgtype}, not {msgtype}")
            return known.channel_id
        text, rihs01 = msgdef(msgtype)
        if msgtype not in self._schemas:
            self._schemas[msgtype] = self._writer.register_schema(
                name=msgtype, encoding="ros2msg", data=text.encode())
        qos_list = [dict(q) for q in (qos if qos is not None else [reliable_qos()])]
        channel = self._writer.register_channel(
            topic=topic, message_encoding="cdr", schema_id=self._schemas[msgtype],
            metadata={"offered_qos_profiles": yaml.safe_dump(qos_list, sort_keys=False).strip()})
        self.topics[topic] = _Topic(topic, msgtype, channel, rihs01, qos_list)
        return channel

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """Append one serialized (CDR) message; `log_time_ns` is the receive time (ns)."""
        entry = self.topics.get(topic)
        if entry is None:
            raise BagError(f"topic {topic} was not added to the bag")
        self._writer.add_message(channel_id=entry.channel_id, log_time=log_time_ns, data=data,
                                 publish_time=log_time_ns if publish_time_ns is None
                                 else publish_time_ns, sequence=entry.count)
        entry.count += 1
        if self.first_ns is None or log_time_ns < self.first_ns:
            self.first_ns = log_time_ns
        if self.last_ns is None or log_time_ns > self.last_ns:
            self.last_ns = log_time_ns
        # The first message of a topic is flushed at once: with it go the schema and channel
        # records (held in the open chunk until then), so a crashed bag lists every topic.
        if entry.count == 1 or time.monotonic() - self._last_flush >= self.flush_interval_s:
            self.flush()

    def flush(self) -> None:
        """Close the open chunk and hand everything to the OS (survives a SIGKILL; no fsync)."""
        self._writer.flush()
        self._last_flush = time.monotonic()

    def flush_if_due(self) -> None:
        """flush() if flush_interval_s has passed (call from a timer when messages stop)."""
        if time.monotonic() - self._last_flush >= self.flush_interval_s:
            self.flush()

    @property
    def counts(self) -> dict[str, int]:
        """Messages written per topic."""
        return {t.name: t.count for t in self.topics.values()}

    def close(self, received: Mapping[str, int] | None = None,
              custom: Mapping[str, str] | None = None) -> Path:
        """Finish the MCAP summary and write metadata.yaml.

        `received` (messages received per topic, e.g. by the recorder) goes into the bag's
        metadata beside the written counts; `custom` adds string entries to custom_data.
        Returns the bag directory.
        """
        if self.closed:
            return self.path
        self.closed = True
        received = dict(received) if received is not None else self.counts
        extra = {"received": json.dumps(received, sort_keys=True)}
        extra.update({k: str(v) for k, v in (custom or {}).items()})
        self._writer.add_metadata(META_RECORD + ".close", extra)
        info = _metadata_dict(self.mcap_path.name, list(self.topics.values()), self.first_ns,
                              self.last_ns, self.compression, self.params, received, custom)
        text = yaml.safe_dump(info["rosbag2_bagfile_information"], sort_keys=False)
        self._writer.add_metadata(ROSBAG2_RECORD, {"serialized_metadata": text})
        self._writer.finish()
        self._file.close()
        _write_yaml_atomic(self.path / "metadata.yaml", info)
        return self.path

    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _metadata_dict(file_name: str, topics: Sequence[_Topic], first_ns: int | None,
                   last_ns: int | None, compression: str, params: Mapping[str, Any],
                   received: Mapping[str, int] | None,
                   custom: Mapping[str, str] | None = None, repaired: bool = False) -> dict:
    """rosbag2 metadata.yaml content (version 9), as rosbags' own writer lays it out."""
    start = first_ns or 0
    duration = max(0, (last_ns or 0) - start)
    total = sum(t.count for t in topics)
    custom_data = {"pitch_sim.params": json.dumps(dict(params), sort_keys=True)}
    if received is not None:
        custom_data["pitch_sim.received"] = json.dumps(dict(received), sort_keys=True)
    if repaired:
        custom_data["pitch_sim.repaired"] = "true"
    custom_data.update({f"pitch_sim.{k}": str(v) for k, v in (custom or {}).items()})
    return {"rosbag2_bagfile_information": {
        "version": BAG_VERSION,
        "storage_identifier": "mcap",
        "relative_file_paths": [file_name],
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": total,
        "topics_with_message_count": [
            {"topic_metadata": {"name": t.name, "type": t.msgtype, "serialization_format": "cdr",
                                "offered_qos_profiles": t.qos, "type_description_hash": t.rihs01},
             "message_count": t.count}
            for t in topics],
        # Compression is per MCAP chunk (the storage's own), not rosbag2's file/message mode.
        "compression_format": "",
        "compression_mode": "",
        "files": [{"path": file_name, "starting_time": {"nanoseconds_since_epoch": start},
                   "duration": {"nanoseconds": duration}, "message_count": total}],
        "custom_data": custom_data,
        "ros_distro": "kilted",
    }}


def _write_yaml_atomic(path: Path, data: Mapping) -> None:
    tmp = path.with_suffix(".yaml.tmp")
    tmp.write_text(yaml.safe_dump(dict(data), sort_keys=False))
    tmp.replace(path)


# --------------------------------------------------------------------------------------------
# Inspection, validation and repair
# --------------------------------------------------------------------------------------------

@dataclasses.dataclass
class BagInfo:
    """What a valid bag holds (from the MCAP summary)."""

    path: Path  # bag directory (or the .mcap file of a bare-file bag)
    mcap_path: Path
    topics: dict[str, str]  # topic -> type
    counts: dict[str, int]  # messages per topic in the file
    params: dict[str, Any]  # the run's parameters ({} if none stored)
    received: dict[str, int] | None  # what the recorder received (None if not stored)
    start_ns: int
    end_ns: int
    has_metadata_yaml: bool

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) * 1e-9


def _summary_or_error(mcap_path: Path):
    """The MCAP summary, or a one-line BagError saying why the file cannot be read."""
    from mcap.reader import make_reader

    size = mcap_path.stat().st_size
    if size == 0:
        raise BagError(f"{mcap_path}: empty file (0 bytes), not an MCAP bag")
    with open(mcap_path, "rb") as fh:
        head = fh.read(len(MCAP_MAGIC))
        if head != MCAP_MAGIC:
            raise BagError(f"{mcap_path}: not an MCAP file (bad magic bytes)")
        fh.seek(max(0, size - len(MCAP_MAGIC)))
        tail = fh.read()
    if tail != MCAP_MAGIC:
        target = mcap_path.parent if mcap_path.name == f"{mcap_path.parent.name}_0.mcap" else mcap_path
        raise BagError(f"{mcap_path}: truncated MCAP file (no summary; recorder killed?): "
                       f"recover it with `pitch-record --repair {target}`")
    try:
        with open(mcap_path, "rb") as fh:
            reader = make_reader(fh)
            summary = reader.get_summary()
            metas = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    except Exception as exc:
        raise BagError(f"{mcap_path}: unreadable MCAP file ({type(exc).__name__}: "
                       f"{str(exc).splitlines()[0] if str(exc) else ''}); try "
                       f"`pitch-record --repair`") from None
    if summary is None:
        raise BagError(f"{mcap_path}: MCAP file without a summary; recover it with "
                       f"`pitch-record --repair`")
    return summary, metas


def inspect(bag: str | os.PathLike) -> BagInfo:
    """Open a bag (directory or .mcap file) and describe it; BagError if it is not readable."""
    path = Path(bag)
    if not path.exists():
        raise BagError(f"{path}: no such file or directory")
    if path.is_dir():
        if not any(path.glob("*.mcap")):
            if (path / "metadata.yaml").exists():
                raise BagError(f"{path}: metadata.yaml but no .mcap file (only MCAP bags are "
                               f"supported)")
            raise BagError(f"{path}: not a bag directory (no metadata.yaml, no .mcap file)")
    mcap_path = mcap_file_of(path)
    summary, metas = _summary_or_error(mcap_path)
    schemas = summary.schemas
    topics: dict[str, str] = {}
    counts: dict[str, int] = {}
    stats = summary.statistics
    for cid, ch in summary.channels.items():
        schema = schemas.get(ch.schema_id)
        topics[ch.topic] = schema.name if schema else ""
        counts[ch.topic] = counts.get(ch.topic, 0) + (
            stats.channel_message_counts.get(cid, 0) if stats else 0)
    params: dict[str, Any] = {}
    if META_RECORD in metas:
        try:
            params = json.loads(metas[META_RECORD].get("params", "{}"))
        except json.JSONDecodeError:
            params = {}
    received = None
    if META_RECORD + ".close" in metas:
        try:
            received = json.loads(metas[META_RECORD + ".close"].get("received", "null"))
        except json.JSONDecodeError:
            received = None
    return BagInfo(path=path, mcap_path=mcap_path, topics=topics, counts=counts, params=params,
                   received=received,
                   start_ns=stats.message_start_time if stats else 0,
                   end_ns=stats.message_end_time if stats else 0,
                   has_metadata_yaml=(path / "metadata.yaml").exists() if path.is_dir() else False)


def validate(bag: str | os.PathLike, require_types: Iterable[str] = (),
             require_any_of: Iterable[str] = ()) -> BagInfo:
    """inspect() plus the checks that make a bag pitch_sim's.

    - at least one pitch_msgs_pkg type (else: "not a pitch_sim bag", naming what it has);
    - every known graph topic (PITCH_TOPICS) present has the expected type;
    - every type of `require_types` is on some topic; at least one of `require_any_of` if given.
    """
    info = inspect(bag)
    if not info.topics:
        raise BagError(f"{info.path}: empty bag (no topics, no messages)")
    have = set(info.topics.values())
    if not any(t.startswith(PITCH_PACKAGE + "/") for t in have):
        listing = ", ".join(f"{k} [{v}]" for k, v in sorted(info.topics.items())) or "no topics"
        raise BagError(f"{info.path}: not a pitch_sim bag (no {PITCH_PACKAGE} topics; has "
                       f"{listing})")
    for topic, expected in PITCH_TOPICS.items():
        got = info.topics.get(topic)
        if got is not None and got != expected:
            raise BagError(f"{info.path}: topic {topic} has type {got}, expected {expected}")
    for msgtype in require_types:
        if msgtype not in have:
            raise BagError(f"{info.path}: missing topic of type {msgtype} (has "
                           f"{', '.join(sorted(info.topics))})")
    any_of = list(require_any_of)
    if any_of and not have.intersection(any_of):
        raise BagError(f"{info.path}: missing topic of type {' or '.join(any_of)} (has "
                       f"{', '.join(sorted(info.topics))})")
    return info


@dataclasses.dataclass
class RepairReport:
    """What repair() found and wrote."""

    bag: Path
    mcap_path: Path
    messages: int  # messages recovered
    counts: dict[str, int]
    first_ns: int | None
    last_ns: int | None
    was_valid: bool  # the file already had its summary (only metadata.yaml was rewritten)
    stopped_at: str  # why reading stopped ("end of file", the error of the incomplete record)


def _read_records(mcap_path: Path) -> tuple[list, str]:
    """Every record of the file up to the first incomplete one, and why reading stopped."""
    from mcap.stream_reader import StreamReader

    records: list = []
    with open(mcap_path, "rb") as fh:
        try:
            for rec in StreamReader(fh, record_size_limit=1 << 30).records:
                records.append(rec)
        except Exception as exc:  # EndOfFile, struct.error, a bad chunk: stop at what is complete
            return records, f"{type(exc).__name__} {str(exc).splitlines()[0] if str(exc) else ''}".strip()
    return records, "end of file"


def repair(bag: str | os.PathLike) -> RepairReport:
    """Recover a bag left by a killed recorder: keep every complete record, rewrite a valid MCAP
    file (summary, indexes) in place and regenerate metadata.yaml. A valid bag only gets its
    metadata.yaml rewritten (counts from the file). BagError if nothing is recoverable."""
    from mcap.records import Channel, Header, Message, Metadata, Schema
    from mcap.writer import CompressionType, Writer

    path = Path(bag)
    if not path.exists():
        raise BagError(f"{path}: no such file or directory")
    mcap_path = mcap_file_of(path)
    if mcap_path.stat().st_size == 0:
        raise BagError(f"{mcap_path}: empty file (0 bytes): nothing to recover")
    with open(mcap_path, "rb") as fh:
        if fh.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise BagError(f"{mcap_path}: not an MCAP file (bad magic bytes): nothing to recover")
    try:
        _summary_or_error(mcap_path)
        was_valid = True
    except BagError:
        was_valid = False
    records, stopped = _read_records(mcap_path)
    header = next((r for r in records if isinstance(r, Header)), None)
    if header is None:
        raise BagError(f"{mcap_path}: no complete MCAP header: nothing to recover")
    schemas = {r.id: r for r in records if isinstance(r, Schema)}
    channels = {r.id: r for r in records if isinstance(r, Channel)}
    metas = [r for r in records if isinstance(r, Metadata) and r.name != ROSBAG2_RECORD]
    messages = [r for r in records if isinstance(r, Message) and r.channel_id in channels]
    compression = _compression_of(mcap_path)
    params: dict[str, Any] = {}
    received = None
    for m in metas:
        if m.name == META_RECORD:
            params = json.loads(m.metadata.get("params", "{}"))
        if m.name == META_RECORD + ".close":
            received = json.loads(m.metadata.get("received", "null"))

    tmp = mcap_path.with_suffix(".mcap.repair")
    ctype = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
             "none": CompressionType.NONE}[compression]
    topics: dict[int, _Topic] = {}
    first = last = None
    with open(tmp, "wb") as fh:
        w = Writer(fh, chunk_size=DEFAULT_CHUNK_SIZE, compression=ctype)
        w.start(profile=header.profile or "ros2", library=header.library)
        for m in metas:
            w.add_metadata(m.name, dict(m.metadata))
        schema_ids = {sid: w.register_schema(s.name, s.encoding, s.data)
                      for sid, s in schemas.items()}
        for cid, ch in channels.items():
            new_id = w.register_channel(ch.topic, ch.message_encoding,
                                        schema_ids.get(ch.schema_id, 0), dict(ch.metadata))
            schema = schemas.get(ch.schema_id)
            msgtype = schema.name if schema else ""
            try:
                rihs = typestore().hash_rihs01(msgtype)
            except Exception:
                rihs = ""
            qos = ch.metadata.get("offered_qos_profiles")
            topics[cid] = _Topic(ch.topic, msgtype, new_id, rihs,
                                 yaml.safe_load(qos) if qos else [])
        for msg in messages:
            t = topics[msg.channel_id]
            w.add_message(t.channel_id, msg.log_time, msg.data, msg.publish_time, msg.sequence)
            t.count += 1
            first = msg.log_time if first is None else min(first, msg.log_time)
            last = msg.log_time if last is None else max(last, msg.log_time)
        bag_topics = list(topics.values())
        info = _metadata_dict(mcap_path.name, bag_topics, first, last, compression, params,
                              received, repaired=not was_valid)
        w.add_metadata(ROSBAG2_RECORD, {"serialized_metadata": yaml.safe_dump(
            info["rosbag2_bagfile_information"], sort_keys=False)})
        w.finish()
    tmp.replace(mcap_path)
    if path.is_dir():
        _write_yaml_atomic(path / "metadata.yaml", info)
    return RepairReport(bag=path, mcap_path=mcap_path, messages=len(messages),
                        counts={t.name: t.count for t in bag_topics}, first_ns=first,
                        last_ns=last, was_valid=was_valid, stopped_at=stopped)


def _compression_of(mcap_path: Path) -> str:
    """Compression of the file's first chunk ("none" if it has none)."""
    from mcap.records import Chunk
    from mcap.stream_reader import StreamReader

    try:
        with open(mcap_path, "rb") as fh:
            for rec in StreamReader(fh, emit_chunks=True, record_size_limit=1 << 30).records:
                if isinstance(rec, Chunk):
                    return rec.compression or "none"
    except Exception:
        pass
    return "zstd"


# --------------------------------------------------------------------------------------------
# Reading into arrays
# --------------------------------------------------------------------------------------------

def iter_raw(bag: str | os.PathLike, topics: Iterable[str] | None = None
             ) -> Iterator[tuple[str, str, int, bytes]]:
    """(topic, type, log_time_ns, CDR bytes) in log-time order, from a valid bag."""
    from mcap.reader import make_reader

    mcap_path = mcap_file_of(bag)
    wanted = set(topics) if topics is not None else None
    with open(mcap_path, "rb") as fh:
        reader = make_reader(fh)
        for schema, channel, message in reader.iter_messages(
                topics=list(wanted) if wanted is not None else None, log_time_order=True):
            yield channel.topic, (schema.name if schema else ""), message.log_time, message.data


def _stamp_s(stamp: Any) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


class Table(dict):
    """Column name -> numpy array, one row per sample (a dict with `len()` of rows as .rows)."""

    @property
    def rows(self) -> int:
        return len(next(iter(self.values()))) if self else 0


@functools.lru_cache(maxsize=None)
def _field_names(cls: type) -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(cls) if not f.name.startswith("__"))


def _flatten(msg: Any, prefix: str, out: dict[str, list]) -> None:
    """Append the fields of one message to column lists: numbers as numbers, header as
    stamp (s), stamp_ns and frame_id, nested messages with a dotted prefix."""
    for name in _field_names(type(msg)):
        value = getattr(msg, name)
        key = prefix + name
        if name == "header" and hasattr(value, "stamp"):
            out.setdefault(prefix + "stamp", []).append(_stamp_s(value.stamp))
            out.setdefault(prefix + "stamp_ns", []).append(
                value.stamp.sec * 1_000_000_000 + value.stamp.nanosec)
            out.setdefault(prefix + "frame_id", []).append(value.frame_id)
        elif hasattr(value, "sec") and hasattr(value, "nanosec"):  # builtin_interfaces/Time
            out.setdefault(key, []).append(_stamp_s(value))
        elif dataclasses.is_dataclass(value):
            _flatten(value, key + ".", out)
        else:
            out.setdefault(key, []).append(value)


def _flatten_states(samples: Sequence[Any], out: dict[str, list]) -> None:
    """_flatten for VehicleState samples (flat numbers + header), the hot path of reading."""
    if not samples:
        return
    names = tuple(n for n in _field_names(type(samples[0])) if n != "header")
    cols = [out.setdefault(n, []) for n in names]
    stamp, stamp_ns, frame = (out.setdefault(k, []) for k in ("stamp", "stamp_ns", "frame_id"))
    for m in samples:
        st = m.header.stamp
        stamp.append(st.sec + st.nanosec * 1e-9)
        stamp_ns.append(st.sec * 1_000_000_000 + st.nanosec)
        frame.append(m.header.frame_id)
        for col, n in zip(cols, names):
            col.append(getattr(m, n))


def _to_table(columns: Mapping[str, list]) -> Table:
    table = Table()
    for key, values in columns.items():
        try:
            arr = np.asarray(values)
            if arr.dtype == object:
                raise ValueError
        except ValueError:
            arr = np.empty(len(values), dtype=object)
            arr[:] = values
        table[key] = arr
    return table


def read_topics(bag: str | os.PathLike, topics: Iterable[str] | None = None) -> dict[str, Table]:
    """Every message of the chosen topics as a Table of columns (VehicleStateBatch flattened into
    its samples, so a batch topic reads like a VehicleState topic). Also `log_time_ns`."""
    columns: dict[str, dict[str, list]] = {}
    store = typestore()
    for topic, msgtype, log_ns, data in iter_raw(bag, topics):
        msg = store.deserialize_cdr(data, msgtype)
        cols = columns.setdefault(topic, {})
        if msgtype == "pitch_msgs_pkg/msg/VehicleStateBatch":
            _flatten_states(msg.samples, cols)
            cols.setdefault("log_time_ns", []).extend([log_ns] * len(msg.samples))
        else:
            _flatten(msg, "", cols)
            cols.setdefault("log_time_ns", []).append(log_ns)
    return {t: _to_table(c) for t, c in columns.items()}


def state_topic(info: BagInfo) -> str:
    """The topic holding the vehicle state: a VehicleStateBatch topic if any (it is the one the
    graph records losslessly in lockstep), else a VehicleState topic."""
    for wanted in reversed(STATE_TYPES):
        for topic, msgtype in sorted(info.topics.items()):
            if msgtype == wanted:
                return topic
    raise BagError(f"{info.path}: missing topic of type {' or '.join(STATE_TYPES)} (has "
                   f"{', '.join(sorted(info.topics))})")


def vehicle_states(bag: str | os.PathLike) -> Table:
    """The vehicle-state samples of a pitch_sim bag as columns (VehicleState field names, plus
    stamp (s), stamp_ns), in step order with duplicates removed; BagError if there are none or
    the steps have gaps."""
    info = validate(bag, require_any_of=STATE_TYPES)
    topic = state_topic(info)
    cols = cdr_arrays.read_columns(mcap_file_of(bag), topic)  # numpy from the CDR; None: rosbags
    table = Table(cols) if cols is not None else read_topics(bag, [topic])[topic]
    if not table.rows:
        raise BagError(f"{info.path}: topic {topic} has no messages")
    steps = table["step"].astype(np.int64)
    order = np.argsort(steps, kind="stable")
    keep = np.ones(len(order), dtype=bool)
    keep[1:] = np.diff(steps[order]) != 0
    idx = order[keep]
    out = Table({k: v[idx] for k, v in table.items()})
    gaps = np.flatnonzero(np.diff(out["step"].astype(np.int64)) != 1)
    if gaps.size:
        k = int(out["step"][gaps[0]])
        raise BagError(f"{info.path}: {topic} has {gaps.size} gap(s) in its steps (first after "
                       f"step {k}): the recording lost samples")
    return out


def step_gaps(table: Mapping[str, np.ndarray]) -> int:
    """Number of missing step indices between the first and the last sample of a table."""
    steps = np.unique(np.asarray(table["step"], dtype=np.int64))
    if steps.size == 0:
        return 0
    return int(steps[-1] - steps[0] + 1 - steps.size)


def read_metadata_yaml(bag: str | os.PathLike) -> dict[str, Any]:
    """The rosbag2 bagfile information of a bag directory (parsed metadata.yaml)."""
    path = Path(bag) / "metadata.yaml"
    if not path.exists():
        raise BagError(f"{bag}: no metadata.yaml (unfinished recording? run `pitch-record "
                       f"--repair {bag}`)")
    data = yaml.safe_load(path.read_text())
    try:
        return data["rosbag2_bagfile_information"]
    except (TypeError, KeyError):
        raise BagError(f"{path}: not a rosbag2 metadata.yaml") from None


def find_bags(paths: Iterable[str | os.PathLike]) -> list[Path]:
    """Bags named on a command line: a bag directory or .mcap file as is; any other directory is
    searched (one level deep, then recursively) for bag directories. BagError for a path that
    does not exist or holds no bag."""
    found: list[Path] = []
    for p in map(Path, paths):
        if not p.exists():
            raise BagError(f"{p}: no such file or directory")
        if p.is_file() or any(p.glob("*.mcap")) or (p / "metadata.yaml").exists():
            found.append(p)
            continue
        subs = sorted({m.parent for m in p.rglob("*.mcap")})
        if not subs:
            raise BagError(f"{p}: no bag in this directory (no .mcap file)")
        found.extend(subs)
    return found
