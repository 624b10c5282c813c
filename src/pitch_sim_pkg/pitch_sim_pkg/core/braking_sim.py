"""Fixed-step simulation of the braking model (Eq. 20): the stepper a real-time node calls.

:class:`BrakingStepper` advances the 12-float state of :mod:`pitch_sim_pkg.core.braking_model`
by one step of ``dt_s`` (1 ms by default) with the classical 4-stage Runge–Kutta method (RK4),
the brake torques held over the step. Plain Python floats, no numpy per step (≈ 3× faster for
12 states); the right-hand side is the same closure :func:`braking_model.make_rhs` that
:func:`braking_model.eq20_rhs` evaluates, so there is one copy of the physics.

Low-speed remedy (braking_model docstring, docs/BRAKING.md): the slip floor keeps the wheel mode
inside RK4's stability region; V and ω are clamped at 0 (the brake can neither reverse a wheel
nor push the vehicle backwards), and with a brake torque on, a speed below
``standstill_speed_mps`` is snapped to rest.

Road: ``stepper.road`` is any object with ``height_slope(x) -> (z, dz/dx)`` (e.g.
:class:`pitch_sim_pkg.core.road.SampledRoad`), replaceable between steps. Position convention
(road module): the front axle is at road distance ``front_start + x`` (``front_start`` defaults
to the wheelbase), the rear axle a wheelbase behind. Within a step the road is sampled at the
RK4 stage times at the start-of-step speed (x, x + V·dt/2, x + V·dt): 3 look-ups per axle.

:func:`simulate_stop` runs a stop with nothing but the stepper and
:func:`brake_actuation.torques_nm`, so a node stepping the same way reproduces it bit for bit.
:func:`braking_metrics` computes the paper's braking measures from plain arrays (a bag's
VehicleState samples give the same numbers).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pitch_sim_pkg.core import braking_model as bm
from pitch_sim_pkg.core.brake_actuation import (BrakeActuation, demand_time_or_nan, pressure_kpa,
                                                 torques_nm)
from pitch_sim_pkg.core.braking_model import BrakingOptions
from pitch_sim_pkg.core.params import ParameterError, VehicleParams
from pitch_sim_pkg.core.road import FlatRoad

# Values smaller than this in magnitude are flushed to 0 every _FLUSH_EVERY steps: a damped
# deviation decaying toward 0 would otherwise reach subnormal floats, which cost ~3–4× per
# operation (TOOLCHAIN.md). Far below any physical resolution.
_TINY = 1e-150
_FLUSH_EVERY = 64


def _flush(v: float) -> float:
    return 0.0 if -_TINY < v < _TINY else v


class BrakingStepper:
    """Fixed-step (RK4) integrator of Eq. 20 for one vehicle; call :meth:`step` once per step.

    Parameters
    ----------
    params : the vehicle.
    options : modelling options (gravity term, slip floor, stop speed).
    initial_speed_mps : forward speed at t = 0 (m/s), >= 0; the state starts at static
        equilibrium with free-rolling wheels.
    dt_s : step (s), in (0, 0.01].
    road : object with ``height_slope(x) -> (z m, dz/dx)``; public attribute ``road``, may be
        replaced between steps. Default: a flat road.
    front_start : road distance of the front axle at x = 0 (m); default the wheelbase.

    After construction and after every :meth:`step`, the attributes/properties give the sample
    at time ``time_s = steps·dt``: ``steps`` (steps taken), ``time_s`` (s), the VehicleState fields (distance, speed, accel_x,
    bounce, bounce_rate, bounce_accel, pitch, pitch_rate, pitch_accel, unsprung_front,
    unsprung_rear, wheel_speed_front, wheel_speed_rear, deflection_front, deflection_rear,
    tire_load_front, tire_load_rear, brake_force_front, brake_force_rear, slip_front,
    slip_rear, road_front, road_rear, brake_torque_front, brake_torque_rear) and ``stopped``.
    Accelerations, loads, forces and slips at a sample are evaluated at the sample's state with
    the torques of the step just taken (0 at k = 0); they are computed lazily, once per sample.
    """

    def __init__(self, params: VehicleParams, options: BrakingOptions = BrakingOptions(),
                 initial_speed_mps: float = 100.0 / 3.6, dt_s: float = 1e-3,
                 road: object | None = None, front_start: float | None = None) -> None:
        if not isinstance(params, VehicleParams):
            raise ParameterError(f"params must be a VehicleParams, got {type(params).__name__}")
        if not isinstance(options, BrakingOptions):
            raise ParameterError(f"options must be a BrakingOptions, got {type(options).__name__}")
        dt = float(dt_s)
        if not (math.isfinite(dt) and 0.0 < dt <= 0.01):
            raise ParameterError(f"dt_s = {dt:g} s is out of range: must be in (0, 0.01]")
        v0 = float(initial_speed_mps)
        if not (math.isfinite(v0) and v0 >= 0.0):
            raise ParameterError(f"initial_speed_mps = {v0:g} m/s is out of range: must be finite and >= 0")
        fs = params.wheelbase if front_start is None else float(front_start)
        if not math.isfinite(fs):
            raise ParameterError(f"front_start = {fs:g} m must be finite")
        self.params = params
        self.options = options
        self.dt = dt
        self.road = FlatRoad() if road is None else road
        self.front_start = fs
        self.wheelbase = params.wheelbase
        self.slip_floor_mps = bm.effective_slip_floor(params, options, dt)
        self._rhs = bm.make_rhs(params, options, self.slip_floor_mps)
        self._lf, self._lr = params.Lf, params.Lr
        self._stop_speed = options.stop_speed_mps
        self._v_rest = options.standstill_speed_mps
        self.steps = 0  # steps taken: this sample is step `steps`
        self.time_s = 0.0  # steps·dt (s)
        self._y = tuple(float(v) for v in bm.initial_state(params, v0))
        self._tb = (0.0, 0.0)
        self._out_k = -1
        self._out: tuple = ()
        self._road_out = (0.0, 0.0)

    # --- the hot path ---
    def step(self, torque_front_nm: float = 0.0, torque_rear_nm: float = 0.0) -> None:
        """Advance one step of ``dt`` with the brake torques (N m, >= 0) held over the step."""
        tbf = float(torque_front_nm)
        tbr = float(torque_rear_nm)
        if not (tbf >= 0.0 and tbr >= 0.0) or tbf == math.inf or tbr == math.inf:
            raise ParameterError(f"brake torques ({tbf:g}, {tbr:g}) N m must be finite and >= 0")
        h = self.dt
        h2 = 0.5 * h
        f = self._rhs
        x, V, zs, vzs, ph, vph, zf, vf, zr, vr, wf, wr = self._y
        road = self.road
        if road.__class__ is FlatRoad:
            z1f = s1f = z2f = s2f = z3f = s3f = z1r = s1r = z2r = s2r = z3r = s3r = 0.0
        else:
            hs = road.height_slope
            xf = self.front_start + x
            xr = xf - self.wheelbase
            z1f, s1f = hs(xf)
            z1r, s1r = hs(xr)
            d = h2 * V
            z2f, s2f = hs(xf + d)
            z2r, s2r = hs(xr + d)
            d = h * V
            z3f, s3f = hs(xf + d)
            z3r, s3r = hs(xr + d)
        (a0, a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, a11, *_) = f(
            x, V, zs, vzs, ph, vph, zf, vf, zr, vr, wf, wr, tbf, tbr, z1f, s1f, z1r, s1r)
        (b0, b1, b2, b3, b4, b5, b6, b7, b8, b9, b10, b11, *_) = f(
            x + h2 * a0, V + h2 * a1, zs + h2 * a2, vzs + h2 * a3, ph + h2 * a4, vph + h2 * a5,
            zf + h2 * a6, vf + h2 * a7, zr + h2 * a8, vr + h2 * a9, wf + h2 * a10, wr + h2 * a11,
            tbf, tbr, z2f, s2f, z2r, s2r)
        (c0, c1, c2, c3, c4, c5, c6, c7, c8, c9, c10, c11, *_) = f(
            x + h2 * b0, V + h2 * b1, zs + h2 * b2, vzs + h2 * b3, ph + h2 * b4, vph + h2 * b5,
            zf + h2 * b6, vf + h2 * b7, zr + h2 * b8, vr + h2 * b9, wf + h2 * b10, wr + h2 * b11,
            tbf, tbr, z2f, s2f, z2r, s2r)
        (d0, d1, d2, d3, d4, d5, d6, d7, d8, d9, d10, d11, *_) = f(
            x + h * c0, V + h * c1, zs + h * c2, vzs + h * c3, ph + h * c4, vph + h * c5,
            zf + h * c6, vf + h * c7, zr + h * c8, vr + h * c9, wf + h * c10, wr + h * c11,
            tbf, tbr, z3f, s3f, z3r, s3r)
        h6 = h / 6.0
        V = V + h6 * (a1 + 2.0 * (b1 + c1) + d1)
        wf = wf + h6 * (a10 + 2.0 * (b10 + c10) + d10)
        wr = wr + h6 * (a11 + 2.0 * (b11 + c11) + d11)
        # Friction clamps: a brake stops a wheel, never reverses it; the vehicle never backs up.
        if wf < 0.0:
            wf = 0.0
        if wr < 0.0:
            wr = 0.0
        if V < self._v_rest and (tbf > 0.0 or tbr > 0.0):
            V = wf = wr = 0.0  # standstill: brakes hold, wheels locked
        elif V < 0.0:
            V = 0.0
        y = (x + h6 * (a0 + 2.0 * (b0 + c0) + d0), V,
             zs + h6 * (a2 + 2.0 * (b2 + c2) + d2), vzs + h6 * (a3 + 2.0 * (b3 + c3) + d3),
             ph + h6 * (a4 + 2.0 * (b4 + c4) + d4), vph + h6 * (a5 + 2.0 * (b5 + c5) + d5),
             zf + h6 * (a6 + 2.0 * (b6 + c6) + d6), vf + h6 * (a7 + 2.0 * (b7 + c7) + d7),
             zr + h6 * (a8 + 2.0 * (b8 + c8) + d8), vr + h6 * (a9 + 2.0 * (b9 + c9) + d9),
             wf, wr)
        k = self.steps + 1
        if not k % _FLUSH_EVERY:
            y = tuple(_flush(v) for v in y)
        self._y = y
        self._tb = (tbf, tbr)
        self.steps = k
        self.time_s = k * h

    # --- the sample's derived quantities (one RHS evaluation per sample, on demand) ---
    def _outputs(self) -> tuple:
        if self._out_k != self.steps:
            x = self._y[0]
            road = self.road
            if road.__class__ is FlatRoad:
                zf = sf = zr = sr = 0.0
            else:
                xf = self.front_start + x
                zf, sf = road.height_slope(xf)
                zr, sr = road.height_slope(xf - self.wheelbase)
            self._out = self._rhs(*self._y, self._tb[0], self._tb[1], zf, sf, zr, sr)
            self._road_out = (zf, zr)
            self._out_k = self.steps
        return self._out

    @property
    def state(self) -> np.ndarray:
        """Copy of the 12-float state (layout of braking_model: IX, IV, ... IWR)."""
        return np.array(self._y)

    def set_state(self, state: np.ndarray | tuple) -> None:
        """Replace the state (12 floats, braking_model layout); steps and time_s are kept."""
        y = tuple(float(v) for v in np.asarray(state, float).reshape(bm.N_STATE))
        if not all(math.isfinite(v) for v in y):
            raise ParameterError("state holds NaN or inf")
        self._y = y
        self._out_k = -1

    # plain state
    @property
    def distance(self) -> float:
        """x (m)."""
        return self._y[bm.IX]

    @property
    def speed(self) -> float:
        """V (m/s)."""
        return self._y[bm.IV]

    @property
    def bounce(self) -> float:
        """zs (m), up positive, from static equilibrium."""
        return self._y[bm.IZS]

    @property
    def bounce_rate(self) -> float:
        """żs (m/s)."""
        return self._y[bm.IVZS]

    @property
    def pitch(self) -> float:
        """φ (rad), nose-down positive."""
        return self._y[bm.IPHI]

    @property
    def pitch_rate(self) -> float:
        """φ̇ (rad/s)."""
        return self._y[bm.IVPHI]

    @property
    def unsprung_front(self) -> float:
        """zuf (m)."""
        return self._y[bm.IZUF]

    @property
    def unsprung_rear(self) -> float:
        """zur (m)."""
        return self._y[bm.IZUR]

    @property
    def wheel_speed_front(self) -> float:
        """ωf (rad/s)."""
        return self._y[bm.IWF]

    @property
    def wheel_speed_rear(self) -> float:
        """ωr (rad/s)."""
        return self._y[bm.IWR]

    @property
    def deflection_front(self) -> float:
        """Front suspension compression zuf − (zs − Lf·φ) (m), positive = compressed."""
        y = self._y
        return y[bm.IZUF] - (y[bm.IZS] - self._lf * y[bm.IPHI])

    @property
    def deflection_rear(self) -> float:
        """Rear suspension compression zur − (zs + Lr·φ) (m)."""
        y = self._y
        return y[bm.IZUR] - (y[bm.IZS] + self._lr * y[bm.IPHI])

    @property
    def brake_torque_front(self) -> float:
        """Front brake torque applied over the last step (N m)."""
        return self._tb[0]

    @property
    def brake_torque_rear(self) -> float:
        """Rear brake torque applied over the last step (N m)."""
        return self._tb[1]

    @property
    def stopped(self) -> bool:
        """True when V is below the stop speed."""
        return self._y[bm.IV] < self._stop_speed

    # derived at the sample
    @property
    def accel_x(self) -> float:
        """ẍ (m/s²), negative when braking."""
        return self._outputs()[bm.IV]

    @property
    def bounce_accel(self) -> float:
        """z̈s (m/s²)."""
        return self._outputs()[bm.IVZS]

    @property
    def pitch_accel(self) -> float:
        """φ̈ (rad/s²)."""
        return self._outputs()[bm.IVPHI]

    @property
    def tire_load_front(self) -> float:
        """Fzf total (N), >= 0."""
        return self._outputs()[bm.OUT_FZF]

    @property
    def tire_load_rear(self) -> float:
        """Fzr total (N), >= 0."""
        return self._outputs()[bm.OUT_FZR]

    @property
    def brake_force_front(self) -> float:
        """fxf (N), positive rearward."""
        return self._outputs()[bm.OUT_FXF]

    @property
    def brake_force_rear(self) -> float:
        """fxr (N), positive rearward."""
        return self._outputs()[bm.OUT_FXR]

    @property
    def slip_front(self) -> float:
        """Front slip (V − ωf·rf)/max(V, v_floor) (-)."""
        return self._outputs()[bm.OUT_SF]

    @property
    def slip_rear(self) -> float:
        """Rear slip (-)."""
        return self._outputs()[bm.OUT_SR]

    @property
    def road_front(self) -> float:
        """Road elevation under the front axle z0f (m)."""
        self._outputs()
        return self._road_out[0]

    @property
    def road_rear(self) -> float:
        """Road elevation under the rear axle z0r (m)."""
        self._outputs()
        return self._road_out[1]

    @property
    def tire_load_static_front(self) -> float:
        """Static front tire load (N)."""
        return self.params.static_tire_front

    @property
    def tire_load_static_rear(self) -> float:
        """Static rear tire load (N)."""
        return self.params.static_tire_rear

    def sample(self) -> dict[str, float]:
        """Every VehicleState field of the current sample as a dict (plus step and t)."""
        o = self._outputs()
        y = self._y
        return {
            "step": self.steps, "t": self.time_s,
            "distance": y[bm.IX], "speed": y[bm.IV], "accel_x": o[bm.IV],
            "bounce": y[bm.IZS], "bounce_rate": y[bm.IVZS], "bounce_accel": o[bm.IVZS],
            "pitch": y[bm.IPHI], "pitch_rate": y[bm.IVPHI], "pitch_accel": o[bm.IVPHI],
            "unsprung_front": y[bm.IZUF], "unsprung_rear": y[bm.IZUR],
            "wheel_speed_front": y[bm.IWF], "wheel_speed_rear": y[bm.IWR],
            "deflection_front": self.deflection_front, "deflection_rear": self.deflection_rear,
            "tire_load_front": o[bm.OUT_FZF], "tire_load_rear": o[bm.OUT_FZR],
            "tire_load_static_front": self.params.static_tire_front,
            "tire_load_static_rear": self.params.static_tire_rear,
            "brake_force_front": o[bm.OUT_FXF], "brake_force_rear": o[bm.OUT_FXR],
            "slip_front": o[bm.OUT_SF], "slip_rear": o[bm.OUT_SR],
            "brake_torque_front": self._tb[0], "brake_torque_rear": self._tb[1],
            "road_front": self._road_out[0], "road_rear": self._road_out[1],
            "cg_to_front": self._lf, "cg_to_rear": self._lr,
        }


#: Columns of a :class:`BrakingHistory`, in the order of :data:`_RECORD` (VehicleState names).
HISTORY_FIELDS: tuple[str, ...] = (
    "t", "distance", "speed", "accel_x", "bounce", "bounce_rate", "bounce_accel",
    "pitch", "pitch_rate", "pitch_accel", "unsprung_front", "unsprung_rear",
    "wheel_speed_front", "wheel_speed_rear", "deflection_front", "deflection_rear",
    "tire_load_front", "tire_load_rear", "brake_force_front", "brake_force_rear",
    "slip_front", "slip_rear", "brake_torque_front", "brake_torque_rear",
    "road_front", "road_rear", "pressure")


@dataclass(frozen=True, eq=False)
class BrakingHistory:
    """Time histories of one stop (arrays, one entry per sample, SI; pressure in kPa).

    ``columns`` maps every name of :data:`HISTORY_FIELDS` to an array; attribute access
    (``hist.pitch``) works too. ``params``, ``actuation``, ``options``, ``dt`` and
    ``slip_floor_mps`` say how it was made; ``stopped`` whether V fell below the stop speed.
    """

    columns: dict[str, np.ndarray]
    params: VehicleParams
    actuation: BrakeActuation
    options: BrakingOptions
    dt: float
    slip_floor_mps: float
    stopped: bool
    extra: dict = field(default_factory=dict)

    def __getattr__(self, name: str) -> np.ndarray:
        cols = self.__dict__.get("columns")
        if cols is not None and name in cols:
            return cols[name]
        raise AttributeError(name)

    def __len__(self) -> int:
        return len(self.columns["t"])

    def metrics(self) -> dict[str, float]:
        """:func:`braking_metrics` of this history."""
        c = self.columns
        return braking_metrics(c["t"], c["speed"], c["distance"], c["pitch"], c["deflection_front"],
                               c["deflection_rear"], c["accel_x"],
                               demand_time_or_nan(self.actuation), self.params,
                               stop_speed_mps=self.options.stop_speed_mps)


def _record(s: BrakingStepper, act: BrakeActuation) -> tuple:
    o = s._outputs()
    y = s._y
    return (s.time_s, y[bm.IX], y[bm.IV], o[bm.IV], y[bm.IZS], y[bm.IVZS], o[bm.IVZS],
            y[bm.IPHI], y[bm.IVPHI], o[bm.IVPHI], y[bm.IZUF], y[bm.IZUR], y[bm.IWF], y[bm.IWR],
            s.deflection_front, s.deflection_rear, o[bm.OUT_FZF], o[bm.OUT_FZR],
            o[bm.OUT_FXF], o[bm.OUT_FXR], o[bm.OUT_SF], o[bm.OUT_SR], s._tb[0], s._tb[1],
            s._road_out[0], s._road_out[1], pressure_kpa(s.time_s - s.dt, act) if s.steps else 0.0)


def simulate_stop(params: VehicleParams, actuation: BrakeActuation = BrakeActuation(),
                  options: BrakingOptions = BrakingOptions(), initial_speed_mps: float = 100.0 / 3.6,
                  road: object | None = None, dt_s: float = 1e-3, max_time_s: float = 30.0,
                  run_to_standstill: bool = False, front_start: float | None = None) -> BrakingHistory:
    """One braking run, built only from :class:`BrakingStepper` and ``torques_nm``.

    The exact loop (a node doing the same reproduces it bit for bit)::

        s = BrakingStepper(params, options, initial_speed_mps, dt_s, road, front_start)
        record sample 0 (the initial state at t = 0)
        for k = 0, 1, ...:
            tf, tr = torques_nm(k * dt_s, actuation, params)
            s.step(tf, tr)
            record sample k + 1 (t = (k + 1)·dt_s)
            if s.stopped and not run_to_standstill: break   # first sample with V < stop speed
            if (k + 1)·dt_s >= max_time_s: break

    ``pressure`` in the history is the treadle pressure used over the step ending at the sample
    (0 at sample 0). ``initial_speed_mps`` must be > 0; ``max_time_s`` > 0 and finite.
    """
    v0 = float(initial_speed_mps) if isinstance(initial_speed_mps, (int, float)) else math.nan
    if not (math.isfinite(v0) and v0 > 0.0):
        raise ParameterError(f"initial speed = {initial_speed_mps!r} m/s is out of range: must be > 0 and finite")
    tmax = float(max_time_s)
    if not (math.isfinite(tmax) and tmax > 0.0):
        raise ParameterError(f"max_time_s = {tmax:g} s is out of range: must be > 0 and finite")
    s = BrakingStepper(params, options, v0, dt_s, road, front_start)
    n_max = int(math.ceil(tmax / s.dt - 1e-9))
    rows = [_record(s, actuation)]
    append = rows.append
    dt = s.dt
    for k in range(n_max):
        tf, tr = torques_nm(k * dt, actuation, params)
        s.step(tf, tr)
        append(_record(s, actuation))
        if not run_to_standstill and s.stopped:
            break
    data = np.array(rows)
    cols = {name: data[:, i].copy() for i, name in enumerate(HISTORY_FIELDS)}
    return BrakingHistory(cols, params, actuation, options, s.dt, s.slip_floor_mps,
                          bool(data[-1, HISTORY_FIELDS.index("speed")] < options.stop_speed_mps))


def _crossing_time(t: np.ndarray, v: np.ndarray, level: float, start: int) -> tuple[float, int]:
    """First time after index ``start`` where v falls below ``level`` (linear interpolation)."""
    below = np.nonzero(v[start:] <= level)[0]
    if below.size == 0:
        return math.nan, -1
    i = start + int(below[0])
    if i == 0:
        return float(t[0]), 0
    v0, v1 = v[i - 1], v[i]
    frac = (v0 - level) / (v0 - v1) if v0 != v1 else 1.0
    return float(t[i - 1] + frac * (t[i] - t[i - 1])), i


def braking_metrics(t, speed, distance, pitch, deflection_front, deflection_rear, accel_x,
                    demand_time_s: float, params: VehicleParams, stop_speed_mps: float = 1.0,
                    brake_force_n: float | None = None) -> dict[str, float]:
    """The paper's braking measures (Fig. 12) and stopping performance, from plain arrays.

    Inputs are per-sample arrays (SI; the VehicleState fields of the same names). The stop
    interval runs from the brake demand to the first time V falls below ``stop_speed_mps``
    (linear interpolation between samples; to the last sample if it never does).

    Returns (SI units, rad, m, m/s², s):

    - ``peak_pitch``: largest nose-down pitch φ over the stop.
    - ``travel_front`` / ``travel_rear``: largest |δ(t) − δ(t_demand)| of that axle's suspension
      compression over the stop ("largest change of deflection", MODEL.md); ``peak_travel`` the
      larger of the two.
    - ``max_decel``: largest −ẍ over the stop.
    - ``stop_time``: demand to V < stop speed (NaN if never); ``stop_distance``: distance then.
    - ``quasi_static_pitch``: Fx·h/kp with tire correction (:func:`braking_model.quasi_static_pitch`);
      Fx = ``brake_force_n`` if given, else M × the median deceleration over the second half of
      the stop interval (the hold phase, where it is constant); ``quasi_static_pitch_rigid``: the
      same with rigid tires (MODEL.md's Fx·h/kp); ``steady_brake_force``: that Fx (N).
    """
    t = np.asarray(t, float)
    v = np.asarray(speed, float)
    x = np.asarray(distance, float)
    phi = np.asarray(pitch, float)
    df = np.asarray(deflection_front, float)
    dr = np.asarray(deflection_rear, float)
    ax = np.asarray(accel_x, float)
    n = t.size
    if n < 2 or any(a.shape != t.shape for a in (v, x, phi, df, dr, ax)):
        raise ParameterError(f"braking_metrics needs >= 2 samples in arrays of one length, got {n}")
    td = float(demand_time_s)
    if not math.isfinite(td):
        raise ParameterError("braking_metrics needs a finite brake demand time (no brake was applied)")
    i0 = int(np.searchsorted(t, td - 1e-12))
    if i0 >= n:
        raise ParameterError(f"brake demand time {td:g} s is after the last sample ({t[-1]:g} s)")
    t_stop, i_stop = _crossing_time(t, v, stop_speed_mps, i0)
    i1 = n if i_stop < 0 else i_stop + 1
    seg = slice(i0, i1)
    if i_stop >= 0:
        frac = (t_stop - t[i_stop - 1]) / (t[i_stop] - t[i_stop - 1]) if i_stop > 0 else 0.0
        x_stop = x[i_stop - 1] + frac * (x[i_stop] - x[i_stop - 1]) if i_stop > 0 else x[0]
        stop_time = t_stop - td
        x_d = float(np.interp(td, t, x))
        stop_distance = float(x_stop - x_d)
    else:
        stop_time = stop_distance = math.nan
    travel_f = float(np.max(np.abs(df[seg] - df[i0])))
    travel_r = float(np.max(np.abs(dr[seg] - dr[i0])))
    if brake_force_n is None:
        t_end = t[i1 - 1]
        hold = (t >= td + 0.5 * (t_end - td)) & (np.arange(n) < i1)
        decel = float(np.median(-ax[hold])) if np.any(hold) else math.nan
        fx = params.total_mass * decel
    else:
        fx = float(brake_force_n)
    return {
        "peak_pitch": float(np.max(phi[seg])),
        "quasi_static_pitch": bm.quasi_static_pitch(params, fx, tire_correction=True),
        "quasi_static_pitch_rigid": bm.quasi_static_pitch(params, fx, tire_correction=False),
        "steady_brake_force": fx,
        "peak_travel": max(travel_f, travel_r),
        "travel_front": travel_f,
        "travel_rear": travel_r,
        "max_decel": float(np.max(-ax[seg])),
        "stop_time": float(stop_time),
        "stop_distance": stop_distance,
    }


def reference_stop(params: VehicleParams, actuation: BrakeActuation = BrakeActuation(),
                   options: BrakingOptions = BrakingOptions(), initial_speed_mps: float = 100.0 / 3.6,
                   road: object | None = None, front_start: float | None = None,
                   method: str = "Radau", rtol: float = 1e-8, atol: float = 1e-10,
                   max_time_s: float = 30.0, sample_dt_s: float = 1e-3,
                   slip_floor_mps: float = 0.0) -> dict[str, np.ndarray]:
    """An independent reference for a stop: scipy's stiff adaptive solver on Eq. 20.

    Plain Eq. 20 by default (``slip_floor_mps = 0``: no regularization), integrated piecewise
    between the kinks of the pressure program (demand + lag, end of the rise) with an event at
    V = stop speed, dense output sampled every ``sample_dt_s``. The road is looked up at the
    solver's own x. Returns arrays t, distance, speed, accel_x, pitch, deflection_front,
    deflection_rear (SI) like a :class:`BrakingHistory`, for :func:`braking_metrics`.
    """
    from scipy.integrate import solve_ivp

    road = FlatRoad() if road is None else road
    fs = params.wheelbase if front_start is None else float(front_start)
    L = params.wheelbase
    rhs = bm.make_rhs(params, options, slip_floor_mps)
    flat = road.__class__ is FlatRoad

    def f(t, y):
        tf, tr = torques_nm(t, actuation, params)
        if flat:
            zf = sf = zr = sr = 0.0
        else:
            xf = fs + y[0]
            zf, sf = road.height_slope(xf)
            zr, sr = road.height_slope(xf - L)
        return rhs(*y.tolist(), tf, tr, zf, sf, zr, sr)[:bm.N_STATE]

    stop_v = options.stop_speed_mps

    def stop_event(t, y):
        return y[bm.IV] - stop_v
    stop_event.terminal = True
    stop_event.direction = -1

    kinks = sorted({b for b in (actuation.pressure_start_s, actuation.hold_start_s)
                    if 0.0 < b < max_time_s})
    edges = [0.0] + kinks + [float(max_time_s)]
    y = bm.initial_state(params, initial_speed_mps)
    ts, ys = [], []
    for a, b in zip(edges[:-1], edges[1:]):
        sol = solve_ivp(f, (a, b), y, method=method, rtol=rtol, atol=atol, dense_output=True,
                        events=stop_event)
        t_end = float(sol.t[-1])
        grid = np.arange(math.ceil(a / sample_dt_s - 1e-9), math.floor(t_end / sample_dt_s + 1e-9) + 1) * sample_dt_s
        grid = grid[(grid >= a) & (grid <= t_end)]
        if ts and grid.size and abs(grid[0] - ts[-1][-1]) < 1e-12:
            grid = grid[1:]
        if grid.size:
            ts.append(grid)
            ys.append(sol.sol(grid).T)
        if sol.status == 1:  # stop event: add the exact crossing as the last sample
            y_end = sol.y[:, -1].copy()
            y_end[bm.IV] = min(y_end[bm.IV], stop_v)  # the root is V = stop speed; drop rounding
            ts.append(np.array([t_end]))
            ys.append(y_end[None, :])
            break
        if sol.status < 0:
            raise RuntimeError(f"reference solver {method} failed at t = {t_end:g} s: {sol.message}")
        y = sol.y[:, -1]
    t = np.concatenate(ts)
    Y = np.vstack(ys)
    ax = np.array([f(ti, yi)[bm.IV] for ti, yi in zip(t, Y)])
    df, dr = bm.suspension_compressions(Y, params)
    return {"t": t, "distance": Y[:, bm.IX], "speed": Y[:, bm.IV], "accel_x": ax,
            "pitch": Y[:, bm.IPHI], "deflection_front": df, "deflection_rear": dr, "state": Y}
