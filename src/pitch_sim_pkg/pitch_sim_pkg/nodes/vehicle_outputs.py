"""The vehicle node's publications: the SimLoop's sink (core.sim_loop.Sink) over rclpy publishers.

Serialized messages, packed from the stepper as soon as a sample is computed
(``nodes.vehicle_wire``: one struct call each, published as bytes); /sprung/pitch is published at
the sample's deadline, the batch, state and clock after it, as they fall due. A failed publish is
counted and warned once a second, never ends the run; with the context gone it stops the loop
quietly.
"""

from __future__ import annotations

import math
import time
from typing import Any

from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from pitch_sim_pkg.core.params import VehicleParams
from pitch_sim_pkg.core.sim_loop import SimLoop
from pitch_sim_pkg.core.stepper import Stepper
from pitch_sim_pkg.contract.topics import (
    BRAKE_TOPIC, CLOCK_TOPIC, PITCH_TOPIC, ROAD_TOPIC, STATE_BATCH_TOPIC, STATE_TOPIC)
from pitch_sim_pkg.nodes.vehicle_wire import VehicleWire


class VehicleOutputs:
    """The loop's sink (core.sim_loop.Sink): serialized messages packed from the stepper as
    soon as a sample is computed, /sprung/pitch published at its deadline, the rest after."""

    def __init__(self, node: Node, pubs: tuple[Any, Any, Any, Any], params: VehicleParams,
                 batch_size: int, clock_every: int, state_every: int) -> None:
        """``pubs``: the publishers of /sprung/pitch, /vehicle/state_batch, /vehicle/state and
        /clock; a batch every ``batch_size`` samples, /clock every ``clock_every`` steps,
        /vehicle/state every ``state_every`` steps (0: never)."""
        self.log = node.get_logger()
        self.ok = node.context.ok
        self.count_publishers = node.count_publishers
        self.params = params
        self.batch_size, self.clock_every, self.state_every = batch_size, clock_every, state_every
        self.pub_pitch, self.pub_batch, self.pub_state, self.pub_clock = (p.publish for p in pubs)
        self.msg_pitch = b""  # the serialized /sprung/pitch of the last sample
        self.loop: SimLoop | None = None  # bind() gives it
        self.publish_failures = 0
        self.nb = 0  # samples in the current batch (the last one is the step being published)
        self._last_warn = -math.inf

    def bind(self, stepper: Stepper, loop: SimLoop) -> None:
        """The packers bound to ``stepper`` (nodes.vehicle_wire); health fields from ``loop``."""
        self.loop = loop
        self.wire = VehicleWire(stepper, self.params, self.batch_size)

    def _health(self) -> tuple[int, int, int, float, float]:
        lp = self.loop
        return (lp.stale_mask, lp.stale_road_steps, lp.stale_brake_steps, lp.pressure_kpa,
                lp.demand_time_s)

    def _publish(self, publish: Any, msg: Any, topic: str) -> None:
        try:
            publish(msg)
        except (RCLError, ExternalShutdownException) as exc:
            if not self.ok():
                self.loop.stop()  # the context went away under us: end quietly
                return
            # Fast DDS gives up on a write after blocking (a reliable reader that stopped
            # acknowledging with the writer's history full): count it, never end the run.
            self.publish_failures += 1
            now = time.monotonic()
            if now - self._last_warn >= 1.0:
                self._last_warn = now
                self.log.warning(f"publishing {topic} failed ({self.publish_failures} so far): "
                                 f"{str(exc).splitlines()[0]}")

    def sample(self, step: int) -> None:
        self.msg_pitch = self.wire.pitch(step)
        self.wire.sample(self.nb, step, *self._health())

    def publish_pitch(self) -> None:
        self._publish(self.pub_pitch, self.msg_pitch, PITCH_TOPIC)

    def publish_rest(self, step: int) -> None:
        self.nb += 1
        if self.nb == self.batch_size:
            self._publish(self.pub_batch, self.wire.batch(self.nb, step),
                          STATE_BATCH_TOPIC)
            self.nb = 0
        if self.state_every and step % self.state_every == 0:
            self._publish(self.pub_state, self.wire.state(step, *self._health()), STATE_TOPIC)
        if step % self.clock_every == 0:
            self._publish(self.pub_clock, self.wire.clock(step), CLOCK_TOPIC)

    def finish(self, step: int) -> None:
        if not self.ok():
            return
        if self.nb:  # the partial batch
            self._publish(self.pub_batch, self.wire.batch(self.nb, step),
                          STATE_BATCH_TOPIC)
            self.nb = 0
        if step % self.clock_every:
            self._publish(self.pub_clock, self.wire.clock(step), CLOCK_TOPIC)
        if self.state_every and step % self.state_every:
            self._publish(self.pub_state, self.wire.state(step, *self._health()), STATE_TOPIC)

    def warning(self, text: str) -> None:
        self.log.warning(text)

    def inputs_missing(self, road: bool, brake: bool) -> None:
        if road:
            self.log.info(f"no road publisher on {ROAD_TOPIC}: running on a flat road"
                          if self.count_publishers(ROAD_TOPIC) == 0 else
                          f"no road segment received on {ROAD_TOPIC} yet: flat road meanwhile")
        if brake:
            self.log.info(f"no brake publisher on {BRAKE_TOPIC}: no brake"
                          if self.count_publishers(BRAKE_TOPIC) == 0 else
                          f"no brake command received on {BRAKE_TOPIC} yet: no brake meanwhile")
