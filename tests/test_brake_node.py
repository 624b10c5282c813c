"""brake_node: the actuation program as BrakeCommand, a renewed lease, demand on request."""

import math

import pytest

from graph_helpers import InProcessNode
from procs import RosProcess
from pitch_sim_pkg.contract.clock import stamp_from_step, stamp_to_s
from pitch_sim_pkg.contract.topics import (
    BRAKE_DEMAND_SERVICE, BRAKE_DEMAND_TOPIC, BRAKE_TOPIC, STATE_TOPIC)
from pitch_sim_pkg.nodes.messages import actuation_from_command
from pitch_sim_pkg.nodes.qos import latched_qos

pytestmark = pytest.mark.ros


def _states(pub, s, first_step, last_step, every=20):
    """Publish VehicleState ``s`` at the steps from ``first_step`` to ``last_step``, every
    ``every`` (the vehicle's stream: the node checks its order, so a lone state 1 s ahead would
    be held until more states confirm it), each stamped with its step's time."""
    for k in range(first_step, last_step + 1, every):
        s.step = k
        s.header.stamp.sec, s.header.stamp.nanosec = stamp_from_step(k)
        pub.publish(s)


def test_program_lease_and_demand_now(ros_env):
    from pitch_msgs_pkg.msg import BrakeCommand, VehicleState
    from std_srvs.srv import Trigger

    from pitch_sim_pkg.core.brake_actuation import BrakeActuation, pressure_kpa

    got = []
    args = ["brake_node", "--ros-args", "-p", "demand_time_s:=.inf", "-p", "lease_s:=0.5",
            "-p", "rise_time_s:=0.3"]
    with InProcessNode("brake_test") as t, RosProcess(args, env=ros_env) as brake:
        t.node.create_subscription(BrakeCommand, BRAKE_TOPIC, got.append, latched_qos(1))
        t.wait_until(lambda: got, 30, "a brake command")
        first = got[-1]
        assert math.isnan(first.demand_time) and first.phase == BrakeCommand.PHASE_IDLE
        assert first.valid_until == pytest.approx(0.5)
        assert actuation_from_command(first) == BrakeActuation(demand_time_s=None, rise_time_s=0.3)
        # the vehicle's time advances: the lease is renewed ahead of it
        pub = t.node.create_publisher(VehicleState, STATE_TOPIC, latched_qos(100))
        t.wait_until(lambda: pub.get_subscription_count() > 0, 30, "the brake node to match")
        s = VehicleState()
        s.tire_load_static_front, s.tire_load_static_rear = 1.0, 3.0
        _states(pub, s, 2000, 2000)
        t.wait_until(lambda: got[-1].valid_until >= 2.5 - 1e-9, 30, "a renewed lease")
        # demand now (Trigger): at the latest simulation time seen
        res = t.call(Trigger, BRAKE_DEMAND_SERVICE, Trigger.Request())
        assert res.success, res.message
        t.wait_until(lambda: got[-1].demand_time == 2.0, 30, "the demand in the command")
        res = t.call(Trigger, BRAKE_DEMAND_SERVICE, Trigger.Request())
        assert not res.success and "already braking" in res.message
        _states(pub, s, 2020, 3000)  # 1 s after the demand: 0.75 s lag, then 0.25 of 0.3 s rise
        t.wait_until(lambda: stamp_to_s(got[-1].header.stamp) == 3.0, 30, "a command at t = 3 s")
        c = got[-1]
        act = actuation_from_command(c)
        assert c.pressure == pytest.approx(pressure_kpa(3.0, act)) and c.phase == BrakeCommand.PHASE_RISE
        # torques reported with the vehicle's static split (1 : 3)
        assert c.torque_front == pytest.approx(0.25 * c.pressure * 98.2)
        assert c.torque_rear == pytest.approx(0.75 * c.pressure * 98.2)
        assert brake.proc.poll() is None


def test_demand_on_the_topic_and_a_second_demand(ros_env):
    """One std_msgs/Empty on /brake/demand: a command demanding braking at the brake node's
    simulation time (the newest /vehicle/state stamp), published at once; a second demand while
    braking changes nothing and is logged (module docstring)."""
    from pitch_msgs_pkg.msg import BrakeCommand, VehicleState
    from std_msgs.msg import Empty


    got = []
    args = ["brake_node", "--ros-args", "-p", "demand_time_s:=.inf", "-p", "lease_s:=0.5"]
    with InProcessNode("brake_topic_test") as t, RosProcess(args, env=ros_env) as brake:
        t.node.create_subscription(BrakeCommand, BRAKE_TOPIC, got.append, latched_qos(1))
        pub_state = t.node.create_publisher(VehicleState, STATE_TOPIC, latched_qos(100))
        pub_demand = t.node.create_publisher(Empty, BRAKE_DEMAND_TOPIC, 10)
        t.wait_until(lambda: got and pub_state.get_subscription_count() > 0
                     and pub_demand.get_subscription_count() > 0, 30, "the brake node to match")
        assert math.isnan(got[-1].demand_time)
        # the node's clock: simulation time 2.5 s from the vehicle (seen once the lease follows it)
        s = VehicleState()
        s.tire_load_static_front, s.tire_load_static_rear = 1.0, 3.0
        _states(pub_state, s, 2500, 2500)
        t.wait_until(lambda: got[-1].valid_until == 3.0, 30, "the lease renewed at t = 2.5 s")
        n_before = len(got)
        pub_demand.publish(Empty())
        t.wait_until(lambda: got[-1].demand_time == got[-1].demand_time, 30, "a command with a demand")
        c = got[-1]
        assert all(math.isnan(m.demand_time) for m in got[:n_before])
        assert c.demand_time == 2.5 and stamp_to_s(c.header.stamp) == 2.5
        assert c.phase == BrakeCommand.PHASE_REACTION_LAG and c.pressure == 0.0
        assert c.valid_until == 3.0
        brake.wait_for(r"brake demand at t = 2\.500 s", timeout_s=10)
        # a second demand, 0.9 s later (braking since 2.5 s): ignored, the program unchanged
        _states(pub_state, s, 2520, 3400)
        t.wait_until(lambda: stamp_to_s(got[-1].header.stamp) == pytest.approx(3.4), 30,
                     "a command at t = 3.4 s")
        pub_demand.publish(Empty())
        brake.wait_for(r"ignoring a brake demand at t = 3\.400 s: already braking since t = 2\.500 s",
                       timeout_s=10)
        n_after = len(got)
        t.wait_until(lambda: len(got) > n_after, 10, "a command after the second demand")
        assert all(m.demand_time == 2.5 for m in got[n_before:])
        assert got[-1].phase == BrakeCommand.PHASE_RISE  # 0.9 s after the demand: 0.75 s lag, rising
        assert brake.output.count("]: brake demand at t =") == 1  # one accepted demand
        assert brake.proc.poll() is None
