"""The one interface of a fixed-step vehicle model: what :class:`sim_loop.SimLoop` steps.

Both :class:`braking_sim.BrakingStepper` (Eq. 20) and :class:`ride_sim.RideStepper` (Eq. 1)
satisfy :class:`Stepper`, so a loop (or a node) never branches on which one it has. The sample
fields a VehicleState carries (pitch, bounce, ...) are read by name on top of this protocol.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable


@runtime_checkable
class Stepper(Protocol):
    """A model advanced one step of ``dt`` (s) at a time.

    - ``steps``: steps taken so far (the current sample is sample ``steps``);
    - ``time_s``: ``steps·dt`` (s), the current sample's time;
    - ``road``: any object with ``height_slope(x m) -> (z m, dz/dx)``, replaceable between steps;
    - ``distance`` (m) travelled since the start; ``front_start`` (m) the front axle's road
      distance at distance 0 (the front axle is at ``front_start + distance``);
    - ``stopped``: the run's stop condition (V below the stop speed; always False without brakes);
    - ``step(torque_front_nm, torque_rear_nm)``: one step with those brake torques (N m) held
      over it; a model without brakes rejects a non-zero torque.
    """

    steps: int
    time_s: float
    road: object
    front_start: float
    dt: float

    @property
    def distance(self) -> float: ...

    @property
    def stopped(self) -> bool: ...

    def step(self, torque_front_nm: float = 0.0, torque_rear_nm: float = 0.0) -> None: ...
