"""QoS intents of the graph as plain data: what each role's reader and writer want.

nodes/qos.py turns an intent into an rclpy QoSProfile; the recorder writes the same intent into a
bag's metadata.yaml (bags.schema.offered_qos). Every profile is keep-last and reliable (a
reliable writer matches reliable and best-effort readers alike); what varies is the depth and the
durability: volatile, or transient local (a late reader still gets the writer's history).
"""

from __future__ import annotations

import dataclasses

from pitch_sim_pkg.contract.clock import STEP_S
from pitch_sim_pkg.contract.flow import span_depth
from pitch_sim_pkg.contract.topics import CLOCK_TOPIC, PITCH_TOPIC, STATE_BATCH_TOPIC, STATE_TOPIC

VOLATILE = "volatile"
TRANSIENT_LOCAL = "transient_local"
RELIABLE = "reliable"
DURABILITIES = (VOLATILE, TRANSIENT_LOCAL)

#: Depth of the per-step streams in realtime mode (1 s of /sprung/pitch): a reliable reader
#: descheduled for less than that (a loaded 2-core machine) loses nothing.
STREAM_DEPTH = 1000
#: History of /vehicle/state_batch kept by the writer in realtime mode (s of simulation).
BATCH_HISTORY_S = 5.0
#: Keep-last depth of the event topics (/brake/command, /metrics/ride): what a reliable writer
#: still holds to resend to a reader whose transport dropped samples (Fast DDS repairs after its
#: 3 s heartbeat): 20 s of brake lease renewals, 10 s of simulation of metrics at 10 Hz.
EVENT_DEPTH = 100
#: Keep-last depth of the flow-control reports and other control traffic.
CONTROL_DEPTH = 100
#: Depth of a recorder's reader queue per topic: in lockstep the vehicle may burst
#: max_lead_steps (2000) steps ahead before it waits for the progress; a shorter queue would
#: overwrite unread samples.
RECORDER_DEPTH = 20_000
#: Depth of a replayed topic's writer; a bag's metadata.yaml records it as the offered depth.
REPLAY_DEPTH = 1000


@dataclasses.dataclass(frozen=True)
class QosIntent:
    """A keep-last profile: ``depth`` messages, ``durability`` (VOLATILE or TRANSIENT_LOCAL),
    ``reliability`` (always RELIABLE in this graph)."""

    depth: int
    durability: str = VOLATILE
    reliability: str = RELIABLE

    def __post_init__(self) -> None:
        if not (isinstance(self.depth, int) and self.depth >= 1):
            raise ValueError(f"QoS depth = {self.depth!r} is out of range: must be an int >= 1")
        if self.durability not in DURABILITIES:
            raise ValueError(f"QoS durability = {self.durability!r} is not one of "
                             f"{', '.join(DURABILITIES)}")
        if self.reliability != RELIABLE:
            raise ValueError(f"QoS reliability = {self.reliability!r}: this graph is {RELIABLE} only")


def stream(depth: int = STREAM_DEPTH) -> QosIntent:
    """Reliable, volatile: /clock, flow-control progress, state readers."""
    return QosIntent(int(depth), VOLATILE)


def latched(depth: int = 1) -> QosIntent:
    """Reliable, transient local: the brake command, the road segments and the vehicle's
    step topics, so a node that starts late still gets the current program / road / history."""
    return QosIntent(int(depth), TRANSIENT_LOCAL)


def control(depth: int = CONTROL_DEPTH) -> QosIntent:
    """Reliable, volatile: flow-control progress reports."""
    return stream(depth)


def offered(durable: bool, depth: int) -> QosIntent:
    """What a recorder or replay uses for a topic whose writers all offer transient local
    (``durable``; as rosbag2 does: a transient-local reader matches only such writers) or not."""
    return latched(depth) if durable else stream(depth)


def vehicle_writers(lockstep: bool, max_lead_steps: int, batch_size: int, state_every_steps: int,
                    clock_every_steps: int) -> dict[str, QosIntent]:
    """Topic -> the intent of the vehicle's writer of it (``state_every_steps`` 0: off).

    Every writer keeps the same span of steps, the samples a reader's transport dropped are
    resent from there (NODES.md). Lockstep: the span exceeds the lead, and the step topics are
    transient local, so a consumer matched late still gets every sample the flow control let
    through. Realtime cannot wait for a slow reader: /sprung/pitch keeps 1 s (STREAM_DEPTH), the
    others BATCH_HISTORY_S. /clock and /sprung/pitch are volatile, as ROS users expect of a
    clock and a 1 kHz stream (a late `ros2 topic echo` gets no history and prints no "message
    was lost"): the start waits for the declared consumers."""
    if lockstep:
        pitch_depth = span_steps = max_lead_steps + 2 * batch_size + 10
    else:
        pitch_depth = STREAM_DEPTH
        span_steps = int(round(BATCH_HISTORY_S / STEP_S))
    return {PITCH_TOPIC: stream(pitch_depth),
            STATE_BATCH_TOPIC: latched(span_depth(span_steps, batch_size)),
            STATE_TOPIC: latched(span_depth(span_steps, state_every_steps or span_steps)),
            CLOCK_TOPIC: stream(span_depth(span_steps, clock_every_steps))}
