"""metrics_node: online measures of batched samples equal the core's batch measures; with
``pitch_source = topic`` the pitch channel comes from /sprung/pitch."""

import json
import os

import numpy as np
import pytest

from graph_helpers import InProcessNode
from procs import RosProcess, temp_dir
from pitch_sim_pkg.contract.clock import stamp_from_step, stamp_to_s
from pitch_sim_pkg.contract.topics import (
    METRICS_TOPIC, PITCH_TOPIC, PROGRESS_TOPIC, STATE_BATCH_TOPIC)
from pitch_sim_pkg.nodes.qos import latched_qos

pytestmark = pytest.mark.ros

RIDE_KEYS = (("rms_vertical_accel", "rms_vertical"), ("rms_pitch_accel", "rms_pitch_accel"),
             ("dlc_front", "dlc_front"), ("dlc_rear", "dlc_rear"),
             ("rms_travel_front", "travel_front"), ("rms_travel_rear", "travel_rear"))
BRAKING_KEYS = ("peak_pitch", "peak_travel", "stop_time", "stop_distance", "max_decel")


def _columns(n: int, p) -> dict:
    """Random but plausible VehicleState columns of n samples: a stop from 20 m/s from 0.5 s."""
    rng = np.random.default_rng(11)
    t = np.arange(n) * 1e-3
    speed = np.maximum(20.0 - 8.0 * np.maximum(t - 0.5, 0.0), 0.0)
    cols = {
        "distance": np.cumsum(speed) * 1e-3, "speed": speed, "accel_x": np.gradient(speed, t),
        "bounce_accel": rng.normal(0, 0.3, n), "pitch_accel": rng.normal(0, 0.1, n),
        "pitch": np.cumsum(rng.normal(0, 1e-4, n)),
        "deflection_front": np.cumsum(rng.normal(0, 1e-4, n)),
        "deflection_rear": np.cumsum(rng.normal(0, 1e-4, n)),
        "tire_load_front": p.static_tire_front * (1 + rng.normal(0, 0.05, n)),
        "tire_load_rear": p.static_tire_rear * (1 + rng.normal(0, 0.05, n)),
    }
    return cols


def _batches(cols: dict, p, B: int) -> list:
    """The columns as VehicleStateBatch messages of B samples, brake demand at t = 0."""
    from pitch_msgs_pkg.msg import VehicleState, VehicleStateBatch

    n = len(cols["speed"])
    out = []
    for k0 in range(0, n, B):
        batch = VehicleStateBatch()
        for k in range(k0, k0 + B):
            s = VehicleState()
            s.step = k
            s.header.stamp.sec, s.header.stamp.nanosec = stamp_from_step(k)
            for name, arr in cols.items():
                setattr(s, name, float(arr[k]))
            s.tire_load_static_front, s.tire_load_static_rear = p.static_tire_front, p.static_tire_rear
            s.cg_to_front, s.cg_to_rear = p.Lf, p.Lr
            s.brake_demand_time = 0.0
            batch.samples.append(s)
        out.append(batch)
    return out


def _check_against_core(res: dict, cols: dict, p) -> None:
    """The node's summary has the core's ride and braking measures of ``cols`` (1e-9)."""
    from pitch_sim_pkg.core.braking_sim import braking_metrics
    from pitch_sim_pkg.core.ride_measures import ride_metrics_from_samples

    want = ride_metrics_from_samples(cols["bounce_accel"], cols["pitch_accel"], cols["tire_load_front"],
                                     cols["tire_load_rear"], cols["deflection_front"],
                                     cols["deflection_rear"], p)
    for mine, theirs in RIDE_KEYS:
        assert res["ride"][mine] == pytest.approx(want[theirs], rel=1e-9), mine
    t = np.arange(len(cols["speed"])) * 1e-3
    bm = braking_metrics(t, cols["speed"], cols["distance"], cols["pitch"], cols["deflection_front"],
                         cols["deflection_rear"], cols["accel_x"], 0.0, p)
    for key in BRAKING_KEYS:
        assert res["braking"][key] == pytest.approx(bm[key], rel=1e-9), key


def test_metrics_equal_core_measures_and_summary_at_shutdown(ros_env):
    from pitch_msgs_pkg.msg import ConsumerProgress, RideMetrics, VehicleStateBatch
    from pitch_sim_pkg.core.params import vehicle

    p = vehicle("I", "S1")
    n, B = 3000, 50
    cols = _columns(n, p)
    d = temp_dir()
    summary = os.path.join(d, "summary.json")
    args = ["metrics_node", "--ros-args", "-p", f"summary_json:={summary}", "-p",
            "consumer_name:=metrics_node", "-p", "window_s:=1.0"]
    got, acks = [], []
    with InProcessNode("metrics_test") as tn, RosProcess(args, env=ros_env) as metrics:
        tn.node.create_subscription(RideMetrics, METRICS_TOPIC, got.append, 100)
        tn.node.create_subscription(ConsumerProgress, PROGRESS_TOPIC, acks.append, 100)
        pub = tn.node.create_publisher(VehicleStateBatch, STATE_BATCH_TOPIC, latched_qos(200))
        tn.wait_until(lambda: pub.get_subscription_count() > 0, 30, "metrics_node to subscribe")
        for batch in _batches(cols, p, B):
            pub.publish(batch)
        tn.wait_until(lambda: acks and acks[-1].last_step == n - 1, 30, "progress of the last step")
        tn.wait_until(lambda: got and stamp_to_s(got[-1].header.stamp) >= 2.9 - 1e-9, 30,
                      "RideMetrics up to the last 0.1 s of simulation time")
        assert metrics.stop() == 0
    assert acks[-1].consumer == "metrics_node"
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in got]
    assert np.allclose(np.diff(stamps), 0.1)  # every 100 samples of simulation time
    res = json.load(open(summary))
    assert res["samples"] == n and res["samples_missed"] == 0
    assert "pitch_samples_missed" not in res  # pitch_source = batch
    _check_against_core(res, cols, p)
    assert "run summary" in metrics.output and "stop time" in metrics.output


def test_pitch_source_topic_takes_the_pitch_from_sprung_pitch(ros_env):
    """Batches carry a wrong pitch channel (half the true one), /sprung/pitch the true one,
    each batch sent BEFORE its pitch samples, one pitch sample never sent: the node waits for
    /sprung/pitch, measures its values, and uses (and counts) the batch's copy for the lost one."""
    from pitch_msgs_pkg.msg import ConsumerProgress, SprungPitch, VehicleStateBatch
    from pitch_sim_pkg.core.params import vehicle

    p = vehicle("I", "S1")
    n, B, lost = 3000, 50, 1234
    cols = _columns(n, p)
    wrong = dict(cols, pitch=0.5 * cols["pitch"], pitch_accel=0.5 * cols["pitch_accel"])
    d = temp_dir()
    summary = os.path.join(d, "summary.json")
    args = ["metrics_node", "--ros-args", "-p", f"summary_json:={summary}", "-p",
            "consumer_name:=metrics_node", "-p", "pitch_source:=topic"]
    acks = []
    with InProcessNode("metrics_topic_test") as tn, RosProcess(args, env=ros_env) as metrics:
        tn.node.create_subscription(ConsumerProgress, PROGRESS_TOPIC, acks.append, 100)
        pub = tn.node.create_publisher(VehicleStateBatch, STATE_BATCH_TOPIC, latched_qos(200))
        pub_pitch = tn.node.create_publisher(SprungPitch, PITCH_TOPIC, latched_qos(n))
        tn.wait_until(lambda: pub.get_subscription_count() > 0 and pub_pitch.get_subscription_count() > 0,
                      30, "metrics_node to subscribe to both topics")
        m = SprungPitch()
        for k0, batch in zip(range(0, n, B), _batches(wrong, p, B)):
            pub.publish(batch)
            for k in range(k0, k0 + B):
                if k != lost:
                    m.step = k
                    m.header.stamp.sec, m.header.stamp.nanosec = stamp_from_step(k)
                    m.pitch, m.pitch_accel = float(cols["pitch"][k]), float(cols["pitch_accel"][k])
                    pub_pitch.publish(m)
        tn.wait_until(lambda: acks and acks[-1].last_step == n - 1, 30, "progress of the last step")
        assert metrics.stop() == 0
    res = json.load(open(summary))
    assert res["samples"] == n and res["samples_missed"] == 0
    assert res["pitch_samples_missed"] == 1
    assert f"no /sprung/pitch sample for step {lost}: using the batch's copy" in metrics.output
    used = dict(cols)
    for key in ("pitch", "pitch_accel"):
        used[key] = cols[key].copy()
        used[key][lost] = wrong[key][lost]
    _check_against_core(res, used, p)


def test_pitch_source_topic_through_the_graph_equals_batch(braking_lockstep_run, braking_lockstep_listened):
    """Lockstep braking: the vehicle's flow control covers /sprung/pitch through the metrics
    node's progress (the last step received on BOTH topics), so no recording is needed and
    every sample gets its /sprung/pitch value: the same summary as pitch_source = batch."""
    # pitch_source = batch (the default): the shared lockstep braking run's summary (recorded;
    # lockstep makes the metrics the same with or without the recorder, test_replay uses them)
    _, live = braking_lockstep_run
    batch = live["metrics"]
    assert "pitch_samples_missed" not in batch  # it is the batch source's summary
    # pitch_source = topic, no recorder: the run shared with test_graph (a listening consumer too)
    topic = dict(braking_lockstep_listened[0]["metrics"])
    assert topic.pop("pitch_samples_missed") == 0
    assert topic["samples_missed"] == 0 and batch["samples_missed"] == 0
    assert batch["samples"] > 10_000  # the whole stop (about 15 s)
    assert topic == batch


class _CountingLogger:
    """A stand-in for the node's rclpy logger: the lines it was asked to log, per level."""

    def __init__(self) -> None:
        self.lines: list[tuple[str, str]] = []

    def __getattr__(self, level: str):
        return lambda text, **_kw: self.lines.append((level, text))


def test_a_lost_pitch_sample_per_step_costs_no_log_call_per_step(ros_domain):
    """Found 2026-12-23: every batch sample without its /sprung/pitch sample called rclpy's
    throttled warning, ~375 us a call though suppressed; a metrics node restarted mid-run (5 s
    of batch history without their pitch) fell behind a 1 kHz vehicle on a slow host for good.
    In process, no DDS traffic: a later /sprung/pitch step first, so every batch sample's pitch
    is lost; the node must count all of them and ask its logger at most once a second."""
    import time

    import rclpy
    from pitch_sim_pkg.core.params import vehicle
    from pitch_sim_pkg.nodes.metrics_node import MetricsNode

    p = vehicle("I", "S1")
    n = 3000
    context = rclpy.Context()
    rclpy.init(args=["--ros-args", "-p", "pitch_source:=topic"], context=context)
    try:
        node = MetricsNode(context=context)
        log = _CountingLogger()
        node.get_logger = lambda: log
        later = type("Pitch", (), {"step": n + 10, "pitch": 0.0, "pitch_accel": 0.0})
        node._on_pitch(later)
        t0 = time.monotonic()
        for batch in _batches(_columns(n, p), p, 50):
            node._on_batch(batch.samples)
        elapsed = time.monotonic() - t0
        node.destroy_node()
    finally:
        context.try_shutdown()
    assert node.pitch_missed == n
    missed = [t for lvl, t in log.lines if "no /sprung/pitch sample" in t]
    assert 1 <= len(missed) <= 1 + elapsed, f"{len(missed)} lines in {elapsed:.2f} s"
