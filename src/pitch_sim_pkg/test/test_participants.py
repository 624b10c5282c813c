"""nodes/participants.py: the split rule, the node-name remaps left out of the second
participant, and its thread's failure handed to the main thread."""

from __future__ import annotations

import threading

import pytest
import rclpy

from pitch_sim_pkg.contract.topics import VEHICLE_TYPES
from pitch_sim_pkg.nodes import participants as pp


def test_vehicle_types_go_to_the_vehicle_side_participant():
    assert all(pp.on_vehicle_side(t) for t in VEHICLE_TYPES)
    assert pp.on_vehicle_side("pitch_msgs_pkg/SprungPitch")  # the short form too
    assert not any(pp.on_vehicle_side(t) for t in ("pitch_msgs_pkg/msg/RoadProfile",
                                                  "pitch_msgs_pkg/msg/BrakeCommand",
                                                  "pitch_msgs_pkg/msg/RideMetrics"))


@pytest.mark.parametrize("remap", [
    ["-r", "__node:=rec2"], ["--remap", "__node:=rec2"], ["-r", "recorder:__node:=rec2"],
    ["-r", "__name:=rec2"]])
def test_node_name_remaps_are_left_out_and_every_other_argument_kept(remap):
    argv = ["pitch-record", "--duration-s", "3", "--ros-args", "-r", "__ns:=/lab", *remap,
            "-r", "/sprung/pitch:=/p", "-p", "use_sim_time:=true"]
    assert pp.without_node_name_remaps(argv) == [
        "pitch-record", "--duration-s", "3", "--ros-args", "-r", "__ns:=/lab",
        "-r", "/sprung/pitch:=/p", "-p", "use_sim_time:=true"]
    assert pp.SideParticipant.node_name("rec2") == "rec2_inputs"


def test_the_side_node_gets_its_name_from_the_first_and_not_the_remap():
    argv = ["x", "--ros-args", "-r", "__node:=rec2"]
    rclpy.init(args=argv)
    side = pp.SideParticipant(argv, "side-test")
    try:
        first = rclpy.create_node("recorder")
        second = rclpy.create_node(pp.SideParticipant.node_name(first.get_name()),
                                   context=side.context)
        assert (first.get_name(), second.get_name()) == ("rec2", "rec2_inputs")
        first.destroy_node()
        second.destroy_node()
    finally:
        side.shutdown()
        rclpy.shutdown()


class _FailingExecutor:
    def __init__(self, after: int) -> None:
        self.calls, self.after = 0, after

    def add_node(self, node: object) -> None:  # the executor's interface
        pass

    def spin_once(self, timeout_sec: float) -> None:  # noqa: ARG002 - the executor's interface
        self.calls += 1
        if self.calls > self.after:
            raise RuntimeError("a callback failed")


def test_second_participant_thread_hands_its_failure_to_the_main_thread():
    """The thread ends on an exception and hands it over, and spins until told to stop
    otherwise."""
    spinning, failed = threading.Event(), []
    spinning.set()
    ex = _FailingExecutor(after=3)
    pp.spin_while(ex, spinning, failed)
    assert ex.calls == 4 and len(failed) == 1 and str(failed[0]) == "a callback failed"
    spinning.clear()
    quiet, none = _FailingExecutor(after=10), []
    pp.spin_while(quiet, spinning, none)
    assert quiet.calls == 0 and none == []


def test_check_raises_what_the_side_thread_failed_on():
    side = pp.SideParticipant([], "side-test")
    try:
        side.executor = _FailingExecutor(after=2)  # its thread's spin_once raises on the 3rd call
        side.start(object())
        side.thread.join(timeout=5.0)
        with pytest.raises(RuntimeError, match="a callback failed"):
            side.check()
    finally:
        side.shutdown()
