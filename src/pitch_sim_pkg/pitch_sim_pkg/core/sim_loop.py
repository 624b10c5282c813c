"""The vehicle's simulation loop, free of ROS: input gates, flow control, stale inputs, the end.

:class:`SimLoop` steps one :class:`~pitch_sim_pkg.core.stepper.Stepper` exactly as the library
does (``simulate_stop``): for each step k -> k+1 the inputs are sampled, the brake torques
``torques_nm(k·dt)`` of the brake program computed, one ``step`` taken, and sample k+1 handed
to the :class:`Sink` (filled at once, its pitch published at the step's deadline, the rest
after). Sample 0, the initial state, comes first.

Inputs are pushed in by an adapter from another thread (:meth:`SimLoop.push_brake`,
:meth:`~SimLoop.push_road`, :meth:`~SimLoop.push_progress`); each push swaps one whole object,
atomic under the GIL, and the loop reads each input once per step.

- realtime (``LoopConfig.realtime``): the loop never waits for an input. A brake program past
  its lease (``valid_until``) is held at its value at ``valid_until``; a road that no longer
  covers the axles is held at its ends (:class:`HeldRoad`); each such step is counted, flagged
  in ``stale_mask`` and warned once a second. While the first segments still arrive, the loop
  stays on its initial (flat) road.
- lockstep: before each step the loop waits until its inputs are there (brake program valid at
  that time, road covering both axles with :data:`ROAD_COVERAGE_MARGIN_M`) and until it is at
  most ``max_lead_steps`` ahead of its slowest declared consumer. Deterministic, lossless.

Pacing is injected (:class:`Pacing`: a realtime pacer or none), so the loop runs on a fake clock
in tests. Consumer acknowledgements are validated: one that is negative, ahead of the steps
taken, or from an undeclared consumer is rejected and counted (``rejected_progress``).
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable, Protocol

from pitch_sim_pkg.core.brake_actuation import (BrakeActuation, demand_time_or_nan, pressure_kpa,
                                                 torques_nm)
from pitch_sim_pkg.core.params import ParameterError, VehicleParams
from pitch_sim_pkg.core.stepper import Stepper

#: Road coverage the vehicle wants ahead of its front axle (m): one step's road look-ups (the RK4
#: stages) reach V·dt ahead. A lockstep vehicle waits for it; a realtime one holds the road's end.
ROAD_COVERAGE_MARGIN_M = 0.5

ENDS = ("none", "stop", "duration")

#: Bits of ``SimLoop.stale_mask`` (the values of VehicleState.STALE_ROAD / STALE_BRAKE).
STALE_ROAD = 1
STALE_BRAKE = 2


def road_covers(start_m: float, end_m: float, front_axle_m: float, wheelbase_m: float,
                margin_m: float = ROAD_COVERAGE_MARGIN_M) -> bool:
    """Does a road covering [start_m, end_m] (road distance, m) hold both axles for one step?

    The front axle at ``front_axle_m`` needs ``margin_m`` ahead of it, the rear axle (a
    wheelbase behind) must still be on the road."""
    return front_axle_m + margin_m <= end_m and front_axle_m - wheelbase_m >= start_m


class HeldRoad:
    """A road held at its ends: outside the covered range the last elevation, zero slope.

    Used only while the road input is stale (realtime): "hold the last value", never a zero."""

    __slots__ = ("inner", "x0", "x1", "z0", "z1")

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.x0, self.x1 = inner.start_distance, inner.end_distance
        self.z0 = inner.height_slope(self.x0)[0]
        self.z1 = inner.height_slope(self.x1)[0]

    def height_slope(self, x: float) -> tuple[float, float]:
        """(elevation m, slope) at road distance ``x`` (m), the ends held outside the road."""
        if x > self.x1:
            return self.z1, 0.0
        if x < self.x0:
            return self.z0, 0.0
        return self.inner.height_slope(x)


@dataclass(frozen=True)
class LoopConfig:
    """How a :class:`SimLoop` runs.

    realtime: never wait for an input (hold stale ones) vs lockstep (wait for every input).
    brake_input: a brake program is an input (pushed); False: never brake (or no brakes).
    road_input: the road is an input (pushed); False: the stepper's initial road throughout.
    consumers: names whose progress gates a lockstep run; max_lead_steps: the most steps the
    loop may be ahead of the slowest of them. end: one of :data:`ENDS`; duration_steps: the
    steps of ``end = duration``. check_inputs_at_step: realtime, the step at which a missing
    input is reported once (:meth:`Sink.inputs_missing`). brake_source, road_source: where
    those inputs come from, as the waiting message names them ('/brake/command').
    start_timeout_s: > 0, both modes: before sample 0 wait (at most this long, wall time) until
    every declared consumer has reported (its "ready", step 0: contract/flow.py) and the loop's
    ``ready()`` holds, so the start is seen (and recorded) as it happened; 0: start at once.
    """

    realtime: bool
    dt_s: float = 1e-3
    brake_input: bool = False
    road_input: bool = False
    consumers: tuple[str, ...] = ()
    max_lead_steps: int = 2000
    end: str = "none"
    duration_steps: int = 60_000
    check_inputs_at_step: int = 1000
    brake_source: str = ""  # where the brake program comes from, for the log (e.g. a topic)
    road_source: str = ""
    start_timeout_s: float = 0.0

    def __post_init__(self) -> None:
        if self.end not in ENDS:
            raise ParameterError(f"end = {self.end!r} is not allowed: one of {', '.join(ENDS)}")
        if self.max_lead_steps < 1:
            raise ParameterError(f"max_lead_steps = {self.max_lead_steps} is out of range: must be >= 1")


class StartTimeout(RuntimeError):
    """The declared consumers (or the loop's ready()) were not there within start_timeout_s;
    the message is one line naming them."""


class Sink(Protocol):
    """Where a :class:`SimLoop`'s samples and messages go (the adapter: messages, a log)."""

    publish_failures: int

    def bind(self, stepper: Stepper, loop: "SimLoop") -> None:
        """From now on the samples come from ``stepper``, the health fields from ``loop``
        (``stale_mask``, ``stale_road_steps``, ...); called once, before sample 0."""

    def sample(self, step: int) -> None:
        """Sample ``step`` was just computed: fill it (the loop's health fields are current)."""

    def publish_pitch(self) -> None:
        """Publish the filled sample's pitch (at its deadline)."""

    def publish_rest(self, step: int) -> None:
        """Publish the rest of sample ``step`` (batch, state, clock as they fall due)."""

    def finish(self, step: int) -> None:
        """The run ended after sample ``step``: send what is still pending."""

    def warning(self, text: str) -> None: ...

    def inputs_missing(self, road: bool, brake: bool) -> None:
        """Realtime: at ``check_inputs_at_step`` the road and/or the brake input never came."""


class Pacing(Protocol):
    """When samples are due: a realtime pacer (step k at t0 + k·dt) or none (as fast as possible)."""

    t0_wall_ns: int

    def start(self) -> None:
        """Sample 0 is due now."""

    def wait(self, step: int) -> None:
        """Block until sample ``step`` is due."""

    def published(self, step: int) -> None:
        """Sample ``step``'s pitch was just published (timing statistics)."""

    def summary(self) -> dict[str, Any]:
        """Timing statistics of the run (may be empty)."""


class NoPacing:
    """Lockstep: every sample is due at once; no timing statistics."""

    def __init__(self) -> None:
        self.t0_wall_ns = time.time_ns()

    def start(self) -> None:
        self.t0_wall_ns = time.time_ns()

    def wait(self, step: int) -> None:  # noqa: ARG002 - protocol
        return None

    def published(self, step: int) -> None:  # noqa: ARG002 - protocol
        return None

    def summary(self) -> dict[str, Any]:
        return {}


class SimLoop:
    """Steps a model from pushed inputs to a sink; see the module docstring.

    ``make_stepper(road)`` builds the model at t = 0 on ``road`` (None: its default, flat road),
    exactly as the library builds it; a lockstep run builds it again on the road it has at its
    start. ``params`` give the brake torques (``torques_nm``) and the wheelbase. ``alive()`` is
    polled every 64 steps (False: end quietly, e.g. the context went away); ``clock()`` is the
    monotonic clock of the rate-limited warnings and the waits (s); ``ready()`` is the
    adapter's own start condition (start_timeout_s): what is still missing, "" when nothing.
    """

    def __init__(self, make_stepper: Callable[[Any], Stepper], params: VehicleParams,
                 config: LoopConfig, sink: Sink, pacing: Pacing | None = None,
                 alive: Callable[[], bool] = lambda: True,
                 clock: Callable[[], float] = time.monotonic,
                 ready: Callable[[], str] = lambda: "") -> None:
        self.make_stepper = make_stepper
        self.params = params
        self.config = config
        self.sink = sink
        self.pacing: Pacing = NoPacing() if pacing is None else pacing
        self.alive = alive
        self.clock = clock
        self.ready = ready
        self.stepper: Stepper = make_stepper(None)
        self.wheelbase = params.wheelbase
        self.end, self.duration_steps = config.end, config.duration_steps
        # --- inputs, swapped in whole by push_* (another thread) ---
        self._brake: tuple[BrakeActuation, float] | None = None  # (program, valid_until s)
        self._road: tuple[Any, float, float] | None = None  # (road, start m, end m)
        self._acks: dict[str, int] = {}
        self._min_ack = -1 if config.consumers else 1 << 62
        self._wake = threading.Event()
        self._stop = False
        # --- state of the run, read by the sink ---
        self.steps = 0
        self.stale_mask = 0
        self.stale_road_steps = 0
        self.stale_brake_steps = 0
        self.rejected_progress = 0
        self.pressure_kpa = 0.0
        self.demand_time_s = math.nan
        self.ended = ""
        self.wall_s = 0.0  # wall time from sample 0 (after a lockstep start's wait) to the end
        self._t_start = 0.0
        self._last_warn: dict[str, float] = {}

    # --- inputs (any thread) -------------------------------------------------------------------
    def push_brake(self, actuation: BrakeActuation, valid_until_s: float) -> None:
        """A brake program, valid (its lease) until simulation time ``valid_until_s`` (s)."""
        self._brake = (actuation, float(valid_until_s))
        self._wake.set()

    def push_road(self, road: Any) -> None:
        """The road as known now (``start_distance``/``end_distance`` m, ``height_slope``)."""
        self._road = (road, road.start_distance, road.end_distance)
        self._wake.set()

    def push_progress(self, consumer: str, last_step: int) -> tuple[str, str] | None:
        """A consumer's acknowledged step; None if accepted, else (reason, why) of its rejection
        (counted in ``rejected_progress``; reasons as contract/validate.py names them:
        "undeclared consumer", "far ahead", "out of range"). An ack can only fall behind the
        steps taken, never pass them."""
        if consumer not in self.config.consumers:
            rejected = ("undeclared consumer", f"progress from {consumer!r}, not a declared "
                        f"consumer {list(self.config.consumers)}")
        elif not (0 <= last_step <= self.steps):
            rejected = ("far ahead" if last_step > self.steps else "out of range",
                        f"progress from {consumer!r} at step {last_step}: out of range, must be "
                        f"in [0, {self.steps}] (the steps taken)")
        else:
            acks = self._acks
            if last_step > acks.get(consumer, -1):
                acks[consumer] = last_step
            if len(acks) == len(self.config.consumers):
                self._min_ack = min(acks.values())
            self._wake.set()
            return None
        self.rejected_progress += 1
        return rejected

    def set_end(self, end: str, duration_steps: int) -> None:
        """Change the end condition while running (a parameter change)."""
        if end not in ENDS:
            raise ParameterError(f"end = {end!r} is not allowed: one of {', '.join(ENDS)}")
        self.end, self.duration_steps = end, int(duration_steps)

    def stop(self) -> None:
        """End the run after the current step (any thread, a signal handler too)."""
        self._stop = True
        self._wake.set()

    @property
    def distance(self) -> float:
        """The stepper's distance travelled (m)."""
        return self.stepper.distance

    # --- gates ---------------------------------------------------------------------------------
    def _road_ready(self) -> bool:
        r = self._road
        return r is not None and road_covers(r[1], r[2], self.stepper.front_start
                                             + self.stepper.distance, self.wheelbase)

    def _brake_ready(self, k: int) -> bool:
        b = self._brake
        return b is not None and k * self.config.dt_s <= b[1]

    def inputs_ready(self, k: int) -> bool:
        """Lockstep: are the inputs of step k -> k+1 here, and is the lead within bounds?"""
        c = self.config
        return (k + 1 <= self._min_ack + c.max_lead_steps
                and (not c.brake_input or self._brake_ready(k))
                and (not c.road_input or self._road_ready()))

    def missing(self, k: int) -> str:
        """What step k -> k+1 waits for, in words."""
        c = self.config
        what = []
        if k + 1 > self._min_ack + c.max_lead_steps:
            late = [n for n in c.consumers if self._acks.get(n, -1) + c.max_lead_steps < k + 1]
            what.append("consumer progress from " + ", ".join(late))
        if c.brake_input and not self._brake_ready(k):
            what.append("a brake command" + (f" on {c.brake_source}" if c.brake_source else ""))
        if c.road_input and not self._road_ready():
            what.append("road coverage" + (f" on {c.road_source}" if c.road_source else ""))
        return "; ".join(what) or "nothing (racing)"

    def _wait_inputs(self, k: int) -> bool:
        """Lockstep: block until the inputs of step k are ready; False when told to stop."""
        t_wait = self.clock()
        while not self.inputs_ready(k):
            if self._stop or not self.alive():
                return False
            self._wake.wait(0.2)
            self._wake.clear()
            if self.clock() - t_wait >= 1.0:
                t_wait = self.clock()
                self.sink.warning(f"lockstep: waiting at step {k} for " + self.missing(k))
        return True

    def _wait_start(self) -> bool:
        """start_timeout_s > 0 with consumers: block until every consumer reported and
        ``ready()`` says nothing is missing; False when told to stop; StartTimeout after
        start_timeout_s (wall time, ``clock``)."""
        c = self.config
        if c.start_timeout_s <= 0 or not c.consumers:
            return True
        deadline = self.clock() + c.start_timeout_s
        while True:
            missing = [n for n in c.consumers if n not in self._acks]
            waiting = ("consumers " + ", ".join(missing)) if missing else self.ready()
            if not waiting:
                return True
            if self._stop or not self.alive():
                return False
            if self.clock() >= deadline:
                raise StartTimeout(f"not started: {waiting} not matched after "
                                   f"{c.start_timeout_s:g} s (start_timeout_s)")
            self._wake.wait(0.01)
            self._wake.clear()

    def _warn(self, kind: str, text: Callable[[], str]) -> None:
        # `text` is a callable: a stale input repeats every step, the line is built once a second
        now = self.clock()
        if now - self._last_warn.get(kind, -math.inf) >= 1.0:
            self._last_warn[kind] = now
            self.sink.warning(text())

    # --- the run -------------------------------------------------------------------------------
    def _start(self) -> bool:
        """Build the stepper, hand sample 0 to the sink; False if stopped before."""
        c, sink = self.config, self.sink
        if not self._wait_start():
            return False
        if not c.realtime:
            # start exactly as the library does, on the road as it is at t = 0
            if not self._wait_inputs(0):
                return False
            if self._road is not None:
                self.stepper = self.make_stepper(self._road[0])
            if self._brake is not None:
                self.demand_time_s = demand_time_or_nan(self._brake[0])
        sink.bind(self.stepper, self)
        self._t_start = self.clock()  # the wall time of a run starts at sample 0
        self.pacing.start()
        sink.sample(0)
        sink.publish_pitch()
        self.pacing.published(0)
        sink.publish_rest(0)
        return True

    def run(self) -> dict[str, Any]:
        """Step until the end condition or :meth:`stop`; returns :meth:`summary`."""
        self._t_start = self.clock()
        if self._start():
            self._steps()
            self.sink.finish(self.steps)
        self.wall_s = self.clock() - self._t_start
        return self.summary()

    def _steps(self) -> None:
        c, sink, pacing = self.config, self.sink, self.pacing
        s = self.stepper
        params, dt, realtime = self.params, c.dt_s, c.realtime
        wheelbase, front_start = self.wheelbase, s.front_start
        check_at = c.check_inputs_at_step if realtime else -1
        current_road: Any = s.road
        road_started = not realtime  # lockstep waited for full coverage already
        tf = tr = 0.0
        k = 0
        while not self._stop:
            t = k * dt
            # ---------- inputs for the step k -> k + 1 ----------
            if k & 63 == 0 and not self.alive():
                break
            if not realtime and not self.inputs_ready(k) and not self._wait_inputs(k):
                break
            brake_in, road_in = self._brake, self._road
            mask = 0
            if brake_in is not None and c.brake_input:
                act, valid_until = brake_in
                if t <= valid_until:
                    tf, tr = torques_nm(t, act, params)
                    self.pressure_kpa = pressure_kpa(t, act)
                else:  # lease expired (realtime only): hold the last value
                    tf, tr = torques_nm(valid_until, act, params)
                    self.pressure_kpa = pressure_kpa(valid_until, act)
                    mask |= STALE_BRAKE
                    self.stale_brake_steps += 1
                    self._warn("brake", lambda: f"brake command stale since t = {valid_until:.3f} s: "
                               f"holding {tf + tr:.0f} N m ({self.stale_brake_steps} steps so far)")
                self.demand_time_s = demand_time_or_nan(act)
            else:
                tf = tr = 0.0
            if road_in is not None:
                road, r0, r1 = road_in
                xf = front_start + s.distance
                if road_covers(r0, r1, xf, wheelbase):
                    if current_road is not road:
                        current_road = s.road = road
                    road_started = True
                elif road_started:  # (before: segments still arriving, stay on the initial road)
                    if current_road.__class__ is not HeldRoad or current_road.inner is not road:
                        current_road = s.road = HeldRoad(road)
                    mask |= STALE_ROAD
                    self.stale_road_steps += 1
                    self._warn("road", lambda: f"road stale: front axle at {xf:.1f} m, road covers "
                               f"[{r0:.1f}, {r1:.1f}] m; holding its end ({self.stale_road_steps} "
                               "steps so far)")
            self.stale_mask = mask
            if k == check_at:
                road_missing, brake_missing = c.road_input and road_in is None, c.brake_input and brake_in is None
                if road_missing or brake_missing:
                    sink.inputs_missing(road_missing, brake_missing)
            # ---------- the step, computed now and handed over at its deadline ----------
            s.step(tf, tr)
            k += 1
            self.steps = k
            sink.sample(k)
            pacing.wait(k)
            sink.publish_pitch()
            pacing.published(k)
            sink.publish_rest(k)
            # ---------- end of the run ----------
            if self.end == "stop" and s.stopped:
                self.ended = f"stopped (V = {s.speed:.3f} m/s < stop speed) at t = {k * dt:.3f} s"
                break
            if self.end != "none" and k >= self.duration_steps:
                self.ended = f"duration reached at t = {k * dt:.3f} s"
                break

    def drain(self, timeout_s: float) -> list[str]:
        """Wait (bounded, wall time) until every declared consumer has acknowledged the last
        step; returns the consumers that did not."""
        k = self.steps
        if not self.config.consumers:
            return []
        deadline = self.clock() + timeout_s
        while self._min_ack < k and self.clock() < deadline and self.alive():
            self._wake.wait(0.05)
            self._wake.clear()
        return [c for c in self.config.consumers if self._acks.get(c, -1) < k]

    def summary(self) -> dict[str, Any]:
        """The run's summary (the vehicle's ``timing:`` line and timing_json)."""
        k, dt, wall = self.steps, self.config.dt_s, self.wall_s
        out = {"mode": "realtime" if self.config.realtime else "lockstep", "steps": k,
               "sim_time_s": k * dt, "wall_time_s": wall,
               "rtf": (k * dt) / wall if wall > 0 else math.nan,
               "stale_road_steps": self.stale_road_steps,
               "stale_brake_steps": self.stale_brake_steps,
               "publish_failures": self.sink.publish_failures,
               "rejected_progress": self.rejected_progress,
               "t0_wall_ns": self.pacing.t0_wall_ns, "ended": self.ended or "interrupted"}
        out.update(self.pacing.summary())
        return out
