"""Message filling and reading of the nodes: core objects <-> pitch_msgs_pkg messages.

The field maps, stamps and validations they follow are the graph contract (contract/); this
module only copies values. The fillers take any object with the message's fields (rclpy messages
in the nodes, plain objects in tests), so nothing here imports rclpy.
"""

from __future__ import annotations

import importlib
import math
from typing import Any, Mapping

from pitch_sim_pkg.contract.clock import NS_PER_S
from pitch_sim_pkg.contract.topics import normalize_type
from pitch_sim_pkg.contract.validate import check_brake_command
from pitch_sim_pkg.core import brake_actuation as ba
from pitch_sim_pkg.core.road import SampledRoad


def message_class(msgtype: str) -> type:
    """The generated (rclpy) message class of 'pkg/msg/Name' or 'pkg/Name'."""
    pkg, kind, name = normalize_type(msgtype).split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


# --- BrakeCommand <-> core.brake_actuation --------------------------------------------------------
def brake_command_fields(act: ba.BrakeActuation) -> dict[str, float]:
    """BrakeCommand program fields for a ``BrakeActuation`` (NaN for 'none' values)."""
    return {
        "demand_time": ba.demand_time_or_nan(act),
        "reaction_lag": float(act.reaction_lag_s),
        "rise_time": float(act.rise_time_s),
        "target_pressure": float(act.target_pressure_kpa),
        "torque_gain": float(act.torque_gain_nm_per_kpa),
        "front_share": math.nan if act.front_share is None else float(act.front_share),
    }


def fill_brake_command(msg: Any, act: ba.BrakeActuation, t_s: float, valid_until_s: float,
                       share_front: float | None) -> Any:
    """Fill a BrakeCommand from a ``BrakeActuation`` evaluated at simulation time ``t_s``.

    ``share_front`` is the front torque share to report in torque_front/torque_rear (the vehicle's
    static split when the program leaves it to the vehicle); None leaves the torques NaN.
    """
    for k, v in brake_command_fields(act).items():
        setattr(msg, k, v)
    p = ba.pressure_kpa(t_s, act)
    msg.phase = ba.phase(t_s, act)
    msg.pressure = p
    share = act.front_share if act.front_share is not None else share_front
    total = act.torque_gain_nm_per_kpa * p
    msg.torque_front = math.nan if share is None else total * share
    msg.torque_rear = math.nan if share is None else total * (1.0 - share)
    msg.valid_until = valid_until_s
    sec, nsec = divmod(int(round(t_s * 1e9)), NS_PER_S)
    msg.header.stamp.sec = sec
    msg.header.stamp.nanosec = nsec
    msg.header.frame_id = ""
    return msg


def actuation_from_command(msg: Any) -> ba.BrakeActuation:
    """The ``BrakeActuation`` a BrakeCommand describes (checked by
    :func:`contract.validate.check_brake_command`, validated by the core)."""
    check_brake_command(msg)
    demand = msg.demand_time
    return ba.BrakeActuation(
        demand_time_s=None if math.isnan(demand) else demand,
        reaction_lag_s=msg.reaction_lag,
        rise_time_s=msg.rise_time,
        target_pressure_kpa=msg.target_pressure,
        torque_gain_nm_per_kpa=msg.torque_gain,
        front_share=None if math.isnan(msg.front_share) else msg.front_share,
    )


# --- core.road -> RoadProfile (the way back: contract.road_segments) ---------------------------
def fill_road_segment(msg: Any, road: SampledRoad, i0: int, i1: int, index: int, road_class: str,
                      gd_n0: float, waviness: float) -> Any:
    """Fill a RoadProfile with samples ``i0..i1`` (inclusive) of a ``SampledRoad``."""
    msg.segment_index = index
    msg.start_distance = road.start_distance + i0 * road.spacing
    msg.spacing = road.spacing
    msg.elevation = road.elevation[i0:i1 + 1].tolist()
    msg.road_class = road_class
    msg.gd_n0 = float(gd_n0)
    msg.waviness = float(waviness)
    msg.seed = int(road.seed)
    return msg


# --- RideStatistics -------------------------------------------------------------------------------
def fill_ride_statistics(msg: Any, summary: Mapping[str, Any]) -> Any:
    """Fill a RideStatistics message from an ``online_stats`` summary dict."""
    msg.duration = float(summary["duration"])
    msg.sample_count = int(summary["sample_count"])
    msg.rms_vertical_accel_points = [float(v) for v in summary["rms_vertical_accel_points"]]
    for name in ("rms_pitch_accel", "rms_vertical_accel", "dlc_front", "dlc_rear",
                 "rms_travel_front", "rms_travel_rear", "peak_pitch", "peak_travel_front",
                 "peak_travel_rear"):
        setattr(msg, name, float(summary[name]))
    return msg
