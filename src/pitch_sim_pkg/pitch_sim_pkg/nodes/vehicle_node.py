"""vehicle_node: the truck's pitch dynamics at a fixed 1 ms step, as a ROS 2 node.

A thin adapter over the core: parameters -> ``VehicleParams`` and a core stepper
(``BrakingStepper``, Eq. 20, or ``RideStepper``, Eq. 1); inputs (road segments, brake program)
-> the stepper's road and torques; the stepper's state -> messages. No physics here.

Every step k -> k+1 is computed exactly as the library does (``simulate_stop``): torques
``torques_nm(k·dt)`` of the brake program, one ``step``, then sample k+1 is published. Sample 0
(the initial state) is published first.

Publications (docs/NODES.md): ``/sprung/pitch`` every step, ``/vehicle/state_batch`` (every
step, ``batch_size`` samples per message), ``/vehicle/state`` at ``state_rate_hz`` (sim time),
``/clock`` every ``clock_every_steps`` steps.

Modes:
- ``realtime``: step k is due at t0 + k ms (absolute deadlines, catch-up, no drift). Missing
  inputs: the last value is held, counted, flagged in ``stale_inputs`` and warned once a second.
- ``lockstep``: as fast as possible; before each step it waits for its inputs (road coverage,
  brake program valid at that time) and never runs more than ``max_lead_steps`` ahead of the
  slowest declared consumer (ConsumerProgress on /flow/progress): deterministic, lossless.

The stepping loop runs in the main thread; an executor thread runs the subscriptions, whose
callbacks only swap in new input objects (one attribute assignment, atomic under the GIL).
"""

from __future__ import annotations

import gc
import json
import math
import sys
import threading
import time
from typing import Any

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from pitch_msgs_pkg.msg import (BrakeCommand, ConsumerProgress, RoadProfile, SprungPitch,
                                VehicleState, VehicleStateBatch)
from rosgraph_msgs.msg import Clock

from pitch_sim_pkg.contract.parameters import (vehicle_from_values, vehicle_label_specs,
                                               vehicle_specs_after_labels)
from pitch_sim_pkg.core import brake_actuation as ba
from pitch_sim_pkg.core import params as vp
from pitch_sim_pkg.core.params import ParameterError
from pitch_sim_pkg.core.road import FlatRoad
from pitch_sim_pkg.nodes.runner import make_node
from pitch_sim_pkg.nodes import conversions as cv
from pitch_sim_pkg.nodes.pacing import Pacer, TimingStats, isolate_calling_thread, resolve_cpu
from pitch_sim_pkg.nodes.ros_params import NodeParameters

_ROAD_MARGIN_M = cv.ROAD_COVERAGE_MARGIN_M  # a module global: read on every realtime step


def _consumers(value: str) -> tuple[str, ...]:
    """The `consumers` parameter ('metrics_node, recorder') as names."""
    return tuple(c.strip() for c in value.split(",") if c.strip())


class _HeldRoad:
    """A road held at its ends: outside the covered range the last elevation, zero slope.

    Used only while the road input is stale (realtime): "hold the last value", never a zero."""

    __slots__ = ("inner", "x0", "x1", "z0", "z1")

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.x0, self.x1 = inner.start_distance, inner.end_distance
        self.z0 = inner.height_slope(self.x0)[0]
        self.z1 = inner.height_slope(self.x1)[0]

    def height_slope(self, x: float) -> tuple[float, float]:
        if x > self.x1:
            return self.z1, 0.0
        if x < self.x0:
            return self.z0, 0.0
        return self.inner.height_slope(x)


class VehicleNode(Node):
    """Owns one core stepper and publishes its state; see the module docstring."""

    def __init__(self) -> None:
        super().__init__("vehicle_node")
        # config and tuning first: the other vehicle fields' defaults are those of that case
        self.prm = NodeParameters(self, vehicle_label_specs(), group_check=self._group_check,
                                  on_change=self._on_change, more=vehicle_specs_after_labels)
        self.prm.check_all()  # bad start-up values: ParameterError -> main() exits 2
        v = self.prm.values
        self.params: vp.VehicleParams = self.prm.built  # built once, by the check
        self.mode = v["mode"]
        self.model = v["model"]
        self.end = v["end"]
        self.duration_steps = int(round(v["duration_s"] / cv.STEP_S))
        self.batch_size = v["batch_size"]
        self.clock_every = v["clock_every_steps"]
        self.state_every = cv.every_steps(v["state_rate_hz"])
        self.consumers = _consumers(v["consumers"])
        self.max_lead = v["max_lead_steps"]
        self.road_from_topic = v["road_input"] == "topic"
        self.brake_from_topic = v["brake_input"] == "topic"

        self.stepper = self._make_stepper(v)
        self.has_brakes = self.model == "eq20"

        # --- inputs, swapped in whole by the callbacks ---
        self._brake: tuple[Any, float] | None = None  # (BrakeActuation, valid_until s)
        self._road: tuple[Any, float, float] | None = None  # (SampledRoad, start, end) road distance
        self._segments: dict[int, Any] = {}
        self._reject_logged: dict[str, float] = {}
        self._acks: dict[str, int] = {}
        self._min_ack = -1 if self.consumers else 1 << 62
        self._wake = threading.Event()

        # --- QoS: every writer keeps the same span of steps, the samples a reader's transport
        # dropped are resent from there (NODES.md). Lockstep: the span exceeds the lead, and the
        # step topics are transient local, so a consumer matched late still gets every sample
        # the flow control let through. Realtime cannot wait for a slow reader: /sprung/pitch
        # keeps 1 s, the others BATCH_HISTORY_S. /clock stays volatile, as a clock should. ---
        if self.mode == "lockstep":
            pitch_depth = span_steps = self.max_lead + 2 * self.batch_size + 10
        else:
            pitch_depth = cv.STREAM_DEPTH
            span_steps = int(round(cv.BATCH_HISTORY_S / cv.STEP_S))
        self.pub_pitch = self.create_publisher(SprungPitch, cv.PITCH_TOPIC,
                                               cv.latched_qos(pitch_depth))
        self.pub_batch = self.create_publisher(VehicleStateBatch, cv.STATE_BATCH_TOPIC, cv.latched_qos(
            cv.span_depth(span_steps, self.batch_size)))
        self.pub_state = self.create_publisher(VehicleState, cv.STATE_TOPIC, cv.latched_qos(
            cv.span_depth(span_steps, self.state_every or span_steps)))
        self.pub_clock = self.create_publisher(Clock, cv.CLOCK_TOPIC, cv.stream_qos(
            cv.span_depth(span_steps, self.clock_every)))
        if self.brake_from_topic:
            self.create_subscription(BrakeCommand, cv.BRAKE_TOPIC, self._on_brake, cv.latched_qos(1))
        if self.road_from_topic:
            self.create_subscription(RoadProfile, cv.ROAD_TOPIC, self._on_road, cv.latched_qos(100))
        self.create_subscription(ConsumerProgress, cv.PROGRESS_TOPIC, self._on_progress,
                                 cv.control_qos(100))

        # --- preallocated messages ---
        self.msg_pitch = SprungPitch()
        self.msg_pitch.header.frame_id = "sprung_cg"
        self._bind_stepper(self.stepper)
        self.msg_clock = Clock()

        self.stale_road_steps = 0
        self.stale_brake_steps = 0
        self.publish_failures = 0
        self.timing = TimingStats()
        self.isolated_cpu: int | None = None  # realtime: the CPU the stepping thread has alone
        self.executor_tid = 0  # native id of the executor thread (main() sets it)
        self.ended = ""
        p = self.params
        self.get_logger().info(
            f"vehicle {p.config} {p.tuning} (ksf {p.ksf:.6g}, ksr {p.ksr:.6g} N/m), model {self.model}, "
            f"mode {self.mode}, {v['initial_speed_kmh']:g} km/h, end {self.end}"
            + (f", consumers {list(self.consumers)}" if self.consumers else ""))

    # --- parameters -------------------------------------------------------------------------
    def _group_check(self, values: dict[str, Any]) -> vp.VehicleParams:
        """The vehicle of ``values`` (the core validates; PM applied once), after the lockstep
        periods check."""
        if values["mode"] == "lockstep" and _consumers(values["consumers"]):
            periods = {f"{name} = {values[name]:g}": steps for name, steps in (
                ("batch_size", values["batch_size"]),
                ("clock_every_steps", values["clock_every_steps"]),
                ("state_rate_hz", cv.every_steps(values["state_rate_hz"]))) if steps}
            cv.check_lockstep_periods(values["max_lead_steps"], periods)
        return vehicle_from_values(values)

    def _on_change(self, names: list[str]) -> None:
        v = self.prm.values
        if "end" in names or "duration_s" in names:
            self.end = v["end"]
            self.duration_steps = int(round(v["duration_s"] / cv.STEP_S))

    def _make_stepper(self, v: dict[str, Any], road: Any = None) -> Any:
        """A new core stepper at t = 0 on ``road`` (flat by default), exactly as the library
        builds it (simulate_stop / RideStepper)."""
        speed = v["initial_speed_kmh"] / 3.6
        road = FlatRoad() if road is None else road
        if self.model == "eq20":
            from pitch_sim_pkg.core.braking_model import BrakingOptions
            from pitch_sim_pkg.core.braking_sim import BrakingStepper

            options = BrakingOptions(gravity_term=v["gravity_term"], stop_speed_mps=v["stop_speed_mps"])
            return BrakingStepper(self.params, options, speed, cv.STEP_S, road)
        from pitch_sim_pkg.core.ride_sim import RideStepper

        return RideStepper(self.params, dt_s=cv.STEP_S, road=road, speed_mps=speed)

    def _bind_stepper(self, stepper: Any) -> None:
        """Use ``stepper`` from now on: message fillers bound to it, constant fields set."""
        self.stepper = stepper
        self.fill_pitch = cv.make_pitch_filler(stepper)
        self.fill_state = cv.make_state_filler(stepper, self.params)
        self.batch = VehicleStateBatch()
        self.batch_samples = [cv.prepare_state_msg(VehicleState(), stepper, self.params)
                              for _ in range(self.batch_size)]
        self.batch.samples = list(self.batch_samples)
        self.msg_state = cv.prepare_state_msg(VehicleState(), stepper, self.params)

    # --- input callbacks (executor thread) ---------------------------------------------------
    def _reject(self, kind: str, text: str) -> None:
        """One error line per kind and second for rejected input messages (last good kept)."""
        now = time.monotonic()
        if now - self._reject_logged.get(kind, -math.inf) >= 1.0:
            self._reject_logged[kind] = now
            self.get_logger().error(text + " (keeping the last good input)")

    def _on_brake(self, msg: BrakeCommand) -> None:
        try:
            act = cv.actuation_from_command(msg)
            if math.isnan(msg.valid_until):
                raise ParameterError("valid_until = nan s is not a number")
        except ParameterError as exc:
            self._reject("brake", f"ignoring an invalid brake command: {exc}")
            return
        self._brake = (act, float(msg.valid_until))
        self._wake.set()

    def _on_road(self, msg: RoadProfile) -> None:
        segs = self._segments
        try:  # a bad segment is rejected alone: it must not poison the road kept so far
            cv.check_road_segment(msg, next(iter(segs.values())).spacing if segs else None)
            cv.check_road_join(msg, segs)  # stored, it would replace a good segment of that index
        except ValueError as exc:
            self._reject("road", f"ignoring a road segment: {exc}")
            return
        segs[msg.segment_index] = msg
        # Forget segments wholly behind the rear axle (with a margin).
        rear = self.stepper.front_start + self.stepper.distance - self.params.wheelbase - 5.0
        for i in [i for i, s in segs.items()
                  if s.start_distance + (len(s.elevation) - 1) * s.spacing < rear]:
            del segs[i]
        if not segs:
            return
        order = sorted(segs)
        run = [segs[order[0]]]
        for i in order[1:]:  # the contiguous run of segments from the first one
            if i != run[-1].segment_index + 1:
                break
            run.append(segs[i])
        try:
            road = cv.road_from_segments(run)
        except (ValueError, ParameterError) as exc:
            del segs[msg.segment_index]
            self._reject("road", f"ignoring road segment {msg.segment_index}: {exc}")
            return
        self._road = (road, road.start_distance, road.end_distance)
        self._wake.set()

    def _on_progress(self, msg: ConsumerProgress) -> None:
        if msg.consumer not in self.consumers:
            return
        acks = self._acks
        if msg.last_step > acks.get(msg.consumer, -1):
            acks[msg.consumer] = msg.last_step
        if len(acks) == len(self.consumers):
            self._min_ack = min(acks.values())
        self._wake.set()

    # --- the run ------------------------------------------------------------------------------
    def run(self) -> int:
        """Step until the end condition or shutdown; returns the exit status."""
        realtime = self.mode == "realtime"
        spin_ns = self.prm.values["spin_us"] * 1000
        if realtime:
            self.isolated_cpu = self._isolate_cpu()
            if self.isolated_cpu is not None:
                spin_ns = cv.STEP_NS  # the CPU is ours: never let it go idle
            self._raise_priority()
            # A cyclic-GC pass can stall a step by milliseconds; the loop allocates (almost)
            # nothing, so collect now and freeze. A shorter GIL switch interval bounds how long
            # the stepping thread waits for the executor thread after waking up.
            gc.collect()
            gc.freeze()
            gc.disable()
            sys.setswitchinterval(0.0002)
        if not realtime:
            # Lockstep: start exactly as the library does, on the road as it is at t = 0.
            if not self._wait_inputs(0, self.params.wheelbase, self.stepper.front_start):
                return 0
            if self._road is not None:
                self._bind_stepper(self._make_stepper(self.prm.values, self._road[0]))
        s = self.stepper
        params = self.params
        dt = cv.STEP_S
        ok = self.context.ok
        torques_nm = ba.torques_nm
        pressure_kpa = ba.pressure_kpa
        step_fn = s.step if self.has_brakes else None
        pub_pitch, pub_batch, pub_state, pub_clock = (self.pub_pitch.publish, self.pub_batch.publish,
                                                      self.pub_state.publish, self.pub_clock.publish)
        fill_pitch, fill_state = self.fill_pitch, self.fill_state
        msg_pitch, batch, samples, msg_state = self.msg_pitch, self.batch, self.batch_samples, self.msg_state
        clock = self.msg_clock.clock
        B, clock_every, state_every = self.batch_size, self.clock_every, self.state_every
        wheelbase, front_start = params.wheelbase, s.front_start
        pacer = Pacer(cv.STEP_NS, spin_ns)
        timing = self.timing
        mono = time.monotonic_ns
        log = self.get_logger()
        last_warn = {"road": 0.0, "brake": 0.0, "wait": 0.0, "publish": 0.0}
        said_no_road = not self.road_from_topic
        said_no_brake = not (self.brake_from_topic and self.has_brakes)
        t_start = time.monotonic()

        act_none = ba.BrakeActuation(demand_time_s=None)
        brake_in = None
        road_in = None
        stale_mask = 0
        nb = 0  # samples in the current batch
        k = 0
        tf = tr = 0.0
        pressure = 0.0
        demand = math.nan
        current_road: Any = s.road
        road_started = not realtime  # lockstep waited for full coverage already

        def warn(kind: str, text) -> None:
            # `text` is a callable: a stale input repeats every 1 ms, the line is built once a second
            now = time.monotonic()
            if now - last_warn[kind] >= 1.0:
                last_warn[kind] = now
                log.warning(text())

        def publish_failed(topic: str, exc: Exception) -> None:
            # Fast DDS gives up on a write after blocking (a reliable reader that stopped
            # acknowledging with the writer's history full): count it, never end the run.
            self.publish_failures += 1
            warn("publish", lambda: f"publishing {topic} failed ({self.publish_failures} so far): "
                 f"{str(exc).splitlines()[0]}")

        # A sample is filled as soon as it is computed and published at its deadline: in
        # realtime only the /sprung/pitch publish lies between the wake-up and the timing record.
        def fill_sample(k: int) -> None:
            fill_pitch(msg_pitch, k)
            fill_state(samples[nb], k, stale_mask, self.stale_road_steps, self.stale_brake_steps,
                       pressure, demand)

        def publish_pitch() -> None:
            try:
                pub_pitch(msg_pitch)
            except RCLError as exc:
                publish_failed(cv.PITCH_TOPIC, exc)

        def publish_rest(k: int) -> None:
            nonlocal nb
            m = samples[nb]
            nb += 1
            if nb == B:
                batch.header.stamp = m.header.stamp
                try:
                    pub_batch(batch)
                except RCLError as exc:
                    publish_failed(cv.STATE_BATCH_TOPIC, exc)
                nb = 0
            if state_every and k % state_every == 0:
                fill_state(msg_state, k, stale_mask, self.stale_road_steps, self.stale_brake_steps,
                           pressure, demand)
                pub_state(msg_state)
            if k % clock_every == 0:
                clock.sec, clock.nanosec = cv.stamp_from_step(k)
                pub_clock(self.msg_clock)

        def flush_batch() -> None:
            nonlocal nb
            if nb:
                batch.samples = samples[:nb]
                batch.header.stamp = samples[nb - 1].header.stamp
                pub_batch(batch)
                batch.samples = list(samples)
                nb = 0

        # ---------- sample 0 ----------
        if not realtime:
            brake_in, road_in = self._brake, self._road
            if road_in is not None:
                current_road = s.road = road_in[0]
            if brake_in is not None:
                demand = ba.demand_time_or_nan(brake_in[0])
        else:
            pacer.restart(0)
        try:
            fill_sample(0)
            publish_pitch()
            if realtime:
                timing.record(pacer.deadline_ns(0), mono())
            publish_rest(0)
        except (RCLError, ExternalShutdownException):
            if ok():
                raise
            return 0  # shut down before the first sample
        check_inputs_at = 1000  # realtime: step at which to say once that an input is missing

        try:
            while True:
                t = k * dt
                # ---------- inputs for the step k -> k + 1 ----------
                if realtime:
                    if k & 63 == 0 and not ok():
                        break
                    brake_in = self._brake
                    road_in = self._road
                else:
                    if k & 63 == 0 and not ok():
                        break
                    if not self._inputs_ready(k, wheelbase, front_start):
                        if not self._wait_inputs(k, wheelbase, front_start):
                            break
                    brake_in = self._brake
                    road_in = self._road
                stale_mask = 0
                # brake program
                if brake_in is not None and self.has_brakes:
                    act, valid_until = brake_in
                    if t <= valid_until:
                        tf, tr = torques_nm(t, act, params)
                        pressure = pressure_kpa(t, act)
                    else:  # lease expired (realtime only): hold the last value
                        tf, tr = torques_nm(valid_until, act, params)
                        pressure = pressure_kpa(valid_until, act)
                        stale_mask |= cv.STALE_BRAKE
                        self.stale_brake_steps += 1
                        warn("brake", lambda: f"brake command stale since t = {valid_until:.3f} s: holding "
                             f"{tf + tr:.0f} N m ({self.stale_brake_steps} steps so far)")
                    demand = act.demand_time_s if act.brakes else math.nan
                else:
                    tf = tr = 0.0
                # road coverage
                if road_in is not None:
                    road, r0, r1 = road_in
                    xf = front_start + s.distance
                    if xf + _ROAD_MARGIN_M <= r1 and xf - wheelbase >= r0:
                        if current_road is not road:
                            current_road = s.road = road
                        road_started = True
                    elif not road_started:
                        pass  # segments still arriving at start-up: stay on the initial road
                    else:
                        if current_road.__class__ is not _HeldRoad or current_road.inner is not road:
                            current_road = s.road = _HeldRoad(road)
                        stale_mask |= cv.STALE_ROAD
                        self.stale_road_steps += 1
                        warn("road", lambda: f"road stale: front axle at {xf:.1f} m, road covers "
                             f"[{r0:.1f}, {r1:.1f}] m; holding its end ({self.stale_road_steps} steps so far)")
                if realtime and k == check_inputs_at:
                    if not said_no_road and road_in is None:
                        log.info(f"no road publisher on {cv.ROAD_TOPIC}: running on a flat road"
                                 if self.count_publishers(cv.ROAD_TOPIC) == 0 else
                                 f"no road segment received on {cv.ROAD_TOPIC} yet: flat road meanwhile")
                        said_no_road = True
                    if not said_no_brake and brake_in is None:
                        log.info(f"no brake publisher on {cv.BRAKE_TOPIC}: no brake"
                                 if self.count_publishers(cv.BRAKE_TOPIC) == 0 else
                                 f"no brake command received on {cv.BRAKE_TOPIC} yet: no brake meanwhile")
                        said_no_brake = True
                # ---------- the step, computed now and published at its deadline ----------
                # (the inputs were sampled above, before the wait, either way)
                if step_fn is not None:
                    step_fn(tf, tr)
                else:
                    s.step()
                k += 1
                fill_sample(k)
                if realtime:
                    deadline = pacer.wait_until(k)
                    woke = mono()
                    publish_pitch()
                    timing.record(deadline, mono(), woke)
                else:
                    publish_pitch()
                publish_rest(k)
                # ---------- end of the run ----------
                if self.end == "stop" and self.has_brakes and s.stopped:
                    self.ended = f"stopped (V = {s.speed:.3f} m/s < stop speed) at t = {k * dt:.3f} s"
                    break
                if self.end != "none" and k >= self.duration_steps:
                    self.ended = f"duration reached at t = {k * dt:.3f} s"
                    break
        except KeyboardInterrupt:
            pass  # Ctrl-C: end quietly with the summary
        except (RCLError, ExternalShutdownException):
            if ok():
                raise  # a real failure, not the context shutting down under a publish
        try:
            if ok():
                flush_batch()
                if k % clock_every:
                    clock.sec, clock.nanosec = cv.stamp_from_step(k)
                    pub_clock(self.msg_clock)
                if state_every and k % state_every:
                    fill_state(msg_state, k, stale_mask, self.stale_road_steps,
                               self.stale_brake_steps, pressure, demand)
                    pub_state(msg_state)
        except (RCLError, ExternalShutdownException):
            if ok():
                raise  # Ctrl-C can shut the context down between ok() and a publish
        wall = time.monotonic() - t_start
        summary = {"mode": self.mode, "steps": k, "sim_time_s": k * dt, "wall_time_s": wall,
                   "rtf": (k * dt) / wall if wall > 0 else math.nan,
                   "stale_road_steps": self.stale_road_steps,
                   "stale_brake_steps": self.stale_brake_steps,
                   "publish_failures": self.publish_failures,
                   "t0_wall_ns": pacer.t0_wall_ns, "ended": self.ended or "interrupted"}
        if realtime:
            summary.update(timing.summary())
        self.timing_summary = summary
        log.info("timing: " + ", ".join(
            f"{k_}={v_:.6g}" if isinstance(v_, float) else f"{k_}={v_}" for k_, v_ in summary.items()))
        if self.ended and ok():
            log.info(f"run ended: {self.ended}; {k} steps")
            self._drain(k)
        path = self.prm.values["timing_json"]
        if path:
            with open(path, "w", encoding="utf-8") as fh:
                json.dump(summary, fh, indent=1)
        return 0

    def _isolate_cpu(self) -> int | None:
        """Realtime with ``cpu`` set: pin the stepping thread alone on its CPU (see pacing);
        returns that CPU, or None (not pinned)."""
        try:
            cpu = resolve_cpu(self.prm.values["cpu"])
            if cpu is None:
                return None
            others = isolate_calling_thread(cpu)
        except (ValueError, OSError) as exc:
            self.get_logger().warning(f"running unpinned: {exc}")
            return None
        self.get_logger().info(f"stepping thread alone on CPU {cpu} (busy-waiting between steps); "
                               f"other threads on CPUs {sorted(others)}")
        return cpu

    def _raise_priority(self) -> None:
        """Realtime: ask the OS for a larger CPU share (niceness, optionally SCHED_FIFO)."""
        import os

        v = self.prm.values
        try:
            if v["nice"] != 0:
                # Linux: the calling (stepping) thread's niceness
                os.setpriority(os.PRIO_PROCESS, 0, v["nice"])
            if v["fifo_priority"] > 0 and self.isolated_cpu is not None:
                # A thread that never sleeps would hit the kernel's realtime throttling
                # (sched_rt_runtime_us: 950 ms per s) and stall 50 ms every second.
                self.get_logger().info("fifo_priority ignored on an isolated CPU (busy-waiting "
                                       "SCHED_FIFO would be throttled)")
            elif v["fifo_priority"] > 0:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(v["fifo_priority"]))
                if self.executor_tid:
                    # The executor thread holds the GIL while a callback runs: preempted there by
                    # an ordinary process, it would keep the stepping thread waiting (priority
                    # inversion). Just below the stepping thread; it runs a few callbacks a second.
                    os.sched_setscheduler(self.executor_tid, os.SCHED_FIFO,
                                          os.sched_param(max(1, v["fifo_priority"] - 1)))
        except (OSError, AttributeError) as exc:
            self.get_logger().warning(f"could not raise the scheduling priority: {exc}")

    def _inputs_ready(self, k: int, wheelbase: float, front_start: float) -> bool:
        """Lockstep: are the inputs for step k -> k+1 here, and is the lead within bounds?"""
        if k + 1 > self._min_ack + self.max_lead:
            return False
        if self.brake_from_topic and self.has_brakes:
            b = self._brake
            if b is None or k * cv.STEP_S > b[1]:
                return False
        if self.road_from_topic:
            r = self._road
            if r is None:
                return False
            xf = front_start + self.stepper.distance
            if not (xf + _ROAD_MARGIN_M <= r[2] and xf - wheelbase >= r[1]):
                return False
        return True

    def _wait_inputs(self, k: int, wheelbase: float, front_start: float) -> bool:
        """Lockstep: block until the inputs of step k are ready; False on shutdown."""
        t_wait = time.monotonic()
        while not self._inputs_ready(k, wheelbase, front_start):
            if not self.context.ok():
                return False
            self._wake.wait(0.2)
            self._wake.clear()
            if time.monotonic() - t_wait >= 1.0:
                t_wait = time.monotonic()
                self.get_logger().warning(f"lockstep: waiting at step {k} for " + self._missing(k, wheelbase, front_start))
        return True

    def _missing(self, k: int, wheelbase: float, front_start: float) -> str:
        what = []
        if k + 1 > self._min_ack + self.max_lead:
            late = [c for c in self.consumers if self._acks.get(c, -1) + self.max_lead < k + 1]
            what.append("consumer progress from " + ", ".join(late))
        if self.brake_from_topic and self.has_brakes and (self._brake is None or k * cv.STEP_S > self._brake[1]):
            what.append(f"a brake command on {cv.BRAKE_TOPIC}")
        if self.road_from_topic:
            what.append(f"road coverage on {cv.ROAD_TOPIC}") if not self._inputs_ready_road(wheelbase, front_start) else None
        return "; ".join(what) or "nothing (racing)"

    def _inputs_ready_road(self, wheelbase: float, front_start: float) -> bool:
        r = self._road
        if r is None:
            return False
        xf = front_start + self.stepper.distance
        return xf + _ROAD_MARGIN_M <= r[2] and xf - wheelbase >= r[1]

    def _drain(self, k: int) -> None:
        """Wait (bounded) until every declared consumer has reported the last step."""
        if not self.consumers:
            return
        deadline = time.monotonic() + self.prm.values["drain_timeout_s"]
        while self._min_ack < k and time.monotonic() < deadline and self.context.ok():
            self._wake.wait(0.05)
            self._wake.clear()
        if self._min_ack < k:
            late = [c for c in self.consumers if self._acks.get(c, -1) < k]
            self.get_logger().warning(f"consumers {', '.join(late)} did not report step {k} in time")


def main(args: list[str] | None = None) -> None:
    """Entry point of ``vehicle_node`` (``ros2 run pitch_sim_pkg vehicle_node``)."""
    status = 0
    try:
        with rclpy.init(args=args):
            node = make_node("vehicle_node", VehicleNode)
            # Not the EventsExecutor: spinning in this second thread it delays the stepping
            # thread's wake-ups (63 % of steps on time instead of > 99 %, measured) and its
            # spin() does not return at shutdown. Realtime inputs are a few messages per second.
            executor = SingleThreadedExecutor()
            executor.add_node(node)
            spinner = threading.Thread(target=_spin_quietly, args=(executor,), daemon=True)
            spinner.start()
            node.executor_tid = spinner.native_id
            try:
                status = node.run()
            finally:
                executor.shutdown(timeout_sec=1.0)
                spinner.join(timeout=2.0)
                node.destroy_node()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    sys.exit(status)


def _spin_quietly(executor: SingleThreadedExecutor) -> None:
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as exc:  # noqa: BLE001 - an executor crash must not hang the stepping loop
        if rclpy.ok():
            print(f"vehicle_node: executor stopped: {exc}", file=sys.stderr)


if __name__ == "__main__":
    main()
