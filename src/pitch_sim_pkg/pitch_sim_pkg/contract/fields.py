"""The VehicleState field map: which field comes from where, in the order of VehicleState.msg.

The vehicle node fills a VehicleState from the stepper (``STEPPER_FIELDS``, same names on both
sides on purpose), the vehicle's parameters (``PARAM_FIELDS``), the brake program it follows
(``BRAKE_FIELDS``) and its input health (``HEALTH_FIELDS``, ``STALE_*`` bits). A
VehicleStateBatch is a list of such samples, stamped with its last sample's time. Plain data.
"""

from __future__ import annotations

from pitch_sim_pkg.core import sim_loop

#: VehicleState fields copied from the core stepper (BrakingStepper / RideStepper attributes of
#: the same name), in the order of VehicleState.msg.
STEPPER_FIELDS: tuple[str, ...] = (
    "distance", "speed", "accel_x",
    "bounce", "bounce_rate", "bounce_accel",
    "pitch", "pitch_rate", "pitch_accel",
    "unsprung_front", "unsprung_rear",
    "wheel_speed_front", "wheel_speed_rear",
    "deflection_front", "deflection_rear",
    "tire_load_front", "tire_load_rear",
    "brake_force_front", "brake_force_rear",
    "slip_front", "slip_rear",
    "brake_torque_front", "brake_torque_rear",
    "road_front", "road_rear",
)

#: VehicleState fields that come from the vehicle's parameters (constant over a run):
#: field -> VehicleParams attribute.
PARAM_FIELDS: dict[str, str] = {
    "tire_load_static_front": "static_tire_front",
    "tire_load_static_rear": "static_tire_rear",
    "cg_to_front": "Lf",
    "cg_to_rear": "Lr",
}

#: Brake-input fields written by the vehicle node (the program it follows).
BRAKE_FIELDS: tuple[str, ...] = ("brake_pressure", "brake_demand_time")

#: Input-health fields written by the vehicle node itself.
HEALTH_FIELDS: tuple[str, ...] = ("stale_inputs", "stale_road_steps", "stale_brake_steps")

#: Bits of VehicleState.stale_inputs (same values as the constants in VehicleState.msg).
STALE_ROAD = sim_loop.STALE_ROAD
STALE_BRAKE = sim_loop.STALE_BRAKE

#: Where the static tire loads sit among the stepper fields in VehicleState.msg (after the
#: dynamic tire loads).
_STATIC_LOADS_AT = STEPPER_FIELDS.index("tire_load_rear") + 1


def vehicle_state_fields() -> tuple[str, ...]:
    """Every data field of VehicleState besides the header, in .msg order: ``step``, the stepper
    fields, the parameter fields, the brake fields, the health fields."""
    return (("step",) + STEPPER_FIELDS[:_STATIC_LOADS_AT]
            + ("tire_load_static_front", "tire_load_static_rear")
            + STEPPER_FIELDS[_STATIC_LOADS_AT:] + BRAKE_FIELDS + ("cg_to_front", "cg_to_rear")
            + HEALTH_FIELDS)


def _check_order() -> None:
    # Guard against a field listed twice or forgotten when the .msg grows (cheap, at import).
    fields = vehicle_state_fields()
    assert len(fields) == len(set(fields)) == (1 + len(STEPPER_FIELDS) + len(PARAM_FIELDS)
                                               + len(BRAKE_FIELDS) + len(HEALTH_FIELDS))


_check_order()
