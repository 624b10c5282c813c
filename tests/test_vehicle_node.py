"""vehicle_node as users start it: alone, at its defaults, publishing /sprung/pitch at 1 kHz."""

import os

import numpy as np
import pytest

from graph_helpers import listener_cmd, load
from procs import RosProcess, temp_dir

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
            assert got > 0.95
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
