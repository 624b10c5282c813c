"""Brake actuation: the emulated driver and brake system of the paper's braking study (Sec. 6).

A brake *demand* is made at ``demand_time_s``. The treadle pressure stays 0 through the driver
reaction plus system lag (0.75 s in the paper), then rises linearly over ``rise_time_s``
(0.25 s) to ``target_pressure_kpa`` (172 kPa) and is held. The total brake torque is
``torque_gain_nm_per_kpa`` (98.2 N m/kPa) times the pressure, split between the axles in
proportion to the static tire loads unless ``front_share`` is given (MODEL.md, "Brake input";
the paper gives only the total gain, so the split is an assumption).

Units: time s, pressure kPa, torque N m. Pure functions of ``(t_s, act[, params])``; the
dataclass validates itself, so the node, the CLI and the library reject the same values with the
same one-line ``ParameterError``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from pitch_sim_pkg.core.params import FieldRange, VehicleParams, check_fields, field_meta

# Phase numbers: the same values as the PHASE_* constants of pitch_msgs/BrakeCommand.msg.
PHASE_IDLE = 0  # no demand yet (or never)
PHASE_REACTION_LAG = 1  # demand made; driver reaction + system lag, pressure still 0
PHASE_RISE = 2  # pressure rising linearly
PHASE_HOLD = 3  # pressure held at its target


_INF = math.inf


@dataclass(frozen=True)
class BrakeActuation:
    """Treadle-pressure program and brake-torque gain (validated on construction).

    Each field's unit, allowed range and description are its metadata (``core.params.FieldRange``):
    the node's parameters, ``pitch-study braking``'s options and the docs are derived from them.
    ``demand_time_s`` ``math.inf`` or ``None`` means never brake; ``front_share`` ``None`` = the
    static tire-load split Fzf,static / (Fzf,static + Fzr,static).
    """

    demand_time_s: float | None = field(default=0.0, metadata=field_meta(
        "simulation time of the brake demand; inf: no demand (only on request)",
        FieldRange("s", 0.0, True, _INF, True, absent="never brake")))
    reaction_lag_s: float = field(default=0.75, metadata=field_meta(
        "driver reaction + system lag before the pressure rises", FieldRange("s", 0.0, True)))
    rise_time_s: float = field(default=0.25, metadata=field_meta(
        "duration of the linear pressure rise", FieldRange("s", 0.0, False)))
    target_pressure_kpa: float = field(default=172.0, metadata=field_meta(
        "held treadle pressure", FieldRange("kPa", 0.0, True)))
    torque_gain_nm_per_kpa: float = field(default=98.2, metadata=field_meta(
        "total brake torque per unit treadle pressure", FieldRange("N m/kPa", 0.0, True)))
    front_share: float | None = field(default=None, metadata=field_meta(
        "front axle share of the brake torque", FieldRange(
            "-", 0.0, True, 1.0, True, absent="the vehicle's static tire-load split")))

    def __post_init__(self) -> None:
        check_fields(self)

    @property
    def brakes(self) -> bool:
        """True if a demand is ever made."""
        return self.demand_time_s is not None and math.isfinite(self.demand_time_s)

    @property
    def pressure_start_s(self) -> float:
        """Time the pressure starts to rise (s): demand + reaction/lag; inf if never."""
        if not self.brakes:
            return math.inf
        return float(self.demand_time_s) + self.reaction_lag_s  # type: ignore[arg-type]

    @property
    def hold_start_s(self) -> float:
        """Time the pressure reaches its target (s); inf if never."""
        return self.pressure_start_s + self.rise_time_s

    @property
    def max_torque_nm(self) -> float:
        """Total brake torque at the held pressure (N m)."""
        return self.torque_gain_nm_per_kpa * self.target_pressure_kpa


def phase(t_s: float, act: BrakeActuation) -> int:
    """Brake phase at time ``t_s`` (s): 0 idle, 1 reaction+lag, 2 rise, 3 hold (BrakeCommand.msg)."""
    if not act.brakes or t_s < act.demand_time_s:  # type: ignore[operator]
        return PHASE_IDLE
    t0 = act.pressure_start_s
    if t_s < t0:
        return PHASE_REACTION_LAG
    if t_s < t0 + act.rise_time_s:
        return PHASE_RISE
    return PHASE_HOLD


def pressure_kpa(t_s: float, act: BrakeActuation) -> float:
    """Treadle pressure at time ``t_s`` (kPa): 0 until demand + lag, linear rise, then held."""
    t0 = act.pressure_start_s
    if t_s <= t0:  # also covers "never" (t0 = inf)
        return 0.0
    u = (t_s - t0) / act.rise_time_s
    return act.target_pressure_kpa * (u if u < 1.0 else 1.0)


def front_share(act: BrakeActuation, params: VehicleParams) -> float:
    """Fraction of the total brake torque on the front axle (-): explicit, or the static
    tire-load split Fzf,static / (Fzf,static + Fzr,static) (MODEL.md, "Brake input")."""
    if act.front_share is not None:
        return float(act.front_share)
    f = params.static_tire_front
    return f / (f + params.static_tire_rear)


def torques_nm(t_s: float, act: BrakeActuation, params: VehicleParams) -> tuple[float, float]:
    """Brake torques (front, rear) at time ``t_s`` (N m), each >= 0."""
    p = pressure_kpa(t_s, act)
    if p == 0.0:
        return 0.0, 0.0
    total = act.torque_gain_nm_per_kpa * p
    s = front_share(act, params)
    return total * s, total * (1.0 - s)


def demand_time_or_nan(act: BrakeActuation) -> float:
    """The demand time for messages (s): NaN when there is no demand (BrakeCommand.demand_time)."""
    return float(act.demand_time_s) if act.brakes else math.nan  # type: ignore[arg-type]
