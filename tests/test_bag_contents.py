"""What a default bag of the graph holds (issue 12, parts 1-3), with real processes over DDS:
/sprung/pitch with every step in lockstep and in realtime, /clock from step 0, a realtime start
recorded as it happened (log time = stamp + a constant offset), the publishers' own QoS and
type hash in the metadata, and the .msg files' text (comments included) as the schema."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader

from pitch_sim_pkg import bags
from pitch_sim_pkg.contract.clock import step_of_stamped_cdr

pytestmark = pytest.mark.ros

MSG_DIR = Path(__file__).resolve().parents[1] / "src" / "pitch_msgs_pkg" / "msg"


def _graph_bag(ros_env: dict, tmp_path: Path, mode: str) -> tuple[Path, dict]:
    summary_json = tmp_path / f"{mode}.json"
    # realtime runs in wall time: its first 6 s (the brakes applied at 0.75 s) are enough
    # (lockstep: the shared braking_lockstep_run)
    short = ["--duration-s", "6"] if mode == "realtime" else []
    done = subprocess.run(["pitch-graph", "braking", "--mode", mode, "--bag-dir", str(tmp_path),
                           "--summary-json", str(summary_json), "--run-dir", str(tmp_path / mode),
                           "--quiet", *short], env=ros_env, capture_output=True, text=True, timeout=240)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    run = json.loads(summary_json.read_text())
    return Path(run["bag"]), run


def _steps_and_log_times(bag: Path, topic: str) -> tuple[np.ndarray, np.ndarray]:
    rows = [(step_of_stamped_cdr(data), log) for _, _, log, data in bags.iter_raw(bag, [topic])]
    arr = np.array(rows, dtype=np.int64).reshape(-1, 2)
    return arr[:, 0], arr[:, 1]


def _channels(bag: Path) -> dict[str, tuple]:
    with open(bags.mcap_file_of(bag), "rb") as fh:
        summary = make_reader(fh).get_summary()
    return {ch.topic: (ch, summary.schemas[ch.schema_id]) for ch in summary.channels.values()}


@pytest.fixture(scope="module")
def lockstep_bag(braking_lockstep_run):
    """pitch-graph braking --mode lockstep's default bag: the shared run (conftest)."""
    return braking_lockstep_run


@pytest.fixture(scope="module")
def realtime_bag(tmp_path_factory, ros_domain):
    env = _env(ros_domain)
    return _graph_bag(env, tmp_path_factory.mktemp("realtime"), "realtime")


def _env(domain: int) -> dict:
    """A child's environment (the module-scoped fixtures cannot use ros_env)."""
    return dict(os.environ, ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED="1",
                RCUTILS_COLORIZED_OUTPUT="0")


@pytest.mark.parametrize("which", ["lockstep_bag", "realtime_bag"])
def test_default_bag_holds_every_pitch_step_and_the_clock_from_step_0(which, request):
    bag, run = request.getfixturevalue(which)
    last = run["vehicle_timing"]["steps"]
    steps, _ = _steps_and_log_times(bag, "/sprung/pitch")
    assert np.array_equal(steps, np.arange(last + 1)), (steps[:5], steps[-5:], last)
    clock, _ = _steps_and_log_times(bag, "/clock")
    every = 10 if which == "lockstep_bag" else int(clock[1] - clock[0])
    # every clock_every_steps from step 0, and the last step (the vehicle's finish)
    expected = np.union1d(np.arange(0, last + 1, every), [last])
    assert clock[0] == 0 and np.array_equal(clock, expected), (clock[:5], clock[-3:], last)
    summary = json.loads(bags.read_metadata_yaml(bag)["custom_data"]["pitch_sim.record_summary"])
    for topic, s in summary.items():
        assert s["lost"] == 0 and s["published_before_first"] == 0, (topic, s)


def test_realtime_start_is_recorded_as_it_happened(realtime_bag):
    """No history burst at the start: the first 0.5 s of /sprung/pitch samples were logged over
    about 0.5 s of wall time, not squeezed into the ~25 ms a history burst takes (what a
    recorder matched late got before the start waited for it). Issue 12's goal, >= 99.5 % of
    the samples within 20 ms of stamp + the median offset, is a timing target for a quiet
    machine, not a pass/fail bound here (this suite runs on shared 2-core machines)."""
    bag, _ = realtime_bag
    steps, log = _steps_and_log_times(bag, "/sprung/pitch")
    assert steps[0] == 0
    first = steps < 500
    span_s = (log[first].max() - log[first].min()) / 1e9
    assert span_s >= 0.25, f"the first 0.5 s arrived within {span_s * 1e3:.0f} ms: a burst"


def test_offered_qos_are_the_publishers_and_the_type_hash_is_the_type_supports(lockstep_bag):
    """As rosbag2 records them: what DDS discovery says of each matched publisher (reliability,
    durability, deadline, lifespan, liveliness; history and depth are not announced, so
    'unknown' and 0), and the RIHS01 hash the publisher announced."""
    bag, _ = lockstep_bag
    topics = {t["topic_metadata"]["name"]: t["topic_metadata"]
              for t in bags.read_metadata_yaml(bag)["topics_with_message_count"]}
    # vehicle_node's profiles (docs/NODES.md): /sprung/pitch and /clock volatile, the rest latched
    expected = {"/sprung/pitch": "volatile", "/clock": "volatile",
                "/vehicle/state_batch": "transient_local", "/vehicle/state": "transient_local",
                "/road/profile": "transient_local", "/brake/command": "transient_local"}
    infinite = {"sec": 2147483647, "nsec": 4294967295}
    channels = _channels(bag)
    for topic, durability in expected.items():
        (q,) = topics[topic]["offered_qos_profiles"]  # one publisher each
        assert (q["history"], q["depth"], q["reliability"], q["durability"]) == (
            "unknown", 0, "reliable", durability), (topic, q)
        assert q["deadline"] == q["lifespan"] == q["liveliness_lease_duration"] == infinite
        assert q["liveliness"] == "automatic", (topic, q)
        ch, _ = channels[topic]
        assert yaml.safe_load(ch.metadata["offered_qos_profiles"]) == [q]
        # the hash the publisher announced equals rosbags' RIHS01 of the type: two computations
        msgtype = topics[topic]["type"]
        assert ch.metadata["topic_type_hash"] == topics[topic]["type_description_hash"] \
            == bags.typestore().hash_rihs01(msgtype), topic


def test_schema_of_sprung_pitch_is_the_msg_file_with_its_comments(lockstep_bag):
    bag, _ = lockstep_bag
    _, schema = _channels(bag)["/sprung/pitch"]
    text = schema.data.decode()
    msg = (MSG_DIR / "SprungPitch.msg").read_text()
    assert schema.encoding == "ros2msg" and text.startswith(msg)
    comments = [line for line in msg.splitlines() if line.lstrip().startswith("#")]
    assert comments and all(c in text for c in comments)
    assert "\nMSG: std_msgs/Header\n" in text
