"""The core stepper a vehicle node's parameter values describe (``model``: eq20 or eq1).

Apart from ``contract.parameters`` because only the vehicle needs it: the ride model imports
scipy (about 0.2 s), which the other nodes, importing the parameter specs, need not load.
"""

from __future__ import annotations

from typing import Any, Mapping

from pitch_sim_pkg.contract.clock import STEP_S
from pitch_sim_pkg.core.braking_model import BrakingOptions
from pitch_sim_pkg.core.braking_sim import BrakingStepper
from pitch_sim_pkg.core.params import VehicleParams
from pitch_sim_pkg.core.ride_sim import RideStepper
from pitch_sim_pkg.core.road import FlatRoad
from pitch_sim_pkg.core.stepper import Stepper


def stepper_from_values(values: Mapping[str, Any], params: VehicleParams,
                        road: Any = None) -> Stepper:
    """A new core stepper at t = 0 for vehicle node ``values`` (``model``: eq20 -> BrakingStepper,
    eq1 -> RideStepper) on ``road`` (flat by default), exactly as the library builds it
    (simulate_stop / RideStepper), at the graph's step (STEP_S)."""
    speed_mps = values["initial_speed_kmh"] / 3.6
    road = FlatRoad() if road is None else road
    if values["model"] == "eq20":
        options = BrakingOptions(gravity_term=values["gravity_term"],
                                 stop_speed_mps=values["stop_speed_mps"])
        return BrakingStepper(params, options, speed_mps, STEP_S, road)
    return RideStepper(params, dt_s=STEP_S, road=road, speed_mps=speed_mps)
