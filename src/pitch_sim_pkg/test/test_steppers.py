"""contract/steppers.py: the vehicle node's stepper, built as the library builds it."""

import pytest

from pitch_sim_pkg.contract import parameters as cp
from pitch_sim_pkg.contract.steppers import stepper_from_values
from pitch_sim_pkg.core import params as vp
from pitch_sim_pkg.core import road as rd
from pitch_sim_pkg.core.braking_model import BrakingOptions
from pitch_sim_pkg.core.braking_sim import BrakingStepper
from pitch_sim_pkg.core.ride_sim import RideStepper


def test_stepper_from_values_is_the_librarys():
    p = vp.vehicle("II", "S3")
    values = cp.defaults(cp.VEHICLE_NODE, {"initial_speed_kmh": 72.0, "stop_speed_mps": 0.5})
    s = stepper_from_values(values, p)
    lib = BrakingStepper(p, BrakingOptions(stop_speed_mps=0.5), 20.0, 1e-3, rd.FlatRoad())
    assert isinstance(s, BrakingStepper) and s.options == lib.options and s.dt == 1e-3
    assert isinstance(s.road, rd.FlatRoad)
    for _ in range(20):
        s.step(1000.0, 2000.0)
        lib.step(1000.0, 2000.0)
    assert s.sample() == lib.sample()
    road = rd.synthesize(rd.road_spec("B"), 50.0, 0.05, 3)
    ride = stepper_from_values(dict(values, model="eq1"), p, road)
    assert isinstance(ride, RideStepper) and ride.road is road and ride.speed == pytest.approx(20.0)
    assert ride.dt == 1e-3
