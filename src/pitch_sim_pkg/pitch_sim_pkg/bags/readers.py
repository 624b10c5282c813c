"""Reading bags into arrays: raw messages in log-time order, topics as column tables, the
vehicle-state samples in step order, and finding the bags named on a command line."""

from __future__ import annotations

import dataclasses
import functools
import os
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping, Sequence

import numpy as np
import yaml
from mcap.reader import make_reader

from pitch_sim_pkg.bags import cdr_arrays
from pitch_sim_pkg.bags.names import mcap_file_of
from pitch_sim_pkg.bags.inspection import BagInfo, validate
from pitch_sim_pkg.bags.schema import BagError, typestore
from pitch_sim_pkg.contract.topics import STATE_TYPES
from pitch_sim_pkg.contract.clock import stamp_to_s


def iter_raw(bag: str | os.PathLike, topics: Iterable[str] | None = None
             ) -> Iterator[tuple[str, str, int, bytes]]:
    """(topic, type, log_time_ns, CDR bytes) in log-time order, from a valid bag."""
    mcap_path = mcap_file_of(bag)
    wanted = set(topics) if topics is not None else None
    with open(mcap_path, "rb") as fh:
        reader = make_reader(fh)
        for schema, channel, message in reader.iter_messages(
                topics=list(wanted) if wanted is not None else None, log_time_order=True):
            yield channel.topic, (schema.name if schema else ""), message.log_time, message.data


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
            out.setdefault(prefix + "stamp", []).append(stamp_to_s(value.stamp))
            out.setdefault(prefix + "stamp_ns", []).append(
                value.stamp.sec * 1_000_000_000 + value.stamp.nanosec)
            out.setdefault(prefix + "frame_id", []).append(value.frame_id)
        elif hasattr(value, "sec") and hasattr(value, "nanosec"):  # builtin_interfaces/Time
            out.setdefault(key, []).append(stamp_to_s(value))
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