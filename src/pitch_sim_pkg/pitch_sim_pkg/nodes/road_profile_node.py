"""road_profile_node: the distance-indexed road as RoadProfile segments that follow the vehicle.

At start the node makes the whole profile with the core (``road.synthesize`` for an ISO 8608
class or a given Gd(n0), w; ``road.load_csv`` for a measured road; zeros for ``flat``), then
publishes it in fixed segments of ``segment_length_m``: always enough to cover the road from
the rear axle to ``look_ahead_m`` ahead of it, so the vehicle never needs the whole road and never
waits. The vehicle's position comes from /vehicle/state (distance ``x``; with the position
convention of ``core.road`` the rear axle is at road distance ``x`` when ``front_start`` is the
wheelbase); the states' order is checked (``contract.validate.state_stream``) and each position
must be reachable from the one before (``check_state_motion``), so one stray state never moves
the window; a restarted vehicle (states from a low step again, in order) gets the road again
from under its axles. Segments are published reliable and transient local (the last few are
kept for a vehicle that starts later). Consecutive segments share one sample (the last of one is
the first of the next), so the vehicle joins them without a gap.

The same parameters give the same samples as ``synthesize(spec, length_m, spacing_m, seed)`` in
the library, so a lockstep run on a random road equals the library run on that road.
"""

from __future__ import annotations

import math

from rclpy.node import Node

from pitch_msgs_pkg.msg import RoadProfile, VehicleState

from pitch_sim_pkg.contract.parameters import check_road_values, road_from_values, road_node_specs
from pitch_sim_pkg.contract.topics import ROAD_TOPIC, STATE_TOPIC
from pitch_sim_pkg.contract.validate import (InputRejected, check_state_distance,
                                             check_state_motion, road_implausible, state_stream)
from pitch_sim_pkg.core.params import ParameterError
from pitch_sim_pkg.nodes.messages import fill_road_segment
from pitch_sim_pkg.nodes.qos import latched_qos, stream_qos
from pitch_sim_pkg.nodes.rejections import InputRejections
from pitch_sim_pkg.nodes.ros_params import NodeParameters
from pitch_sim_pkg.nodes.runner import spin_node


class RoadProfileNode(Node):
    """Publishes the road window around the vehicle; see the module docstring."""

    def __init__(self) -> None:
        super().__init__("road_profile_node")
        self.prm = NodeParameters(self, road_node_specs(), group_check=check_road_values)
        self.prm.check_all()
        v = self.prm.values
        self.road, self.label, self.gd_n0, self.waviness = road_from_values(v)
        why = road_implausible(self.road.elevation, self.road.spacing)
        if why is not None:  # the vehicle would reject every segment: refuse at start, exit 2
            raise ParameterError(f"road {v['road']} ({self.label}): {why}")
        self.seg_n = max(1, int(round(v["segment_length_m"] / self.road.spacing)))
        self.n_samples = self.road.elevation.size
        self.n_segments = int(math.ceil((self.n_samples - 1) / self.seg_n))
        depth = int(math.ceil(v["look_ahead_m"] / (self.seg_n * self.road.spacing))) + 4
        self.pub = self.create_publisher(RoadProfile, ROAD_TOPIC, latched_qos(depth))
        self.create_subscription(VehicleState, STATE_TOPIC, self._on_state, stream_qos(10))
        self.next_segment = 0
        self.rear = 0.0
        self.said_end = False
        self.msg = RoadProfile()
        self.rejections = InputRejections(self.get_logger(), ("state",))
        # the states' order, and each position reachable from the one before at MAX_SPEED_MPS
        self.stream = state_stream(check_state_motion)
        self.publish_ahead()
        self.get_logger().info(
            f"road {v['road']} ({self.label}), {self.road.length:.0f} m from "
            f"{self.road.start_distance:g} m, spacing {self.road.spacing:g} m, seed {v['seed']}, "
            f"{self.n_segments} segments of {self.seg_n * self.road.spacing:g} m")

    def _on_state(self, msg: VehicleState) -> None:
        try:
            check_state_distance(msg)
        except InputRejected as exc:  # dropped, counted; the road window stays where it was
            self.rejections.reject("state", exc, f"ignoring a vehicle state with {exc}")
            return
        # A stray state (a step going back or far ahead, a position it could not have reached)
        # is rejected: it never moves the road window.
        restart, taken, rejected = self.stream.push(msg.step, msg)
        for reason, text in rejected:
            self.rejections.reject("state", reason, f"/vehicle/state: {text}")
        if not taken:
            return
        if restart:
            self._rewind(taken[0].distance)
        self.rear = taken[-1].distance
        self.publish_ahead()

    def _rewind(self, x: float) -> None:
        """A restarted vehicle (confirmed by its states) gets its road again, from the segment
        under its rear axle at ``x`` (one before, for margin)."""
        j = max(0, int((x - self.road.start_distance) // (self.seg_n * self.road.spacing)) - 1)
        if j < self.next_segment:
            self.get_logger().info(f"the vehicle restarted at {x:.1f} m (was at {self.rear:.1f} "
                                   f"m): publishing the road again from segment {j}")
            self.next_segment = j

    def log_summary(self) -> None:
        """At exit: the rejected inputs per reason (print: the context may be down already)."""
        print(self.rejections.exit_line("road_profile_node"), flush=True)

    def publish_ahead(self) -> None:
        """Publish every segment that starts before rear axle + look-ahead."""
        horizon = self.rear + self.prm.values["look_ahead_m"]
        road, n = self.road, self.seg_n
        while self.next_segment < self.n_segments:
            j = self.next_segment
            i0 = j * n
            if road.start_distance + i0 * road.spacing > horizon:
                break
            i1 = min(i0 + n, self.n_samples - 1)
            fill_road_segment(self.msg, road, i0, i1, j, self.label, self.gd_n0, self.waviness)
            self.pub.publish(self.msg)
            self.next_segment += 1
        if self.next_segment >= self.n_segments and not self.said_end and horizon > road.end_distance:
            self.said_end = True
            self.get_logger().warning(
                f"the road ends at {road.end_distance:.1f} m (length_m); the vehicle will hold "
                "its last elevation beyond it")


def main(args: list[str] | None = None) -> None:
    """Entry point of ``road_profile_node``."""
    spin_node("road_profile_node", RoadProfileNode, args, on_exit=RoadProfileNode.log_summary)


if __name__ == "__main__":
    main()
