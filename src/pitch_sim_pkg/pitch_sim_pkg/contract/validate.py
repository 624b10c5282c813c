"""Duck-typed validation of the graph's messages: anything with the message's fields will do.

Each check only reads fields, so the nodes (rclpy messages), the offline tools (rosbags
messages) and the unit tests (plain objects) share it. A bad message gives one line naming the
value and the allowed range (:class:`InputRejected`), and the reason it is counted under
(``NONFINITE``, ``OUT_OF_RANGE``, ``PRODUCT_OUT_OF_RANGE``, ``OUT_OF_ORDER``, ``FAR_AHEAD``, ...):
a node drops it, keeps its last good input and counts it per reason (:class:`Rejections`).
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from pitch_sim_pkg.contract.clock import NS_PER_S, STEP_NS, STEP_S
from pitch_sim_pkg.core.brake_actuation import BrakeActuation
from pitch_sim_pkg.core.params import ParameterError, check_field


#: Plausible physical ranges of the graph's inputs: a message beyond one is corrupt, not a
#: vehicle, and is dropped (the node keeps its last good input). Far beyond the paper's truck
#: (172 kPa, 98.2 N m/kPa, ISO 8608 class H roads peak at |z| 1.7 m and slope 2.3 at 0.05 m).
MAX_BRAKE_PRESSURE_KPA = 20_000.0  # 200 bar, hydraulic brakes included
MAX_BRAKE_TORQUE_NM = 1e6  # total over both axles
MAX_BRAKE_TIME_S = 60.0  # reaction lag, pressure rise time
MAX_ROAD_ELEVATION_M = 10.0  # |z| of a road profile (relative to its datum)
MAX_ROAD_SLOPE = 5.0  # |dz/dx| between neighbouring samples
MAX_PITCH_RAD = 1.0  # |pitch| of a vehicle sample (the paper's truck: 0.02 rad)
MAX_SPEED_MPS = 100.0  # |speed| of a vehicle sample (the parameters allow 300 km/h)
#: A road segment may start at most this far beyond the road kept (the look_ahead_m bound).
MAX_ROAD_AHEAD_M = 1e5
MAX_TIRE_LOAD_N = 1e7  # a static tire load of a vehicle sample (the paper's truck: about 1e5 N)
MAX_DISTANCE_M = 1e7  # |distance| of a vehicle sample (roads are at most 1000 km: length_m)

# --- the /vehicle/state stream, as the brake and road nodes check its order (state_stream) ---
#: A state at most this many steps after the last one is in order (the period at the default
#: 50 Hz); after a gap, or in a slower stream, states are taken once STATE_CONFIRM_SAMPLES follow
#: each other, and the window becomes their spacing.
STATE_WINDOW_STEPS = 20
#: A restart or a jump of the stream counts once this many states follow it in order (0.1 s at
#: 50 Hz); one stray state never moves the stream.
STATE_CONFIRM_SAMPLES = 5
#: A step back below this (10 s), or more than this behind the stream, may be a restarted
#: vehicle (held until confirmed): it publishes from step 0, and a node that discovers it late
#: sees it from a later step. A step back by less, to a later one, is out of order.
STATE_RESTART_BELOW_STEPS = 10_000
#: A step more than this after the last one (1 h) is corrupt: rejected at once, not held.
STATE_MAX_GAP_STEPS = 3_600_000
#: Two states' distances may differ by MAX_SPEED_MPS x their time apart plus this margin.
STATE_DISTANCE_MARGIN_M = 1.0

# --- why an input message was rejected: the reasons a node counts (Rejections) and reports ---
NONFINITE = "nonfinite"  # NaN or +-inf where a number is needed
OUT_OF_RANGE = "out of range"  # finite, but beyond the field's range
PRODUCT_OUT_OF_RANGE = "product out of range"  # each factor possible, their product not
OUT_OF_ORDER = "out of order"  # a segment or step that does not fit where the stream is
FAR_AHEAD = "far ahead"  # a segment or step implausibly far beyond the stream
MALFORMED = "malformed"  # too few samples, a spacing other than the road's
DUPLICATE = "duplicate"  # a step already taken, or behind the stream
NOT_CONTINUED = "not continued"  # held samples of a restart or gap the stream did not follow
INVALID = "invalid"  # rejected by a check that gives no reason of its own


class InputRejected(ParameterError):
    """A rejected input message: one line naming the value and the allowed range (the text),
    and the reason it is counted under (one of the constants above)."""

    def __init__(self, reason: str, text: str) -> None:
        super().__init__(text)
        self.reason = reason


def rejection_reason(exc: BaseException) -> str:
    """The reason of a rejection (InputRejected), else INVALID (e.g. a check of the core's)."""
    return getattr(exc, "reason", INVALID)


def _value_reason(value: float) -> str:
    return OUT_OF_RANGE if math.isfinite(value) else NONFINITE


def first_nonfinite(msg: Any, fields: Sequence[str]) -> tuple[str, float] | None:
    """(field, value) of the first non-finite float among ``fields`` of ``msg``, else None."""
    for f in fields:
        v = getattr(msg, f)
        if not math.isfinite(v):
            return f, v
    return None


def check_brake_command(msg: Any) -> None:
    """Reject a BrakeCommand whose values are impossible (InputRejected naming the first bad
    value and the allowed range): pressure finite and >= 0, torques finite and >= 0 or NaN ("not
    reported"), valid_until not NaN (+inf: valid for ever), the program fields within the core's
    ranges (check_brake_program), then the plausible ranges (check_brake_plausible)."""
    p = msg.pressure
    if not (math.isfinite(p) and p >= 0.0):
        raise InputRejected(_value_reason(p), f"pressure = {p:g} kPa is out of range: must be "
                            "finite and >= 0")
    for name in ("torque_front", "torque_rear"):
        v = getattr(msg, name)
        if not math.isnan(v) and not (math.isfinite(v) and v >= 0.0):
            raise InputRejected(_value_reason(v), f"{name} = {v:g} N m is out of range: must be "
                                "finite and >= 0 (NaN: not reported)")
    if math.isnan(msg.valid_until):
        raise InputRejected(NONFINITE, "valid_until = nan s is not a number (+inf: valid for ever)")
    check_brake_program(msg)
    check_brake_plausible(msg)


#: BrakeCommand program field -> the BrakeActuation field (and range) it carries
_PROGRAM_FIELDS = (("demand_time", "demand_time_s"), ("reaction_lag", "reaction_lag_s"),
                   ("rise_time", "rise_time_s"), ("target_pressure", "target_pressure_kpa"),
                   ("torque_gain", "torque_gain_nm_per_kpa"), ("front_share", "front_share"))
_PROGRAM_RANGES = {f.name: f.metadata["range"] for f in dataclasses.fields(BrakeActuation)}


def check_brake_program(msg: Any) -> None:
    """Reject a BrakeCommand whose program fields the core's BrakeActuation would refuse, with
    the core's sentence (its field names and ranges) and a reason; NaN is "absent" where the
    core allows None (demand_time: no demand yet, front_share: the static split)."""
    for field, name in _PROGRAM_FIELDS:
        v, r = getattr(msg, field), _PROGRAM_RANGES[name]
        if r.absent and math.isnan(v):
            continue
        try:
            check_field(name, v, r)
        except ParameterError as exc:
            raise InputRejected(_value_reason(v), str(exc)) from None


def _at_most(name: str, value: float, hi: float, unit: str) -> None:
    if value > hi:
        raise InputRejected(OUT_OF_RANGE, f"{name} = {value:g} {unit} is out of range: must be "
                            f"<= {hi:g} {unit}")


def check_brake_plausible(msg: Any) -> None:
    """Reject a BrakeCommand beyond the plausible ranges (InputRejected, one line): pressures
    <= MAX_BRAKE_PRESSURE_KPA, torques and the held torque target_pressure x torque_gain <=
    MAX_BRAKE_TORQUE_NM, lag and rise time <= MAX_BRAKE_TIME_S. Each factor may pass alone while
    their product overflows, so the product is checked too. Non-finite or negative program
    fields are left to the core's one-line check (BrakeActuation)."""
    _at_most("pressure", msg.pressure, MAX_BRAKE_PRESSURE_KPA, "kPa")
    for name in ("torque_front", "torque_rear"):
        v = getattr(msg, name)
        if not math.isnan(v):
            _at_most(name, v, MAX_BRAKE_TORQUE_NM, "N m")
    p, g = msg.target_pressure, msg.torque_gain
    if math.isfinite(p):
        _at_most("target_pressure_kpa", p, MAX_BRAKE_PRESSURE_KPA, "kPa")
    if math.isfinite(p) and math.isfinite(g) and p >= 0.0 and g >= 0.0 and p * g > MAX_BRAKE_TORQUE_NM:
        raise InputRejected(PRODUCT_OUT_OF_RANGE, f"held brake torque = torque_gain x "
                            f"target_pressure = {g:g} N m/kPa x {p:g} kPa = {p * g:g} N m is out "
                            f"of range: must be <= {MAX_BRAKE_TORQUE_NM:g} N m")
    for name, field in (("reaction_lag_s", "reaction_lag"), ("rise_time_s", "rise_time")):
        v = getattr(msg, field)
        if math.isfinite(v):
            _at_most(name, v, MAX_BRAKE_TIME_S, "s")


def check_road_segment(msg: Any, spacing: float | None = None) -> None:
    """Raise InputRejected (one line, a ValueError) if a RoadProfile segment cannot be part of a
    road: fewer than 2 samples, non-finite values, spacing <= 0 or different from ``spacing``,
    an implausible elevation or slope (road_implausible)."""
    i, n, dx = msg.segment_index, len(msg.elevation), msg.spacing
    if n < 2:
        raise InputRejected(MALFORMED, f"road segment {i}: {n} samples, need >= 2")
    if not (math.isfinite(dx) and dx > 0):
        raise InputRejected(_value_reason(dx), f"road segment {i}: spacing = {dx!r} m must be > 0")
    if spacing is not None and abs(dx - spacing) > 1e-12 * spacing:
        raise InputRejected(MALFORMED, f"road segment {i}: spacing {dx:g} m differs from the "
                            f"road's {spacing:g} m")
    if not math.isfinite(msg.start_distance):
        raise InputRejected(NONFINITE, f"road segment {i}: start_distance = {msg.start_distance!r} m")
    elev = np.asarray(msg.elevation, dtype=float)
    bad = np.flatnonzero(~np.isfinite(elev))
    if bad.size:
        j = int(bad[0])
        raise InputRejected(NONFINITE, f"road segment {i}: elevation[{j}] = {elev[j]:g} m is not "
                            f"finite ({bad.size} such sample{'s' if bad.size > 1 else ''})")
    why = road_implausible(elev, dx)
    if why is not None:
        raise InputRejected(OUT_OF_RANGE, f"road segment {i}: {why}")


def road_implausible(elevation: np.ndarray, spacing_m: float) -> str | None:
    """Why finite road samples ``elevation`` (m, ``spacing_m`` apart) are no road, else None:
    |z| <= MAX_ROAD_ELEVATION_M and |dz/dx| <= MAX_ROAD_SLOPE (one phrase naming the value)."""
    big = np.flatnonzero(np.abs(elevation) > MAX_ROAD_ELEVATION_M)
    if big.size:
        i = int(big[0])
        return (f"elevation[{i}] = {elevation[i]:g} m is out of range: |z| must be <= "
                f"{MAX_ROAD_ELEVATION_M:g} m")
    if elevation.size > 1:
        slope = np.abs(np.diff(elevation)) / spacing_m
        i = int(np.argmax(slope))
        if slope[i] > MAX_ROAD_SLOPE:
            return (f"slope between elevation[{i}] and [{i + 1}] = {slope[i]:g} is out of range: "
                    f"|dz/dx| must be <= {MAX_ROAD_SLOPE:g}")
    return None


def segment_end(msg: Any) -> float:
    """Distance (m) of a RoadProfile segment's last sample."""
    return msg.start_distance + (len(msg.elevation) - 1) * msg.spacing


def check_road_join(msg: Any, segments: Mapping[int, Any]) -> None:
    """Raise InputRejected (one line, a ValueError; OUT_OF_ORDER, or FAR_AHEAD from
    check_road_window) if segment ``msg`` does not join its neighbours by index in
    ``segments`` (index -> RoadProfile): it must start where segment i-1 ends and end where
    segment i+1 starts (consecutive segments share one sample). A new segment at a distance its
    index does not give, or more than MAX_ROAD_AHEAD_M beyond the road kept, is stray and
    rejected too (check_road_window)."""
    i, dx = msg.segment_index, msg.spacing
    prev = segments.get(i - 1)
    if prev is not None:
        end = segment_end(prev)
        if abs(msg.start_distance - end) > 1e-6 * dx:
            raise InputRejected(OUT_OF_ORDER, f"road segment {i}: start_distance = "
                                f"{msg.start_distance:.6g} m does not join segment {i - 1}, which "
                                f"ends at {end:.6g} m")
    nxt = segments.get(i + 1)
    if nxt is not None:
        end = segment_end(msg)
        if abs(nxt.start_distance - end) > 1e-6 * dx:
            raise InputRejected(OUT_OF_ORDER, f"road segment {i}: its end at {end:.6g} m does not "
                                f"join segment {i + 1}, which starts at "
                                f"{nxt.start_distance:.6g} m")
    if segments and i not in segments:
        check_road_window(msg, segments)


def check_road_window(msg: Any, segments: Mapping[int, Any]) -> None:
    """Raise InputRejected (one line) if a new segment index ``msg`` cannot belong to the road of
    ``segments`` (non-empty): a start distance other than its index gives (segments have one
    length, the last may be shorter), or a start more than MAX_ROAD_AHEAD_M beyond the road
    kept. An index before the first kept is fine where its index puts it: a restarted vehicle
    gets the latched segments ahead first, then the road again from under its axles."""
    i, lo, hi = msg.segment_index, min(segments), max(segments)
    first = segments[lo]
    length = max(segment_end(s) - s.start_distance for s in segments.values())
    expected = first.start_distance + (i - lo) * length
    if abs(msg.start_distance - expected) > 1e-6 * msg.spacing + 1e-9 * abs(expected):
        raise InputRejected(OUT_OF_ORDER, f"road segment {i}: start_distance = "
                            f"{msg.start_distance:.6g} m, but segment {lo} at "
                            f"{first.start_distance:.6g} m and {length:.6g} m per segment put it "
                            f"at {round(expected, 6):.6g} m")
    ahead = msg.start_distance - segment_end(segments[hi])
    if ahead > MAX_ROAD_AHEAD_M:
        raise InputRejected(FAR_AHEAD, f"road segment {i} starts {ahead:.6g} m beyond the road "
                            f"kept: at most {MAX_ROAD_AHEAD_M:g} m ahead")


def check_state_distance(msg: Any) -> None:
    """The road node's input: a VehicleState's distance finite and |x| <= MAX_DISTANCE_M
    (InputRejected, one line)."""
    x = msg.distance
    if not math.isfinite(x):
        raise InputRejected(NONFINITE, f"distance = {x:g} m is not finite")
    if abs(x) > MAX_DISTANCE_M:
        raise InputRejected(OUT_OF_RANGE, f"distance = {x:g} m is out of range: |x| must be <= "
                            f"{MAX_DISTANCE_M:g} m")


def check_state_static_loads(msg: Any) -> None:
    """The brake node's input: a VehicleState's static tire loads finite and in
    (0, MAX_TIRE_LOAD_N] N (InputRejected, one line); a zero or negative one would give a torque
    split outside [0, 1] and a command the vehicle rejects."""
    for name in ("tire_load_static_front", "tire_load_static_rear"):
        v = getattr(msg, name)
        if not math.isfinite(v):
            raise InputRejected(NONFINITE, f"{name} = {v:g} N is not finite")
        if not 0.0 < v <= MAX_TIRE_LOAD_N:
            raise InputRejected(OUT_OF_RANGE, f"{name} = {v:g} N is out of range: must be in "
                                f"(0, {MAX_TIRE_LOAD_N:g}] N")


#: The VehicleState fields the ride and braking measures read (metrics_node).
RIDE_SAMPLE_FIELDS = ("bounce_accel", "pitch_accel", "tire_load_front", "tire_load_rear",
                      "deflection_front", "deflection_rear", "pitch", "speed", "distance", "accel_x")


def ride_sample_problem(s: Any) -> str | None:
    """The metrics node's input: why a VehicleState sample cannot enter the measures (one phrase
    naming the value and the allowed range), else None: finite measures, positive geometry and
    static loads, |pitch| and |speed| within MAX_PITCH_RAD and MAX_SPEED_MPS."""
    bad = first_nonfinite(s, RIDE_SAMPLE_FIELDS)
    if bad is not None:
        return f"{bad[0]} = {bad[1]:g} (must be finite)"
    for f in ("cg_to_front", "cg_to_rear", "tire_load_static_front", "tire_load_static_rear"):
        v = getattr(s, f)
        if not (math.isfinite(v) and v > 0):
            return f"{f} = {v:g} (must be finite and > 0)"
    if abs(s.pitch) > MAX_PITCH_RAD:
        return f"pitch = {s.pitch:g} rad is out of range: |pitch| must be <= {MAX_PITCH_RAD:g} rad"
    if abs(s.speed) > MAX_SPEED_MPS:
        return f"speed = {s.speed:g} m/s is out of range: |speed| must be <= {MAX_SPEED_MPS:g} m/s"
    return None


def check_state_stamp(msg: Any) -> None:
    """A VehicleState's header stamp is its step's simulation time (step x 1 ms, exactly), so
    the step the stream is checked by and the time a node uses agree (InputRejected, one line)."""
    st, step = msg.header.stamp, msg.step
    ns = st.sec * NS_PER_S + st.nanosec
    if ns != step * STEP_NS:
        raise InputRejected(MALFORMED, f"stamp = {ns / NS_PER_S:.9g} s is not the time of step "
                            f"{step} ({step * STEP_S:.9g} s)")


def check_state_motion(prev: Any, msg: Any) -> None:
    """The road node's input: a VehicleState's distance reachable from the one before it in the
    stream, |dx| <= MAX_SPEED_MPS x (steps apart x 1 ms) + STATE_DISTANCE_MARGIN_M
    (InputRejected, one line: FAR_AHEAD forward, OUT_OF_ORDER back)."""
    dt_s = (msg.step - prev.step) * STEP_S
    dx = msg.distance - prev.distance
    most = MAX_SPEED_MPS * dt_s + STATE_DISTANCE_MARGIN_M
    if abs(dx) > most:
        raise InputRejected(FAR_AHEAD if dx > 0 else OUT_OF_ORDER,
                            f"distance = {msg.distance:.6g} m is {dx:+.6g} m from the state "
                            f"{msg.step - prev.step} steps before ({prev.distance:.6g} m): at most "
                            f"{most:.6g} m ({MAX_SPEED_MPS:g} m/s for {dt_s:g} s + "
                            f"{STATE_DISTANCE_MARGIN_M:g} m)")


def counts_text(counts: Mapping[str, int]) -> str:
    """Rejections per reason as 'nonfinite 2, out of range 1', or 'none'."""
    return ", ".join(f"{reason} {n}" for reason, n in counts.items()) or "none"


def inputs_text(by_input: Mapping[str, Mapping[str, int]]) -> str:
    """Rejections per input and reason as 'road: out of order 1; brake: none'."""
    return "; ".join(f"{name}: {counts_text(c)}" for name, c in by_input.items())


class LogGate:
    """At most one True per key every ``period_s``: the rate limit of a log line on a per-message
    path, checked before the line is built.

    Not rclpy's ``throttle_duration_sec``: that costs ~375 us a call here, suppressed or not (it
    identifies its caller from the stack), a third of a core at 1 kHz; a node that logged that way
    per sample fell behind a 1 kHz vehicle on a slow host and never caught up (docs/RELIABILITY.md).
    """

    def __init__(self, period_s: float = 1.0, clock: Callable[[], float] = time.monotonic) -> None:
        self.period_s = period_s
        self.clock = clock
        self._logged: dict[str, float] = {}

    def due(self, key: str = "") -> bool:
        """True when a line for ``key`` may be logged now (then not again for ``period_s``)."""
        now = self.clock()
        if now - self._logged.get(key, -math.inf) >= self.period_s:
            self._logged[key] = now
            return True
        return False


class Rejections:
    """Rejected inputs of a node: a count per reason, and at most one log line per reason every
    ``period_s`` (a flood of bad messages must not flood the log)."""

    def __init__(self, period_s: float = 1.0, clock: Callable[[], float] = time.monotonic) -> None:
        self.counts: dict[str, int] = {}
        self._gate = LogGate(period_s, clock)

    @property
    def total(self) -> int:
        """Rejections so far, all reasons."""
        return sum(self.counts.values())

    def add(self, reason: str) -> bool:
        """Count one rejection for ``reason``; True when it should be logged now."""
        self.counts[reason] = self.counts.get(reason, 0) + 1
        return self._gate.due(reason)


class StepStream:
    """The order check of a step-indexed stream (VehicleState samples of every step, or every few
    steps): what to take, what to reject, when a new run starts.

    A step at most ``window_steps`` after the last one taken is in order and taken at once (1:
    every step is sampled). A step taken already or behind the stream is rejected: DUPLICATE where
    every step is sampled (window 1: it was taken), else OUT_OF_ORDER (DUPLICATE for the last step
    again). A stray sample must not move the stream, so a discontinuity is only a candidate: a
    step back below ``restart_below_steps`` (a restart) or, with ``restart_behind_steps``, more
    than that behind the stream (a restart first seen late: its start went by unseen), or a jump
    beyond the window (lost samples). Its samples are held until ``confirm_samples`` of them follow each other (a
    restart's within ``confirm_samples`` windows of each other), then taken, after a restart if
    it went back; the window becomes at least their spacing, so a stream slower than
    ``window_steps`` is followed too. They are dropped (NOT_CONTINUED) when the old stream goes on
    first or a new restart candidate comes. A jump of more than ``max_gap_steps`` is rejected
    outright (FAR_AHEAD).

    ``fits(prev, item)``, if given, checks a sample against the one before it in the stream
    (never across a restart) and raises InputRejected: the sample is rejected with its reason,
    the stream does not move. ``push(step, item)`` returns (restart, items to take in order,
    rejections as (kind, text)).
    """

    def __init__(self, confirm_samples: int = 100, max_gap_steps: int = 60_000,
                 window_steps: int = 1, restart_below_steps: int = 1,
                 restart_behind_steps: int | None = None,
                 fits: Callable[[Any, Any], None] | None = None) -> None:
        self.confirm_samples = confirm_samples
        self.max_gap_steps = max_gap_steps
        self.min_window_steps = window_steps
        self.window_steps = window_steps
        self.restart_below_steps = restart_below_steps
        self.restart_behind_steps = restart_behind_steps
        self.fits = fits
        self.last_step = -1  # -1: nothing taken yet (the first sample is taken as it comes)
        self.last_item: Any = None
        self.held: list[tuple[int, Any]] = []
        self.held_restart = False

    def push(self, step: int, item: Any) -> tuple[bool, list[Any], list[tuple[str, str]]]:
        """Offer one sample; see the class docstring."""
        out: list[tuple[str, str]] = []
        if self.held:
            done = self._push_held(step, item, out)
            if done is not None:
                return done
        last = self.last_step
        if last < 0 or last < step <= last + self.window_steps:
            why = self._misfit(step, self.last_item, item)
            if why is not None:
                return False, [], out + [why]
            self.last_step, self.last_item = step, item
            return False, [item], out
        if step <= last:
            if self._may_restart(step) and not self.held:
                self.held, self.held_restart = [(step, item)], True
                return False, [], out
            return False, [], out + [self._behind(step)]
        if step - last - 1 > self.max_gap_steps:
            return False, [], out + [(FAR_AHEAD, f"ignoring sample {step}: {step - last} steps "
                                      f"after the last one (step {last}); at most "
                                      f"{self.max_gap_steps}")]
        why = self._misfit(step, self.last_item, item)  # a gap: still reachable from the last
        if why is not None:
            return False, [], out + [why]
        self.held, self.held_restart = [(step, item)], False
        return False, [], out

    def _push_held(self, step: int, item: Any, out: list[tuple[str, str]]) -> Any:
        """The held candidate's part of push: its result, or None to go on (the candidate kept,
        or dropped with a NOT_CONTINUED in ``out``)."""
        held, last = self.held, self.last_step
        first, newest = held[0][0], held[-1][0]
        if step > last and (self.held_restart or step < first):  # the old stream went on
            out.append((NOT_CONTINUED, f"ignoring {len(held)} sample(s) from step {first}: the "
                        f"stream went on at step {step}"))
            held.clear()
            return None
        # A jump goes on with any later step; a restart only within its own spacing, so an old
        # run's stray state (behind the old stream, far beyond the new run) is not taken for it.
        reach = (self.window_steps * self.confirm_samples if self.held_restart
                 else self.max_gap_steps)
        if newest < step <= newest + reach:  # the candidate goes on
            why = self._misfit(step, held[-1][1], item)
            if why is not None:
                return False, [], out + [why]
            held.append((step, item))
            return self._confirm() if len(held) >= self.confirm_samples else (False, [], out)
        if first <= step <= newest:
            return False, [], out + [(DUPLICATE, f"ignoring sample {step}: a duplicate")]
        if step <= last and self._may_restart(step):  # a newer restart candidate
            out.append((NOT_CONTINUED, f"ignoring {len(held)} sample(s) from step {first}: a new "
                        f"run starts at step {step}"))
            held.clear()
        return None

    def _may_restart(self, step: int) -> bool:
        """Whether ``step``, behind the stream, may be the start of a new run."""
        behind = self.restart_behind_steps
        return (step < self.restart_below_steps
                or (behind is not None and self.last_step - step > behind))

    def _confirm(self) -> tuple[bool, list[Any], list[tuple[str, str]]]:
        """Take the held samples: confirmed (a restart, or the stream after a gap)."""
        held, restart = self.held, self.held_restart
        steps = [s for s, _ in held]
        if len(steps) > 1:
            spacing = min(b - a for a, b in zip(steps, steps[1:]))
            self.window_steps = max(self.min_window_steps, spacing)
        self.last_step, self.last_item = held[-1]
        items = [it for _, it in held]
        held.clear()
        return restart, items, []

    def _behind(self, step: int) -> tuple[str, str]:
        """The rejection of a step behind the stream."""
        last = self.last_step
        if self.min_window_steps == 1:
            return DUPLICATE, (f"ignoring sample {step}: a duplicate or out of order (expected "
                               f"step {last + 1})")
        if step == last:
            return DUPLICATE, f"ignoring sample {step}: a duplicate of the last one"
        return OUT_OF_ORDER, (f"ignoring sample {step}: out of order, {last - step} steps behind "
                              f"the stream (at step {last})")

    def _misfit(self, step: int, prev: Any, item: Any) -> tuple[str, str] | None:
        """(reason, text) if ``item`` (at ``step``) does not fit after ``prev`` (the ``fits``
        check), else None."""
        if self.fits is None or prev is None:
            return None
        try:
            self.fits(prev, item)
        except InputRejected as exc:
            return exc.reason, f"ignoring sample {step}: {exc}"
        return None


def state_stream(fits: Callable[[Any, Any], None] | None = None) -> StepStream:
    """The order check of /vehicle/state (a state every ``state_rate_hz`` period: 20 steps by
    default) for its consumers: a StepStream with the STATE_* bounds; ``fits`` as in StepStream
    (the road node: check_state_motion)."""
    return StepStream(STATE_CONFIRM_SAMPLES, STATE_MAX_GAP_STEPS, STATE_WINDOW_STEPS,
                      STATE_RESTART_BELOW_STEPS, STATE_RESTART_BELOW_STEPS, fits)
