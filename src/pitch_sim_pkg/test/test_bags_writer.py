"""bags/writer.py: a BagWriter's bag read back by independent readers (rosbags, mcap), its
metadata.yaml, compressions, crash-safe flushing and bad arguments."""

from __future__ import annotations

import gc
import json
import shutil
import tracemalloc
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader as Rosbag2Reader

from bag_samples import SP, pitch_msg, write_bag
from pitch_sim_pkg import bags
from pitch_sim_pkg.bags.inspection import compression_of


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


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_compressions_round_trip(tmp_path, compression):
    path = write_bag(tmp_path / f"c_{compression}", n=200, compression=compression)
    assert compression_of(bags.mcap_file_of(path)) == compression
    assert bags.read_topics(path)["/sprung/pitch"]["step"].tolist() == list(range(200))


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


def test_an_open_writer_keeps_about_a_kilobyte_a_chunk_and_nothing_a_message(tmp_path):
    """What a long recording's writer grows by: the mcap Writer keeps one ChunkIndex per closed
    chunk (with its message-index offsets) for the summary it writes at close, ~0.9 KB here;
    nothing of the messages themselves. 2 chunks/s (the 0.5 s flush) is ~0.1 MiB a minute, the
    soak's recorder growth (docs/RELIABILITY.md)."""
    w = bags.BagWriter(tmp_path / "long")
    w.add_topic("/sprung/pitch", SP)
    data = bags.serialize(pitch_msg(7), SP)
    t = [0]

    def chunks(n: int, per_chunk: int) -> int:
        """Retained bytes after n more chunks of per_chunk messages each."""
        for _ in range(n):
            for _ in range(per_chunk):
                w.write("/sprung/pitch", data, t[0])
                t[0] += 1000
            w.flush()
        gc.collect()
        return tracemalloc.get_traced_memory()[0]

    tracemalloc.start()
    try:
        base = chunks(20, 10)
        few = chunks(300, 10) - base  # 300 chunks of 10 messages
        base = chunks(20, 10)
        many = chunks(300, 100) - base  # 300 chunks of 100 messages: 10x the messages
    finally:
        tracemalloc.stop()
        w.close()
    assert 100 * 300 < few < 2000 * 300, f"{few / 300:.0f} B a chunk"
    assert abs(many - few) < 100 * 300, f"{few / 300:.0f} vs {many / 300:.0f} B a chunk"


def test_writer_rejects_bad_arguments(tmp_path):
    with pytest.raises(bags.BagError, match="compression 'gzip'"):
        bags.BagWriter(tmp_path / "a", compression="gzip")
    with pytest.raises(bags.BagError, match=r"chunk_size = 0 bytes is out of range: must be in \[1, 1e\+08\]"):
        bags.BagWriter(tmp_path / "b", chunk_size=0)
    with pytest.raises(bags.BagError, match="flush_interval_s = nan is not a number"):
        bags.BagWriter(tmp_path / "b", flush_interval_s=float("nan"))
    write_bag(tmp_path / "c", n=10)
    with pytest.raises(bags.BagError, match="already exists"):
        bags.BagWriter(tmp_path / "c")
    (tmp_path / "file").write_text("x")
    with pytest.raises(bags.BagError, match="already exists"):
        bags.BagWriter(tmp_path / "file")
    assert not (tmp_path / "b").exists()  # nothing created for a bad argument


def test_writer_says_where_it_cannot_write(tmp_path):
    # /proc refuses new entries even to root (os.access would say yes to root anywhere)
    with pytest.raises(bags.BagError, match=r"^/proc/pitch_sim_bag: cannot write there \("):
        bags.BagWriter("/proc/pitch_sim_bag")
    (tmp_path / "ro").mkdir()
    (tmp_path / "ro" / "x").write_text("")
    (tmp_path / "ro" / "x").chmod(0o444)
    with pytest.raises(bags.BagError, match="cannot write there"):  # a file where a dir goes
        bags.BagWriter(tmp_path / "ro" / "x" / "bag")
