"""vehicle_node as users start it: alone, at its defaults, publishing /sprung/pitch at 1 kHz."""

import os
import time

import numpy as np
import pytest

from graph_helpers import InProcessNode, listener_cmd, load
from procs import RosProcess, temp_dir
from pitch_sim_pkg.contract.topics import PITCH_TOPIC, PROGRESS_TOPIC
from pitch_sim_pkg.nodes.qos import control_qos, stream_qos

pytestmark = pytest.mark.ros


def test_alone_publishes_1khz_to_default_and_sensor_qos_subscribers(ros_env):
    d = temp_dir()
    out_default, out_sensor = os.path.join(d, "default.json"), os.path.join(d, "sensor.json")
    with RosProcess(listener_cmd(out_default, "--qos", "default", "--count", "3000", "--fifo", "20"), env=ros_env) as ld, \
         RosProcess(listener_cmd(out_sensor, "--qos", "sensor", "--count", "1000", "--fifo", "20"), env=ros_env) as ls, \
         RosProcess(["vehicle_node"], env=ros_env) as vehicle:
        vehicle.wait_for(r"no road publisher on /road/profile: running on a flat road", timeout_s=30)
        vehicle.wait_for(r"no brake publisher on /brake/command: no brake", timeout_s=5)
        assert ld.wait(timeout_s=60) == 0
        assert ls.wait(timeout_s=30) == 0
        assert vehicle.proc.poll() is None, "vehicle_node must run until stopped"
    assert vehicle.output.count("no road publisher") == 1  # said once
    for out in (out_default, out_sensor):
        r = load(out)
        steps = np.array(r["step"])
        assert steps.size >= 1000
        assert np.all(np.diff(steps) >= 1)  # in order
        got = steps.size / (steps[-1] - steps[0] + 1)
        print(f"{os.path.basename(out)}: {steps.size} messages, {100 * got:.2f} % of the steps in their span")
        if out == out_default:
            # reliable writer, but a default reader keeps only 10 messages: a Python reader
            # stalled > 10 ms by the loaded machine drops the oldest (TOOLCHAIN.md); the
            # listeners run SCHED_FIFO (as the vehicle may), so other jobs starve them less
            assert got > 0.85  # 0.906 seen once in a fresh-clone make test on a noisy host
        # stamped with simulation time: step k at exactly k ms
        assert np.all(np.array(r["stamp_ns"]) == steps * 1_000_000)
    r = load(out_default)
    steps, recv = np.array(r["step"]), np.array(r["recv_ns"]) * 1e-9
    rate = (steps[-1] - steps[0]) / (recv[-1] - recv[0])
    print(f"received {steps.size} messages at {rate:.1f} Hz")
    assert 950.0 < rate < 1050.0
    # cruising at its defaults: flat road, no brake -> stays at static equilibrium
    assert np.max(np.abs(r["pitch"])) < 1e-9


@pytest.mark.parametrize("args, text", [
    (["ms:=-1.0"], "ms = -1"), (["config:=IV"], "unknown configuration"),
    (["mode:=fast"], "mode = 'fast' is not allowed"),
    # a sampled topic's period longer than the lead: a consumer counting it would wait forever
    (["mode:=lockstep", "consumers:=recorder", "max_lead_steps:=15"],
     "state_rate_hz = 50 is a message every 20 steps, more than max_lead_steps = 15")])
def test_bad_start_up_value_exits_2_with_one_line(ros_env, args, text):
    ros_args = [a for arg in args for a in ("-p", arg)]
    with RosProcess(["vehicle_node", "--ros-args", *ros_args], env=ros_env) as p:
        rc = p.wait(timeout_s=30)
    assert rc == 2
    lines = [line for line in p.output.splitlines() if line.strip()]
    assert any(text in line for line in lines), p.output
    assert "Traceback" not in p.output


def test_lockstep_garbage_progress_is_rejected_and_cannot_open_the_gate(ros_env):
    """A declared consumer's ack far ahead of the vehicle (2**64-1) is rejected and counted; the
    vehicle stays max_lead_steps ahead of the last honest ack until honest acks come."""
    from pitch_msgs_pkg.msg import ConsumerProgress, SprungPitch


    lead, n = 50, 200
    timing = os.path.join(temp_dir(), "timing.json")
    args = ["vehicle_node", "--ros-args", "-p", "mode:=lockstep", "-p", "consumers:=probe",
            "-p", f"max_lead_steps:={lead}", "-p", "batch_size:=10", "-p", "clock_every_steps:=10",
            "-p", "state_rate_hz:=50.0", "-p", "road_input:=flat", "-p", "brake_input:=none",
            "-p", "end:=duration", "-p", f"duration_s:={n / 1000}", "-p", f"timing_json:={timing}"]
    steps: list[int] = []
    with InProcessNode("progress_probe") as t, RosProcess(args, env=ros_env) as vehicle:
        t.node.create_subscription(SprungPitch, PITCH_TOPIC, lambda m: steps.append(m.step),
                                   stream_qos(lead + 100))
        pub = t.node.create_publisher(ConsumerProgress, PROGRESS_TOPIC, control_qos(10))
        ack = ConsumerProgress(consumer="probe", last_step=2**64 - 1)
        # no sample before the declared consumer is ready (step 0), then the first lead
        ready = ConsumerProgress(consumer="probe", last_step=0)
        deadline = time.monotonic() + 30
        while not steps:
            assert time.monotonic() < deadline, vehicle.output[-2000:]
            pub.publish(ready)
            time.sleep(0.05)  # the re-send period of a consumer
        assert min(steps) == 0
        t.wait_until(lambda: steps and max(steps) == lead, 30, f"step {lead} (the first lead)")
        deadline = time.monotonic() + 30
        while "ignoring progress from 'probe' at step 18446744073709551615" not in vehicle.output:
            assert time.monotonic() < deadline, vehicle.output[-2000:]
            pub.publish(ack)
            time.sleep(0.05)  # the re-send period of a consumer, as the real ones do
        assert max(steps) == lead and vehicle.proc.poll() is None  # the gate held
        while vehicle.proc.poll() is None:  # honest acks from now on
            assert time.monotonic() < deadline + 30, vehicle.output[-2000:]
            pub.publish(ConsumerProgress(consumer="probe", last_step=max(steps)))
            time.sleep(0.05)
        assert vehicle.proc.returncode == 0
    summary = load(timing)
    assert summary["steps"] == n and summary["rejected_progress"] > 0
    assert sorted(set(steps)) == list(range(n + 1))  # complete


def test_default_realtime_run_takes_sched_fifo_when_permitted(ros_env):
    """`ros2 run pitch_sim_pkg vehicle_node` with its defaults gets the best set-up the machine
    permits: here (root, CAP_SYS_NICE) the stepping thread runs at SCHED_FIFO 10."""
    if os.geteuid() != 0:
        pytest.skip("needs CAP_SYS_NICE (root) to be granted SCHED_FIFO")
    with RosProcess(["vehicle_node"], env=ros_env) as p:
        m = p.wait_for(r"stepping thread at SCHED_FIFO 10, its (\d+) other threads \(executor, "
                       r"DDS\) at 9", timeout_s=30)
        prio = _priorities(p.proc.pid)
        # every thread: the stepping thread at 10, the others (and any started since) at 9
        assert sorted(prio.values()).count(10) == 1, prio
        assert sorted(prio.values())[:-1] == [9] * (len(prio) - 1), prio
        assert len(prio) - 1 >= int(m.group(1)) >= 2, prio  # the executor's and DDS's at least
        assert p.stop() == 0


def test_on_a_cpu_of_its_own_the_other_threads_take_sched_fifo(ros_env):
    """cpu -2: the stepping thread busy-waits alone on the last CPU at normal scheduling (a
    SCHED_FIFO thread that never sleeps is throttled); every other thread of the node runs at
    SCHED_FIFO 10 on the other CPUs, so that no ordinary process preempts one holding the GIL
    or a writer's lock the stepping thread needs at its deadline."""
    if os.geteuid() != 0:
        pytest.skip("needs CAP_SYS_NICE (root) to be granted SCHED_FIFO")
    if len(os.sched_getaffinity(0)) < 2:
        pytest.skip("needs two CPUs")
    last = max(os.sched_getaffinity(0))
    with RosProcess(["vehicle_node", "--ros-args", "-p", "cpu:=-2"], env=ros_env) as p:
        m = p.wait_for(r"its (\d+) other threads \(executor, DDS\) at 10 SCHED_FIFO", timeout_s=30)
        prio = _priorities(p.proc.pid)
        normal = [t for t, v in prio.items() if v == 0]
        assert len(normal) == 1 and os.sched_getaffinity(normal[0]) == {last}, prio
        others = [t for t in prio if t not in normal]
        assert {prio[t] for t in others} == {10} and len(others) >= int(m.group(1)), prio
        assert all(last not in os.sched_getaffinity(t) for t in others)
        assert p.stop() == 0


def _priorities(pid: int) -> dict[int, int]:
    """Each thread of process ``pid``: its SCHED_FIFO priority, 0 at normal scheduling."""
    out = {}
    for t in (int(t) for t in os.listdir(f"/proc/{pid}/task")):
        fifo = os.sched_getscheduler(t) == os.SCHED_FIFO
        out[t] = os.sched_getparam(t).sched_priority if fifo else 0
    return out


def test_without_privileges_one_line_each_and_runs_on(ros_env):
    """Without CAP_SYS_NICE (a container without --cap-add SYS_NICE): one warning for the
    niceness and one for SCHED_FIFO, each naming what to grant; the node runs on at 1 kHz."""
    if os.geteuid() != 0:
        pytest.skip("dropping CAP_SYS_NICE with setpriv needs root")
    cmd = ["setpriv", "--inh-caps=-sys_nice", "--bounding-set=-sys_nice", "vehicle_node"]
    with RosProcess(cmd, env=ros_env) as p:
        p.wait_for(r"no brake publisher", timeout_s=30)  # step 1000: it runs on
        assert p.stop() == 0
    warnings = [line for line in p.output.splitlines() if "could not raise the scheduling" in line]
    assert len(warnings) == 2, p.output
    assert "nice -10 not permitted" in warnings[0] and "--cap-add SYS_NICE" in warnings[0]
    assert "SCHED_FIFO 10 not permitted" in warnings[1] and "--ulimit rtprio=99" in warnings[1]
