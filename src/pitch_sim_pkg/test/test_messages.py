"""nodes/messages.py: round trips through messages give back the core objects (the vehicle's
packed topics: test_vehicle_wire.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pitch_msgs_pkg import msg

from pitch_sim_pkg.contract.road_segments import road_from_segments
from pitch_sim_pkg.core.brake_actuation import BrakeActuation
from pitch_sim_pkg.core.online_stats import OnlineRideStats
from pitch_sim_pkg.core.params import ParameterError, vehicle
from pitch_sim_pkg.core.road import road_spec, synthesize
from pitch_sim_pkg.nodes import messages as mm


@pytest.mark.parametrize("act", [BrakeActuation(), BrakeActuation(demand_time_s=None),
                                 BrakeActuation(demand_time_s=2.5, rise_time_s=0.1, front_share=0.3)])
def test_brake_command_round_trip(act):
    m = mm.fill_brake_command(msg.BrakeCommand(), act, 1.0, 2.0, 0.4)
    assert mm.actuation_from_command(m) == act
    assert m.valid_until == 2.0
    if act.front_share is None:
        assert math.isnan(m.front_share)


def test_actuation_from_a_bad_command_is_rejected():
    m = mm.fill_brake_command(msg.BrakeCommand(), BrakeActuation(), 1.0, 2.0, 0.4)
    m.pressure = -5.0
    with pytest.raises(ParameterError, match="pressure = -5 kPa"):
        mm.actuation_from_command(m)


def test_road_segments_join_into_the_same_samples():
    """fill_road_segment, then contract.road_segments.road_from_segments: the road back."""
    road = synthesize(road_spec("C"), 50.0, 0.05, seed=3)
    n, segs = 100, []
    for j, i0 in enumerate(range(0, road.elevation.size - 1, n)):
        segs.append(mm.fill_road_segment(msg.RoadProfile(), road, i0,
                                         min(i0 + n, road.elevation.size - 1), j, "C", 256e-6, 2.0))
    back = road_from_segments(segs[::-1])  # any order
    np.testing.assert_array_equal(back.elevation, road.elevation)
    assert back.start_distance == road.start_distance and back.spacing == road.spacing
    with pytest.raises(ValueError, match="do not join"):
        road_from_segments([segs[0], segs[2]])


def test_ride_statistics_carry_every_summary_value():
    p = vehicle("I", "S1")
    stats = OnlineRideStats(p.Lf, p.Lr, p.static_tire_front, p.static_tire_rear, 100, 1e-3)
    rng = np.random.default_rng(0)
    for _ in range(300):
        stats.update(*rng.normal(size=6) * 0.1, 0.01)
    summary = stats.cumulative()
    m = mm.fill_ride_statistics(msg.RideStatistics(), summary)
    for name in msg.RideStatistics.get_fields_and_field_types():
        want = summary[name]
        got = getattr(m, name)
        assert (list(got) == [float(v) for v in want]) if name == "rms_vertical_accel_points" \
            else got == pytest.approx(want), name


def test_message_class():
    assert mm.message_class("pitch_msgs_pkg/msg/VehicleStateBatch") is msg.VehicleStateBatch
    assert mm.message_class("pitch_msgs_pkg/VehicleStateBatch") is msg.VehicleStateBatch
