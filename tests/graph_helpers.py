"""Helpers of the node-graph tests and the graph benchmark.

Run as a script it is a separate subscriber PROCESS (``python tests/graph_helpers.py listen``):
it subscribes to /sprung/pitch (default or sensor-data QoS, or transient local as a declared
lockstep consumer reporting ConsumerProgress), records step, pitch, rate, acceleration, stamp
and the receipt wall time of every message, and writes them as JSON when it has ``--count``
messages, at ``--duration-s``, or at SIGINT. It prints ``listener: matched`` once a publisher is
matched, so a test can wait for it (never a fixed sleep).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))


def listen(argv: list[str] | None = None) -> int:
    import rclpy
    import rclpy.executors
    from rclpy.executors import ExternalShutdownException
    from rclpy.qos import qos_profile_sensor_data

    from pitch_msgs_pkg.msg import SprungPitch
    from pitch_sim_pkg.contract.topics import PITCH_TOPIC
    from pitch_sim_pkg.nodes.flow_client import FlowClient
    from pitch_sim_pkg.nodes.qos import stream_qos

    p = argparse.ArgumentParser()
    p.add_argument("--qos", choices=("default", "sensor", "consumer"), default="default")
    p.add_argument("--count", type=int, default=0, help="stop after this many messages (0: never)")
    p.add_argument("--duration-s", type=float, default=0.0, help="stop after this wall time once matched")
    p.add_argument("--consumer", default="", help="report progress under this name")
    p.add_argument("--out", required=True)
    p.add_argument("--nice", type=int, default=0, help="scheduling niceness (needs privileges < 0)")
    p.add_argument("--fifo", type=int, default=0, help="SCHED_FIFO priority (needs privileges)")
    p.add_argument("--dds-fifo", type=int, default=0,
                   help="SCHED_FIFO priority of its Fast DDS threads, as pitch_sim's readers do (0: none)")
    p.add_argument("--executor", choices=("single", "events"), default="single",
                   help="single: rclpy SingleThreadedExecutor (a default user node); events: the EventsExecutor")
    a = p.parse_args(argv)
    try:
        if a.nice:
            os.setpriority(os.PRIO_PROCESS, 0, a.nice)
        if a.fifo:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(a.fifo))
    except OSError as exc:
        print(f"listener: cannot raise the priority: {exc}", flush=True)

    steps, pitch, rate, accel, stamp_ns, recv_ns = [], [], [], [], [], []
    with rclpy.init():
        node = rclpy.create_node("graph_listener")
        if a.dds_fifo:  # its Fast DDS threads exist once the node does
            from pitch_sim_pkg.nodes.realtime import raise_dds_threads

            print(f"listener: {raise_dds_threads(a.dds_fifo)}", flush=True)
        if a.qos == "default":
            qos = 10
        elif a.qos == "sensor":
            qos = qos_profile_sensor_data
        else:
            qos = stream_qos(50000)  # /sprung/pitch is volatile; the vehicle waits for us
        # a declared lockstep consumer reports as every pitch_sim consumer does (one client)
        flow = FlowClient(node, a.consumer) if a.consumer else None
        now = time.time_ns

        def on_msg(m: SprungPitch) -> None:
            recv_ns.append(now())
            steps.append(m.step)
            pitch.append(m.pitch)
            rate.append(m.pitch_rate)
            accel.append(m.pitch_accel)
            stamp_ns.append(m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec)
            if flow is not None:
                flow.update(m.step)

        sub = node.create_subscription(SprungPitch, PITCH_TOPIC, on_msg, qos)
        matched_at = None
        # One persistent executor: rclpy.spin_once(node) adds and removes the node on every
        # call, which costs more than a message and makes a 1 kHz reader fall behind.
        if a.executor == "events":  # what every pitch_sim node uses (nodes/runner.py)
            from pitch_sim_pkg.nodes.runner import make_executor

            executor = make_executor()
        else:
            executor = rclpy.executors.SingleThreadedExecutor()
        executor.add_node(node)
        try:
            while rclpy.ok():
                executor.spin_once(timeout_sec=0.05)
                if matched_at is None and sub.get_publisher_count() > 0:
                    matched_at = time.monotonic()
                    print("listener: matched", flush=True)
                if a.count and len(steps) >= a.count:
                    break
                if a.duration_s and matched_at is not None and time.monotonic() - matched_at >= a.duration_s:
                    break
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
    with open(a.out, "w", encoding="utf-8") as fh:
        json.dump({"step": steps, "pitch": pitch, "pitch_rate": rate, "pitch_accel": accel,
                   "stamp_ns": stamp_ns, "recv_ns": recv_ns}, fh)
    print(f"listener: done, {len(steps)} messages", flush=True)
    return 0


def listener_cmd(out: str, *extra: str) -> list[str]:
    """The command line of a listener process writing to ``out``."""
    return [sys.executable, os.path.join(HERE, "graph_helpers.py"), "listen", "--out", out, *extra]


def load(out: str) -> dict:
    with open(out, encoding="utf-8") as fh:
        return json.load(fh)


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "listen":
        sys.exit(listen(sys.argv[2:]))
    print("usage: graph_helpers.py listen --out FILE [--qos default|sensor|consumer] ...", file=sys.stderr)
    sys.exit(2)


class InProcessNode:
    """rclpy in the test process: a node spun by a background thread (subscriptions, service
    clients). Use as a context manager after the ``ros_env`` fixture set the domain."""

    def __init__(self, name: str = "graph_test", events: bool = False) -> None:
        self.name = name
        self.events = events  # rclpy's EventsExecutor (the nodes' own, ~5x less CPU a message)

    def __enter__(self) -> "InProcessNode":
        import threading

        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(self.name, context=self.context)
        if self.events:
            from pitch_sim_pkg.nodes.runner import make_executor
            self.executor = make_executor(self.context)
        else:
            self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()
        return self

    def _spin(self) -> None:
        try:
            self.executor.spin()
        except Exception:  # noqa: BLE001 - shutdown
            pass

    def __exit__(self, *exc) -> None:
        self.executor.shutdown(timeout_sec=2.0)
        self.node.destroy_node()
        self.context.try_shutdown()
        self.thread.join(timeout=5.0)

    def wait_until(self, predicate, timeout_s: float, what: str) -> None:
        deadline = time.monotonic() + timeout_s
        while not predicate():
            if time.monotonic() > deadline:
                raise TimeoutError(f"timed out after {timeout_s} s waiting for {what}")
            time.sleep(0.02)

    def split_readers(self, prefix: str, timeout_s: float = 30.0) -> tuple:
        """For a process that splits its subscriptions over two DDS participants
        (nodes/participants.py), with this node publishing /sprung/pitch and /brake/command: the
        subscription infos of the nodes named ``prefix...`` on each, once both exist; asserts
        that they are two participants (GUID prefixes: an endpoint GID's first 12 bytes)."""
        from pitch_msgs_pkg.msg import BrakeCommand, SprungPitch

        self.node.create_publisher(SprungPitch, "/sprung/pitch", 10)
        self.node.create_publisher(BrakeCommand, "/brake/command", 10)

        def readers(topic: str) -> list:
            return [i for i in self.node.get_subscriptions_info_by_topic(topic)
                    if i.node_name.startswith(prefix)]

        self.wait_until(lambda: readers("/sprung/pitch") and readers("/brake/command"), timeout_s,
                        f"{prefix}'s subscriptions on /sprung/pitch and /brake/command")
        (pitch,), (brake,) = readers("/sprung/pitch"), readers("/brake/command")
        assert bytes(pitch.endpoint_gid[:12]) != bytes(brake.endpoint_gid[:12])
        return pitch, brake

    def call(self, srv_type, name: str, request, timeout_s: float = 10.0):
        """Call a service (waiting for it, bounded) and return the response."""
        client = self.node.create_client(srv_type, name)
        try:
            if not client.wait_for_service(timeout_sec=timeout_s):
                raise TimeoutError(f"service {name} not available within {timeout_s} s")
            future = client.call_async(request)
            self.wait_until(future.done, timeout_s, f"a response of {name}")
            return future.result()
        finally:
            self.node.destroy_client(client)
