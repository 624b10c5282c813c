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
from dataclasses import dataclass

from pitch_sim_pkg.core.params import ParameterError, VehicleParams

# Phase numbers: the same values as the PHASE_* constants of pitch_msgs/BrakeCommand.msg.
PHASE_IDLE = 0  # no demand yet (or never)
PHASE_REACTION_LAG = 1  # demand made; driver reaction + system lag, pressure still 0
PHASE_RISE = 2  # pressure rising linearly
PHASE_HOLD = 3  # pressure held at its target


def _number(name: str, value: object, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{name} = {value!r} is not a number ({unit})")
    v = float(value)
    if math.isnan(v):
        raise ParameterError(f"{name} = nan {unit} is not a number")
    return v


@dataclass(frozen=True)
class BrakeActuation:
    """Treadle-pressure program and brake-torque gain (validated on construction).

    Parameters
    ----------
    demand_time_s : time of the brake demand (s), finite and >= 0; ``math.inf`` or ``None`` means
        never brake.
    reaction_lag_s : driver reaction + system lag before pressure builds (s), >= 0.
    rise_time_s : duration of the linear pressure rise (s), > 0.
    target_pressure_kpa : held treadle pressure (kPa), >= 0.
    torque_gain_nm_per_kpa : total brake torque per unit pressure (N m/kPa), >= 0, finite.
    front_share : fraction of the total torque on the front axle, in [0, 1]; ``None`` = the static
        tire-load split Fzf,static / (Fzf,static + Fzr,static).
    """

    demand_time_s: float | None = 0.0
    reaction_lag_s: float = 0.75
    rise_time_s: float = 0.25
    target_pressure_kpa: float = 172.0
    torque_gain_nm_per_kpa: float = 98.2
    front_share: float | None = None

    def __post_init__(self) -> None:
        if self.demand_time_s is not None:
            d = _number("demand_time_s", self.demand_time_s, "s")
            if d < 0.0 or d == -math.inf:
                raise ParameterError(
                    f"demand_time_s = {d:g} s is out of range: must be >= 0 (inf or None: never)")
        lag = _number("reaction_lag_s", self.reaction_lag_s, "s")
        if not (math.isfinite(lag) and lag >= 0.0):
            raise ParameterError(f"reaction_lag_s = {lag:g} s is out of range: must be finite and >= 0")
        rise = _number("rise_time_s", self.rise_time_s, "s")
        if not (math.isfinite(rise) and rise > 0.0):
            raise ParameterError(f"rise_time_s = {rise:g} s is out of range: must be finite and > 0")
        p = _number("target_pressure_kpa", self.target_pressure_kpa, "kPa")
        if not (math.isfinite(p) and p >= 0.0):
            raise ParameterError(
                f"target_pressure_kpa = {p:g} kPa is out of range: must be finite and >= 0")
        k = _number("torque_gain_nm_per_kpa", self.torque_gain_nm_per_kpa, "N m/kPa")
        if not (math.isfinite(k) and k >= 0.0):
            raise ParameterError(
                f"torque_gain_nm_per_kpa = {k:g} N m/kPa is out of range: must be finite and >= 0")
        if self.front_share is not None:
            s = _number("front_share", self.front_share, "-")
            if not 0.0 <= s <= 1.0:
                raise ParameterError(f"front_share = {s:g} is out of range: must be in [0, 1] (or None)")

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
