"""Opening, validating and repairing bags: what a bag holds (inspect), whether it is pitch_sim's
(validate), and the recovery of a bag left by a killed recorder (repair)."""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path
from typing import Any, Iterable

import yaml
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import Writer

from pitch_sim_pkg.bags.names import mcap_file_of
from pitch_sim_pkg.bags.schema import PITCH_PACKAGE, PITCH_TOPICS, BagError, typestore
from pitch_sim_pkg.bags.writer import (COMPRESSION_TYPES, DEFAULT_CHUNK_SIZE, MCAP_MAGIC,
                                       META_RECORD, ROSBAG2_RECORD, TopicEntry, metadata_dict,
                                       write_yaml_atomic)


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
    was_valid: bool  # the file already had its summary (the .mcap was not rewritten)
    stopped_at: str  # why reading stopped ("end of file", the error of the incomplete record)
    rewrote: tuple[str, ...] = ()  # the files written (none: a complete, healthy bag)


def _read_records(mcap_path: Path) -> tuple[list, str]:
    """Every record of the file up to the first incomplete one, and why reading stopped."""
    records: list = []
    with open(mcap_path, "rb") as fh:
        try:
            for rec in StreamReader(fh, record_size_limit=1 << 30).records:
                records.append(rec)
        except Exception as exc:  # EndOfFile, struct.error, a bad chunk: stop at what is complete
            return records, f"{type(exc).__name__} {str(exc).splitlines()[0] if str(exc) else ''}".strip()
    return records, "end of file"


def _healthy(path: Path, info: BagInfo) -> bool:
    """Whether a bag whose MCAP file is valid needs nothing: a bare .mcap file, or a directory
    whose metadata.yaml reads and counts what the file holds."""
    if not path.is_dir():
        return True
    try:
        meta = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    except (OSError, yaml.YAMLError, TypeError, KeyError):
        return False
    return isinstance(meta, dict) and meta.get("message_count") == sum(info.counts.values())


def repair(bag: str | os.PathLike) -> RepairReport:
    """Recover a bag left by a killed recorder: keep every complete record, rewrite a valid MCAP
    file (summary, indexes) in place and regenerate metadata.yaml. A valid MCAP file is never
    rewritten: a healthy bag is left as it is (``rewrote`` empty), a missing or stale
    metadata.yaml is regenerated from the file. BagError if nothing is recoverable."""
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
        info = inspect(path)
        was_valid = True
    except BagError:
        was_valid = False
    if was_valid and _healthy(path, info):
        return RepairReport(bag=path, mcap_path=mcap_path, messages=sum(info.counts.values()),
                            counts=dict(info.counts), first_ns=info.start_ns, last_ns=info.end_ns,
                            was_valid=True, stopped_at="end of file")
    records, stopped = _read_records(mcap_path)
    header = next((r for r in records if isinstance(r, Header)), None)
    if header is None:
        raise BagError(f"{mcap_path}: no complete MCAP header: nothing to recover")
    schemas = {r.id: r for r in records if isinstance(r, Schema)}
    channels = {r.id: r for r in records if isinstance(r, Channel)}
    metas = [r for r in records if isinstance(r, Metadata) and r.name != ROSBAG2_RECORD]
    messages = [r for r in records if isinstance(r, Message) and r.channel_id in channels]
    compression = compression_of(mcap_path)
    params: dict[str, Any] = {}
    received = None
    for m in metas:
        if m.name == META_RECORD:
            params = json.loads(m.metadata.get("params", "{}"))
        if m.name == META_RECORD + ".close":
            received = json.loads(m.metadata.get("received", "null"))

    if was_valid:  # a valid file with a missing or stale metadata.yaml: only that is written
        topics = {cid: _topic_entry(ch, schemas, cid) for cid, ch in channels.items()}
        first, last = _count(topics, messages)
        rewrote: tuple[str, ...] = ()
    else:
        topics, first, last = _rewrite(mcap_path, header, metas, schemas, channels, messages,
                                       compression, params, received)
        rewrote = (mcap_path.name,)
    bag_topics = list(topics.values())
    meta = metadata_dict(mcap_path.name, bag_topics, first, last, compression, params,
                         received, repaired=not was_valid)
    if path.is_dir():
        write_yaml_atomic(path / "metadata.yaml", meta)
        rewrote += ("metadata.yaml",)
    return RepairReport(bag=path, mcap_path=mcap_path, messages=len(messages),
                        counts={t.name: t.count for t in bag_topics}, first_ns=first,
                        last_ns=last, was_valid=was_valid, stopped_at=stopped, rewrote=rewrote)


def _topic_entry(ch: Channel, schemas: dict[int, Schema], channel_id: int) -> TopicEntry:
    """metadata.yaml's entry of a channel: type, type hash, offered QoS (count 0)."""
    schema = schemas.get(ch.schema_id)
    msgtype = schema.name if schema else ""
    rihs = ch.metadata.get("topic_type_hash", "")
    if not rihs:  # a bag of before topic_type_hash: the hash of its type
        try:
            rihs = typestore().hash_rihs01(msgtype)
        except Exception:
            rihs = ""
    qos = ch.metadata.get("offered_qos_profiles")
    return TopicEntry(ch.topic, msgtype, channel_id, rihs, yaml.safe_load(qos) if qos else [])


def _count(topics: dict[int, TopicEntry], messages: list[Message]) -> tuple[int | None, int | None]:
    """Count ``messages`` into their topics (by original channel id); (first, last) log time."""
    first = last = None
    for msg in messages:
        topics[msg.channel_id].count += 1
        first = msg.log_time if first is None else min(first, msg.log_time)
        last = msg.log_time if last is None else max(last, msg.log_time)
    return first, last


def _rewrite(mcap_path: Path, header: Header, metas: list[Metadata], schemas: dict[int, Schema],
             channels: dict[int, Channel], messages: list[Message], compression: str,
             params: dict[str, Any], received: Any) -> tuple[dict[int, TopicEntry], int | None, int | None]:
    """A valid MCAP file of the complete records, written next to the file and moved over it;
    (topics by original channel id, first, last log time)."""
    tmp = mcap_path.with_suffix(".mcap.repair")
    with open(tmp, "wb") as fh:
        w = Writer(fh, chunk_size=DEFAULT_CHUNK_SIZE, compression=COMPRESSION_TYPES[compression])
        w.start(profile=header.profile or "ros2", library=header.library)
        for m in metas:
            w.add_metadata(m.name, dict(m.metadata))
        schema_ids = {sid: w.register_schema(s.name, s.encoding, s.data)
                      for sid, s in schemas.items()}
        topics = {cid: _topic_entry(ch, schemas, w.register_channel(
            ch.topic, ch.message_encoding, schema_ids.get(ch.schema_id, 0), dict(ch.metadata)))
            for cid, ch in channels.items()}
        for msg in messages:
            w.add_message(topics[msg.channel_id].channel_id, msg.log_time, msg.data,
                          msg.publish_time, msg.sequence)
        first, last = _count(topics, messages)
        info = metadata_dict(mcap_path.name, list(topics.values()), first, last, compression,
                             params, received, repaired=True)
        w.add_metadata(ROSBAG2_RECORD, {"serialized_metadata": yaml.safe_dump(
            info["rosbag2_bagfile_information"], sort_keys=False)})
        w.finish()
    tmp.replace(mcap_path)
    return topics, first, last


def compression_of(mcap_path: Path) -> str:
    """Compression of the file's first chunk ("none" if it has none)."""
    try:
        with open(mcap_path, "rb") as fh:
            for rec in StreamReader(fh, emit_chunks=True, record_size_limit=1 << 30).records:
                if isinstance(rec, Chunk):
                    return rec.compression or "none"
    except Exception:
        pass
    return "zstd"
