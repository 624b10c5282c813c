"""nodes/vehicle_wire.py: every packed message deserializes with rclpy to the stepper's values,
field by field (the packers are generated from the layout; rclpy's deserializer is the judge)."""

from __future__ import annotations

import pytest
from pitch_msgs_pkg import msg
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock

from pitch_sim_pkg.contract import clock, fields
from pitch_sim_pkg.core.braking_sim import BrakingStepper
from pitch_sim_pkg.core.params import vehicle
from pitch_sim_pkg.core.ride_sim import RideStepper
from pitch_sim_pkg.core.road import road_spec, synthesize
from pitch_sim_pkg.nodes.vehicle_wire import FRAME_ID, VehicleWire, WireReader

HEALTH = (fields.STALE_ROAD, 7, 0, 12.5, 0.25)  # stale_mask, stale_road, stale_brake, kPa, s


def braking(steps: int = 50) -> tuple[BrakingStepper, object]:
    p = vehicle("I", "S1")
    s = BrakingStepper(p, initial_speed_mps=20.0)
    for _ in range(steps):
        s.step(1000.0, 2000.0)
    return s, p


def check_state(m, stepper, params, step: int, health=HEALTH) -> None:
    """``m`` is step ``step`` of ``stepper`` on ``params``: every field the contract names."""
    for f in fields.STEPPER_FIELDS:
        assert getattr(m, f) == getattr(stepper, f, 0.0), f
    for f, attr in fields.PARAM_FIELDS.items():
        assert getattr(m, f) == float(getattr(params, attr)), f
    assert m.step == step and clock.stamp_to_s(m.header.stamp) == pytest.approx(step * 1e-3)
    assert m.header.stamp.nanosec == (step % 1000) * 1_000_000 and m.header.frame_id == FRAME_ID
    assert (m.stale_inputs, m.stale_road_steps, m.stale_brake_steps, m.brake_pressure,
            m.brake_demand_time) == health


def test_state_carries_every_field():
    s, p = braking()
    data = VehicleWire(s, p, 10).state(1234, *HEALTH)
    check_state(deserialize_message(data, msg.VehicleState), s, p, 1234)
    assert len(data) == len(serialize_message(deserialize_message(data, msg.VehicleState)))


def test_ride_stepper_fields_it_does_not_have_are_zero():
    p = vehicle("I", "S1")
    s = RideStepper(p, road=synthesize(road_spec("C"), 20.0, 0.05, seed=1), speed_mps=10.0)
    for _ in range(20):
        s.step()
    absent = [f for f in fields.STEPPER_FIELDS if not hasattr(s, f)]
    assert absent  # the linear ride model has no brakes
    m = deserialize_message(VehicleWire(s, p, 4).state(20, *HEALTH), msg.VehicleState)
    check_state(m, s, p, 20)
    assert all(getattr(m, f) == 0.0 for f in absent)


def test_pitch_and_clock():
    s, p = braking(3)
    w = VehicleWire(s, p, 10)
    m = deserialize_message(w.pitch(3_000_001), msg.SprungPitch)
    assert (m.step, m.pitch, m.pitch_rate, m.pitch_accel) == (3_000_001, s.pitch, s.pitch_rate,
                                                              s.pitch_accel)
    assert (m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id) == (3000, 1_000_000,
                                                                               FRAME_ID)
    c = deserialize_message(w.clock(61_250), Clock)
    assert (c.clock.sec, c.clock.nanosec) == (61, 250_000_000)


@pytest.mark.parametrize("n", [10, 3, 1])
def test_batch_whole_and_partial(n):
    """A batch of 10 and partial ones: each sample as the stepper was when it was packed, the
    header stamped with the last sample, nothing after the n-th."""
    s, p = braking(0)
    w = VehicleWire(s, p, 10)
    seen = []
    for i in range(n):
        s.step(1000.0 * i, 500.0)
        health = (i % 4, i, 2 * i, 10.0 * i, 0.5)
        w.sample(i, 100 + i, *health)
        seen.append(({f: getattr(s, f) for f in fields.STEPPER_FIELDS}, health))
    data = w.batch(n, 100 + n - 1)
    b = deserialize_message(data, msg.VehicleStateBatch)
    assert len(b.samples) == n and clock.stamp_to_s(b.header.stamp) == pytest.approx((99 + n) * 1e-3)
    for i, (m, (values, health)) in enumerate(zip(b.samples, seen)):
        check_state(m, type("Frozen", (), values), p, 100 + i, health)
    assert len(data) == len(serialize_message(b))  # no stale bytes of a fuller batch after it


def test_a_full_batch_after_a_partial_one_is_whole():
    s, p = braking(5)
    w = VehicleWire(s, p, 4)
    for i in range(2):
        w.sample(i, i, *HEALTH)
    w.batch(2, 1)
    for i in range(4):
        w.sample(i, 10 + i, *HEALTH)
    b = deserialize_message(w.batch(4, 13), msg.VehicleStateBatch)
    assert [m.step for m in b.samples] == [10, 11, 12, 13]


# --- WireReader: the consumers' side ---------------------------------------------------------
def packed_batch(n: int = 7) -> tuple[bytes, object]:
    s, p = braking(0)
    w = VehicleWire(s, p, 10)
    for i in range(n):
        s.step(800.0 * i, 400.0)
        w.sample(i, 40 + i, i % 4, i, 0, 3.0 * i, 0.125)
    return w.batch(n, 40 + n - 1), p


def same_samples(got, want) -> None:
    assert len(got) == len(want)
    for a, b in zip(got, want):
        for name in msg.VehicleState.get_fields_and_field_types():
            if name != "header":
                assert getattr(a, name) == getattr(b, name), name
        assert a.header.stamp == b.header.stamp and a.header.frame_id == b.header.frame_id


def test_reader_gives_back_every_field_of_a_packed_batch():
    data, _ = packed_batch()
    got = WireReader().batch(data)
    assert type(got[0]).__name__ == "State"  # the fast path
    same_samples(got, deserialize_message(data, msg.VehicleStateBatch).samples)


def test_reader_takes_any_well_formed_batch_through_rclpy():
    """Another publisher's batch (another frame id, a header frame id): the same values."""
    b = deserialize_message(packed_batch()[0], msg.VehicleStateBatch)
    b.header.frame_id = "odom"
    b.samples[2].header.frame_id = "base_link"
    got = WireReader().batch(serialize_message(b))
    assert type(got[0]).__name__ == "VehicleState"  # rclpy's
    same_samples(got, b.samples)


@pytest.mark.parametrize("cut", [1, 9, 200])
def test_reader_rejects_bytes_that_are_not_a_batch(cut):
    data, _ = packed_batch()
    with pytest.raises(ValueError, match="bytes that are not a VehicleStateBatch"):
        WireReader().batch(data[:-cut])


def test_reader_refuses_a_count_the_bytes_do_not_hold():
    data, _ = packed_batch(3)
    r = WireReader()
    at = r._first - 4
    lying = data[:at] + (2**31).to_bytes(4, "little") + data[at + 4:]
    with pytest.raises(ValueError):
        r.batch(lying)


def test_reader_pitch_fast_and_foreign():
    s, p = braking(4)
    r = WireReader()
    fast = r.pitch(VehicleWire(s, p, 10).pitch(4))
    assert (fast.step, fast.pitch, fast.pitch_accel, fast.header.frame_id) == (
        4, s.pitch, s.pitch_accel, FRAME_ID)
    other = msg.SprungPitch(step=9, pitch=float("nan"))  # values are the node's to check
    other.header.frame_id = "x"
    got = r.pitch(serialize_message(other))
    assert got.step == 9 and got.pitch != got.pitch
    with pytest.raises(ValueError, match="not a SprungPitch"):
        r.pitch(b"\x00\x01\x00\x00\x01")


def test_reader_does_not_trust_a_frame_id_with_another_length():
    """The frame id's bytes as the vehicle's but its length field longer: not the fast path
    (which would read every later field shifted); rclpy then finds the bytes short."""
    s, p = braking(2)
    data = bytearray(VehicleWire(s, p, 10).pitch(2))
    at = data.index(b"sprung_cg") - 4
    data[at:at + 4] = (14).to_bytes(4, "little")
    with pytest.raises(ValueError):
        WireReader().pitch(bytes(data))
