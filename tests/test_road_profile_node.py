"""road_profile_node: segments that join into the library's road, following the vehicle."""

import os

import numpy as np
import pytest

from graph_helpers import InProcessNode
from procs import RosProcess, temp_dir
from pitch_sim_pkg.contract.topics import ROAD_TOPIC, STATE_TOPIC
from pitch_sim_pkg.contract.road_segments import road_from_segments
from pitch_sim_pkg.nodes.qos import latched_qos

pytestmark = pytest.mark.ros


def test_segments_equal_the_library_road_and_follow_the_vehicle(ros_env):
    from pitch_msgs_pkg.msg import RoadProfile, VehicleState
    from pitch_sim_pkg.core.road import road_spec, synthesize

    args = ["road_profile_node", "--ros-args", "-p", "road:=B", "-p", "seed:=7", "-p",
            "length_m:=400.0", "-p", "look_ahead_m:=30.0", "-p", "segment_length_m:=10.0"]
    segs = {}
    with InProcessNode("road_test") as t, RosProcess(args, env=ros_env) as road:
        t.node.create_subscription(RoadProfile, ROAD_TOPIC, lambda m: segs.__setitem__(m.segment_index, m),
                                   latched_qos(100))
        t.wait_until(lambda: 3 in segs, 30, "the initial road window")
        assert max(segs) == 3  # covers [0, 40] m: look-ahead 30 m from the rear axle at 0
        pub = t.node.create_publisher(VehicleState, STATE_TOPIC, latched_qos(10))
        state = VehicleState()
        state.distance = 100.0
        t.wait_until(lambda: pub.get_subscription_count() > 0, 30, "the road node to match")
        pub.publish(state)
        t.wait_until(lambda: 13 in segs, 30, "segments ahead of the moved vehicle")
        assert max(segs) == 13
        assert road.proc.poll() is None
    want = synthesize(road_spec("B"), 400.0, 0.05, 7)
    got = road_from_segments([segs[i] for i in sorted(segs)])
    assert got.start_distance == 0.0 and got.spacing == want.spacing
    n = got.elevation.size
    np.testing.assert_array_equal(got.elevation, want.elevation[:n])
    assert segs[0].road_class == "B" and segs[0].seed == 7 and segs[0].gd_n0 == pytest.approx(64e-6)


def test_bad_profile_file_exits_2_with_one_line(ros_env):
    d = temp_dir()
    bad = os.path.join(d, "bad.csv")
    with open(bad, "w") as fh:
        fh.write("distance,elevation\n0,0\n1,abc\n")
    with RosProcess(["road_profile_node", "--ros-args", "-p", "road:=file", "-p",
                     f"profile_file:={bad}"], env=ros_env) as p:
        assert p.wait(timeout_s=30) == 2
    assert "road file" in p.output and "Traceback" not in p.output


def test_measured_profile_file_is_published(ros_env):
    from pitch_msgs_pkg.msg import RoadProfile

    d = temp_dir()
    path = os.path.join(d, "road.csv")
    x = np.arange(0, 60.01, 0.1)
    np.savetxt(path, np.c_[x, 0.01 * np.sin(x)], delimiter=",", header="distance,elevation", comments="")
    segs = {}
    with InProcessNode("road_file_test") as t, \
         RosProcess(["road_profile_node", "--ros-args", "-p", "road:=file", "-p", f"profile_file:={path}",
                     "-p", "spacing_m:=0.1", "-p", "look_ahead_m:=100.0"], env=ros_env):
        t.node.create_subscription(RoadProfile, ROAD_TOPIC, lambda m: segs.__setitem__(m.segment_index, m),
                                   latched_qos(100))
        t.wait_until(lambda: len(segs) >= 3, 30, "the file's segments")
    got = road_from_segments([segs[i] for i in sorted(segs)])
    assert segs[0].road_class == "file"
    np.testing.assert_allclose(got.elevation, 0.01 * np.sin(x[:got.elevation.size]), atol=1e-12)
