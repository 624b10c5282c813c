"""Duck-typed validation of the graph's messages: anything with the message's fields will do.

Each check only reads fields, so the nodes (rclpy messages), the offline tools (rosbags
messages) and the unit tests (plain objects) share it. A bad message gives one line naming the
value and the allowed range.
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np

from pitch_sim_pkg.core.params import ParameterError


def first_nonfinite(msg: Any, fields: Sequence[str]) -> tuple[str, float] | None:
    """(field, value) of the first non-finite float among ``fields`` of ``msg``, else None."""
    for f in fields:
        v = getattr(msg, f)
        if not math.isfinite(v):
            return f, v
    return None


def check_brake_command(msg: Any) -> None:
    """Reject a BrakeCommand whose reported values are impossible (ParameterError naming the
    first bad value and the allowed range): pressure finite and >= 0, torques finite and >= 0
    or NaN ("not reported"), valid_until not NaN (+inf: valid for ever). The program fields are
    checked by the core (BrakeActuation)."""
    p = msg.pressure
    if not (math.isfinite(p) and p >= 0.0):
        raise ParameterError(f"pressure = {p:g} kPa is out of range: must be finite and >= 0")
    for name in ("torque_front", "torque_rear"):
        v = getattr(msg, name)
        if not math.isnan(v) and not (math.isfinite(v) and v >= 0.0):
            raise ParameterError(f"{name} = {v:g} N m is out of range: must be finite and >= 0 "
                                 "(NaN: not reported)")
    if math.isnan(msg.valid_until):
        raise ParameterError("valid_until = nan s is not a number (+inf: valid for ever)")


def check_road_segment(msg: Any, spacing: float | None = None) -> None:
    """Raise ValueError (one line) if a RoadProfile segment cannot be part of a road: fewer than
    2 samples, non-finite values, spacing <= 0 or different from ``spacing``."""
    n = len(msg.elevation)
    if n < 2:
        raise ValueError(f"road segment {msg.segment_index}: {n} samples, need >= 2")
    if not (math.isfinite(msg.spacing) and msg.spacing > 0):
        raise ValueError(f"road segment {msg.segment_index}: spacing = {msg.spacing!r} m must be > 0")
    if spacing is not None and abs(msg.spacing - spacing) > 1e-12 * spacing:
        raise ValueError(f"road segment {msg.segment_index}: spacing {msg.spacing:g} m differs "
                         f"from the road's {spacing:g} m")
    if not math.isfinite(msg.start_distance):
        raise ValueError(f"road segment {msg.segment_index}: start_distance = {msg.start_distance!r} m")
    elev = np.asarray(msg.elevation, dtype=float)
    bad = np.flatnonzero(~np.isfinite(elev))
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"road segment {msg.segment_index}: elevation[{i}] = {elev[i]:g} m is "
                         f"not finite ({bad.size} such sample{'s' if bad.size > 1 else ''})")


def segment_end(msg: Any) -> float:
    """Distance (m) of a RoadProfile segment's last sample."""
    return msg.start_distance + (len(msg.elevation) - 1) * msg.spacing


def check_road_join(msg: Any, segments: Mapping[int, Any]) -> None:
    """Raise ValueError (one line) if segment ``msg`` does not join its neighbours by index in
    ``segments`` (index -> RoadProfile): it must start where segment i-1 ends and end where
    segment i+1 starts (consecutive segments share one sample)."""
    i, dx = msg.segment_index, msg.spacing
    prev = segments.get(i - 1)
    if prev is not None:
        end = segment_end(prev)
        if abs(msg.start_distance - end) > 1e-6 * dx:
            raise ValueError(f"road segment {i}: start_distance = {msg.start_distance:.6g} m does "
                             f"not join segment {i - 1}, which ends at {end:.6g} m")
    nxt = segments.get(i + 1)
    if nxt is not None:
        end = segment_end(msg)
        if abs(nxt.start_distance - end) > 1e-6 * dx:
            raise ValueError(f"road segment {i}: its end at {end:.6g} m does not join segment "
                             f"{i + 1}, which starts at {nxt.start_distance:.6g} m")
