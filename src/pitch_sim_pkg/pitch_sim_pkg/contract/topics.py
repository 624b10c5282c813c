"""The graph's topics: absolute names, message types, and which of them the vehicle publishes.

Every node can remap a name with ``-r /old:=/new``; these are the defaults every node, the
recorder, the replay and the offline bag tools agree on. Plain data: no rclpy.
"""

from __future__ import annotations

from pitch_sim_pkg.core import sim_loop

PITCH_TOPIC = "/sprung/pitch"  # pitch_msgs_pkg/SprungPitch, every 1 ms step
STATE_TOPIC = "/vehicle/state"  # pitch_msgs_pkg/VehicleState, at `state_rate_hz` (sim time)
STATE_BATCH_TOPIC = "/vehicle/state_batch"  # pitch_msgs_pkg/VehicleStateBatch, every step, batched
ROAD_TOPIC = "/road/profile"  # pitch_msgs_pkg/RoadProfile segments (transient local)
BRAKE_TOPIC = "/brake/command"  # pitch_msgs_pkg/BrakeCommand (transient local)
BRAKE_DEMAND_TOPIC = "/brake/demand"  # std_msgs/Empty: "brake now"
BRAKE_DEMAND_SERVICE = "/brake/demand_now"  # std_srvs/Trigger: "brake now"
METRICS_TOPIC = "/metrics/ride"  # pitch_msgs_pkg/RideMetrics
PROGRESS_TOPIC = "/flow/progress"  # pitch_msgs_pkg/ConsumerProgress (lockstep flow control, flow.py)
CLOCK_TOPIC = "/clock"  # rosgraph_msgs/Clock, simulation time

#: Every topic of the graph with its message type, e.g. for the recorder's default topic list.
GRAPH_TOPICS: dict[str, str] = {
    PITCH_TOPIC: "pitch_msgs_pkg/msg/SprungPitch",
    STATE_TOPIC: "pitch_msgs_pkg/msg/VehicleState",
    STATE_BATCH_TOPIC: "pitch_msgs_pkg/msg/VehicleStateBatch",
    ROAD_TOPIC: "pitch_msgs_pkg/msg/RoadProfile",
    BRAKE_TOPIC: "pitch_msgs_pkg/msg/BrakeCommand",
    METRICS_TOPIC: "pitch_msgs_pkg/msg/RideMetrics",
    PROGRESS_TOPIC: "pitch_msgs_pkg/msg/ConsumerProgress",
    CLOCK_TOPIC: "rosgraph_msgs/msg/Clock",
}

#: Type of the flow-control reports (never recorded by default: it is the graph's own chatter).
PROGRESS_TYPE = GRAPH_TOPICS[PROGRESS_TOPIC]

#: The message package of pitch_sim's own types: a bag is "pitch_sim's" when it carries one.
PITCH_PACKAGE = "pitch_msgs_pkg"

#: Types of the topics the vehicle publishes, each message stamped with the simulation time of its
#: last step (a batch: its last sample's). A lockstep recorder's progress is the last step written
#: on all of them: every one counts, the sampled ones too, since a topic left out could run more
#: than the lead ahead while its writer repairs a gap, and the writer would drop it first. The
#: sampled topics hold the progress back by less than their period (flow.check_lockstep_periods).
VEHICLE_TYPES: tuple[str, ...] = (
    "pitch_msgs_pkg/msg/SprungPitch", "pitch_msgs_pkg/msg/VehicleStateBatch",
    "pitch_msgs_pkg/msg/VehicleState", "rosgraph_msgs/msg/Clock")

#: The vehicle's topics (names of the VEHICLE_TYPES topics): a declared consumer is ready for
#: the start once its subscriptions on them are matched (flow.py).
VEHICLE_TOPIC_NAMES: tuple[str, ...] = tuple(t for t, ty in GRAPH_TOPICS.items() if ty in VEHICLE_TYPES)

#: What a bag holds by default, in every mode: every graph topic as it was on the wire,
#: /sprung/pitch included, but the flow-control chatter (the recorder's default topic set).
RECORD_TOPICS: tuple[str, ...] = tuple(t for t in GRAPH_TOPICS if t != PROGRESS_TOPIC)

#: The vehicle-state types, in order of preference for an offline reader (the batch is what the
#: graph records losslessly in lockstep).
STATE_TYPES: tuple[str, ...] = ("pitch_msgs_pkg/msg/VehicleState",
                                "pitch_msgs_pkg/msg/VehicleStateBatch")

#: Road coverage the vehicle wants ahead of its front axle (m), defined by the loop that uses it.
ROAD_COVERAGE_MARGIN_M = sim_loop.ROAD_COVERAGE_MARGIN_M


def normalize_type(msgtype: str) -> str:
    """A message type name in the full form: 'pkg/Name' or 'pkg/msg/Name' -> 'pkg/msg/Name'."""
    parts = msgtype.split("/")
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    return msgtype
