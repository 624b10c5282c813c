"""metrics_node: the paper's ride and braking measures, online, published as RideMetrics.

Samples come from /vehicle/state_batch (every step's full state, batched: one message per
``batch_size`` steps instead of one per step, TOOLCHAIN.md; subscribed raw and read with
``nodes.vehicle_wire.WireReader``, bytes that are not a message rejected as malformed) and,
with ``pitch_source = topic``, the pitch channel from /sprung/pitch: a batch sample waits for its
/sprung/pitch sample (the topics arrive in either order); one that never comes (a later step
came first, or ``contract.pairing.PITCH_WAIT_STEPS`` samples wait) is counted as
``pitch_samples_missed`` in the summary, and the batch's copy is used. Both streams are
order-checked (``contract.validate.StepStream``): a stray, duplicate or far-future step is
rejected and counted (``rejected`` in the summary), never resets the statistics or clears the
pitch queue; a restarted vehicle is followed from the batches' step 0 (``contract.pairing``).
Each sample costs O(1) (``core.online_stats``): rms pitch acceleration, rms vertical acceleration
at the 5 points, DLC, rms travel, peak nose-down pitch, peak travel over a sliding window and
since start; largest deceleration, stop time and distance from the brake demand (the vehicle
stamps the demand time on every sample).

RideMetrics is published every ``1/publish_rate_hz`` of SIMULATION time (driven by the sample
stamps, so a lockstep run publishes the same metrics as a realtime one, and ``use_sim_time`` is
honoured by construction). With ``consumer_name`` set, the node reports its progress on
/flow/progress so a lockstep vehicle never outruns it. At shutdown it logs a summary table and
writes it to ``summary_json`` if set.
"""

from __future__ import annotations

import json
import math
from itertools import repeat
from typing import Any

from rclpy.node import Node

from pitch_msgs_pkg.msg import RideMetrics, SprungPitch, VehicleStateBatch

from pitch_sim_pkg.contract.clock import STEP_S
from pitch_sim_pkg.contract.qos import EVENT_DEPTH
from pitch_sim_pkg.contract.topics import METRICS_TOPIC, PITCH_TOPIC, STATE_BATCH_TOPIC
from pitch_sim_pkg.contract.pairing import PitchPairing, sample_stream
from pitch_sim_pkg.contract.validate import MALFORMED, NONFINITE, LogGate, Rejections, ride_sample_problem
from pitch_sim_pkg.contract.parameters import metrics_node_specs
from pitch_sim_pkg.core.online_stats import OnlineBrakingStats, OnlineRideStats
from pitch_sim_pkg.nodes.flow_client import FlowClient
from pitch_sim_pkg.nodes.messages import fill_ride_statistics
from pitch_sim_pkg.nodes.qos import latched_qos, stream_qos
from pitch_sim_pkg.nodes.runner import spin_node
from pitch_sim_pkg.nodes.vehicle_wire import WireReader
from pitch_sim_pkg.nodes.ros_params import NodeParameters
from pitch_sim_pkg.output import json_safe, render


class MetricsNode(Node):
    """Online measures of the run; see the module docstring."""

    def __init__(self, context: Any = None) -> None:
        super().__init__("metrics_node", context=context)  # context: None, rclpy's default
        self.prm = NodeParameters(self, metrics_node_specs())
        self.prm.check_all()
        v = self.prm.values
        self.window_s = v["window_s"]
        self.warmup_steps = int(round(v["warmup_s"] / STEP_S))
        self.ride: OnlineRideStats | None = None  # built at the first sample (geometry, loads)
        self.brake = OnlineBrakingStats(v["stop_speed_mps"])
        self.pitch_from_topic = v["pitch_source"] == "topic"
        self.consumer = v["consumer_name"]
        self.next_step = 0
        self.samples_missed = 0
        self.last_step = -1
        self.stale_road = 0
        self.stale_brake = 0
        self.stale_flags_seen = 0
        # pitch_source = topic: each batch sample with its /sprung/pitch sample, both streams
        # order-checked, the runs the batches' (contract.pairing)
        self.pairing = PitchPairing()
        self.pitch_missed = 0
        self.rejections = Rejections()
        self.log_gate = LogGate()
        # A restarted vehicle matched late (its first seconds out of the batches' history) is
        # first seen from a later step, far behind the old run: sample_stream follows it.
        self.stream = sample_stream()
        self.batch_run = 0
        self.next_publish_step = 0
        self.next_log_step = 0
        self.msg = RideMetrics()
        self.pub = self.create_publisher(RideMetrics, METRICS_TOPIC, latched_qos(EVENT_DEPTH))
        # Transient local + deep queue: a lockstep vehicle's history reaches a late subscriber.
        # Raw: the bytes are read with nodes.vehicle_wire (rclpy's conversion cost ~20x more).
        self.wire = WireReader()
        self.create_subscription(VehicleStateBatch, STATE_BATCH_TOPIC, self._on_batch_bytes,
                                 latched_qos(2000), raw=True)
        if self.pitch_from_topic:
            # volatile: /sprung/pitch is (it matches a transient-local writer too)
            self.create_subscription(SprungPitch, PITCH_TOPIC, self._on_pitch_bytes,
                                     stream_qos(20000), raw=True)
        self.flow = FlowClient(self, self.consumer, v["ack_every_steps"]) if self.consumer else None

    # --- samples ------------------------------------------------------------------------------
    def _on_pitch_bytes(self, data: bytes) -> None:
        try:
            msg = self.wire.pitch(data)
        except ValueError as exc:
            self._reject(f"pitch {MALFORMED}", f"ignoring a /sprung/pitch message: {exc}")
            return
        self._on_pitch(msg)

    def _on_batch_bytes(self, data: bytes) -> None:
        try:
            samples = self.wire.batch(data)
        except ValueError as exc:
            self._reject(MALFORMED, f"ignoring a {STATE_BATCH_TOPIC} message: {exc}")
            return
        self._on_batch(samples)

    def _on_pitch(self, msg: Any) -> None:
        """One /sprung/pitch sample (``.step``, ``.pitch``, ``.pitch_accel``)."""
        if not (math.isfinite(msg.pitch) and math.isfinite(msg.pitch_accel)):
            # dropped before it can be paired with a batch sample (its batch's copy is used)
            self._reject(f"pitch {NONFINITE}", f"ignoring /sprung/pitch sample {msg.step}: pitch = "
                         f"{msg.pitch:g}, pitch_accel = {msg.pitch_accel:g} (must be finite)")
            return
        # Order-checked like the batches: a step that goes back (a duplicate, a stray) is
        # rejected, never clears the queue; a restart counts once confirmed.
        samples, pitches, rejected = self.pairing.push_pitch(msg.step, (msg.pitch, msg.pitch_accel))
        for kind, text in rejected:
            self._reject(f"pitch {kind}", f"/sprung/pitch: {text}")
        if samples:
            self._take(samples, pitches)

    def _on_batch(self, samples: Any) -> None:
        """One batch's VehicleState samples, in order. Checked (values, then order) before a
        sample is paired with its /sprung/pitch sample: a stray step must neither reset the run
        nor drain the pitch queue up to its step."""
        accepted = []
        for sample in samples:
            why = ride_sample_problem(sample)
            if why is not None:
                self._reject("implausible", f"ignoring sample {sample.step}: {why}")
                continue
            restart, taken, rejected = self.stream.push(sample.step, sample)
            for kind, text in rejected:
                self._reject(kind, text)
            if restart:
                self._flush(accepted)
                accepted = []
                self.batch_run += 1
                self.pairing.new_run(self.batch_run)  # the old run's waiting samples go
                self.get_logger().info(f"the vehicle restarted (step 0 after step "
                                       f"{self.last_step}): new statistics")
                self._new_run()
            accepted += taken
        self._flush(accepted)

    def _flush(self, samples: list) -> None:
        """Fold accepted samples in order (pitch_source = topic: once paired)."""
        if self.pitch_from_topic:
            samples, pitches = self.pairing.push_samples(self.batch_run, samples)
        else:
            pitches = repeat(None)
        if samples:
            self._take(samples, pitches)

    def _take(self, samples: Any, pitches: Any) -> None:
        """Fold accepted VehicleState samples in order; ``pitches``: each one's (pitch,
        pitch_accel) from /sprung/pitch, or None (pitch_source = topic only)."""
        ride = self.ride
        brake = self.brake
        dt = STEP_S
        every = max(1, int(round(1.0 / (self.prm.values["publish_rate_hz"] * dt))))
        for s, got in zip(samples, pitches):
            ride, brake = self._fold(s, got, ride, brake, every)
        if self.flow is not None:
            self.flow.update(self._processed(), self.prm.values["ack_every_steps"])

    def _reject(self, kind: str, text: str) -> None:
        """Count a rejected input by kind; a WARN line per kind at most once a second."""
        if self.rejections.add(kind):
            self.get_logger().warning(f"{text} ({self.rejections.counts[kind]} {kind} rejected "
                                      "so far; last good input kept)")

    def _fold(self, s: Any, got: Any, ride: Any, brake: Any, every: int) -> tuple[Any, Any]:
        """Fold one accepted sample into the statistics; returns (ride, brake) stats."""
        dt = STEP_S
        step = s.step
        if step > self.next_step:
            self.samples_missed += step - self.next_step
        self.next_step = step + 1
        if ride is None:
            window = max(1, int(round(self.window_s / dt)))
            ride = self.ride = OnlineRideStats(s.cg_to_front, s.cg_to_rear, s.tire_load_static_front,
                                               s.tire_load_static_rear, window, dt)
        pitch, pitch_accel = s.pitch, s.pitch_accel
        if got is not None:
            pitch, pitch_accel = got
        elif self.pitch_from_topic:
            self.pitch_missed += 1
            if self.log_gate.due("pitch missed"):  # per sample: never rclpy's throttle (LogGate)
                self.get_logger().warning(f"no /sprung/pitch sample for step {step}: using the "
                                          f"batch's copy ({self.pitch_missed} so far)")
        if step >= self.warmup_steps:
            ride.update(s.bounce_accel, pitch_accel, s.tire_load_front, s.tire_load_rear,
                        s.deflection_front, s.deflection_rear, pitch)
        d = s.brake_demand_time
        if d == d and d != brake.demand_time:
            brake.set_demand(d)
        brake.update(step * dt, s.speed, s.distance, s.accel_x, pitch, s.deflection_front,
                     s.deflection_rear)
        self.stale_road, self.stale_brake = s.stale_road_steps, s.stale_brake_steps
        self.stale_flags_seen |= s.stale_inputs
        self.last_step = step
        if step >= self.next_publish_step:
            self.next_publish_step = step + every
            self.publish(s.header.stamp)
        if step >= self.next_log_step:
            self._log_progress(s)
        return ride, brake

    def _processed(self) -> int:
        """Last step fully received: with pitch_source = topic, also on /sprung/pitch (the
        vehicle's flow control must bound that stream too)."""
        if self.pitch_from_topic:
            return min(self.last_step, self.pairing.last_step)
        return self.last_step

    def _new_run(self) -> None:
        """Statistics from scratch (the vehicle restarted); samples_missed keeps counting."""
        self.ride = None
        self.brake = OnlineBrakingStats(self.prm.values["stop_speed_mps"])
        self.next_step = 0
        self.last_step = -1
        self.next_publish_step = 0
        self.next_log_step = 0

    def _log_progress(self, s) -> None:
        period = self.prm.values["log_period_s"]
        if period <= 0:
            self.next_log_step = 1 << 62
            return
        self.next_log_step = s.step + max(1, int(round(period / STEP_S)))
        c = self.ride.cumulative() if self.ride is not None else {}
        self.get_logger().info(
            f"t = {s.step * STEP_S:6.2f} s  V = {s.speed:6.2f} m/s  pitch = {s.pitch:+.5f} rad  "
            f"peak pitch = {c.get('peak_pitch', math.nan):.5f} rad  peak travel f/r = "
            f"{c.get('peak_travel_front', math.nan):.4f}/{c.get('peak_travel_rear', math.nan):.4f} m"
            + (f"  stale road/brake = {s.stale_road_steps}/{s.stale_brake_steps}"
               if s.stale_inputs else ""))

    # --- output -------------------------------------------------------------------------------
    def publish(self, stamp: Any) -> None:
        if self.ride is None:
            return
        m = self.msg
        m.header.stamp = stamp
        fill_ride_statistics(m.window, self.ride.windowed())
        fill_ride_statistics(m.cumulative, self.ride.cumulative())
        m.window_length = self.window_s
        b = self.brake
        m.max_decel = b.max_decel_run
        m.stop_time = b.stop_time
        m.stop_distance = b.stop_distance
        m.stale_road_steps = self.stale_road
        m.stale_brake_steps = self.stale_brake
        m.samples_missed = self.samples_missed
        self.pub.publish(m)

    def summary(self) -> dict[str, Any]:
        """The run's final measures: ride (since start), braking, input health."""
        ride = self.ride.cumulative() if self.ride is not None else {}
        out: dict[str, Any] = {"samples": ride.get("sample_count", 0),
                               "sim_time_s": (self.last_step * STEP_S) if self.last_step >= 0 else 0.0,
                               "samples_missed": self.samples_missed,
                               "stale_road_steps": self.stale_road,
                               "stale_brake_steps": self.stale_brake}
        if self.pitch_from_topic:
            # samples without their /sprung/pitch message (the batch's copy used)
            out["pitch_samples_missed"] = self.pitch_missed
        out["rejected"] = dict(self.rejections.counts)  # per kind; none folded in
        out["ride"] = ride
        out["braking"] = self.brake.summary()
        return out

    def log_summary(self) -> None:
        s = self.summary()
        r, b = s["ride"], s["braking"]
        rows = []

        def row(name: str, value: Any, unit: str) -> None:
            rows.append({"measure": name, "value": value, "unit": unit})

        row("simulated time", s["sim_time_s"], "s")
        row("samples (missed)", f"{s['samples']} ({s['samples_missed']})", "")
        if r:
            row("rms pitch accel", r["rms_pitch_accel"], "rad/s^2")
            row("rms vertical accel (5 pts)", r["rms_vertical_accel"], "m/s^2")
            row("DLC front / rear", f"{r['dlc_front']:.4g} / {r['dlc_rear']:.4g}", "-")
            row("rms travel front / rear", f"{r['rms_travel_front']:.4g} / {r['rms_travel_rear']:.4g}", "m")
            row("peak pitch (nose-down)", r["peak_pitch"], "rad")
            row("peak travel front / rear", f"{r['peak_travel_front']:.4g} / {r['peak_travel_rear']:.4g}", "m")
        if b["demand_time"] == b["demand_time"]:
            row("brake demand at", b["demand_time"], "s")
            row("peak pitch over the stop", b["peak_pitch"], "rad")
            row("peak travel over the stop", b["peak_travel"], "m")
            row("max deceleration", b["max_decel"], "m/s^2")
            row("stop time", b["stop_time"], "s")
            row("stop distance", b["stop_distance"], "m")
        row("stale road / brake steps", f"{s['stale_road_steps']} / {s['stale_brake_steps']}", "")
        # print, not the logger: this runs after the context is shut down (no /rosout)
        print("metrics_node: run summary\n" + render(rows, "table"), flush=True)
        path = self.prm.values["summary_json"]
        if path:
            with open(path, "w", encoding="utf-8") as fh:
                json.dump(json_safe(s), fh, indent=1)


def main(args: list[str] | None = None) -> None:
    """Entry point of ``metrics_node``."""
    spin_node("metrics_node", MetricsNode, args, on_exit=MetricsNode.log_summary)


if __name__ == "__main__":
    main()
