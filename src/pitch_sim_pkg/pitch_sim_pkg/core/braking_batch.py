"""Batch RK4 of the braking model (Eq. 20) over N parameter sets at once, on a flat road (numpy).

:func:`simulate_stops` integrates N vehicles side by side with exactly the loop of
:func:`braking_sim.simulate_stop` (RK4 at ``dt_s``, brake torques of :func:`torques_nm` held over
each step, the same friction clamps, standstill snap and subnormal flush), one numpy array of N
per state variable instead of one Python float, so a step costs the same for 1 or 1000 cases.
It does not keep the histories: the paper's braking measures (:func:`braking_sim.braking_metrics`)
are accumulated sample by sample (running maxima from the brake demand to the stop crossing,
the crossing interpolated as there), and only −ẍ is kept, for the median deceleration of the
hold phase, whose window is known only once a case has stopped.

The right-hand side below is the scalar :func:`braking_model.make_rhs` written for arrays with the
road terms of a flat road (z0 = slope = 0) dropped, which changes no floating-point result.
Every case ends at its own stop: samples after it are computed (the batch steps on until the last
case stops or ``max_time_s``) but never used. Results equal the scalar stop to ~1e-12 relative
(tested to 1e-9); only the transcendental functions (numpy's vs the math module's arctan, sin)
may differ in the last bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from pitch_sim_pkg.core import braking_model as bm
from pitch_sim_pkg.core import measures
from pitch_sim_pkg.core.brake_actuation import BrakeActuation, demand_time_or_nan, front_share, pressure_kpa
from pitch_sim_pkg.core.braking_model import BrakingOptions
from pitch_sim_pkg.core.braking_sim import _FLUSH_EVERY, _TINY
from pitch_sim_pkg.core.braking_study import ROW_KEYS
from pitch_sim_pkg.core.params import ParameterError, VehicleParams

#: Keys of :func:`simulate_stops`' metrics, as :func:`braking_sim.braking_metrics` names them.
METRIC_KEYS: tuple[str, ...] = (
    "peak_pitch", "quasi_static_pitch", "quasi_static_pitch_rigid", "steady_brake_force",
    "peak_travel", "travel_front", "travel_rear", "max_decel", "stop_time", "stop_distance")

_BLOCK = 2048  # samples per block of the −ẍ record (grown block by block, not preallocated)


@dataclass(frozen=True)
class _Coeffs:
    """Per-case constants of Eq. 20 (the closure locals of make_rhs): arrays of N, or (2, N)
    with row 0 the front axle and row 1 the rear, so both axles cost one numpy call."""

    arm: np.ndarray  # (2, N): −Lf, +Lr (m): the mount's vertical motion is zs + arm·φ
    Lf: np.ndarray
    Lr: np.ndarray
    h: np.ndarray
    ks: np.ndarray  # (2, N) ksf, ksr (N/m)
    cs: np.ndarray  # (2, N) csf, csr (N s/m)
    kt: np.ndarray  # (2, N) ktf, ktr (N/m)
    ct: np.ndarray  # (2, N) ctf, ctr (N s/m)
    fz0: np.ndarray  # (2, N) static tire loads (N)
    r: np.ndarray  # (2, N) rolling radii (m)
    inv_mu: np.ndarray  # (2, N) 1/muf, 1/mur
    inv_iw: np.ndarray  # (2, N) 1/Iwf, 1/Iwr
    inv_ms: np.ndarray
    inv_is: np.ndarray
    inv_m: np.ndarray
    B: np.ndarray
    C: np.ndarray
    E: np.ndarray
    mu: np.ndarray
    gphi: np.ndarray
    vfloor: np.ndarray

    @property
    def floor_positive(self) -> bool:
        """Every slip floor > 0, so the slip denominator never vanishes."""
        return bool(np.all(self.vfloor > 0.0))

    @classmethod
    def of(cls, vehicles: Sequence[VehicleParams], options: BrakingOptions, dt_s: float) -> "_Coeffs":
        def arr(f) -> np.ndarray:
            return np.array([f(p) for p in vehicles], dtype=float)

        def pair(front, rear) -> np.ndarray:
            return np.stack([arr(front), arr(rear)])
        return cls(
            arm=pair(lambda p: -p.Lf, lambda p: p.Lr), Lf=arr(lambda p: p.Lf), Lr=arr(lambda p: p.Lr),
            h=arr(lambda p: p.h), ks=pair(lambda p: p.ksf, lambda p: p.ksr),
            cs=pair(lambda p: p.damping_front, lambda p: p.damping_rear),
            kt=pair(lambda p: p.ktf, lambda p: p.ktr), ct=pair(lambda p: p.ctf, lambda p: p.ctr),
            fz0=pair(lambda p: p.static_tire_front, lambda p: p.static_tire_rear),
            r=pair(lambda p: p.rf, lambda p: p.rr),
            inv_mu=pair(lambda p: 1.0 / p.muf, lambda p: 1.0 / p.mur),
            inv_iw=pair(lambda p: 1.0 / p.Iwf, lambda p: 1.0 / p.Iwr),
            inv_ms=arr(lambda p: 1.0 / p.ms), inv_is=arr(lambda p: 1.0 / p.Is),
            inv_m=arr(lambda p: 1.0 / p.total_mass),
            B=arr(lambda p: p.tire_B), C=arr(lambda p: p.tire_C), E=arr(lambda p: p.tire_E),
            mu=arr(lambda p: p.tire_mu),
            gphi=arr(lambda p: p.ms * p.g * (1.0 / p.total_mass) if options.gravity_term else 0.0),
            vfloor=arr(lambda p: bm.effective_slip_floor(p, options, dt_s)))


# Rows of the (12, N) state in braking_model's layout: unsprung positions, rates, wheel speeds.
_ZU, _VU, _W = slice(bm.IZUF, bm.IZUR + 1, 2), slice(bm.IVZUF, bm.IVZUR + 1, 2), slice(bm.IWF, bm.IWR + 1)


def _rhs(c: _Coeffs, y: np.ndarray, tb: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Eq. 20 on a flat road for N cases (make_rhs' formulas and clamps): writes the (12, N)
    derivatives of state ``y`` (12, N) under brake torques ``tb`` (2, N) into ``out``; returns
    ẍ before the at-rest clamp (it does not depend on the torques)."""
    V, zs, vzs, phi, vphi = y[bm.IV], y[bm.IZS], y[bm.IVZS], y[bm.IPHI], y[bm.IVPHI]
    zu, vu, w = y[_ZU], y[_VU], y[_W]
    # Dynamic suspension forces, front and rear (static parts cancel the weights exactly).
    fs = c.ks * (zu - zs - c.arm * phi) + c.cs * (vu - vzs - c.arm * vphi)
    # Total tire loads; a tire cannot pull the road.
    fz = c.kt * (-zu)
    fz += c.fz0
    fz += c.ct * (-vu)
    np.maximum(fz, 0.0, out=fz)
    # Slip with the regularized denominator (V > v_floor ? V : v_floor), then the MF.
    den = np.maximum(V, c.vfloor)
    if c.floor_positive:
        s = (V - w * c.r) / den
    else:  # V = 0 with no floor: at rest, no slip
        pos = den > 0.0
        s = np.where(pos, (V - w * c.r) / np.where(pos, den, 1.0), 0.0)
    bs = c.B * s
    t = bs - np.arctan(bs)
    t *= c.E
    np.subtract(bs, t, out=t)
    np.arctan(t, out=t)
    t *= c.C
    np.sin(t, out=t)
    fx = c.mu * fz
    fx *= t
    # Wheels: brake friction holds a stopped wheel unless the tire torque overcomes it.
    dw = fx * c.r
    dw -= tb
    dw *= c.inv_iw
    stopped = w <= 0.0
    if stopped.any():  # rare: only a locked wheel needs the clamp
        dw[stopped & (dw < 0.0)] = 0.0
    out[_W] = dw
    ax = c.gphi * phi - (fx[0] + fx[1]) * c.inv_m
    out[bm.IX] = V
    out[bm.IV] = _clamped_ax(ax, V, tb)
    out[bm.IZS] = vzs
    out[bm.IVZS] = (fs[0] + fs[1]) * c.inv_ms
    out[bm.IPHI] = vphi
    hz = c.h + zs
    out[bm.IVPHI] = (c.Lr * fs[1] - c.Lf * fs[0] + fx[0] * hz + fx[1] * hz) * c.inv_is
    out[_ZU] = vu
    out[_VU] = (fz - c.fz0 - fs) * c.inv_mu
    return ax


def _clamped_ax(ax: np.ndarray, V: np.ndarray, tb: np.ndarray) -> np.ndarray:
    """make_rhs' at-rest clamp of ẍ under torques ``tb`` (no creep back; the brake holds)."""
    rest = V <= 0.0
    if not rest.any():  # the common case: every vehicle moving
        return ax
    return np.where(rest & ((ax < 0.0) | (tb[0] + tb[1] > 0.0)), 0.0, ax)


class _Rk4:
    """RK4 of every case with BrakingStepper.step's clamps; stage buffers allocated once."""

    def __init__(self, c: _Coeffs, n: int, h: float, v_rest: float) -> None:
        self.c, self.h, self.v_rest = c, h, v_rest
        self.k = [np.empty((bm.N_STATE, n)) for _ in range(4)]

    def first_stage(self, y: np.ndarray, tb: np.ndarray) -> np.ndarray:
        """Stage 1 of the next step (the derivative at ``y``); returns the unclamped ẍ at y."""
        return _rhs(self.c, y, tb, self.k[0])

    def finish(self, y: np.ndarray, tb: np.ndarray) -> np.ndarray:
        """Stages 2–4 after :meth:`first_stage` at ``y``; returns the new state."""
        h, h2, (a, b, cc, d) = self.h, 0.5 * self.h, self.k
        _rhs(self.c, y + h2 * a, tb, b)
        _rhs(self.c, y + h2 * b, tb, cc)
        _rhs(self.c, y + h * cc, tb, d)
        new = y + (h / 6.0) * (a + 2.0 * (b + cc) + d)
        # Friction clamps: a brake stops a wheel, never reverses it; the vehicle never backs up.
        np.maximum(new[_W], 0.0, out=new[_W])
        rest = np.nonzero((new[bm.IV] < self.v_rest) & ((tb[0] > 0.0) | (tb[1] > 0.0)))[0]
        if rest.size:  # standstill: brakes hold, wheels locked
            new[bm.IV, rest] = new[bm.IWF, rest] = new[bm.IWR, rest] = 0.0
        np.maximum(new[bm.IV], 0.0, out=new[bm.IV])
        return new


def _check_inputs(vehicles: Sequence[VehicleParams], initial_speed_mps: float, dt_s: float,
                  max_time_s: float) -> tuple[float, float, float]:
    if not vehicles:
        raise ParameterError("no vehicle to brake (empty batch)")
    for p in vehicles:
        if not isinstance(p, VehicleParams):
            raise ParameterError(f"vehicles must be VehicleParams, got {type(p).__name__}")
    dt = float(dt_s)
    if not (math.isfinite(dt) and 0.0 < dt <= 0.01):
        raise ParameterError(f"dt_s = {dt:g} s is out of range: must be in (0, 0.01]")
    v0 = float(initial_speed_mps)
    if not (math.isfinite(v0) and v0 > 0.0):
        raise ParameterError(f"initial speed = {v0:g} m/s is out of range: must be > 0 and finite")
    tmax = float(max_time_s)
    if not (math.isfinite(tmax) and tmax > 0.0):
        raise ParameterError(f"max_time_s = {tmax:g} s is out of range: must be > 0 and finite")
    return v0, dt, tmax


def simulate_stops(vehicles: Sequence[VehicleParams], actuation: BrakeActuation = BrakeActuation(),
                   options: BrakingOptions = BrakingOptions(), initial_speed_mps: float = 100.0 / 3.6,
                   dt_s: float = 1e-3, max_time_s: float = 30.0) -> list[dict[str, float]]:
    """Brake every vehicle from ``initial_speed_mps`` (m/s) on a flat road with one program:
    one dict of :data:`METRIC_KEYS` per vehicle (rad, m, m/s², s, N), in order, equal to
    ``simulate_stop(p, actuation, options, initial_speed_mps, dt_s=dt_s,
    max_time_s=max_time_s).metrics()`` for each p."""
    vehicles = list(vehicles)
    v0, dt, tmax = _check_inputs(vehicles, initial_speed_mps, dt_s, max_time_s)
    td = demand_time_or_nan(actuation)
    if not math.isfinite(td):
        raise ParameterError("braking metrics need a finite brake demand time (no brake was applied)")
    n = len(vehicles)
    c = _Coeffs.of(vehicles, options, dt)
    share = np.array([front_share(actuation, p) for p in vehicles])
    split = np.stack([share, 1.0 - share])  # torques_nm: total·s, total·(1 − s)
    level = float(options.stop_speed_mps)
    n_max = int(math.ceil(tmax / dt - 1e-9))
    i0 = int(np.searchsorted(np.arange(n_max + 1) * dt, td - 1e-12))  # the demand sample
    rk = _Rk4(c, n, dt, options.standstill_speed_mps)

    y = np.array([bm.initial_state(p, v0) for p in vehicles]).T.copy()  # (12, N)
    zero = np.zeros((2, n))
    tb = zero
    # Running measures over [demand sample, stop crossing] (braking_metrics' "seg").
    peak_pitch = np.full(n, -np.inf)
    max_decel = np.full(n, -np.inf)
    travel = np.zeros((2, n))  # front, rear
    d0 = np.zeros((2, n))  # suspension compressions at the demand sample
    crossed = np.zeros(n, bool)  # V <= stop speed reached at or after the demand sample: done
    i_stop = np.full(n, -1)
    t_stop = np.full(n, np.nan)
    x_stop = np.full(n, np.nan)
    x_demand = np.full(n, np.nan)
    v_prev = x_prev = np.zeros(n)
    blocks: list[np.ndarray] = []
    k = 0
    while True:
        pk = pressure_kpa(k * dt, actuation)  # the torques of step k → k + 1
        tb_next = zero if pk == 0.0 else (actuation.torque_gain_nm_per_kpa * pk) * split
        # --- sample k (t = k·dt); its ẍ is under the torques of the step just taken ---
        neg_ax = -_clamped_ax(rk.first_stage(y, tb_next), y[bm.IV], tb)
        if k % _BLOCK == 0:
            blocks.append(np.full((_BLOCK, n), np.nan))
        blocks[-1][k % _BLOCK] = neg_ax
        t, x, V, phi = k * dt, y[bm.IX], y[bm.IV], y[bm.IPHI]
        d = y[_ZU] - (y[bm.IZS] + c.arm * phi)  # compressions δf, δr (braking_model)
        t_prev = (k - 1) * dt
        if k == 0 and td <= 0.0:
            x_demand = x.copy()
        elif k > 0 and t_prev < td <= t:  # np.interp(td, t, x) between the bracketing samples
            x_demand = x_prev + (td - t_prev) * ((x - x_prev) / (t - t_prev))
        if k == i0:
            d0 = d
        if k >= i0:
            seg = ~crossed
            if crossed.any():  # a stopped case's later samples are not part of its stop
                peak_pitch = np.where(seg, np.maximum(peak_pitch, phi), peak_pitch)
                max_decel = np.where(seg, np.maximum(max_decel, neg_ax), max_decel)
                travel = np.where(seg, np.maximum(travel, np.abs(d - d0)), travel)
            else:
                np.maximum(peak_pitch, phi, out=peak_pitch)
                np.maximum(max_decel, neg_ax, out=max_decel)
                np.maximum(travel, np.abs(d - d0), out=travel)
            new = seg & (V <= level)
            if new.any():
                if k == 0:
                    ts, xs = np.full(n, t), x
                else:  # braking_metrics' linear interpolation of the crossing
                    same = v_prev == V
                    frac = np.where(same, 1.0, (v_prev - level) / np.where(same, 1.0, v_prev - V))
                    ts = t_prev + frac * (t - t_prev)
                    xs = x_prev + ((ts - t_prev) / (t - t_prev)) * (x - x_prev)
                t_stop = np.where(new, ts, t_stop)
                x_stop = np.where(new, xs, x_stop)
                i_stop = np.where(new, k, i_stop)
                crossed |= new
        if crossed.all() or k >= n_max:
            break
        # --- step k → k + 1 ---
        v_prev, x_prev = V.copy(), x.copy()
        y = rk.finish(y, tb_next)
        tb = tb_next
        k += 1
        if not k % _FLUSH_EVERY:
            y[(-_TINY < y) & (y < _TINY)] = 0.0

    neg_ax_hist = np.concatenate(blocks)[:k + 1]
    times = np.arange(k + 1) * dt
    out = []
    for j, p in enumerate(vehicles):
        i1 = k + 1 if i_stop[j] < 0 else int(i_stop[j]) + 1
        t_end = times[i1 - 1]
        hold = times[:i1] >= td + 0.5 * (t_end - td)
        decel = float(np.median(neg_ax_hist[:i1, j][hold])) if np.any(hold) else math.nan
        fx = p.total_mass * decel
        stopped = i_stop[j] >= 0
        out.append({
            "peak_pitch": float(peak_pitch[j]),
            "quasi_static_pitch": bm.quasi_static_pitch(p, fx, tire_correction=True),
            "quasi_static_pitch_rigid": bm.quasi_static_pitch(p, fx, tire_correction=False),
            "steady_brake_force": fx,
            "peak_travel": max(float(travel[0, j]), float(travel[1, j])),
            "travel_front": float(travel[0, j]), "travel_rear": float(travel[1, j]),
            "max_decel": float(max_decel[j]),
            "stop_time": float(t_stop[j] - td) if stopped else math.nan,
            "stop_distance": float(x_stop[j] - x_demand[j]) if stopped else math.nan,
        })
    return out


def braking_rows(vehicles: Sequence[VehicleParams], actuation: BrakeActuation = BrakeActuation(),
                 options: BrakingOptions = BrakingOptions(), initial_speed_mps: float = 100.0 / 3.6,
                 dt_s: float = 1e-3) -> list[dict]:
    """:func:`braking_study.braking_row`'s rows (its ROW_KEYS) for a batch, in one vectorized run."""
    rows = []
    for p, m in zip(vehicles, simulate_stops(vehicles, actuation, options, initial_speed_mps, dt_s)):
        row = {"config": p.config, "tuning": p.tuning,
               "psr": float(measures.psr(p.ksf, p.ksr)),
               "pm": float(measures.pitch_margin(p.ksf, p.ksr, p.D))}
        row.update({k: m[k] for k in ROW_KEYS[4:]})
        rows.append(row)
    return rows
