"""contract/road_segments.py: the vehicle's road input without ROS: segments checked before they
are kept, forgotten behind the rear axle, stitched into the contiguous road from the first."""

from __future__ import annotations

import math
import types

import numpy as np
import pytest

from pitch_sim_pkg.contract import road_segments as rs
from pitch_sim_pkg.contract import validate

N, DX = 5, 0.1  # samples per segment, spacing (m): a segment covers 0.4 m
LENGTH = (N - 1) * DX


def _seg(index, start=None, elevation=None, spacing=DX):
    start = index * LENGTH if start is None else start
    elev = elevation if elevation is not None else [0.01 * index + 0.001 * j for j in range(N)]
    return types.SimpleNamespace(segment_index=index, start_distance=start, spacing=spacing,
                                 elevation=elev, road_class="C", seed=7)


def _joined(index):
    """Segment ``index`` whose first sample is segment ``index - 1``'s last (they share it)."""
    prev = _seg(index - 1).elevation[-1]
    return _seg(index, elevation=[prev + 0.001 * j for j in range(N)])


def test_each_accepted_segment_gives_the_road_of_the_first_run():
    road_segs = rs.RoadSegments()
    v0 = road_segs.offer(_seg(0), rear_axle_m=0.0)
    assert not v0.rejected and v0.road.start_distance == 0.0
    assert v0.road.end_distance == pytest.approx(LENGTH)
    v1 = road_segs.offer(_joined(1), rear_axle_m=0.0)
    assert v1.road.end_distance == pytest.approx(2 * LENGTH)
    assert v1.road.elevation.size == 2 * N - 1  # the shared sample once
    np.testing.assert_array_equal(v1.road.elevation[N - 1:], _joined(1).elevation)
    assert v1.road.name == "C" and v1.road.seed == 7


def test_a_gap_ends_the_road_at_the_first_run():
    road_segs = rs.RoadSegments()
    road_segs.offer(_seg(0), rear_axle_m=0.0)
    v = road_segs.offer(_seg(3), rear_axle_m=0.0)  # ahead, where its index puts it: kept
    assert not v.rejected and v.road.end_distance == pytest.approx(LENGTH)
    assert sorted(road_segs.segments) == [0, 3]
    assert [s.segment_index for s in road_segs.first_run()] == [0]


@pytest.mark.parametrize("bad, words, reason", [
    (_seg(2, elevation=[0.0, math.nan, 0.0, 0.0, 0.0]),
     "road segment 2: elevation[1] = nan m is not finite", validate.NONFINITE),
    (_seg(2, spacing=0.2), "road segment 2: spacing 0.2 m differs from the road's 0.1 m",
     validate.MALFORMED),
    (_seg(2, start=0.7), "road segment 2: start_distance = 0.7 m does not join segment 1, which "
     "ends at 0.8 m", validate.OUT_OF_ORDER),
    # under a kept index: stored, it would replace the good segment 0
    (_seg(0, start=100_000.0), "road segment 0: its end at 100000 m does not join segment 1",
     validate.OUT_OF_ORDER),
])
def test_a_bad_segment_is_rejected_alone_and_the_road_kept(bad, words, reason):
    road_segs = rs.RoadSegments()
    road_segs.offer(_seg(0), rear_axle_m=0.0)
    road_segs.offer(_joined(1), rear_axle_m=0.0)
    kept = dict(road_segs.segments)
    v = road_segs.offer(bad, rear_axle_m=0.0)
    assert v.rejected and v.road is None
    assert validate.rejection_reason(v.error) == reason
    assert v.text.startswith(f"ignoring a road segment: {words}"), v.text
    assert road_segs.segments == kept  # the road kept so far is untouched


def test_segments_behind_the_rear_axle_are_forgotten():
    road_segs = rs.RoadSegments()
    road_segs.offer(_seg(0), rear_axle_m=0.0)
    road_segs.offer(_joined(1), rear_axle_m=0.0)
    # segment 0 ends at 0.4 m: kept while the rear axle is less than FORGET_BEHIND_M beyond it
    v = road_segs.offer(_joined(2), rear_axle_m=LENGTH + rs.FORGET_BEHIND_M - 0.01)
    assert sorted(road_segs.segments) == [0, 1, 2] and v.road.start_distance == 0.0
    v = road_segs.offer(_joined(3), rear_axle_m=LENGTH + rs.FORGET_BEHIND_M + 0.01)
    assert sorted(road_segs.segments) == [1, 2, 3]
    assert v.road.start_distance == pytest.approx(LENGTH)


def test_everything_behind_gives_no_road():
    road_segs = rs.RoadSegments()
    v = road_segs.offer(_seg(0), rear_axle_m=100.0)
    assert not v.rejected and v.road is None and not road_segs.segments


def test_a_segment_whose_road_cannot_be_built_is_dropped(monkeypatch):
    road_segs = rs.RoadSegments()
    road_segs.offer(_seg(0), rear_axle_m=0.0)

    def refuse(segments):
        raise ValueError("road segments 0 and 1 do not join: 0.4 m vs 0.5 m")

    monkeypatch.setattr(rs, "road_from_segments", refuse)
    v = road_segs.offer(_joined(1), rear_axle_m=0.0)
    assert v.rejected and validate.rejection_reason(v.error) == validate.INVALID
    assert v.text == "ignoring road segment 1: road segments 0 and 1 do not join: 0.4 m vs 0.5 m"
    assert sorted(road_segs.segments) == [0]  # not kept


def test_road_from_segments_refuses_a_gap():
    with pytest.raises(ValueError, match="road segments 0 and 2 do not join: 0.4 m vs 0.8 m"):
        rs.road_from_segments([_seg(2), _seg(0)])
