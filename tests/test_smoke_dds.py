"""Toolchain check: a pitch_msgs_pkg/SprungPitch crosses DDS between two separate processes."""

import pytest

from procs import RosProcess

pytestmark = pytest.mark.ros


def test_sprung_pitch_between_two_processes(ros_env):
    with RosProcess(["smoke_listener", "--ros-args", "-p", "count:=20"], env=ros_env) as listener, \
         RosProcess(["smoke_talker", "--ros-args", "-p", "count:=0"], env=ros_env) as talker:
        assert listener.wait(timeout_s=60) == 0
        listener.wait_for(r"received 20 SprungPitch messages", timeout_s=1)
        assert talker.proc.poll() is None, "the talker should still be publishing"
        assert talker.stop() == 0
