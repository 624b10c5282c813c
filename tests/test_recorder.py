"""pitch-record with real processes over DDS: decodable bags, exact counts, crash recovery."""

from __future__ import annotations

import json
import os
import random
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from graph_helpers import InProcessNode
from pitch_sim_pkg import bags
from procs import RosProcess, graph_children

pytestmark = pytest.mark.ros

HERE = Path(__file__).resolve().parent
PUB = [sys.executable, str(HERE / "recorder_pub.py")]
PAUSE_S = 1.0  # how long the recorder is stopped in mid-run
TOPICS = ["/sprung/pitch", "/vehicle/state", "/vehicle/state_batch", "/clock"]


def _published(proc: RosProcess) -> dict[str, int]:
    return {m.group(1): int(m.group(2))
            for m in re.finditer(r"published (\S+) (\d+)", proc.output)}


def _record(ros_env, bag: Path, steps: int, timeout_s: float) -> tuple[dict, str]:
    """Record `steps` ms of the test publisher; returns (published counts, recorder output)."""
    with RosProcess(["pitch-record", "-o", str(bag), "--topics", *TOPICS],
                    env=ros_env, stop_timeout_s=20) as rec:
        rec.wait_for(r"pitch-record: bag ", 20)
        pub = RosProcess(PUB + ["--steps", str(steps)], env=ros_env)
        try:
            pub.wait_for("matched", 30)
            assert pub.wait(timeout_s) == 0, pub.output
        finally:
            pub.kill()
        rc = rec.stop()
        assert rc == 0, rec.output
    return _published(pub), rec.output


@pytest.fixture(scope="module")
def short_bag(tmp_path_factory, ros_domain):
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain), PYTHONUNBUFFERED="1")
    bag = tmp_path_factory.mktemp("rec") / "short"
    published, out = _record(env, bag, 2000, 40)
    return bag, published, out


def test_bag_decodes_with_rosbags_anyreader(short_bag):
    bag, published, _ = short_bag
    with AnyReader([bag]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        assert types["/vehicle/state_batch"] == "pitch_msgs_pkg/msg/VehicleStateBatch"
        decoded = {}
        for conn, _, raw in reader.messages():
            decoded.setdefault(conn.topic, reader.deserialize(raw, conn.msgtype))
    assert decoded["/sprung/pitch"].header.frame_id == "sprung_cg"
    assert decoded["/vehicle/state"].speed == 27.0
    assert [s.step for s in decoded["/vehicle/state_batch"].samples] == list(range(10))


def test_bag_decodes_with_mcap_ros2_decoder(short_bag):
    bag, _, _ = short_bag
    seen = {}
    with open(bags.mcap_file_of(bag), "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages():
            seen.setdefault(channel.topic, msg)
    assert set(seen) == set(TOPICS)
    assert seen["/vehicle/state"].speed == 27.0
    assert len(seen["/vehicle/state_batch"].samples) == 10
    assert seen["/clock"].clock.sec == 0


def test_metadata_counts_are_what_was_received_and_published(short_bag):
    bag, published, out = short_bag
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in meta["topics_with_message_count"]}
    received = json.loads(meta["custom_data"]["pitch_sim.received"])
    summary = json.loads(meta["custom_data"]["pitch_sim.record_summary"])
    assert counts == received
    assert published == {"/sprung/pitch": 2000, "/vehicle/state": 2000,
                         "/vehicle/state_batch": 200, "/clock": 2000}
    assert counts == published
    for topic in TOPICS:
        assert summary[topic]["lost"] in (0, None), summary
    assert bags.validate(bag).counts == counts


def test_1khz_on_every_topic_published_equals_recorded(ros_env, tmp_path):
    bag = tmp_path / "khz"
    published, out = _record(ros_env, bag, 10_000, 60)
    counts = bags.validate(bag).counts
    assert published["/sprung/pitch"] == 10_000
    assert counts == published, out
    states = bags.vehicle_states(bag)  # raises on a gap
    assert states.rows == 10_000


@pytest.mark.parametrize("remap, names", [
    ([], ("recorder", "recorder_inputs")),
    (["--ros-args", "-r", "__node:=rec2"], ("rec2", "rec2_inputs"))])
def test_vehicle_topics_reach_a_participant_of_their_own(ros_env, tmp_path, remap, names):
    """Only the vehicle's writers push into the shared-memory port the recorder's vehicle side
    listens on (nodes/participants.py): a vehicle topic is subscribed by node ``recorder``, any
    other by ``recorder_inputs`` (a node-name remap renames both, apart), two participants."""
    with InProcessNode("recorder_split_probe") as probe:
        with RosProcess(["pitch-record", "-o", str(tmp_path / "split"), *remap], env=ros_env,
                        stop_timeout_s=20) as rec:
            rec.wait_for(r"pitch-record: bag ", 20)
            pitch, brake = probe.split_readers(names[0])
            assert (pitch.node_name, brake.node_name) == names
            assert rec.stop() == 0, rec.output


def test_realtime_graph_15s_published_equals_recorded(ros_env, tmp_path):
    summary_json = tmp_path / "summary.json"
    done = subprocess.run(["pitch-graph", "ride", "--mode", "realtime", "--duration-s", "15",
                           "--bag-dir", str(tmp_path), "--summary-json", str(summary_json),
                           "--quiet"], env=ros_env, capture_output=True, text=True, timeout=150)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    run = json.loads(summary_json.read_text())
    bag = Path(run["bag"])
    # Samples the vehicle published: steps 0 .. sim_time / 1 ms (step 0 is the initial state).
    steps = int(round(run["vehicle_timing"]["sim_time_s"] / 1e-3)) + 1
    assert steps >= 15_001
    counts = bags.validate(bag).counts
    meta = bags.read_metadata_yaml(bag)
    summary = json.loads(meta["custom_data"]["pitch_sim.record_summary"])
    # The per-step streams: every step the vehicle published is in the bag.
    assert counts["/sprung/pitch"] == steps
    assert bags.vehicle_states(bag).rows == steps  # the batches: no gap, nothing missing
    for topic, s in summary.items():
        # Every topic: what its publishers sent (sequence numbers) was received and written;
        # /clock is volatile, so messages sent before the recorder matched are counted apart.
        assert s["lost"] == 0, (topic, s)
        assert s["received"] == counts[topic] == s["published"], (topic, s)
        if topic in ("/sprung/pitch", "/vehicle/state_batch", "/vehicle/state"):
            assert s["published_before_first"] == 0, (topic, s)


def test_lockstep_recorder_paused_loses_nothing_on_any_topic(ros_env, tmp_path):
    # The recorder stopped (SIGSTOP) for a second in mid-run. Its transport drops samples; the
    # writers resend them from their histories at the next heartbeat. The recorder's progress
    # counts every vehicle topic, /clock and /vehicle/state too, so the vehicle waits for that
    # instead of overwriting them: nothing is lost on any topic. (Before: /clock lost 10.)
    summary_json = tmp_path / "summary.json"
    with RosProcess(["pitch-graph", "braking", "--mode", "lockstep", "--bag-dir", str(tmp_path),
                     "--summary-json", str(summary_json)], env=ros_env) as graph:
        graph.wait_for(r"\[recorder\] pitch-record: first message on /clock", 60)
        recorder = graph_children(graph.proc.pid)["pitch-record"]
        os.kill(recorder, signal.SIGSTOP)
        try:
            time.sleep(PAUSE_S)  # the fault itself: far longer than the vehicle needs to stall
        finally:
            os.kill(recorder, signal.SIGCONT)
        assert graph.wait(timeout_s=120) == 0, graph.output[-3000:]
    # the recorder reported the last step (its 0.1 s re-send): the vehicle's drain did not time out
    assert "did not report step" not in graph.output, graph.output[-3000:]
    run = json.loads(summary_json.read_text())
    print(f"vehicle wall time {run['vehicle_timing']['wall_time_s']:.2f} s")
    assert run["vehicle_timing"]["wall_time_s"] > PAUSE_S, "the pause held the vehicle back"
    summary = json.loads(bags.read_metadata_yaml(Path(run["bag"]))["custom_data"]
                         ["pitch_sim.record_summary"])
    assert {"/clock", "/vehicle/state", "/vehicle/state_batch"} <= set(summary), summary
    for topic, s in summary.items():
        assert s["lost"] == 0, (topic, s)


def test_sigkill_ten_times_repair_loses_at_most_last_second(ros_env, tmp_path):
    rng = random.Random(12345)
    transport_gaps = 0  # steps DDS did not deliver (not the recorder's doing): reported only
    for i in range(10):
        bag = tmp_path / f"killed{i}"
        # A fresh publisher per kill: a SIGKILLed reader stays matched (and its shared-memory
        # port stays open) until its lease expires, which would stall a long-lived writer.
        rec = RosProcess(["pitch-record", "-o", str(bag), "--topics", *TOPICS], env=ros_env)
        # --linger-s 0: its one reader is SIGKILLed, no reader is left to catch up
        pub = RosProcess(PUB + ["--steps", "0", "--linger-s", "0"], env=ros_env)
        try:
            t0_ns = int(pub.wait_for(r"matched t0_ns=(\d+)", 30).group(1))
            rec.wait_for(r"first message on /sprung/pitch", 20)
            # The random moment (not a synchronization), after the first message arrived, so
            # the bound tests the flush policy, not a recording shorter than the bound.
            time.sleep(rng.uniform(0.5, 2.0))
            killed_ns = time.time_ns()
            rec.kill()
        finally:
            rec.kill()
            pub.stop()
        assert not (bag / "metadata.yaml").exists()
        if i == 0:  # the command once (its exit status and output) ...
            done = subprocess.run(["pitch-record", "--repair", str(bag)], env=ros_env,
                                  capture_output=True, text=True, timeout=60)
            assert done.returncode == 0, f"kill {i}: {done.stderr}"
            assert "pitch-record: repaired " in done.stdout, f"kill {i}: {done.stdout}"
        else:  # ... then the library call it makes (no ~1 s rclpy import per kill)
            report = bags.repair(bag)
            assert not report.was_valid and report.messages > 0, f"kill {i}: {report}"
        info = bags.validate(bag)
        assert (bag / "metadata.yaml").exists()
        table = bags.read_topics(bag, ["/sprung/pitch"]).get("/sprung/pitch")
        assert table is not None and table.rows > 0, f"kill {i}: no /sprung/pitch recovered"
        steps = table["step"].astype(np.int64)
        # Crash + repair leave a prefix of what the recorder wrote: its per-topic receive index
        # (the MCAP sequence) runs 0..n-1 without a hole on every topic.
        with open(bags.mcap_file_of(bag), "rb") as fh:
            seqs: dict[str, list[int]] = {}
            for _, channel, message in make_reader(fh).iter_messages(log_time_order=False):
                seqs.setdefault(channel.topic, []).append(message.sequence)
        for topic, seq in seqs.items():
            assert sorted(seq) == list(range(len(seq))), f"kill {i}: hole in {topic}"
        transport_gaps += bags.step_gaps(table)
        # Loss measured from the publisher's side: step k was published at t0 + k ms (paced
        # 1 kHz), so this also counts what was received but still queued when killed.
        published_ns = t0_ns + int(steps[-1]) * 1_000_000
        lost_s = (killed_ns - published_ns) * 1e-9
        assert lost_s <= 1.0, f"kill {i}: lost the last {lost_s:.3f} s"
        assert (killed_ns - info.end_ns) * 1e-9 <= 1.0  # and by the recorder's clock
    print(f"steps missing inside the recovered ranges (DDS delivery, all kills): {transport_gaps}")
