"""The vehicle's road input: RoadProfile segments kept, checked, stitched into one road.

A road node publishes the road as numbered segments (``segment_index``, consecutive segments
share one sample). The vehicle keeps the segments it gets by index (:class:`RoadSegments`):
each new one is checked alone and against its neighbours before it is kept
(``validate.check_road_segment``, ``check_road_join``), so one bad segment never replaces a good
one nor poisons the road kept so far; segments wholly behind the rear axle are forgotten; the
road is the contiguous run of segments from the first kept one (:func:`road_from_segments`).
Duck-typed: rclpy messages, rosbags messages and plain objects all do.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from pitch_sim_pkg.contract.validate import check_road_join, check_road_segment, segment_end
from pitch_sim_pkg.core.params import ParameterError
from pitch_sim_pkg.core.road import SampledRoad

#: A segment is forgotten once its end is this far behind the rear axle (m).
FORGET_BEHIND_M = 5.0


def road_from_segments(segments: Sequence[Any]) -> SampledRoad:
    """One ``SampledRoad`` from consecutive RoadProfile segments (sorted by start distance; each
    segment's last sample is the next one's first). Raises ValueError on a gap."""
    segs = sorted(segments, key=lambda s: s.start_distance)
    parts = []
    dx = segs[0].spacing
    for a, b in zip(segs, segs[1:]):
        end_a = segment_end(a)
        if abs(b.start_distance - end_a) > 1e-6 * dx:
            raise ValueError(f"road segments {a.segment_index} and {b.segment_index} do not join: "
                             f"{end_a:.6g} m vs {b.start_distance:.6g} m")
        parts.append(np.asarray(a.elevation)[:-1])
    parts.append(np.asarray(segs[-1].elevation))
    return SampledRoad(start_distance=segs[0].start_distance, spacing=dx,
                       elevation=np.concatenate(parts), name=segs[0].road_class,
                       seed=int(segs[0].seed))


@dataclass(frozen=True)
class SegmentVerdict:
    """What one offered segment gives: the road to use now (None: no change), or its rejection
    (``error``: its reason is ``validate.rejection_reason(error)``; ``text``: the log line)."""

    road: SampledRoad | None = None
    error: Exception | None = None
    text: str = ""

    @property
    def rejected(self) -> bool:
        return self.error is not None


class RoadSegments:
    """The segments a vehicle keeps (index -> segment), and the road they make; see the module
    docstring. Used from one thread (the node's executor)."""

    def __init__(self) -> None:
        self.segments: dict[int, Any] = {}

    def offer(self, msg: Any, rear_axle_m: float) -> SegmentVerdict:
        """Check segment ``msg``, keep it, forget the segments wholly behind ``rear_axle_m``
        (road distance of the rear axle, m) and return the road of the contiguous run from the
        first kept segment; a rejected segment leaves the segments kept as they were."""
        segs = self.segments
        try:  # a bad segment is rejected alone: it must not poison the road kept so far
            check_road_segment(msg, next(iter(segs.values())).spacing if segs else None)
            check_road_join(msg, segs)  # stored, it would replace a good segment of that index
        except ValueError as exc:
            return SegmentVerdict(error=exc, text=f"ignoring a road segment: {exc}")
        segs[msg.segment_index] = msg
        behind = rear_axle_m - FORGET_BEHIND_M
        for i in [i for i, s in segs.items() if segment_end(s) < behind]:
            del segs[i]
        if not segs:
            return SegmentVerdict()
        try:
            return SegmentVerdict(road=road_from_segments(self.first_run()))
        except (ValueError, ParameterError) as exc:
            segs.pop(msg.segment_index, None)  # (None: already forgotten, behind the axle)
            return SegmentVerdict(error=exc, text=f"ignoring road segment {msg.segment_index}: {exc}")

    def first_run(self) -> list[Any]:
        """The contiguous run of kept segments (by index) from the first one."""
        segs = self.segments
        order = sorted(segs)
        run = [segs[order[0]]]
        for i in order[1:]:
            if i != run[-1].segment_index + 1:
                break
            run.append(segs[i])
        return run
