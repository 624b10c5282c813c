"""bags/inspection.py: inspect and validate (what makes a bag pitch_sim's; one-line errors) and the
repair of truncated bags."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

from bag_samples import SP, VS, VSB, pitch_msg, write_bag
from pitch_sim_pkg import bags


@pytest.fixture(scope="module")
def bag(tmp_path_factory) -> Path:
    return write_bag(tmp_path_factory.mktemp("bags") / "unit_bag")


def test_inspect_reads_params_and_counts(bag):
    info = bags.validate(bag)
    assert info.params == {"scenario": "unit", "config": "I"}
    assert info.counts == {"/sprung/pitch": 3000, "/vehicle/state_batch": 300}
    assert info.received == info.counts
    assert info.topics["/vehicle/state_batch"] == VSB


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
    mcap = bags.mcap_file_of(bag)
    data, mtime = mcap.read_bytes(), mcap.stat().st_mtime_ns
    healthy = bags.repair(bag)
    assert healthy.was_valid and healthy.rewrote == () and healthy.messages == 550
    (bag / "metadata.yaml").unlink()
    report = bags.repair(bag)
    assert report.was_valid and report.messages == 550 and report.rewrote == ("metadata.yaml",)
    meta = bags.read_metadata_yaml(bag)
    assert meta["message_count"] == 550 and "pitch_sim.repaired" not in meta["custom_data"]
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: {message_count: 3}\n")
    assert bags.repair(bag).rewrote == ("metadata.yaml",)  # stale counts: regenerated
    assert bags.read_metadata_yaml(bag)["message_count"] == 550
    assert (mcap.read_bytes(), mcap.stat().st_mtime_ns) == (data, mtime)  # never rewritten
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", mcap.name]


def test_repair_keeps_the_publishers_qos_schema_and_type_hash(tmp_path):
    """A crashed recording repaired: metadata.yaml gets back each channel's offered QoS and
    announced type hash, and the schema stays the .msg text."""
    qos = [bags.qos_dict("unknown", 0, "reliable", "volatile")]
    fake_hash = "RIHS01_" + "12" * 32  # not the type's own: must come from the channel
    with bags.BagWriter(tmp_path / "src", chunk_size=4096) as w:
        w.add_topic("/sprung/pitch", SP, qos=qos, type_hash=fake_hash)
        for k in range(2000):
            w.write("/sprung/pitch", bags.serialize(pitch_msg(k), SP), k)
    bag = _truncated_copy(tmp_path / "src", tmp_path / "cut",
                          bags.mcap_file_of(tmp_path / "src").stat().st_size * 2 // 3)
    assert not bags.repair(bag).was_valid
    (topic,) = bags.read_metadata_yaml(bag)["topics_with_message_count"]
    tm = topic["topic_metadata"]
    assert tm["offered_qos_profiles"] == qos and tm["type_description_hash"] == fake_hash
    with open(bags.mcap_file_of(bag), "rb") as fh:
        (schema,) = make_reader(fh).get_summary().schemas.values()
    assert schema.data.decode() == bags.ros2msg_schema(SP)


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


def test_error_messages_are_one_line(tmp_path):
    (tmp_path / "e.mcap").write_bytes(b"")
    for target in [tmp_path / "nope", tmp_path / "e.mcap", tmp_path]:
        with pytest.raises(bags.BagError) as err:
            bags.validate(target)
        assert "\n" not in str(err.value)
