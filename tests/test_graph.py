"""The node graph through real processes over DDS: lockstep = library, realtime tracking,
stale inputs when a node dies, the launcher's fail-fast."""

import json
import os
import re
import signal
import time

import numpy as np
import pytest

from graph_helpers import InProcessNode, listener_cmd, load
from procs import RosProcess, graph_children as _children, temp_dir
from pitch_sim_pkg.contract.clock import stamp_to_s
from pitch_sim_pkg.contract.topics import METRICS_TOPIC, STATE_TOPIC

pytestmark = pytest.mark.ros


def test_lockstep_braking_equals_the_library(braking_lockstep_listened):
    from pitch_sim_pkg.core.brake_actuation import BrakeActuation
    from pitch_sim_pkg.core.braking_sim import simulate_stop
    from pitch_sim_pkg.core.params import vehicle

    # pitch-graph braking --mode lockstep --no-record with a declared consumer listening (its own
    # process) and metrics_node's pitch from /sprung/pitch: shared with test_metrics_node
    run, r = braking_lockstep_listened
    lib = simulate_stop(vehicle("I", "S1"), BrakeActuation(), initial_speed_mps=100 / 3.6)
    want = lib.metrics()
    got = run["metrics"]["braking"]
    for key in ("peak_pitch", "peak_travel", "travel_front", "travel_rear", "stop_time",
                "stop_distance", "max_decel"):
        assert got[key] == pytest.approx(want[key], rel=1e-9), key
    steps = np.array(r["step"])
    n = len(lib)
    assert steps.tolist() == list(range(n)), "every sample 0..stop, once, in order"
    for key in ("pitch", "pitch_rate", "pitch_accel"):
        np.testing.assert_allclose(r[key], lib.columns[key], rtol=1e-9, atol=1e-15, err_msg=key)
    vt = run["vehicle_timing"]
    print(f"lockstep braking: {n} steps, {vt['rtf']:.2f}x real time")


def test_lockstep_ride_equals_the_library_ride_stepper(ros_env):
    import yaml

    from pitch_sim_pkg.core.params import vehicle
    from pitch_sim_pkg.core.ride_measures import ride_metrics_from_samples
    from pitch_sim_pkg.core.ride_sim import RideStepper
    from pitch_sim_pkg.core.road import road_spec, synthesize

    d = temp_dir()
    summary = os.path.join(d, "summary.json")
    with RosProcess(["pitch-graph", "ride", "--mode", "lockstep", "--duration-s", "3", "--no-record",
                     "--quiet", "--summary-json", summary, "--run-dir", d], env=ros_env) as graph:
        assert graph.wait(timeout_s=120) == 0, graph.output[-3000:]
    res = json.load(open(summary))
    length = yaml.safe_load(open(os.path.join(d, "params.yaml")))["road_profile_node"]["ros__parameters"]["length_m"]
    p = vehicle("I", "S1")
    s = RideStepper(p, 1e-3, synthesize(road_spec("B"), length, 0.05, 0), 70 / 3.6)
    names = ("bounce_accel", "pitch_accel", "tire_load_front", "tire_load_rear",
             "deflection_front", "deflection_rear")
    rows = [[getattr(s, n) for n in names]]
    for _ in range(3000):
        s.step()
        rows.append([getattr(s, n) for n in names])
    want = ride_metrics_from_samples(*np.array(rows).T, p)
    got = res["metrics"]["ride"]
    assert res["metrics"]["samples"] == 3001
    for mine, theirs in (("rms_vertical_accel", "rms_vertical"), ("rms_pitch_accel", "rms_pitch_accel"),
                         ("dlc_front", "dlc_front"), ("dlc_rear", "dlc_rear"),
                         ("rms_travel_front", "travel_front"), ("rms_travel_rear", "travel_rear")):
        assert got[mine] == pytest.approx(want[theirs], rel=1e-9), mine


def test_realtime_12s_tracks_wall_time(ros_env):
    d = temp_dir()
    out, summary = os.path.join(d, "pitch.json"), os.path.join(d, "summary.json")
    cmd = ["pitch-graph", "ride", "--mode", "realtime", "--duration-s", "12", "--no-record",
           "--quiet", "--summary-json", summary, "--run-dir", d]
    with RosProcess(listener_cmd(out, "--qos", "default", "--duration-s", "60"), env=ros_env) as listener:
        with RosProcess(cmd, env=ros_env) as graph:
            assert graph.wait(timeout_s=90) == 0, graph.output[-3000:]
        listener.stop()
    r = load(out)
    stamps = np.array(r["stamp_ns"]) * 1e-9
    recv = np.array(r["recv_ns"]) * 1e-9
    # Drift of simulated against wall time, seen from another process: the smallest
    # receipt - stamp offset (queueing delays filtered out) over the first and the last second.
    sel = stamps >= 1.0
    stamps, recv = stamps[sel], recv[sel]
    first, last = stamps < stamps[0] + 1.0, stamps > stamps[-1] - 1.0
    sim_span = stamps[-1] - stamps[0]
    drift = np.min(recv[last] - stamps[last]) - np.min(recv[first] - stamps[first])
    wall_span = sim_span + drift
    vt = json.load(open(summary))["vehicle_timing"]
    print(f"realtime 12 s: sim {sim_span:.4f} s over wall {wall_span:.4f} s "
          f"(ratio {sim_span / wall_span:.5f}); vehicle: RTF {vt['rtf']:.5f}, "
          f"{vt['missed']} of {vt['published']} steps published > 1 ms after their deadline "
          f"({vt['within_deadline_pct']:.2f} % within), lateness p50/p99/max "
          f"{vt['lateness_p50_us']:.0f}/{vt['lateness_p99_us']:.0f}/{vt['lateness_max_us']:.0f} us")
    assert sim_span > 9.0
    assert abs(sim_span / wall_span - 1.0) < 0.01
    assert abs(vt["rtf"] - 1.0) < 0.01
    assert vt["steps"] == 12000


#: A brake demand that never comes in the run, but finite: the vehicle's state shows it
#: (brake_demand_time) once the brake command reached the vehicle (NaN before).
NEVER_S = 1.0e6


def _stale_graph(ros_env, d):
    """vehicle + road + brake + metrics, started one by one (no launcher: it would stop the
    graph when a node dies), realtime, 36 km/h on a class B road, no brake demand."""
    params = os.path.join(d, "params.yaml")
    with open(params, "w") as fh:
        fh.write("""
vehicle_node:
  ros__parameters: {mode: realtime, model: eq20, initial_speed_kmh: 36.0, end: none}
road_profile_node:
  ros__parameters: {road: B, look_ahead_m: 12.0, segment_length_m: 2.0, length_m: 2000.0}
brake_node:
  ros__parameters: {demand_time_s: %r, lease_s: 0.5}
metrics_node:
  ros__parameters: {publish_rate_hz: 20.0}
""" % NEVER_S)
    ros_args = ["--ros-args", "--params-file", params]
    return {name: RosProcess([name] + ros_args, env=ros_env)
            for name in ("road_profile_node", "brake_node", "metrics_node", "vehicle_node")}


def test_killing_brake_or_road_node_is_flagged_and_reported(ros_env):
    from pitch_msgs_pkg.msg import RideMetrics, VehicleState

    d = temp_dir()
    procs = _stale_graph(ros_env, d)
    got: list = []
    states: list = []
    try:
        with InProcessNode("stale_test") as t:
            t.node.create_subscription(RideMetrics, METRICS_TOPIC, got.append, 100)
            t.node.create_subscription(VehicleState, STATE_TOPIC, lambda m: states.append(m), 100)
            t.wait_until(lambda: len(got) > 5, 60, "RideMetrics")
            # Both inputs reached the vehicle before they are killed (discovery may take a few
            # seconds under load; an input never received is not stale, it is absent).
            t.wait_until(lambda: states and states[-1].brake_demand_time == NEVER_S
                         and states[-1].road_front != 0.0, 60, "the brake command and the road at the vehicle")
            assert got[-1].stale_brake_steps == 0 and got[-1].stale_road_steps == 0
            procs["brake_node"].kill()
            t.wait_until(lambda: got[-1].stale_brake_steps > 0, 20, "stale brake steps reported")
            m = got[-1]
            procs["road_profile_node"].kill()
            t.wait_until(lambda: got[-1].stale_road_steps > 0, 20, "stale road steps reported")
            # the vehicle keeps stepping: simulation time keeps advancing
            t0 = stamp_to_s(got[-1].header.stamp)
            t.wait_until(lambda: stamp_to_s(got[-1].header.stamp) > t0 + 1.0, 20, "time advancing")
            assert got[-1].stale_brake_steps > m.stale_brake_steps
            # nothing lost after start-up (a late-matched first batch is counted, not hidden)
            assert got[-1].samples_missed == m.samples_missed
        v = procs["vehicle_node"]
        v.wait_for(r"brake command stale since", timeout_s=5)
        v.wait_for(r"road stale: front axle", timeout_s=5)
        assert v.proc.poll() is None
    finally:
        for p in procs.values():
            p.stop()


def test_launcher_fails_fast_naming_the_dead_node(ros_env):
    with RosProcess(["pitch-graph", "braking", "--no-record"], env=ros_env) as graph:
        graph.wait_for(r"\[vehicle_node\].*vehicle I S1", timeout_s=60)
        kids = _children(graph.proc.pid)
        assert "brake_node" in kids, kids
        os.kill(kids["brake_node"], signal.SIGKILL)
        t0 = time.monotonic()
        rc = graph.wait(timeout_s=30)
    assert rc == 1
    assert "node brake_node died" in graph.output
    assert time.monotonic() - t0 < 20
    # the others were stopped, not orphaned
    for name, pid in kids.items():
        assert not os.path.exists(f"/proc/{pid}") or open(f"/proc/{pid}/stat").read().split()[2] == "Z", name


def test_launcher_forwards_ctrl_c_and_stops_the_nodes(ros_env):
    with RosProcess(["pitch-graph", "braking", "--no-record"], env=ros_env) as graph:
        graph.wait_for(r"\[vehicle_node\].*vehicle I S1", timeout_s=60)
        kids = _children(graph.proc.pid)
        assert set(kids) >= {"vehicle_node", "brake_node", "road_profile_node", "metrics_node"}, kids
        graph.interrupt()  # SIGINT to the launcher only: the nodes run in their own sessions
        rc = graph.wait(timeout_s=40)
    assert rc == 130
    assert "interrupted; stopping the graph" in graph.output
    assert "run summary" in graph.output  # the metrics node ended cleanly and summarized
    out = graph.output
    assert "Traceback" not in out, out[max(0, out.find("Traceback") - 300):][:4000]
    for name, pid in kids.items():
        assert not os.path.exists(f"/proc/{pid}") or open(f"/proc/{pid}/stat").read().split()[2] == "Z", name


@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="needs two CPUs")
def test_realtime_cpu_isolation_pins_the_stepping_thread_alone(ros_env):
    """vehicle_node.cpu = -2 under pitch-graph: the stepping thread alone on the last CPU, the
    vehicle's other threads and every other node on the remaining CPUs."""
    allowed = os.sched_getaffinity(0)
    cpu = max(allowed)
    with RosProcess(["pitch-graph", "ride", "--mode", "realtime", "--duration-s", "30", "--no-record",
                     "--set", "vehicle_node.cpu=-2"], env=ros_env) as graph:
        graph.wait_for(rf"stepping thread alone on CPU {cpu} ", timeout_s=60)
        nodes = _children(graph.proc.pid)
        vehicle = nodes.pop("vehicle_node")
        assert len(nodes) == 3, nodes
        assert os.sched_getaffinity(vehicle) == {cpu}  # the main (stepping) thread
        others = [int(t) for t in os.listdir(f"/proc/{vehicle}/task") if int(t) != vehicle]
        assert others and all(os.sched_getaffinity(t) == allowed - {cpu} for t in others)
        for name, pid in nodes.items():
            assert os.sched_getaffinity(pid) == allowed - {cpu}, name
        assert os.sched_getaffinity(graph.proc.pid) == allowed - {cpu}  # the launcher itself
        graph.interrupt()
        assert graph.wait(timeout_s=60) in (0, 130), graph.output[-3000:]


def _fifo_priorities(pid: int) -> dict[int, tuple[str, int]]:
    """Each thread of ``pid``: (name, its SCHED_FIFO priority or 0)."""
    out = {}
    for t in os.listdir(f"/proc/{pid}/task"):
        fifo = os.sched_getscheduler(int(t)) == os.SCHED_FIFO
        name = open(f"/proc/{pid}/task/{t}/comm", encoding="utf-8").read().strip()
        out[int(t)] = (name, os.sched_getparam(int(t)).sched_priority if fifo else 0)
    return out


def test_realtime_fifo_for_the_stepping_thread_and_the_others_below(ros_env):
    """fifo_priority 10 (the default): under pitch-graph too, the stepping thread at SCHED_FIFO
    10 and every other thread of the vehicle (the executor's, Fast DDS's: they hold the GIL and
    the writers' locks it needs) at 9; a reader's (the metrics node's) Fast DDS threads at
    SCHED_FIFO 1, its own at normal scheduling (pitch-graph's realtime PITCH_SIM_DDS_FIFO)."""
    with RosProcess(["pitch-graph", "ride", "--mode", "realtime", "--duration-s", "30", "--no-record",
                     "--set", "vehicle_node.cpu=-1"], env=ros_env) as graph:
        graph.wait_for(r"\[vehicle_node\].*vehicle I S1", timeout_s=60)
        vehicle = _children(graph.proc.pid)["vehicle_node"]
        deadline = time.monotonic() + 30  # run() raises the priorities once its inputs are set up
        while not re.search(r"stepping thread at SCHED_FIFO 10, its (\d+) other threads", graph.output):
            if "could not raise the scheduling priority" in graph.output:
                pytest.skip("no privileges for SCHED_FIFO here")
            assert time.monotonic() < deadline, graph.output[-3000:]
            time.sleep(0.05)
        said = int(re.search(r"its (\d+) other threads", graph.output).group(1))
        prio = {t: p for t, (_, p) in _fifo_priorities(vehicle).items()}
        metrics = graph.wait_for(r"\[metrics_node\].*: (\d+) DDS threads at SCHED_FIFO 1", timeout_s=30)
        reader = _fifo_priorities(_children(graph.proc.pid)["metrics_node"])
        graph.interrupt()
        assert graph.wait(timeout_s=60) in (0, 130), graph.output[-3000:]
    assert prio.pop(vehicle) == 10, prio
    assert set(prio.values()) == {9} and len(prio) >= said >= 2, prio
    dds = {t: p for t, (name, p) in reader.items() if name.startswith("dds.")}
    assert set(dds.values()) == {1} and len(dds) >= int(metrics.group(1)) >= 2, reader
    assert {p for t, (name, p) in reader.items() if t not in dds} == {0}, reader
