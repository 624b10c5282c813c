"""pitch-record's helpers, command line and start-up readiness, without peers on DDS."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import rclpy
from pitch_msgs_pkg.msg import RideMetrics, SprungPitch, VehicleState, VehicleStateBatch
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock

from bag_samples import write_bag
from pitch_sim_pkg import bags
from pitch_sim_pkg.contract.clock import stamp_from_step
from pitch_sim_pkg.nodes import recorder_node as rn


def test_output_paths(monkeypatch, tmp_path):
    monkeypatch.setenv("PITCH_SIM_ROOT", str(tmp_path))
    assert rn.resolve_output("run1") == tmp_path / "bags" / "run1"
    assert rn.resolve_output("some/dir/run1") == Path("some/dir/run1")
    assert rn.resolve_output("/abs/run1") == Path("/abs/run1")
    assert rn.resolve_output(None).parent == tmp_path / "bags"


def test_params_json(tmp_path):
    good = tmp_path / "p.json"
    good.write_text(json.dumps({"scenario": "braking"}))
    assert rn.load_params_json(str(good)) == {"scenario": "braking"}
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(bags.BagError, match="not JSON"):
        rn.load_params_json(str(bad))
    (tmp_path / "list.json").write_text("[1, 2]")
    with pytest.raises(bags.BagError, match="expected a JSON object"):
        rn.load_params_json(str(tmp_path / "list.json"))
    with pytest.raises(bags.BagError, match="No such file"):
        rn.load_params_json(str(tmp_path / "missing.json"))


def test_topic_stats_from_sequence_numbers():
    st = rn.TopicStats()
    gid_a, gid_b = {"data": [1] * 16}, {"data": [2] * 16}
    for seq in (3, 4, 6, 7):  # publisher A: 5 missing, 1..2 sent before we matched
        st.note({"publication_sequence_number": seq, "publisher_gid": gid_a})
    for seq in (1, 2):
        st.note({"publication_sequence_number": seq, "publisher_gid": gid_b})
    assert st.received == 6
    assert st.published() == 5 + 2
    assert st.published_before_first() == 2
    unknown = rn.TopicStats()
    unknown.note({"publication_sequence_number": None, "publisher_gid": None})
    assert unknown.received == 1 and unknown.published() is None


def _exit_status(argv: list[str]) -> int:
    """rn.main's status, an argparse error (SystemExit) included."""
    try:
        return rn.main(argv)
    except SystemExit as exc:
        return int(exc.code)


@pytest.fixture
def no_ros(monkeypatch):
    """rclpy.init made to fail the test: a rejected command line starts no ROS/DDS."""
    def init(*_a, **_k):
        raise AssertionError("ROS was started")
    monkeypatch.setattr(rn.rclpy, "init", init)


@pytest.mark.parametrize("argv, words", [
    (["--params-json", "/nonexistent/p.json", "-o", "/tmp/x_never"], "--params-json"),
    (["--duration-s", "0"], "argument --duration-s: duration_s = 0 s is out of range: must be in (0, 1e+06]"),
    (["--duration-s", "nan"], "argument --duration-s: duration_s = nan is not a number (s); must be in (0, 1e+06]"),
    (["--duration-s", "inf"], "duration_s = inf s is out of range: must be in (0, 1e+06]"),
    (["--duration-s", "-5"], "duration_s = -5 s is out of range: must be in (0, 1e+06]"),
    (["--duration-s", "1e300"], "duration_s = 1e+300 s is out of range: must be in (0, 1e+06]"),
    (["--duration-s", "soon"], "duration_s = 'soon' is not a number (s)"),
    (["--chunk-size", "0"], "chunk_size = 0 bytes is out of range: must be in [1, 1e+08]"),
    (["--chunk-size", "1.5"], "chunk_size = '1.5' is not an integer"),
    (["--flush-interval-s", "inf"], "flush_interval_s = inf s is out of range: must be in (0, 3600]"),
    (["-o", "/proc/pitch_sim_never"], "/proc/pitch_sim_never: cannot write there"),
    (["--repair", "/nonexistent/bag"], "no such file"),
])
def test_bad_arguments_exit_2_with_one_line(argv, words, capsys, no_ros):
    assert _exit_status(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0], err


def test_output_naming_an_existing_file_is_refused_before_ros(tmp_path, capsys, no_ros):
    f = tmp_path / "notes.txt"
    f.write_text("keep me")
    assert _exit_status(["-o", str(f)]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line == f"pitch-record: {f}: already exists; choose another bag name"
    assert f.read_text() == "keep me"


def test_repair_of_a_healthy_bag_changes_nothing(tmp_path, capsys):
    bag = write_bag(tmp_path / "ok", n=200)
    files = sorted(p for p in bag.iterdir())
    before = {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in files}
    assert rn.main(["--repair", str(bag)]) == 0
    (line,) = capsys.readouterr().out.strip().splitlines()
    assert line == f"pitch-record: {bag} is complete: nothing to repair (220 messages)"
    assert sorted(p for p in bag.iterdir()) == files  # no file added (no .repair left over)
    assert {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in files} == before


def test_repair_command_on_a_truncated_copy(tmp_path, capsys):
    fixture = Path(__file__).resolve().parents[3] / "bags" / "fixtures" / "truncated"
    if not fixture.is_dir():
        pytest.skip("bags/fixtures not in this tree")
    bag = tmp_path / "truncated"
    bag.mkdir()
    (bag / "truncated_0.mcap").write_bytes((fixture / "truncated_0.mcap").read_bytes())
    assert rn.main(["--repair", str(bag)]) == 0
    assert "messages recovered" in capsys.readouterr().out
    assert bags.validate(bag).params["note"] == "fixture"


@pytest.mark.parametrize("step", [0, 7, 1234, 123_456_789])
def test_step_reader_gives_the_step_of_every_vehicle_topic(step):
    # The bytes the recorder gets (rclpy's own serialization), for each topic it counts.
    def stamped(m):
        m.header.stamp.sec, m.header.stamp.nanosec = stamp_from_step(step)
        m.header.frame_id = "sprung_cg"  # a string before `step`: the stamp does not move
        return m

    clock = Clock()
    clock.clock.sec, clock.clock.nanosec = stamp_from_step(step)
    # as the vehicle sends it: the batch stamped with its last sample's time
    batch = stamped(VehicleStateBatch(samples=[VehicleState(step=max(step - 1, 0)),
                                               VehicleState(step=step)]))
    for msgtype, m in [("pitch_msgs_pkg/msg/SprungPitch", stamped(SprungPitch(step=step))),
                       ("pitch_msgs_pkg/msg/VehicleState", stamped(VehicleState(step=step))),
                       ("pitch_msgs_pkg/msg/VehicleStateBatch", batch),
                       ("rosgraph_msgs/msg/Clock", clock)]:
        assert rn.step_reader(msgtype)(serialize_message(m)) == step, msgtype
    assert rn.step_reader("pitch_msgs_pkg/msg/RideMetrics") is None  # not the vehicle's
    assert rn.step_reader("pitch_msgs_pkg/msg/BrakeCommand") is None
    assert serialize_message(RideMetrics())  # (the type exists: the None above is a choice)


class _Endpoint:
    """The two fields of rclpy's TopicEndpointInfo the recorder reads."""

    def __init__(self, qos: QoSProfile, type_hash: str) -> None:
        self.qos_profile, self.topic_type_hash = qos, type_hash


def test_offered_profiles_and_type_hash_are_the_publishers():
    q = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=7, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.TRANSIENT_LOCAL, deadline=Duration(seconds=2.5))
    (got,) = rn.offered_profiles([_Endpoint(q, "RIHS01_" + "ab" * 32)])
    assert (got["history"], got["depth"], got["reliability"], got["durability"]) == (
        "keep_last", 7, "reliable", "transient_local")
    assert got["deadline"] == {"sec": 2, "nsec": 500_000_000}
    assert got["lifespan"] == {"sec": 2147483647, "nsec": 4294967295}  # unset: infinite
    assert rn.type_hash_of([_Endpoint(q, "")]) is None
    assert rn.type_hash_of([_Endpoint(q, ""), _Endpoint(q, "RIHS01_" + "ab" * 32)]) == "RIHS01_" + "ab" * 32


class _Sub:
    def __init__(self, publishers: int) -> None:
        self.publishers = publishers

    def get_publisher_count(self) -> int:
        return self.publishers


class _NoWriter:
    def flush_if_due(self) -> None:
        pass


@pytest.mark.parametrize("topics", [None, ["/sprung/pitch", "/clock"]])
def test_ready_waits_for_the_wait_for_topics_it_records(topics, monkeypatch):
    """Ready (the start report) once every vehicle topic it records and every --wait-for topic it
    records has a matched publisher; a --wait-for topic outside --topics is not waited for."""
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")  # no peers: nothing discovered
    rclpy.init()
    try:
        rec = rn.Recorder(_NoWriter(), topics, True, "recorder", discovery_period_s=3600.0,
                          wait_for=["/road/profile", "/brake/command"])
        vehicle = [t for t in rn.VEHICLE_TOPIC_NAMES if topics is None or t in topics]
        rec.subs = {t: _Sub(1) for t in vehicle}
        waits = topics is None
        assert rec.flow.ready() is (not waits)
        rec.subs["/road/profile"] = _Sub(1)
        rec.subs["/brake/command"] = _Sub(0)  # discovered, no writer matched yet
        assert rec.flow.ready() is (not waits)
        rec.subs["/brake/command"] = _Sub(1)
        assert rec.flow.ready() is True
        rec.destroy_node()
    finally:
        rclpy.shutdown()
