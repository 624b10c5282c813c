"""cdr_arrays: numpy columns straight from the CDR bytes equal rosbags' (every field, its dtype,
the row order), on every fixture and on bags written here with every layout variation the CDR
allows (string lengths, batch sizes, alignment phases, NaN, huge integers, several chunks,
compressions); a layout it does not read falls back (None) instead of decoding garbage."""

from __future__ import annotations

import dataclasses
import math
import struct
from pathlib import Path

import numpy as np
import pytest

from pitch_sim_pkg import bags
from pitch_sim_pkg.bags import cdr_arrays

FIXTURES = Path(__file__).resolve().parents[3] / "bags" / "fixtures"
VS = "pitch_msgs_pkg/msg/VehicleState"
VSB = "pitch_msgs_pkg/msg/VehicleStateBatch"
SP = "pitch_msgs_pkg/msg/SprungPitch"
CLOCK = "rosgraph_msgs/msg/Clock"


def assert_same_columns(got: dict, ref: dict) -> None:
    """Exact equality: the same keys in the same order, dtypes, values (NaN equal to NaN)."""
    assert list(got) == list(ref)
    for k in ref:
        assert got[k].dtype == ref[k].dtype, (k, got[k].dtype, ref[k].dtype)
        np.testing.assert_array_equal(got[k], ref[k], err_msg=k)
        if got[k].dtype.kind == "f":  # the bits too (NaN payloads, -0.0)
            assert got[k].tobytes() == ref[k].tobytes(), k


def both(bag: Path, topic: str) -> tuple[dict | None, dict]:
    return cdr_arrays.read_columns(bags.mcap_file_of(bag), topic), bags.read_topics(bag, [topic])[topic]


def _stamp(ts, ns: int, frame: str):
    return ts.types["std_msgs/msg/Header"](
        stamp=ts.types["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
        frame_id=frame)


def state(ts, k: int, frame: str = "sprung_cg", **over):
    cls = ts.types[VS]
    names = [f.name for f in dataclasses.fields(cls)
             if not f.name.startswith("__") and f.name != "header" and not f.name.isupper()]
    ints = {"step", "stale_inputs", "stale_road_steps", "stale_brake_steps"}
    # distinct, non-trivial values per field and step (so a swapped offset cannot pass)
    vals = {n: (k * 7 + i) if n in ints else math.sin(k + 0.1 * i) * 10 ** (i % 7 - 3)
            for i, n in enumerate(names)}
    vals["step"], vals["stale_inputs"] = k, k % 4
    vals.update(over)
    return cls(header=_stamp(ts, k * 1_000_000, frame), **vals)


def write(path: Path, batches: list[list[int]], frames=None, compression: str = "zstd",
          chunk_size: int | None = None, little_endian: bool = True, **over) -> Path:
    ts = bags.typestore()
    kw = {"chunk_size": chunk_size} if chunk_size else {}
    with bags.BagWriter(path, compression=compression, **kw) as w:
        for topic, t in (("/vehicle/state_batch", VSB), ("/vehicle/state", VS),
                         ("/sprung/pitch", SP), ("/clock", CLOCK)):
            w.add_topic(topic, t)
        for i, ks in enumerate(batches):
            frame = frames[i % len(frames)] if frames else "sprung_cg"
            samples = [state(ts, k, frame, **over) for k in ks]
            msg = ts.types[VSB](header=samples[-1].header, samples=samples)
            log = 10**9 + ks[-1] * 10**6
            w.write("/vehicle/state_batch",
                    bytes(ts.serialize_cdr(msg, VSB, little_endian=little_endian)), log)
            w.write("/vehicle/state", bytes(ts.serialize_cdr(samples[0], VS,
                                                             little_endian=little_endian)), log)
            for k in ks:
                p = ts.types[SP](header=_stamp(ts, k * 10**6, frame), step=k, pitch=1e-4 * k,
                                 pitch_rate=-2.0 * k, pitch_accel=0.5)
                w.write("/sprung/pitch", bytes(ts.serialize_cdr(p, SP, little_endian=little_endian)),
                        10**9 + k * 10**6)
            clock = ts.types[CLOCK](clock=ts.types["builtin_interfaces/msg/Time"](
                sec=ks[-1] // 1000, nanosec=(ks[-1] % 1000) * 10**6))
            w.write("/clock", bytes(ts.serialize_cdr(clock, CLOCK, little_endian=little_endian)), log)
    return path


def consecutive(n_batches: int, size: int, start: int = 0) -> list[list[int]]:
    return [list(range(start + i * size, start + (i + 1) * size)) for i in range(n_batches)]


@pytest.mark.parametrize("fixture", sorted(p.name for p in FIXTURES.iterdir() if p.is_dir()))
def test_every_fixture_topic_equals_rosbags_or_falls_back(fixture):
    bag = FIXTURES / fixture
    try:
        info = bags.inspect(bag)
    except bags.BagError:  # the truncated fixture has no summary: no index to read through
        assert cdr_arrays.read_columns(bags.mcap_file_of(bag), "/vehicle/state_batch") is None
        return
    decoded = 0
    for topic in info.topics:
        got, ref = both(bag, topic)
        if got is not None:
            assert_same_columns(got, ref)
            decoded += 1
    assert decoded >= 1


@pytest.mark.parametrize("frames, sizes", [
    (["sprung_cg"], [10]),
    # frame_id lengths 0..9 move every later field by 1..7 bytes of padding
    ([""] + ["f" * n for n in range(1, 10)], [10]),
    (["sprung_cg", "ü-frame"], [1, 3, 10, 7]),  # UTF-8, and batch sizes varying per message
])
def test_batches_of_every_layout_equal_rosbags(tmp_path, frames, sizes):
    batches, k = [], 0
    for i in range(60):
        n = sizes[i % len(sizes)]
        batches.append(list(range(k, k + n)))
        k += n
    bag = write(tmp_path / "b", batches, frames, chunk_size=4096)  # many chunks
    for topic in ("/vehicle/state_batch", "/vehicle/state", "/sprung/pitch", "/clock"):
        got, ref = both(bag, topic)
        assert got is not None, topic
        assert_same_columns(got, ref)


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_compressions(tmp_path, compression):
    bag = write(tmp_path / "c", consecutive(30, 10), compression=compression, chunk_size=8192)
    got, ref = both(bag, "/vehicle/state_batch")
    assert_same_columns(got, ref)


def test_nan_inf_and_integers_beyond_int64(tmp_path):
    bag = write(tmp_path / "n", consecutive(5, 4), brake_demand_time=math.nan,
                pitch=-math.inf, stale_road_steps=2**64 - 1)
    got, ref = both(bag, "/vehicle/state_batch")
    assert_same_columns(got, ref)
    assert got["stale_road_steps"].dtype == np.uint64 and got["stale_road_steps"][0] == 2**64 - 1


def test_log_time_order_with_duplicates_and_out_of_order_writes(tmp_path):
    # a batch written twice (a replayed history) and one written late: rosbags' order kept
    batches = consecutive(20, 10)
    batches = batches[:5] + [batches[3]] + batches[5:12] + batches[13:] + [batches[12]]
    bag = write(tmp_path / "o", batches, chunk_size=2048)
    got, ref = both(bag, "/vehicle/state_batch")
    assert_same_columns(got, ref)


def test_vehicle_states_same_through_both_paths(tmp_path, monkeypatch):
    bag = write(tmp_path / "v", consecutive(50, 10), chunk_size=4096)
    fast = bags.vehicle_states(bag)
    monkeypatch.setattr(cdr_arrays, "read_columns", lambda *a: None)
    slow = bags.vehicle_states(bag)
    assert_same_columns(dict(fast), dict(slow))
    assert np.array_equal(fast["step"], np.arange(500))


def test_big_endian_and_unknown_layouts_fall_back(tmp_path):
    bag = write(tmp_path / "be", consecutive(3, 10), little_endian=False)
    assert cdr_arrays.read_columns(bags.mcap_file_of(bag), "/vehicle/state_batch") is None
    # ... and the tables still come, through rosbags
    assert bags.vehicle_states(bag).rows == 30
    # sequences and arrays are not laid out: the road profile (float64[]) falls back
    ts = bags.typestore()
    with bags.BagWriter(tmp_path / "road") as w:
        w.add_topic("/road/profile", "pitch_msgs_pkg/msg/RoadProfile")
        msg = ts.types["pitch_msgs_pkg/msg/RoadProfile"](
            header=_stamp(ts, 0, ""), segment_index=0, start_distance=0.0, spacing=0.1,
            elevation=np.zeros(3), road_class="A", gd_n0=0.0, waviness=2.0, seed=1)
        w.write("/road/profile", bags.serialize(msg, "pitch_msgs_pkg/msg/RoadProfile"), 1)
    assert cdr_arrays.read_columns(bags.mcap_file_of(tmp_path / "road"), "/road/profile") is None


def test_layout_follows_the_bags_own_schema(tmp_path):
    """A bag of another version of a message (fields reordered, other types) is decoded with the
    schema it carries, not with ours."""
    text = ("std_msgs/Header header\nfloat32 a\nint16 b\nbool c\nstring note\nfloat64 d\n"
            "uint8 K=3\n" + "=" * 80 + "\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\n"
            "string frame_id\n" + "=" * 80 + "\nMSG: builtin_interfaces/Time\nint32 sec\n"
            "uint32 nanosec\n")
    from mcap.writer import Writer

    def cdr(i: int) -> bytes:
        note = ("x" * (i % 5)).encode() + b"\0"
        frame = b"base\0"
        out = bytearray(b"\x00\x01\x00\x00")

        def put(fmt: str, *v, align: int):
            while (len(out) - 4) % align:
                out.append(0)
            out.extend(struct.pack("<" + fmt, *v))
        put("iI", -i, 7 * i, align=4)
        put("I", len(frame), align=4)
        out.extend(frame)
        put("f", 0.5 * i, align=4)
        put("h", -i, align=2)
        put("?", i % 2 == 1, align=1)
        put("I", len(note), align=4)
        out.extend(note)
        put("d", i / 3, align=8)
        return bytes(out)

    path = tmp_path / "other.mcap"
    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start("ros2", "test")
        sid = w.register_schema("other_pkg/msg/Thing", "ros2msg", text.encode())
        cid = w.register_channel("/thing", "cdr", sid)
        for i in range(40):
            w.add_message(cid, log_time=i, publish_time=i, data=cdr(i))
        w.finish()
    got = cdr_arrays.read_columns(path, "/thing")
    assert got is not None
    i = np.arange(40)
    assert list(got) == ["stamp", "stamp_ns", "frame_id", "a", "b", "c", "note", "d", "K",
                         "log_time_ns"]
    assert np.array_equal(got["stamp_ns"], -i * 10**9 + 7 * i)
    assert np.array_equal(got["a"], 0.5 * i) and got["a"].dtype == np.float64
    assert np.array_equal(got["b"], -i) and got["b"].dtype == np.int64
    assert np.array_equal(got["c"], i % 2 == 1)
    assert list(got["note"]) == ["x" * (n % 5) for n in i]
    assert np.array_equal(got["d"], i / 3)
    assert np.all(got["K"] == 3) and np.all(got["frame_id"] == "base")


def test_a_message_that_does_not_fit_its_schema_falls_back(tmp_path):
    bag = write(tmp_path / "t", consecutive(3, 10))
    mcap = bags.mcap_file_of(bag)
    types = cdr_arrays.types_from_schema(VS, bags.msgdef(VS)[0])
    good = bags.serialize(state(bags.typestore(), 1), VS)
    assert cdr_arrays.layout_of(types, VS, good).length == len(good)
    for bad in (good[:-9], good + b"\0" * 8, b"\x00\x00" + good[2:]):
        with pytest.raises(cdr_arrays.Unsupported):
            cdr_arrays.layout_of(types, VS, bad)
    assert cdr_arrays.read_columns(mcap, "/no/such/topic") is None
