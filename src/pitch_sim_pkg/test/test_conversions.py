"""conversions: the one message <-> core mapping (fields, brake program, road segments)."""

import math

import numpy as np
import pytest

from pitch_msgs_pkg import msg
from pitch_sim_pkg.core.brake_actuation import BrakeActuation
from pitch_sim_pkg.core.braking_sim import BrakingStepper
from pitch_sim_pkg.core.params import vehicle
from pitch_sim_pkg.core.road import road_spec, synthesize
from pitch_sim_pkg.nodes import conversions as cv


def test_field_list_is_the_message_definition():
    fields = [k for k in msg.VehicleState.get_fields_and_field_types() if k != "header"]
    assert fields == list(cv.vehicle_state_fields())


def test_state_filler_copies_every_stepper_field():
    p = vehicle("I", "S1")
    s = BrakingStepper(p, initial_speed_mps=20.0)
    for _ in range(50):
        s.step(1000.0, 2000.0)
    m = cv.prepare_state_msg(msg.VehicleState(), s, p)
    cv.make_state_filler(s, p)(m, 1234, cv.STALE_ROAD, 7, 0, 12.5, 0.0)
    for f in cv.STEPPER_FIELDS:
        assert getattr(m, f) == getattr(s, f), f
    assert m.step == 1234 and (m.header.stamp.sec, m.header.stamp.nanosec) == (1, 234_000_000)
    assert m.tire_load_static_front == p.static_tire_front and m.cg_to_front == p.Lf
    assert m.stale_inputs == cv.STALE_ROAD and m.stale_road_steps == 7 and m.brake_pressure == 12.5
    d = cv.state_dict(m)
    assert d["t"] == pytest.approx(1.234) and d["pitch"] == s.pitch


def test_pitch_filler():
    s = BrakingStepper(vehicle(), initial_speed_mps=20.0)
    s.step(5e3, 5e3)
    m = msg.SprungPitch()
    cv.make_pitch_filler(s)(m, 1)
    assert (m.step, m.pitch, m.pitch_rate, m.pitch_accel) == (1, s.pitch, s.pitch_rate, s.pitch_accel)
    assert m.header.stamp.nanosec == 1_000_000


@pytest.mark.parametrize("act", [BrakeActuation(), BrakeActuation(demand_time_s=None),
                                 BrakeActuation(demand_time_s=2.5, rise_time_s=0.1, front_share=0.3)])
def test_brake_command_round_trip(act):
    m = cv.fill_brake_command(msg.BrakeCommand(), act, 1.0, 2.0, 0.4)
    assert cv.actuation_from_command(m) == act
    assert m.valid_until == 2.0
    if act.front_share is None:
        assert math.isnan(m.front_share)


def test_road_segments_join_into_the_same_samples():
    road = synthesize(road_spec("C"), 50.0, 0.05, seed=3)
    n, segs = 100, []
    for j, i0 in enumerate(range(0, road.elevation.size - 1, n)):
        segs.append(cv.fill_road_segment(msg.RoadProfile(), road, i0,
                                         min(i0 + n, road.elevation.size - 1), j, "C", 256e-6, 2.0))
    back = cv.road_from_segments(segs[::-1])  # any order
    np.testing.assert_array_equal(back.elevation, road.elevation)
    assert back.start_distance == road.start_distance and back.spacing == road.spacing
    with pytest.raises(ValueError, match="do not join"):
        cv.road_from_segments([segs[0], segs[2]])


def test_step_of_stamped_cdr_both_byte_orders():
    little = bytes([0, 1, 0, 0]) + (5).to_bytes(4, "little") + (3_000_000).to_bytes(4, "little")
    big = bytes([0, 0, 0, 0]) + (5).to_bytes(4, "big") + (3_000_000).to_bytes(4, "big")
    assert cv.step_of_stamped_cdr(little) == cv.step_of_stamped_cdr(big) == 5003
    with pytest.raises(ValueError, match="at least 12 bytes, got 8"):
        cv.step_of_stamped_cdr(little[:8])


def test_lockstep_periods_must_fit_the_lead():
    assert cv.every_steps(50.0) == 20 and cv.every_steps(0.0) == 0 and cv.every_steps(0.5) == 2000
    cv.check_lockstep_periods(2000, {"batch_size = 50": 50, "state_rate_hz = 0.5": 2000})
    with pytest.raises(cv.ParameterError, match=r"^clock_every_steps = 50 is a message every 50 "
                       r"steps, more than max_lead_steps = 20"):
        cv.check_lockstep_periods(20, {"batch_size = 10": 10, "clock_every_steps = 50": 50})
