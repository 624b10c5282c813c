"""Test publisher for the recorder tests: pitch_sim topics at 1 kHz with step numbers.

    python recorder_pub.py --steps N [--batch 10] [--wait-subs 1] [--linger-s 1.0]

Publishes, every 1 ms of wall time (absolute deadlines), a SprungPitch on /sprung/pitch, a
VehicleState on /vehicle/state and a rosgraph Clock on /clock, and every `--batch` steps a
VehicleStateBatch on /vehicle/state_batch. It first waits until every publisher has `--wait-subs`
subscribers, then prints "published TOPIC COUNT" lines and "done" when finished (after keeping
its writers `--linger-s` for reliable readers to catch up). `--steps 0` runs until SIGINT.
"""

from __future__ import annotations

import argparse
import signal
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from pitch_msgs_pkg.msg import SprungPitch, VehicleState, VehicleStateBatch


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--steps", type=int, default=1000)
    p.add_argument("--batch", type=int, default=10)
    p.add_argument("--wait-subs", type=int, default=1)
    p.add_argument("--rate-hz", type=float, default=1000.0, help="steps per second")
    p.add_argument("--linger-s", type=float, default=1.0,
                   help="how long the writers stay after the last step (0: no reader to wait for)")
    args = p.parse_args()
    stop = {"flag": False}
    with rclpy.init():
        signal.signal(signal.SIGINT, lambda *a: stop.update(flag=True))
        node = rclpy.create_node("recorder_test_pub")
        # The vehicle node's profiles: the per-step streams reliable + transient local (a reader
        # matched mid-stream still gets every sample since), /clock reliable + volatile.
        qos = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        pubs = {
            "/sprung/pitch": node.create_publisher(SprungPitch, "/sprung/pitch", latched),
            "/vehicle/state": node.create_publisher(VehicleState, "/vehicle/state", latched),
            "/vehicle/state_batch": node.create_publisher(VehicleStateBatch,
                                                          "/vehicle/state_batch", latched),
            "/clock": node.create_publisher(Clock, "/clock", qos),
        }
        deadline = time.monotonic() + 30.0
        while any(pub.get_subscription_count() < args.wait_subs for pub in pubs.values()):
            if time.monotonic() > deadline:
                print("timeout waiting for subscribers", flush=True)
                return 1
            rclpy.spin_once(node, timeout_sec=0.02)
        counts = dict.fromkeys(pubs, 0)
        pitch, state, clock = SprungPitch(), VehicleState(), Clock()
        state.header.frame_id = pitch.header.frame_id = "sprung_cg"
        batch: list[VehicleState] = []
        t0 = time.monotonic()
        # Step k is due at wall time t0_ns + k / rate: a test can tell when a step was published.
        print(f"matched t0_ns={time.time_ns()}", flush=True)
        k = 0
        while not stop["flag"] and (args.steps == 0 or k < args.steps):
            due = t0 + k / args.rate_hz
            wait = due - time.monotonic()
            if wait > 0.0015:
                time.sleep(wait - 0.001)
            while time.monotonic() < due:
                pass
            ns = k * 1_000_000
            sec, nsec = divmod(ns, 1_000_000_000)
            for m in (pitch.header.stamp, state.header.stamp, clock.clock):
                m.sec, m.nanosec = sec, nsec
            pitch.step = state.step = k
            pitch.pitch = state.pitch = 1e-5 * k
            state.speed = 27.0
            pubs["/sprung/pitch"].publish(pitch)
            pubs["/vehicle/state"].publish(state)
            pubs["/clock"].publish(clock)
            counts["/sprung/pitch"] += 1
            counts["/vehicle/state"] += 1
            counts["/clock"] += 1
            sample = VehicleState()
            sample.header.stamp.sec, sample.header.stamp.nanosec = sec, nsec
            sample.step, sample.pitch, sample.speed = k, state.pitch, 27.0
            batch.append(sample)
            if len(batch) == args.batch:
                msg = VehicleStateBatch()
                msg.header.stamp = sample.header.stamp
                msg.samples = batch
                pubs["/vehicle/state_batch"].publish(msg)
                counts["/vehicle/state_batch"] += 1
                batch = []
            k += 1
        for topic, n in counts.items():
            print(f"published {topic} {n}", flush=True)
        # Keep the writers alive while reliable readers catch up.
        end = time.monotonic() + args.linger_s
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
        print("done", flush=True)
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except (KeyboardInterrupt, ExternalShutdownException):
        sys.exit(0)
