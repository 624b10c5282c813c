"""Bag I/O without ROS: write, read back with independent readers, repair, validate."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader as Rosbag2Reader

from pitch_sim_pkg import bags

SP = "pitch_msgs_pkg/msg/SprungPitch"
VS = "pitch_msgs_pkg/msg/VehicleState"
VSB = "pitch_msgs_pkg/msg/VehicleStateBatch"


def _types():
    ts = bags.typestore()
    return ts, ts.types["std_msgs/msg/Header"], ts.types["builtin_interfaces/msg/Time"]


def pitch_msg(k: int):
    ts, H, T = _types()
    return ts.types[SP](header=H(stamp=T(sec=k // 1000, nanosec=(k % 1000) * 1_000_000),
                                 frame_id="sprung_cg"),
                        step=k, pitch=1e-4 * k, pitch_rate=-2.0 * k, pitch_accel=0.5)


def state_msg(k: int):
    ts, H, T = _types()
    cls = ts.types[VS]
    kwargs = {}
    import dataclasses
    for f in dataclasses.fields(cls):
        if f.name.startswith("__") or f.name == "header":
            continue
        kwargs[f.name] = 0.0
    kwargs.update(step=k, stale_inputs=0, stale_road_steps=0, stale_brake_steps=0,
                  pitch=0.01 * k, speed=27.0 - 0.001 * k)
    return cls(header=H(stamp=T(sec=k // 1000, nanosec=(k % 1000) * 1_000_000),
                        frame_id="sprung_cg"), **kwargs)


def batch_msg(ks):
    ts, H, T = _types()
    samples = [state_msg(k) for k in ks]
    return ts.types[VSB](header=samples[-1].header, samples=samples)


def write_bag(path: Path, n: int = 3000, batch: int = 10, params=None, **kw) -> Path:
    with bags.BagWriter(path, params=params or {"scenario": "unit", "config": "I"}, **kw) as w:
        w.add_topic("/sprung/pitch", SP)
        w.add_topic("/vehicle/state_batch", VSB)
        for k in range(n):
            w.write("/sprung/pitch", bags.serialize(pitch_msg(k), SP), 10**9 + k * 10**6)
            if (k + 1) % batch == 0:
                w.write("/vehicle/state_batch",
                        bags.serialize(batch_msg(range(k + 1 - batch, k + 1)), VSB),
                        10**9 + k * 10**6)
    return path


@pytest.fixture(scope="module")
def bag(tmp_path_factory) -> Path:
    return write_bag(tmp_path_factory.mktemp("bags") / "unit_bag")


def test_rosbags_anyreader_decodes_custom_types(bag):
    with AnyReader([bag]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert counts == {"/sprung/pitch": 3000, "/vehicle/state_batch": 300}
        steps = []
        for conn, _, raw in reader.messages(connections=[c for c in reader.connections
                                                         if c.topic == "/vehicle/state_batch"]):
            msg = reader.deserialize(raw, conn.msgtype)
            steps += [s.step for s in msg.samples]
        assert steps == list(range(3000))


def test_mcap_reader_with_ros2_decoder_decodes_custom_types(bag):
    with open(bags.mcap_file_of(bag), "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        seen = {}
        for schema, channel, _, decoded in reader.iter_decoded_messages():
            seen.setdefault(channel.topic, decoded)
    assert seen["/sprung/pitch"].header.frame_id == "sprung_cg"
    assert seen["/sprung/pitch"].pitch_rate == -0.0
    assert [s.step for s in seen["/vehicle/state_batch"].samples] == list(range(10))


def test_metadata_yaml_is_rosbag2_and_has_counts_and_params(bag):
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in meta["topics_with_message_count"]}
    assert counts == {"/sprung/pitch": 3000, "/vehicle/state_batch": 300}
    assert meta["message_count"] == 3300
    assert json.loads(meta["custom_data"]["pitch_sim.params"]) == {"scenario": "unit", "config": "I"}
    # rosbags' own rosbag2 reader parses it
    with Rosbag2Reader(bag) as reader:
        assert reader.message_count == 3300
        assert reader.duration == 2999 * 10**6 + 1
        assert {c.topic: c.msgcount for c in reader.connections} == counts


def test_inspect_reads_params_and_counts(bag):
    info = bags.validate(bag)
    assert info.params == {"scenario": "unit", "config": "I"}
    assert info.counts == {"/sprung/pitch": 3000, "/vehicle/state_batch": 300}
    assert info.received == info.counts
    assert info.topics["/vehicle/state_batch"] == VSB


def test_vehicle_states_flattens_batches_in_step_order(bag):
    table = bags.vehicle_states(bag)
    assert table.rows == 3000
    np.testing.assert_array_equal(table["step"], np.arange(3000))
    np.testing.assert_allclose(table["pitch"], 0.01 * np.arange(3000), rtol=0, atol=0)
    np.testing.assert_allclose(table["stamp"], np.arange(3000) * 1e-3, rtol=0, atol=1e-12)


def test_vehicle_states_rejects_gaps(tmp_path):
    with bags.BagWriter(tmp_path / "gappy") as w:
        w.add_topic("/vehicle/state", VS)
        for k in [0, 1, 2, 4, 5]:
            w.write("/vehicle/state", bags.serialize(state_msg(k), VS), k)
    with pytest.raises(bags.BagError, match="gap"):
        bags.vehicle_states(tmp_path / "gappy")


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_compressions_round_trip(tmp_path, compression):
    path = write_bag(tmp_path / f"c_{compression}", n=200, compression=compression)
    assert bags._compression_of(bags.mcap_file_of(path)) == compression
    assert bags.read_topics(path)["/sprung/pitch"]["step"].tolist() == list(range(200))


def _truncated_copy(src: Path, dst: Path, size: int) -> Path:
    dst.mkdir()
    data = bags.mcap_file_of(src).read_bytes()[:size]
    (dst / f"{dst.name}_0.mcap").write_bytes(data)
    return dst


def test_repair_recovers_every_complete_chunk_at_any_cut(tmp_path):
    # Small chunks so that a cut anywhere leaves many complete ones.
    src = write_bag(tmp_path / "src", n=3000, chunk_size=16 * 1024)
    full = bags.mcap_file_of(src).stat().st_size
    rng = np.random.default_rng(1)
    cuts = sorted(set(rng.integers(200, full - 1, size=12).tolist()))
    prev = -1
    for i, cut in enumerate(cuts):
        bag = _truncated_copy(src, tmp_path / f"cut{i}", cut)
        with pytest.raises(bags.BagError, match="truncated"):
            bags.validate(bag)
        report = bags.repair(bag)
        assert not report.was_valid
        info = bags.validate(bag)  # valid again
        assert info.params["scenario"] == "unit"  # the params record survives a crash
        steps = bags.read_topics(bag, ["/sprung/pitch"]).get("/sprung/pitch", {"step": []})["step"]
        steps = list(np.asarray(steps))
        assert steps == list(range(len(steps)))  # a prefix: no gaps
        assert len(steps) >= prev  # a later cut never recovers fewer
        prev = len(steps)
        meta = bags.read_metadata_yaml(bag)
        assert meta["message_count"] == report.messages
        assert meta["custom_data"]["pitch_sim.repaired"] == "true"
        with AnyReader([bag]) as reader:
            assert sum(c.msgcount for c in reader.connections) == report.messages
    assert prev > 2000  # the last cut is late in the file: most of it came back


def test_repair_of_a_valid_bag_keeps_everything(tmp_path):
    bag = write_bag(tmp_path / "ok", n=500)
    (bag / "metadata.yaml").unlink()
    report = bags.repair(bag)
    assert report.was_valid and report.messages == 550
    assert bags.read_metadata_yaml(bag)["message_count"] == 550


def test_flush_interval_puts_messages_on_disk_before_close(tmp_path):
    w = bags.BagWriter(tmp_path / "open", flush_interval_s=1e-9)
    w.add_topic("/sprung/pitch", SP)
    for k in range(50):
        w.write("/sprung/pitch", bags.serialize(pitch_msg(k), SP), k)
    # not closed: copy the file as a crash would leave it, then repair the copy
    crash = tmp_path / "crash"
    crash.mkdir()
    shutil.copy(w.mcap_path, crash / "crash_0.mcap")
    assert bags.repair(crash).messages == 50
    w.close()


def test_bag_name_says_what_produced_it():
    name = bags.bag_name("braking", "I", "S1", "flat", 100.0, stamp="20260101T000000000Z")
    assert name == "braking_I_S1_flat_100kmh_20260101T000000000Z"


# ------------------------------ bad input ------------------------------

def test_missing_path(tmp_path):
    with pytest.raises(bags.BagError, match="no such file"):
        bags.validate(tmp_path / "nope")


def test_empty_file(tmp_path):
    (tmp_path / "empty.mcap").write_bytes(b"")
    with pytest.raises(bags.BagError, match="empty file"):
        bags.validate(tmp_path / "empty.mcap")


def test_not_mcap(tmp_path):
    (tmp_path / "x.mcap").write_text("hello, I am text\n" * 10)
    with pytest.raises(bags.BagError, match="not an MCAP file"):
        bags.validate(tmp_path / "x.mcap")


def test_directory_without_bag(tmp_path):
    (tmp_path / "d").mkdir()
    with pytest.raises(bags.BagError, match="not a bag directory"):
        bags.validate(tmp_path / "d")


def test_foreign_bag_names_its_topics(tmp_path):
    ts = bags.typestore()
    String = ts.types["std_msgs/msg/String"]
    with bags.BagWriter(tmp_path / "foreign") as w:
        w.add_topic("/chatter", "std_msgs/msg/String")
        w.write("/chatter", bags.serialize(String(data="hi"), "std_msgs/msg/String"), 1)
    with pytest.raises(bags.BagError, match=r"not a pitch_sim bag.*/chatter \[std_msgs/msg/String\]"):
        bags.validate(tmp_path / "foreign")


def test_wrong_type_on_a_graph_topic(tmp_path):
    ts = bags.typestore()
    with bags.BagWriter(tmp_path / "wrong") as w:
        w.add_topic("/sprung/pitch", "std_msgs/msg/Float64")
        w.add_topic("/vehicle/state", VS)
        w.write("/sprung/pitch", bags.serialize(ts.types["std_msgs/msg/Float64"](data=1.0),
                                                "std_msgs/msg/Float64"), 1)
    with pytest.raises(bags.BagError, match="/sprung/pitch has type std_msgs/msg/Float64"):
        bags.validate(tmp_path / "wrong")


def test_missing_state_topic(tmp_path):
    with bags.BagWriter(tmp_path / "pitch_only") as w:
        w.add_topic("/sprung/pitch", SP)
        w.write("/sprung/pitch", bags.serialize(pitch_msg(0), SP), 1)
    with pytest.raises(bags.BagError, match="missing topic of type .*VehicleState"):
        bags.vehicle_states(tmp_path / "pitch_only")


def test_writer_rejects_bad_arguments(tmp_path):
    with pytest.raises(bags.BagError, match="compression 'gzip'"):
        bags.BagWriter(tmp_path / "a", compression="gzip")
    with pytest.raises(bags.BagError, match="chunk_size 0"):
        bags.BagWriter(tmp_path / "b", chunk_size=0)
    write_bag(tmp_path / "c", n=10)
    with pytest.raises(bags.BagError, match="already exists"):
        bags.BagWriter(tmp_path / "c")


def test_error_messages_are_one_line(tmp_path):
    (tmp_path / "e.mcap").write_bytes(b"")
    for target in [tmp_path / "nope", tmp_path / "e.mcap", tmp_path]:
        with pytest.raises(bags.BagError) as err:
            bags.validate(target)
        assert "\n" not in str(err.value)
