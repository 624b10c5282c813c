"""brake_node: the emulated driver and brake system (Sec. 6), publishing BrakeCommand.

The node owns a ``core.brake_actuation.BrakeActuation`` (demand time, reaction + lag, rise,
hold, torque gain and split) and publishes it as a BrakeCommand (transient local, so a vehicle
that starts later still gets it). The vehicle evaluates ``torques_nm(t)`` of that program at each
of its own steps, exactly as the library does, as long as ``t <= valid_until``.

``valid_until`` is a lease: the latest simulation time seen on /vehicle/state plus
``lease_s``. The node renews it when half of the lease is used up, so a live brake node never
makes the vehicle wait, and a dead one is noticed by the vehicle (stale brake input) within
``lease_s`` of simulation time. The states' order is checked (``contract.validate.state_stream``):
a state going back or jumping ahead is rejected and counted, never moves the simulation time; a
restarted vehicle (its states from a low step again, in order) gets a new lease once 5 states
confirm it.

A demand "now" (``std_srvs/Trigger`` service ``/brake/demand_now`` or any message on the
``std_msgs/Empty`` topic ``/brake/demand``) sets the demand time to the latest known simulation
time (the newest /vehicle/state stamp taken; 0 before the first) and publishes the command at once,
if braking was not demanded yet (no demand, or a ``demand_time_s`` still ahead: the demand moves
to now). A demand while already braking changes nothing: the service answers
``success = false``, "already braking since t = ...", a message on the topic is logged.
"""

from __future__ import annotations

import dataclasses
import math

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from pitch_msgs_pkg.msg import BrakeCommand, VehicleState
from std_msgs.msg import Empty
from std_srvs.srv import Trigger

from pitch_sim_pkg.contract.clock import stamp_to_s
from pitch_sim_pkg.contract.parameters import actuation_from_values, brake_node_specs
from pitch_sim_pkg.contract.qos import EVENT_DEPTH
from pitch_sim_pkg.contract.topics import (BRAKE_DEMAND_SERVICE, BRAKE_DEMAND_TOPIC, BRAKE_TOPIC,
                                           STATE_TOPIC)
from pitch_sim_pkg.contract.validate import (InputRejected, LogGate, check_state_stamp,
                                             check_state_static_loads, state_stream)
from pitch_sim_pkg.nodes.messages import fill_brake_command
from pitch_sim_pkg.nodes.qos import latched_qos, stream_qos
from pitch_sim_pkg.nodes.rejections import InputRejections
from pitch_sim_pkg.nodes.ros_params import NodeParameters
from pitch_sim_pkg.nodes.runner import spin_node


class BrakeNode(Node):
    """Publishes the brake program with a renewed lease; see the module docstring."""

    def __init__(self) -> None:
        super().__init__("brake_node")
        self.prm = NodeParameters(self, brake_node_specs(), group_check=actuation_from_values,
                                  on_change=self._on_change)
        self.prm.check_all()
        self.requested_demand: float | None = None  # a demand "now" overrides demand_time_s
        self.act = self.prm.built  # the BrakeActuation of the parameters, built by the check
        self.sim_time = 0.0  # latest simulation time seen (s)
        self.static_share: float | None = None
        self.valid_until = -math.inf
        self.msg = BrakeCommand()
        self.rejections = InputRejections(self.get_logger(), ("state",))
        self.log_gate = LogGate()  # the ignored demands' line
        self.stream = state_stream()  # the states' order: one stray never moves sim_time
        # A late subscriber gets the history too; the vehicle's depth-1 reader keeps the newest.
        self.pub = self.create_publisher(BrakeCommand, BRAKE_TOPIC, latched_qos(EVENT_DEPTH))
        self.create_subscription(VehicleState, STATE_TOPIC, self._on_state, stream_qos(10))
        self.create_subscription(Empty, BRAKE_DEMAND_TOPIC, self._on_demand_msg, 10)
        self.create_service(Trigger, BRAKE_DEMAND_SERVICE, self._on_trigger)
        # a wall-clock timer, also under use_sim_time (the lease is renewed on sim time)
        self.create_timer(self.prm.values["republish_period_s"], self.publish,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.publish()
        d = self.act.demand_time_s
        self.get_logger().info(
            "brake program: " + (f"demand at t = {d:g} s" if self.act.brakes else "no demand yet")
            + f", lag {self.act.reaction_lag_s:g} s, rise {self.act.rise_time_s:g} s to "
            f"{self.act.target_pressure_kpa:g} kPa, {self.act.torque_gain_nm_per_kpa:g} N m/kPa")

    def _on_change(self, names: list[str]) -> None:
        self.act = self.prm.built
        if self.requested_demand is not None:
            self.act = dataclasses.replace(self.act, demand_time_s=self.requested_demand)
        self.publish()

    def _on_state(self, msg: VehicleState) -> None:
        try:
            check_state_static_loads(msg)
            check_state_stamp(msg)
        except InputRejected as exc:  # dropped, counted; the last good state is kept
            self.rejections.reject("state", exc, f"ignoring a vehicle state with {exc}")
            return
        # A state going back or jumping ahead is held until the stream confirms it (a restarted
        # vehicle), else rejected: one stray state never resets the lease nor moves sim_time.
        restart, taken, rejected = self.stream.push(msg.step, msg)
        for reason, text in rejected:
            self.rejections.reject("state", reason, f"/vehicle/state: {text}")
        if restart:
            self.get_logger().info(f"the vehicle restarted (step {taken[0].step} after "
                                   f"t = {self.sim_time:.3f} s): a new lease")
            self.valid_until = -math.inf
        if taken:
            self._follow(taken[-1])

    def _follow(self, msg: VehicleState) -> None:
        """Take the newest accepted state: simulation time, static split, the lease renewed."""
        f, r = msg.tire_load_static_front, msg.tire_load_static_rear
        t = stamp_to_s(msg.header.stamp)
        self.sim_time = t
        self.static_share = f / (f + r)
        if t > self.valid_until - 0.5 * self.prm.values["lease_s"]:
            self.publish()

    def demand_now(self) -> bool:
        """Demand braking at the latest known simulation time; False if already demanded."""
        if self.act.brakes and self.act.demand_time_s <= self.sim_time:
            return False
        self.requested_demand = self.sim_time
        self.act = dataclasses.replace(self.act, demand_time_s=self.sim_time)
        self.get_logger().info(f"brake demand at t = {self.sim_time:.3f} s")
        self.publish()
        return True

    def _already_braking(self) -> str:
        return f"already braking since t = {self.act.demand_time_s:.3f} s"

    def _on_demand_msg(self, _msg: Empty) -> None:
        # a flood of demands costs a compare each (LogGate: never rclpy's throttle)
        if not self.demand_now() and self.log_gate.due():
            self.get_logger().info(f"ignoring a brake demand at t = {self.sim_time:.3f} s: "
                                   + self._already_braking())

    def _on_trigger(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success = self.demand_now()
        response.message = (f"brake demand at t = {self.act.demand_time_s:.3f} s"
                            if response.success else self._already_braking())
        return response

    def log_summary(self) -> None:
        """At exit: the rejected inputs per reason (print: the context may be down already)."""
        print(self.rejections.exit_line("brake_node"), flush=True)

    def publish(self) -> None:
        self.valid_until = self.sim_time + self.prm.values["lease_s"]
        fill_brake_command(self.msg, self.act, self.sim_time, self.valid_until, self.static_share)
        self.pub.publish(self.msg)


def main(args: list[str] | None = None) -> None:
    """Entry point of ``brake_node``."""
    spin_node("brake_node", BrakeNode, args, on_exit=BrakeNode.log_summary)


if __name__ == "__main__":
    main()
