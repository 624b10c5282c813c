"""metrics_node: online measures of batched samples equal the core's batch measures."""

import json
import os

import numpy as np
import pytest

from graph_helpers import InProcessNode
from procs import RosProcess, temp_dir

pytestmark = pytest.mark.ros


def test_metrics_equal_core_measures_and_summary_at_shutdown(ros_env):
    from pitch_msgs_pkg.msg import ConsumerProgress, RideMetrics, VehicleState, VehicleStateBatch
    from pitch_sim_pkg.core.braking_sim import braking_metrics
    from pitch_sim_pkg.core.params import vehicle
    from pitch_sim_pkg.core.ride_measures import ride_metrics_from_samples
    from pitch_sim_pkg.nodes import conversions as cv

    p = vehicle("I", "S1")
    n, B = 3000, 50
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
    d = temp_dir()
    summary = os.path.join(d, "summary.json")
    args = ["metrics_node", "--ros-args", "-p", f"summary_json:={summary}", "-p",
            "consumer_name:=metrics_node", "-p", "window_s:=1.0"]
    got, acks = [], []
    with InProcessNode("metrics_test") as tn, RosProcess(args, env=ros_env) as metrics:
        tn.node.create_subscription(RideMetrics, cv.METRICS_TOPIC, got.append, 100)
        tn.node.create_subscription(ConsumerProgress, cv.PROGRESS_TOPIC, acks.append, 100)
        pub = tn.node.create_publisher(VehicleStateBatch, cv.STATE_BATCH_TOPIC, cv.latched_qos(200))
        tn.wait_until(lambda: pub.get_subscription_count() > 0, 30, "metrics_node to subscribe")
        for k0 in range(0, n, B):
            batch = VehicleStateBatch()
            for k in range(k0, k0 + B):
                s = VehicleState()
                s.step = k
                s.header.stamp.sec, s.header.stamp.nanosec = cv.stamp_from_step(k)
                for name, arr in cols.items():
                    setattr(s, name, float(arr[k]))
                s.tire_load_static_front, s.tire_load_static_rear = p.static_tire_front, p.static_tire_rear
                s.cg_to_front, s.cg_to_rear = p.Lf, p.Lr
                s.brake_demand_time = 0.0
                batch.samples.append(s)
            pub.publish(batch)
        tn.wait_until(lambda: acks and acks[-1].last_step == n - 1, 30, "progress of the last step")
        tn.wait_until(lambda: got and cv.stamp_to_s(got[-1].header.stamp) >= 2.9 - 1e-9, 30,
                      "RideMetrics up to the last 0.1 s of simulation time")
        assert metrics.stop() == 0
    assert acks[-1].consumer == "metrics_node"
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in got]
    assert np.allclose(np.diff(stamps), 0.1)  # every 100 samples of simulation time
    res = json.load(open(summary))
    assert res["samples"] == n and res["samples_missed"] == 0
    want = ride_metrics_from_samples(cols["bounce_accel"], cols["pitch_accel"], cols["tire_load_front"],
                                     cols["tire_load_rear"], cols["deflection_front"],
                                     cols["deflection_rear"], p)
    r = res["ride"]
    for mine, theirs in (("rms_vertical_accel", "rms_vertical"), ("rms_pitch_accel", "rms_pitch_accel"),
                         ("dlc_front", "dlc_front"), ("dlc_rear", "dlc_rear"),
                         ("rms_travel_front", "travel_front"), ("rms_travel_rear", "travel_rear")):
        assert r[mine] == pytest.approx(want[theirs], rel=1e-9), mine
    bm = braking_metrics(t, speed, cols["distance"], cols["pitch"], cols["deflection_front"],
                         cols["deflection_rear"], cols["accel_x"], 0.0, p)
    b = res["braking"]
    for key in ("peak_pitch", "peak_travel", "stop_time", "stop_distance", "max_decel"):
        assert b[key] == pytest.approx(bm[key], rel=1e-9), key
    assert "run summary" in metrics.output and "stop time" in metrics.output
