"""contract/fields.py: the VehicleState field map is the message definition, in order."""

from __future__ import annotations

from pitch_msgs_pkg.msg import VehicleState

from pitch_sim_pkg.contract import fields
from pitch_sim_pkg.core.braking_sim import BrakingStepper
from pitch_sim_pkg.core.params import vehicle


def test_field_list_is_the_message_definition():
    names = [k for k in VehicleState.get_fields_and_field_types() if k != "header"]
    assert names == list(fields.vehicle_state_fields())


def test_stale_bits_are_the_message_constants():
    assert fields.STALE_ROAD == VehicleState.STALE_ROAD
    assert fields.STALE_BRAKE == VehicleState.STALE_BRAKE
    assert fields.STALE_ROAD & fields.STALE_BRAKE == 0


def test_stepper_and_param_fields_exist_on_the_core_objects():
    p = vehicle("I", "S1")
    s = BrakingStepper(p, initial_speed_mps=20.0)
    assert [f for f in fields.STEPPER_FIELDS if not hasattr(s, f)] == []
    assert [a for a in fields.PARAM_FIELDS.values() if not hasattr(p, a)] == []
