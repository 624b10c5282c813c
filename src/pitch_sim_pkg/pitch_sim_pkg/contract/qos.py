"""QoS intents of the graph as plain data: what each role's reader and writer want.

nodes/qos.py turns an intent into an rclpy QoSProfile; the recorder writes the same intent into a
bag's metadata.yaml (bags.schema.offered_qos). Every profile is keep-last and reliable (a
reliable writer matches reliable and best-effort readers alike); what varies is the depth and the
durability: volatile, or transient local (a late reader still gets the writer's history).
"""

from __future__ import annotations

import dataclasses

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
