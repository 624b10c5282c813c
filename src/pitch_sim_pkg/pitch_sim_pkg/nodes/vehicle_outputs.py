"""The vehicle node's publications: the SimLoop's sink (core.sim_loop.Sink) over rclpy publishers.

Preallocated messages, filled from the stepper as soon as a sample is computed (the fillers of
``nodes.messages``); /sprung/pitch is published at the sample's deadline, the batch, state and clock
after it, as they fall due. A failed publish is counted and warned once a second, never ends the
run; with the context gone it stops the loop quietly.
"""

from __future__ import annotations

import math
import time
from typing import Any

from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from pitch_msgs_pkg.msg import SprungPitch, VehicleState, VehicleStateBatch
from rosgraph_msgs.msg import Clock

from pitch_sim_pkg.core.params import VehicleParams
from pitch_sim_pkg.core.sim_loop import SimLoop
from pitch_sim_pkg.core.stepper import Stepper
from pitch_sim_pkg.contract.clock import stamp_from_step
from pitch_sim_pkg.contract.topics import (
    BRAKE_TOPIC, CLOCK_TOPIC, PITCH_TOPIC, ROAD_TOPIC, STATE_BATCH_TOPIC, STATE_TOPIC)
from pitch_sim_pkg.nodes.messages import make_pitch_filler, make_state_filler, prepare_state_msg


class VehicleOutputs:
    """The loop's sink (core.sim_loop.Sink): preallocated messages filled from the stepper as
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
        self.msg_pitch = SprungPitch()
        self.msg_pitch.header.frame_id = "sprung_cg"
        self.msg_clock = Clock()
        self.loop: SimLoop | None = None  # bind() gives it
        self.publish_failures = 0
        self.nb = 0  # samples in the current batch
        self._last_warn = -math.inf

    def bind(self, stepper: Stepper, loop: SimLoop) -> None:
        """Fillers bound to ``stepper``, the constant fields set; health fields from ``loop``."""
        self.loop = loop
        self.fill_pitch = make_pitch_filler(stepper)
        self.fill_state = make_state_filler(stepper, self.params)
        self.batch = VehicleStateBatch()
        self.samples = [prepare_state_msg(VehicleState(), stepper, self.params)
                        for _ in range(self.batch_size)]
        self.batch.samples = list(self.samples)
        self.msg_state = prepare_state_msg(VehicleState(), stepper, self.params)

    def _fill(self, msg: VehicleState, k: int) -> None:
        lp = self.loop
        self.fill_state(msg, k, lp.stale_mask, lp.stale_road_steps, lp.stale_brake_steps,
                        lp.pressure_kpa, lp.demand_time_s)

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
        self.fill_pitch(self.msg_pitch, step)
        self._fill(self.samples[self.nb], step)

    def publish_pitch(self) -> None:
        self._publish(self.pub_pitch, self.msg_pitch, PITCH_TOPIC)

    def publish_rest(self, step: int) -> None:
        m = self.samples[self.nb]
        self.nb += 1
        if self.nb == self.batch_size:
            self.batch.header.stamp = m.header.stamp
            self._publish(self.pub_batch, self.batch, STATE_BATCH_TOPIC)
            self.nb = 0
        if self.state_every and step % self.state_every == 0:
            self._fill(self.msg_state, step)
            self._publish(self.pub_state, self.msg_state, STATE_TOPIC)
        if step % self.clock_every == 0:
            self._publish_clock(step)

    def _publish_clock(self, step: int) -> None:
        clock = self.msg_clock.clock
        clock.sec, clock.nanosec = stamp_from_step(step)
        self._publish(self.pub_clock, self.msg_clock, CLOCK_TOPIC)

    def finish(self, step: int) -> None:
        if not self.ok():
            return
        if self.nb:  # the partial batch
            self.batch.samples = self.samples[:self.nb]
            self.batch.header.stamp = self.samples[self.nb - 1].header.stamp
            self._publish(self.pub_batch, self.batch, STATE_BATCH_TOPIC)
            self.batch.samples = list(self.samples)
            self.nb = 0
        if step % self.clock_every:
            self._publish_clock(step)
        if self.state_every and step % self.state_every:
            self._fill(self.msg_state, step)
            self._publish(self.pub_state, self.msg_state, STATE_TOPIC)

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
