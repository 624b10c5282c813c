"""Online (O(1) per sample) statistics of the paper's ride and braking measures.

The metrics node sees one sample per 1 ms step and must keep up at many times real time, so
every measure is kept as running sums (since start) and as sums over a sliding window held in
ring buffers, plus running and sliding-window peaks (monotonic deques, amortized O(1)).

Measures (MODEL.md, "Measures the paper reports"):

- rms pitch acceleration, rms φ̈ (rad/s²);
- rms vertical acceleration at 5 points evenly spaced from the front suspension mount (xp = Lf
  ahead of the c.g.) to the rear one (xp = −Lr): a_n = z̈s − xp_n·φ̈. Since
  mean(a_n²) = mean(z̈s²) − 2·xp_n·mean(z̈s·φ̈) + xp_n²·mean(φ̈²), three running sums give all
  five points exactly; the summary is √(Σ rms_n²/5);
- DLC (dynamic load coefficient) per axle: rms of (Fz − Fz,static)/Fz,static (-);
- rms suspension travel per axle: rms of the deflection (deviation from static) (m);
- peak nose-down pitch: the largest φ (rad, nose-down positive);
- peak travel per axle: the largest |δ − δ(first sample)| (m), "largest change of deflection".

Sliding-window sums are recomputed from the ring buffer once per window length, so rounding
cannot accumulate (still O(1) amortized). No numpy in the per-sample path: plain floats are
faster for one sample at a time.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

from .params import ParameterError

#: Number of evenly spaced points of the vertical-acceleration measure (front mount .. rear mount).
N_POINTS = 5

# Channel order of the running sums.
_ZZ, _ZP, _PP, _DLCF, _DLCR, _DF, _DR = range(7)
_N_SUMS = 7


def point_offsets(Lf: float, Lr: float) -> tuple[float, ...]:
    """Distances xp (m) ahead of the c.g. of the 5 points, front mount (Lf) to rear mount (−Lr)."""
    L = Lf + Lr
    return tuple(Lf - i * L / (N_POINTS - 1) for i in range(N_POINTS))


class _MonotonicMax:
    """Sliding-window maximum over the last ``window`` samples (amortized O(1))."""

    __slots__ = ("window", "dq")

    def __init__(self, window: int) -> None:
        self.window = window
        self.dq: deque = deque()

    def push(self, i: int, v: float) -> None:
        dq = self.dq
        while dq and dq[-1][1] <= v:
            dq.pop()
        dq.append((i, v))
        limit = i - self.window
        while dq[0][0] <= limit:
            dq.popleft()

    def value(self) -> float:
        return self.dq[0][1] if self.dq else math.nan


class OnlineRideStats:
    """Ride measures since start and over the last ``window_samples`` samples.

    Parameters
    ----------
    Lf, Lr : c.g. to front / rear axle (m) (the suspension mounts of the 5-point measure).
    static_front, static_rear : static tire loads (N), > 0.
    window_samples : sliding-window length in samples (>= 1).
    dt_s : sample interval (s), for the durations reported.
    """

    def __init__(self, Lf: float, Lr: float, static_front: float, static_rear: float,
                 window_samples: int, dt_s: float = 1e-3) -> None:
        for name, v in (("Lf", Lf), ("Lr", Lr), ("static_front", static_front),
                        ("static_rear", static_rear), ("dt_s", dt_s)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ParameterError(f"{name} = {v!r} is out of range: must be > 0 and finite")
        if isinstance(window_samples, bool) or not isinstance(window_samples, int) or window_samples < 1:
            raise ParameterError(f"window_samples = {window_samples!r} is out of range: must be an integer >= 1")
        self.Lf, self.Lr = float(Lf), float(Lr)
        self.xp = point_offsets(self.Lf, self.Lr)
        self.inv_sf = 1.0 / static_front
        self.inv_sr = 1.0 / static_rear
        self.window = window_samples
        self.dt = float(dt_s)
        self.n = 0
        self.total = [0.0] * _N_SUMS
        self.win = [0.0] * _N_SUMS
        self._ring = [[0.0] * window_samples for _ in range(_N_SUMS)]
        self._pos = 0
        self.d0f = 0.0
        self.d0r = 0.0
        self.peak_pitch = -math.inf
        self.peak_tf = 0.0
        self.peak_tr = 0.0
        self._wmax_pitch = _MonotonicMax(window_samples)
        self._wmax_tf = _MonotonicMax(window_samples)
        self._wmax_tr = _MonotonicMax(window_samples)

    def update(self, bounce_accel: float, pitch_accel: float, tire_load_front: float,
               tire_load_rear: float, deflection_front: float, deflection_rear: float,
               pitch: float) -> None:
        """Add one sample (SI units as in VehicleState; tire loads total, deflections from static)."""
        n = self.n
        if n == 0:
            self.d0f = deflection_front
            self.d0r = deflection_rear
        za, pa = bounce_accel, pitch_accel
        gf = (tire_load_front * self.inv_sf) - 1.0
        gr = (tire_load_rear * self.inv_sr) - 1.0
        vals = (za * za, za * pa, pa * pa, gf * gf, gr * gr,
                deflection_front * deflection_front, deflection_rear * deflection_rear)
        total, win, ring, pos = self.total, self.win, self._ring, self._pos
        for c in range(_N_SUMS):
            v = vals[c]
            r = ring[c]
            total[c] += v
            win[c] += v - r[pos]
            r[pos] = v
        pos += 1
        if pos == self.window:
            pos = 0
            for c in range(_N_SUMS):  # exact re-sum once per window: no drift (O(1) amortized)
                win[c] = math.fsum(ring[c])
        self._pos = pos
        tf = abs(deflection_front - self.d0f)
        tr = abs(deflection_rear - self.d0r)
        if pitch > self.peak_pitch:
            self.peak_pitch = pitch
        if tf > self.peak_tf:
            self.peak_tf = tf
        if tr > self.peak_tr:
            self.peak_tr = tr
        self._wmax_pitch.push(n, pitch)
        self._wmax_tf.push(n, tf)
        self._wmax_tr.push(n, tr)
        self.n = n + 1

    @property
    def window_count(self) -> int:
        """Samples currently in the sliding window."""
        return min(self.n, self.window)

    def _summary(self, sums: list, count: int, peaks: tuple[float, float, float]) -> dict[str, Any]:
        if count == 0:
            nan = math.nan
            return {"duration": 0.0, "sample_count": 0, "rms_pitch_accel": nan,
                    "rms_vertical_accel": nan, "rms_vertical_accel_points": [nan] * N_POINTS,
                    "dlc_front": nan, "dlc_rear": nan, "rms_travel_front": nan,
                    "rms_travel_rear": nan, "peak_pitch": nan, "peak_travel_front": nan,
                    "peak_travel_rear": nan}
        m = [s / count for s in sums]
        for c in (_ZZ, _PP, _DLCF, _DLCR, _DF, _DR):  # sums of squares: never below 0 by rounding
            if m[c] < 0.0:
                m[c] = 0.0
        points = [math.sqrt(max(m[_ZZ] - 2.0 * x * m[_ZP] + x * x * m[_PP], 0.0)) for x in self.xp]
        return {
            "duration": count * self.dt,
            "sample_count": count,
            "rms_pitch_accel": math.sqrt(m[_PP]),
            "rms_vertical_accel": math.sqrt(sum(p * p for p in points) / N_POINTS),
            "rms_vertical_accel_points": points,
            "dlc_front": math.sqrt(m[_DLCF]),
            "dlc_rear": math.sqrt(m[_DLCR]),
            "rms_travel_front": math.sqrt(m[_DF]),
            "rms_travel_rear": math.sqrt(m[_DR]),
            "peak_pitch": peaks[0],
            "peak_travel_front": peaks[1],
            "peak_travel_rear": peaks[2],
        }

    def cumulative(self) -> dict[str, Any]:
        """Measures since the first sample (keys as the RideStatistics message)."""
        peaks = (self.peak_pitch, self.peak_tf, self.peak_tr) if self.n else (math.nan,) * 3
        return self._summary(self.total, self.n, peaks)

    def windowed(self) -> dict[str, Any]:
        """Measures over the last ``window_samples`` samples (keys as RideStatistics)."""
        peaks = (self._wmax_pitch.value(), self._wmax_tf.value(), self._wmax_tr.value())
        return self._summary(self.win, self.window_count, peaks)


class OnlineBrakingStats:
    """The braking measures of :func:`braking_sim.braking_metrics`, online (O(1) per sample).

    Same definitions, sample for sample: the stop interval runs from the first sample at or
    after the brake demand to the first sample whose speed is <= ``stop_speed_mps`` (inclusive);
    the stop time is the linearly interpolated crossing of the stop speed minus the demand time;
    the stop distance runs from the (interpolated) distance at the demand to the interpolated
    distance at the crossing. Over the stop interval: peak nose-down pitch, largest change of
    each axle's deflection from its value at the demand sample, largest deceleration −ẍ.
    Before a demand (or without one) nothing but ``max_decel_run`` (over every sample) moves.
    """

    def __init__(self, stop_speed_mps: float = 1.0, history_samples: int = 60000) -> None:
        if not (isinstance(stop_speed_mps, (int, float)) and math.isfinite(stop_speed_mps)
                and stop_speed_mps > 0):
            raise ParameterError(f"stop_speed_mps = {stop_speed_mps!r} m/s is out of range: must be > 0")
        self.stop_speed = float(stop_speed_mps)
        self.demand_time = math.nan
        self.max_decel_run = 0.0
        self.stop_time = math.nan
        self.stop_distance = math.nan
        self.peak_pitch = math.nan
        self.travel_front = math.nan
        self.travel_rear = math.nan
        self.max_decel = math.nan
        self._in_stop = False
        self._done = False
        self._x_demand = math.nan
        self._d0f = self._d0r = 0.0
        self._prev: tuple[float, float, float] | None = None  # (t, v, x) of the previous sample
        # Recent samples, so a demand time learnt late (it reached the node after samples past
        # it) is still measured from its own sample: replayed once, O(history) once.
        self._hist: deque = deque(maxlen=history_samples)

    def set_demand(self, demand_time_s: float) -> None:
        """The brake demand time (s); NaN: none. Samples already seen at or after it (within
        the history) are replayed, so the result does not depend on when the demand is learnt."""
        td = float(demand_time_s)
        if self._done or td == self.demand_time:
            return
        self.demand_time = td
        self._in_stop = False
        self._prev = None
        if td != td:
            return
        hist = list(self._hist)
        self._hist.clear()
        for sample in hist:
            if sample[0] < td - 1e-12:
                self._hist.append(sample)
                self._prev = sample[:3]
            else:
                self.update(*sample)

    @property
    def stopped(self) -> bool:
        """True once the stop speed has been crossed after a demand."""
        return self._done and not math.isnan(self.stop_time)

    def update(self, t_s: float, speed: float, distance: float, accel_x: float, pitch: float,
               deflection_front: float, deflection_rear: float) -> None:
        """Add one sample (s, m/s, m, m/s², rad, m, m), in time order."""
        if not self._done:
            self._hist.append((t_s, speed, distance, accel_x, pitch, deflection_front, deflection_rear))
        decel = -accel_x
        if decel > self.max_decel_run:
            self.max_decel_run = decel
        td = self.demand_time
        if not self._done and td == td:
            if not self._in_stop and t_s >= td - 1e-12:  # the demand sample (searchsorted)
                self._in_stop = True
                prev = self._prev
                if prev is not None and prev[0] < td:
                    t0, _, x0 = prev
                    self._x_demand = x0 + (td - t0) / (t_s - t0) * (distance - x0)
                else:
                    self._x_demand = distance
                self._d0f, self._d0r = deflection_front, deflection_rear
                self.peak_pitch, self.travel_front, self.travel_rear = pitch, 0.0, 0.0
                self.max_decel = decel
            elif self._in_stop:
                if pitch > self.peak_pitch:
                    self.peak_pitch = pitch
                tf = abs(deflection_front - self._d0f)
                tr = abs(deflection_rear - self._d0r)
                if tf > self.travel_front:
                    self.travel_front = tf
                if tr > self.travel_rear:
                    self.travel_rear = tr
                if decel > self.max_decel:
                    self.max_decel = decel
            if self._in_stop and speed <= self.stop_speed:
                prev = self._prev
                if prev is None:
                    t_stop, x_stop = t_s, distance
                else:
                    t0, v0, x0 = prev
                    frac = (v0 - self.stop_speed) / (v0 - speed) if v0 != speed else 1.0
                    t_stop = t0 + frac * (t_s - t0)
                    x_stop = x0 + frac * (distance - x0)
                self.stop_time = t_stop - td
                self.stop_distance = x_stop - self._x_demand
                self._done = True
                self._in_stop = False
        self._prev = (t_s, speed, distance)

    def summary(self) -> dict[str, float]:
        """Keys as braking_metrics: peak_pitch, peak_travel, travel_front, travel_rear,
        max_decel, stop_time, stop_distance (NaN where not reached)."""
        tf, tr = self.travel_front, self.travel_rear
        return {"peak_pitch": self.peak_pitch,
                "peak_travel": max(tf, tr) if tf == tf else math.nan,
                "travel_front": tf, "travel_rear": tr, "max_decel": self.max_decel,
                "stop_time": self.stop_time, "stop_distance": self.stop_distance,
                "demand_time": self.demand_time}
