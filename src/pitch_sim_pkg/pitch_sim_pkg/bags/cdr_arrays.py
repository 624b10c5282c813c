"""Columns of a bag topic straight from its CDR bytes into numpy arrays, at the speed of the data.

The rosbags path (deserialize each message into Python objects, then append every field to a list)
costs ~15 us per VehicleState sample. Here the MCAP file is read through its own index: for each
chunk holding the topic, the chunk's MessageIndex gives the offset of every message of the channel;
the chunk is decompressed once and the messages of one byte length are joined into a 2-D uint8
array; the body viewed as words of 1, 2, 4 or 8 bytes gives every field with one gather per word
size, at offsets computed from the topic's own schema (the ``ros2msg`` text in the bag), so a bag
of another version of a message is decoded with its own layout. Blocks of ~1 MB are decoded while
in the CPU cache and written straight to their rows of the output (log-time order).

CDR (XCDR1, as rmw_fastrtps writes it): a 4-byte encapsulation header (byte 1 = 1: little
endian), then the fields in order, each primitive aligned to its size relative to the end of that
header; a string is a uint32 length (the NUL included) and the bytes; a sequence a uint32 count and
the elements. A string's length (the header's frame_id) and a sequence's count make the layout
vary, so a layout is taken from one message and every message of the same byte length is checked
to carry the same lengths and counts at the same offsets before it is read with it.

The columns are those of ``bags.read_topics`` for the topic, values and dtypes equal (tested on
every fixture against rosbags): a header gives ``stamp`` (s), ``stamp_ns`` and ``frame_id``; a
``builtin_interfaces`` Time/Duration a float (s); nested messages dotted names; integers int64;
``log_time_ns`` per row; a VehicleStateBatch one row per sample. Anything this module does not
lay out (fixed arrays, other sequences, a big-endian or compressed-otherwise file, no index):
:func:`read_columns` returns None and the caller uses rosbags. No ROS import.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import lz4.frame
import numpy as np
import zstandard
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import ChunkIndex
from rosbags.typesys import get_types_from_msg
from rosbags.typesys.base import Nodetype

#: The message type read one row per sample of its ``samples`` sequence (bags.read_topics does).
BATCH_TYPE = "pitch_msgs_pkg/msg/VehicleStateBatch"
#: Types whose sec/nanosec read as one float in seconds (rosbags' Time objects in _flatten).
TIME_TYPES = ("builtin_interfaces/msg/Time", "builtin_interfaces/msg/Duration")
HEADER_TYPE = "std_msgs/msg/Header"
#: Bytes of messages decoded at once (fits a core's L2 cache; see _decode_blocks).
BLOCK_BYTES = 1024 * 1024
#: Distinct layouts tolerated on one topic before giving up (each costs a Python walk).
MAX_LAYOUTS = 64

_CDR_ORIGIN = 4  # alignment is relative to the end of the encapsulation header
_PRIMITIVES: dict[str, str] = {  # ROS primitive -> little-endian numpy type
    "bool": "?", "byte": "u1", "char": "u1", "octet": "u1", "uint8": "u1", "int8": "i1",
    "uint16": "<u2", "int16": "<i2", "uint32": "<u4", "int32": "<i4",
    "uint64": "<u8", "int64": "<i8", "float32": "<f4", "float64": "<f8",
}
_SIZES = {dt: np.dtype(dt).itemsize for dt in _PRIMITIVES.values()}
# MCAP record layout (mcap spec): opcode u8, record length u64, then the fields.
_OP_MESSAGE = 0x05
_MSG_DATA_OFFSET = 1 + 8 + 2 + 4 + 8 + 8  # opcode, length, channel, sequence, log and publish time
_MSG_FIELDS_LEN = 2 + 4 + 8 + 8


class Unsupported(ValueError):
    """A layout or file this module does not read (the caller falls back to rosbags)."""


# --------------------------------------------------------------------------------------------
# Layout of one message, from its type definitions and its bytes
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Column:
    """One output column: ``kind`` num (a primitive at ``offset``), time_s / time_ns (sec at
    ``offset``, nanosec 4 bytes on), str (``size`` bytes at ``offset``, the NUL excluded) or
    const (a constant of the .msg: ``value``)."""

    key: str
    kind: str
    offset: int
    dtype: str = ""
    size: int = 0
    value: Any = None


@dataclass(frozen=True)
class Layout:
    """Where everything is in a message of ``length`` bytes: the columns of each row (one row, or
    one per batch sample), and the (offset, value) of every uint32 length/count it depends on."""

    length: int
    rows: tuple[tuple[Column, ...], ...]
    checks: tuple[tuple[int, int], ...]


def _align(pos: int, size: int) -> int:
    rel = pos - _CDR_ORIGIN
    return pos + (-rel) % size


def _u32(data: bytes, pos: int) -> int:
    if pos + 4 > len(data):
        raise Unsupported("message shorter than its layout")
    return int.from_bytes(data[pos:pos + 4], "little")


def _walk(types: Mapping[str, Any], typename: str, data: bytes, pos: int, prefix: str,
          cols: list[Column], checks: list[tuple[int, int]]) -> int:
    """Lay out one (nested) message from byte ``pos``; append its columns; return the end."""
    try:
        consts, fields = types[typename]
    except KeyError:
        raise Unsupported(f"no definition of {typename}") from None
    pos = _walk_fields(types, fields, data, pos, prefix, cols, checks)
    # rosbags' message classes carry the constants as fields too (after the others)
    cols.extend(Column(prefix + name, "const", 0, value=value) for name, _, value in consts)
    return pos


def _walk_fields(types: Mapping[str, Any], fields: Sequence, data: bytes, pos: int, prefix: str,
                 cols: list[Column], checks: list[tuple[int, int]]) -> int:
    for name, (node, arg) in fields:
        key = prefix + name
        if node == Nodetype.BASE and arg[0] == "string":
            pos = _align(pos, 4)
            n = _u32(data, pos)
            if n < 1:
                raise Unsupported("a CDR string of length 0")
            checks.append((pos, n))
            cols.append(Column(key, "str", pos + 4, size=n - 1))
            pos += 4 + n
        elif node == Nodetype.BASE and arg[0] in _PRIMITIVES:
            dt = _PRIMITIVES[arg[0]]
            size = _SIZES[dt]
            pos = _align(pos, size)
            cols.append(Column(key, "num", pos, dt))
            pos += size
        elif node == Nodetype.NAME and _normalize(arg) in TIME_TYPES:
            pos = _align(pos, 4)  # int32 sec, uint32 nanosec
            cols.append(Column(key, "time_s", pos))
            pos += 8
        elif node == Nodetype.NAME and name == "header" and _normalize(arg) == HEADER_TYPE:
            pos = _align(pos, 4)
            cols.append(Column(prefix + "stamp", "time_s", pos))
            cols.append(Column(prefix + "stamp_ns", "time_ns", pos))
            sub: list[Column] = []
            pos = _walk(types, HEADER_TYPE, data, pos, "", sub, checks)
            cols.extend(Column(prefix + c.key, c.kind, c.offset, c.dtype, c.size)
                        for c in sub if c.key == "frame_id")
        elif node == Nodetype.NAME:
            pos = _walk(types, _normalize(arg), data, pos, key + ".", cols, checks)
        else:
            raise Unsupported(f"field {key}: arrays and sequences are not laid out")
    return pos


def layout_of(types: Mapping[str, Any], msgtype: str, data: bytes) -> Layout:
    """The layout of ``data`` (one CDR message of ``msgtype``); Unsupported if it has none."""
    if len(data) < _CDR_ORIGIN or data[0] != 0 or data[1] != 1:
        raise Unsupported("not little-endian plain CDR")
    checks: list[tuple[int, int]] = []
    if msgtype != BATCH_TYPE:
        cols: list[Column] = []
        end = _walk(types, msgtype, data, _CDR_ORIGIN, "", cols, checks)
        rows: list[tuple[Column, ...]] = [tuple(cols)]
    else:
        fields = types[msgtype][1]
        if [f[0] for f in fields] != ["header", "samples"] or fields[1][1][0] != Nodetype.SEQUENCE:
            raise Unsupported(f"{msgtype}: not a header and a samples sequence")
        end = _walk_fields(types, fields[:1], data, _CDR_ORIGIN, "", [], checks)
        end = _align(end, 4)
        count = _u32(data, end)
        checks.append((end, count))
        end += 4
        sample_type = _normalize(fields[1][1][1][0][1])
        rows = []
        for _ in range(count):
            cols = []
            end = _walk(types, sample_type, data, end, "", cols, checks)
            if any("." in c.key for c in cols):
                raise Unsupported(f"{sample_type}: nested fields in a batch sample")
            # the order of bags._flatten_states: the fields, then the header's three columns
            hdr = ("stamp", "stamp_ns", "frame_id")
            rows.append(tuple([c for c in cols if c.key not in hdr]
                              + [c for c in cols if c.key in hdr]))
    if not 0 <= len(data) - end < 8:  # at most the padding to the next 8-byte boundary
        raise Unsupported(f"message of {len(data)} bytes, its layout ends at {end}")
    return Layout(len(data), tuple(rows), tuple(checks))


def _normalize(name: str) -> str:
    parts = name.split("/")
    return f"{parts[0]}/msg/{parts[1]}" if len(parts) == 2 else name


def types_from_schema(msgtype: str, schema_text: str) -> dict[str, Any]:
    """Type definitions (rosbags' parse) of ``msgtype`` and its dependencies, from a ``ros2msg``
    schema (the .msg text, dependencies after ``====`` / ``MSG: pkg/Name`` lines)."""
    try:
        return dict(get_types_from_msg(schema_text, msgtype))
    except Exception as exc:  # rosbags raises its own parse errors
        raise Unsupported(f"cannot parse the schema of {msgtype}: {exc}") from None


# --------------------------------------------------------------------------------------------
# Decoding many messages of one layout
# --------------------------------------------------------------------------------------------

def _word_index(c: Column, size: int, offset: int | None = None) -> int:
    rel = (c.offset if offset is None else offset) - _CDR_ORIGIN
    if rel % size:
        raise Unsupported(f"{c.key}: not aligned to its size")
    return rel // size


@dataclass(frozen=True)
class _Plan:
    """How decode_group reads a layout: per word size, the (name, dtype) of each field and the
    (fields x rows) word indices; the columns in order with, per row, its Column."""

    words: tuple[tuple[int, tuple[tuple[str, str], ...], np.ndarray], ...]
    columns: tuple[tuple[str, tuple[Column, ...]], ...]


def _plan(layout: Layout) -> _Plan:
    by_key = [{o.key: o for o in row} for row in layout.rows]
    columns = tuple((c.key, tuple(bk[c.key] for bk in by_key)) for c in layout.rows[0])
    per_size: dict[int, list[tuple[str, str, list[int]]]] = {}
    for key, cols in columns:
        first = cols[0]
        if first.kind == "num":
            size = _SIZES[first.dtype]
            per_size.setdefault(size, []).append(
                (key, first.dtype, [_word_index(c, size) for c in cols]))
        elif first.kind == "time_s":  # (time_ns columns read the same two words)
            per_size.setdefault(4, []).append((key + ".sec", "<i4",
                                               [_word_index(c, 4) for c in cols]))
            per_size.setdefault(4, []).append((key + ".nanosec", "<u4",
                                               [_word_index(c, 4, c.offset + 4) for c in cols]))
    words = tuple((size, tuple((e[0], e[1]) for e in entries),
                   np.array([e[2] for e in entries], dtype=np.intp))
                  for size, entries in per_size.items())
    return _Plan(words, columns)


def decode_group(layout: Layout, rows_u8: np.ndarray, plan: _Plan | None = None,
                 flat: bool = True) -> dict[str, np.ndarray]:
    """Columns of M messages of ``layout`` (``rows_u8``: M x length uint8), each M*rows long,
    message-major (the samples of message 0, then of message 1, ...); ``flat=False``: each an
    (M, rows) array, possibly a strided view (for a caller that copies it into place anyway).

    CDR aligns every primitive to its size from the origin, so the message body viewed as words
    of 1, 2, 4 or 8 bytes holds each field in one word: per word size, ONE gather takes every
    field of every row (M x fields x rows), then each column is a reshaped view of its part."""
    m, n = len(rows_u8), len(layout.rows)
    plan = plan or _plan(layout)  # (callers decoding many blocks pass it: hashing a Layout is slow)
    length = rows_u8.shape[1]
    rows_u8 = np.ascontiguousarray(rows_u8)
    words: dict[str, np.ndarray] = {}
    for size, names, idx in plan.words:
        # the body after the encapsulation header as words of `size` bytes: a view, no copy
        w = np.ndarray((m, (length - _CDR_ORIGIN) // size), dtype=f"<u{size}", buffer=rows_u8,
                       offset=_CDR_ORIGIN, strides=(length, size))
        got = w[:, idx]  # (M, fields, rows)
        for f, (name, dt) in enumerate(names):
            words[name] = got[:, f, :].view(dt)
    out: dict[str, np.ndarray] = {}
    for key, cols in plan.columns:
        first = cols[0]
        if first.kind == "num":
            out[key] = words[key]
        elif first.kind == "const":
            out[key] = np.full((m, n), first.value, dtype=np.asarray([first.value]).dtype)
        elif first.kind == "str":
            out[key] = _decode_strings(rows_u8, cols).reshape(m, n)
        else:
            base = next(k for k, cs in plan.columns
                        if cs[0].kind == "time_s" and cs[0].offset == first.offset)
            sec, nsec = words[base + ".sec"], words[base + ".nanosec"]
            if first.kind == "time_s":  # as Python computes sec + nanosec * 1e-9
                out[key] = sec.astype(np.float64) + nsec.astype(np.float64) * 1e-9
            else:
                out[key] = sec.astype(np.int64) * 1_000_000_000 + nsec.astype(np.int64)
    return {k: v.reshape(-1) for k, v in out.items()} if flat else out


def _decode_strings(rows_u8: np.ndarray, cols: Sequence[Column]) -> np.ndarray:
    """A string column (M*rows, message-major), UTF-8 decoded; one value repeated (a frame_id in
    every sample) is found with one comparison and decoded once."""
    m, sizes = len(rows_u8), {c.size for c in cols}
    if sizes == {0}:
        return np.full(m * len(cols), "", dtype="<U1")
    if len(sizes) == 1:
        size = sizes.pop()
        raw = rows_u8[:, np.array([c.offset for c in cols])[:, None] + np.arange(size)]
        if np.all(raw == raw[:1, :1]):
            return np.full(m * len(cols), raw[0, 0].tobytes().decode("utf-8"))
    parts = [np.char.decode(np.ascontiguousarray(rows_u8[:, c.offset:c.offset + c.size])
                            .view(f"S{c.size}").reshape(m), "utf-8")
             if c.size else np.full(m, "", dtype="<U1") for c in cols]
    return np.stack(parts, axis=1).reshape(-1)


#: The dtype np.asarray gives a list of rosbags' Python values, by numpy dtype kind.
_PYTHON_DTYPE = {"i": np.dtype(np.int64), "u": np.dtype(np.int64), "f": np.dtype(np.float64),
                 "b": np.dtype(np.bool_)}


def _as_python_would(col: np.ndarray) -> np.ndarray:
    """The dtype np.asarray gives the list of Python values rosbags returns: int64 for integers
    that fit (uint64 otherwise), float64 for every float, the strings' widest width."""
    if col.dtype.kind in "iu" and col.dtype != np.int64:
        if col.dtype == np.uint64 and col.size and int(col.max()) > np.iinfo(np.int64).max:
            return col
        return col.astype(np.int64)
    if col.dtype.kind == "f" and col.dtype != np.float64:
        return col.astype(np.float64)
    return col


# --------------------------------------------------------------------------------------------
# The MCAP file, through its index
# --------------------------------------------------------------------------------------------

def _decompress(data: bytes, compression: str, size: int) -> bytes:
    if compression == "zstd":
        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == "lz4":
        return lz4.frame.decompress(data)
    if compression == "":
        return data
    raise Unsupported(f"chunk compression {compression!r}")


def _chunk_records(fh: Any, ci: ChunkIndex) -> bytes:
    """The uncompressed records of a chunk (Chunk record: start/end time u64, uncompressed size
    u64, crc u32, compression string, records length u64, records)."""
    fh.seek(ci.chunk_start_offset)
    raw = fh.read(ci.chunk_length)
    if len(raw) != ci.chunk_length or raw[0] != 0x06:
        raise Unsupported("chunk index points at no chunk")
    pos = 1 + 8 + 8 + 8 + 8 + 4
    n = int.from_bytes(raw[pos:pos + 4], "little")
    pos += 4 + n + 8
    records = _decompress(raw[pos:], ci.compression, ci.uncompressed_size)
    if len(records) != ci.uncompressed_size:
        raise Unsupported("chunk of an unexpected uncompressed size")
    return records


def _message_index(fh: Any, offset: int) -> np.ndarray:
    """(log_time, offset) pairs of a MessageIndex record at ``offset`` (u8 opcode, u64 length,
    u16 channel, u32 byte length of the pairs, the pairs)."""
    fh.seek(offset)
    head = fh.read(1 + 8 + 2 + 4)
    if len(head) != 15 or head[0] != 0x07:
        raise Unsupported("no message index where the chunk index says")
    n = int.from_bytes(head[11:15], "little")
    return np.frombuffer(fh.read(n), dtype="<u8").reshape(-1, 2)


def read_columns(mcap_path: str | os.PathLike, topic: str) -> dict[str, np.ndarray] | None:
    """Every message of ``topic`` as columns (those of ``bags.read_topics``, in its log-time order,
    ``log_time_ns`` included); None when this module cannot lay the topic out (use rosbags)."""
    try:
        return _read_columns(mcap_path, topic)
    except (Unsupported, McapError, EOFError):  # (a damaged file: rosbags' path says what is wrong)
        return None


def _read_columns(mcap_path: str | os.PathLike, topic: str) -> dict[str, np.ndarray] | None:
    with open(mcap_path, "rb") as fh:
        summary = make_reader(fh).get_summary()
        if summary is None or not summary.chunk_indexes:
            raise Unsupported("no chunk index")
        chans = [c for c in summary.channels.values() if c.topic == topic]
        if len(chans) != 1 or chans[0].message_encoding != "cdr":
            raise Unsupported(f"{topic}: not one CDR channel")
        chan = chans[0]
        schema = summary.schemas.get(chan.schema_id)
        if schema is None or schema.encoding != "ros2msg":
            raise Unsupported(f"{topic}: no ros2msg schema")
        msgtype = _normalize(schema.name)
        text = schema.data.decode("utf-8")
        # per message length: the messages' bytes (views into the chunks) and sort keys
        by_len: dict[int, tuple[list[memoryview], list[np.ndarray]]] = {}
        for ci in summary.chunk_indexes:
            if chan.id not in ci.message_index_offsets:
                continue
            index = _message_index(fh, ci.message_index_offsets[chan.id])
            if len(index):
                _gather_chunk(_chunk_records(fh, ci), index, ci.chunk_start_offset, by_len)
    if not by_len:
        raise Unsupported(f"{topic}: no messages")
    return _assemble(msgtype, text, by_len)


def _gather_chunk(records: bytes, index: np.ndarray, chunk_start: int, by_len: dict) -> None:
    """Append the chunk's messages of the channel (``index``: its MessageIndex pairs) by length."""
    buf = np.frombuffer(records, dtype=np.uint8)
    offs = index[:, 1].astype(np.int64)
    if offs.max() + _MSG_DATA_OFFSET > len(buf) or np.any(buf[offs] != _OP_MESSAGE):
        raise Unsupported("message index offsets do not point at messages")
    rec_len = _gather(buf, offs + 1, 8).view("<u8").reshape(-1).astype(np.int64)
    data_len = rec_len - _MSG_FIELDS_LEN
    log_time = _gather(buf, offs + 1 + 8 + 2 + 4, 8).view("<u8").reshape(-1)
    # sort keys as mcap's log-time-order reader yields: (log time, chunk, position in chunk)
    keys = np.stack([log_time, np.full(len(offs), chunk_start, dtype=np.uint64),
                     offs.astype(np.uint64)], axis=1)
    starts = offs + _MSG_DATA_OFFSET
    lengths = np.unique(data_len)
    for length in lengths:
        sel = np.flatnonzero(data_len == length) if len(lengths) > 1 else slice(None)
        n = int(length)
        parts, key_parts = by_len.setdefault(n, ([], []))
        # memoryview slices, joined once per length in _assemble: the bytes are copied once
        view = memoryview(records)
        parts.extend([view[a:a + n] for a in starts[sel].tolist()])
        key_parts.append(keys[sel])


def _gather(buf: np.ndarray, starts: np.ndarray, size: int) -> np.ndarray:
    """``size`` bytes from each of ``starts``: an (len(starts), size) uint8 array."""
    return buf[starts[:, None] + np.arange(size)]


def _matches(layout: Layout, rows: np.ndarray) -> np.ndarray:
    """Which messages (rows of equal length) carry the layout's string lengths and counts."""
    if rows.shape[1] != layout.length:
        return np.zeros(len(rows), dtype=bool)
    offs = np.array([0] + [off for off, _ in layout.checks], dtype=np.intp)
    # every uint32 the layout depends on, in one gather; word 0: the encapsulation header
    got = np.ascontiguousarray(rows[:, offs[:, None] + np.arange(4)]).view("<u4")[:, :, 0]
    want = np.array([0x0100] + [v for _, v in layout.checks], dtype=np.uint32)
    return np.all(got[:, 1:] == want[1:], axis=1) & ((got[:, 0] & 0xFFFF) == want[0])


#: Layouts (and parsed types) seen in this process, by (type, schema text): pitch-tables reads
#: hundreds of bags of the same layouts; walking a batch's layout costs milliseconds.
_KNOWN: dict[tuple[str, str], tuple[dict[str, Any], dict[int, list[Layout]]]] = {}


def _assemble(msgtype: str, text: str,
              by_len: Mapping[int, tuple[list[memoryview], list[np.ndarray]]]
              ) -> dict[str, np.ndarray]:
    """The columns, rows in log-time order. Pass 1 gives each message its layout (one vectorized
    check per block and known layout); pass 2 decodes each block while it is in the CPU cache
    and writes it straight to its rows of the output."""
    if (msgtype, text) not in _KNOWN:
        if len(_KNOWN) >= MAX_LAYOUTS:
            _KNOWN.clear()
        _KNOWN[(msgtype, text)] = (types_from_schema(msgtype, text), {})
    types, known = _KNOWN[(msgtype, text)]
    # pass 1: per length, the rows (one array), and per block the layout of each message
    work = []  # (layout, rows of a block or a subset, index of its messages in `key`)
    keys, counts, base = [], [], 0
    for n, (parts, key_parts) in by_len.items():
        rows_all = np.frombuffer(b"".join(parts), dtype=np.uint8).reshape(-1, n)
        k = np.concatenate(key_parts)
        cnt = np.zeros(len(k), dtype=np.int64)
        layouts = known.setdefault(n, [])
        step = max(1, BLOCK_BYTES // n)
        for b0 in range(0, len(rows_all), step):
            rows = rows_all[b0:b0 + step]
            pending = np.ones(len(rows), dtype=bool)
            i = 0
            while pending.any():
                if i == len(layouts):  # none fits: lay out the first message left
                    if len(layouts) >= MAX_LAYOUTS:
                        raise Unsupported("too many distinct layouts")
                    first = int(np.flatnonzero(pending)[0])
                    layouts.append(layout_of(types, msgtype, rows[first].tobytes()))
                layout = layouts[i]
                fits = pending & _matches(layout, rows)
                if fits.any():
                    sel = np.flatnonzero(fits)
                    whole = bool(fits.all())
                    work.append((layout, rows if whole else rows[sel],
                                 base + b0 + (np.arange(len(rows)) if whole else sel)))
                    cnt[b0 + sel] = len(layout.rows)
                    pending &= ~fits
                i += 1
        keys.append(k)
        counts.append(cnt)
        base += len(k)
    key, n_msg = np.concatenate(keys), np.concatenate(counts)
    order = np.lexsort((key[:, 2], key[:, 1], key[:, 0]))
    n_sorted = n_msg[order]
    total = int(n_msg.sum())
    dest = np.empty(len(n_msg), dtype=np.int64)  # first output row of each message
    dest[order] = np.cumsum(n_sorted) - n_sorted
    # pass 2
    out: dict[str, np.ndarray] = {}
    strings: dict[str, list[tuple[Any, np.ndarray]]] = {}
    plans: dict[int, _Plan] = {}
    names: list[str] | None = None
    unsigned: set[str] = set()  # uint64 columns, stored as int64 bits until the end
    for layout, rows, msg_idx in work:
        plan = plans.get(id(layout)) or plans.setdefault(id(layout), _plan(layout))
        dec = decode_group(layout, rows, plan, flat=False)
        if names is None:
            names = list(dec)
        elif list(dec) != names:
            raise Unsupported("layouts with different fields on one topic")
        per = len(layout.rows)
        d = dest[msg_idx]
        contiguous = len(d) == 1 or bool(np.all(np.diff(d) == per))
        where: Any = (slice(int(d[0]), int(d[0]) + len(d) * per) if contiguous
                      else (d[:, None] + np.arange(per)).reshape(-1))
        for k, v in dec.items():
            if v.dtype.kind == "U":  # widths may differ between blocks
                strings.setdefault(k, []).append((where, v.reshape(-1)))
                out.setdefault(k, v)
                continue
            if v.dtype == np.uint64:
                unsigned.add(k)
                v = v.view(np.int64)
            col = out.get(k)
            if col is None:
                col = out[k] = np.empty(total, dtype=_PYTHON_DTYPE[v.dtype.kind])
            elif col.dtype != _PYTHON_DTYPE[v.dtype.kind]:
                raise Unsupported(f"{k}: different types on one topic")
            if contiguous:  # straight from the gathered words into place: one copy
                col[where].reshape(v.shape)[...] = v
            else:
                col[where] = v.reshape(-1)
    for k in unsigned:  # np.asarray of Python ints: int64 if they fit, else uint64
        if np.any(out[k] < 0):
            out[k] = out[k].view(np.uint64)
    for k, parts in strings.items():
        width = max(v.dtype.itemsize for _, v in parts) // 4
        col = out[k] = np.empty(total, dtype=f"<U{width}")
        for where, v in parts:
            col[where] = v
    out["log_time_ns"] = _as_python_would(np.repeat(key[order, 0], n_sorted))
    return out
