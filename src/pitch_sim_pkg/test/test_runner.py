"""runner: SIGINT/SIGTERM become a stop request (a flag and callbacks), nothing shut down; --help;
the project's Fast DDS profile."""

import os
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET

import pytest

from pitch_sim_pkg.contract.parameters import metrics_node_specs
from pitch_sim_pkg.nodes import runner
from pitch_sim_pkg.nodes.runner import StopRequest


@pytest.fixture
def restore_handlers():
    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    yield
    for s, h in saved.items():
        signal.signal(s, h)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_sets_the_flag_and_calls_back_without_raising(restore_handlers, signum):
    stop = StopRequest(grace_s=None).install()
    calls = []
    stop.on_stop(lambda: calls.append("loop"))
    assert not stop.requested and calls == []
    os.kill(os.getpid(), signum)  # the handler runs in this (main) thread before kill returns
    assert stop.requested and calls == ["loop"]


def test_a_callback_registered_after_the_request_runs_at_once(restore_handlers):
    stop = StopRequest(grace_s=None).install()
    os.kill(os.getpid(), signal.SIGINT)
    calls = []
    stop.on_stop(lambda: calls.append(1))
    assert calls == [1]


_STUCK = """
import os
from pitch_sim_pkg.nodes.runner import StopRequest
StopRequest(grace_s={grace}).install()
print("up", flush=True)
r, w = os.pipe()
os.read(r, 1)  # stuck: nothing ever ends this read (PEP 475 retries it after the handler)
"""


def test_a_stop_that_hangs_ends_after_the_grace_with_every_stack():
    proc = subprocess.Popen([sys.executable, "-c", _STUCK.format(grace=0.5)], text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout.readline() == "up\n"
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=20)
    assert proc.returncode == 1, err
    assert time.monotonic() - t0 >= 0.5
    assert "Timeout (0:00:00.500000)!" in err, err  # faulthandler's header
    assert 'line 7 in <module>' in err, err  # the main thread's stack: where it hung


def test_without_a_stop_request_the_watchdog_never_fires():
    proc = subprocess.Popen([sys.executable, "-c", _STUCK.format(grace=0.2)], text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout.readline() == "up\n"
    time.sleep(0.6)  # three graces without a signal: still running
    assert proc.poll() is None
    proc.kill()
    proc.communicate(timeout=10)


@pytest.mark.parametrize("argv", [["metrics_node", "--help"], ["/x/lib/pitch_sim_pkg/metrics_node", "-h",
                                                                "--ros-args", "-p", "window_s:=2.0"]])
def test_help_prints_the_parameters_and_exits_0(argv, capsys):
    with pytest.raises(SystemExit) as ex:
        runner.exit_on_help(argv)
    assert ex.value.code == 0
    out = capsys.readouterr().out
    for spec in metrics_node_specs():
        assert spec.name in out
    assert out.startswith("usage: metrics_node ")


def test_help_after_ros_args_is_not_ours():
    runner.exit_on_help(["vehicle_node", "--ros-args", "-p", "x:=1", "--help"])  # returns
    runner.exit_on_help(["vehicle_node"])


# --- the project's Fast DDS profile ------------------------------------------------------------
_DDS = "{http://www.eprosima.com}"
_NODE = ("import rclpy; from std_msgs.msg import String; rclpy.init(); "
         "n = rclpy.create_node('profile_probe'); n.create_publisher(String, '/probe', 1); print('up')")


def test_the_profile_sets_only_the_writer_heartbeat_and_the_start_up_announcements():
    root = ET.parse(runner.FASTDDS_PROFILES).getroot()
    (part,) = root.iter(_DDS + "participant")
    assert part.get("is_default_profile") == "true"
    disc = part.find(f"{_DDS}rtps/{_DDS}builtin/{_DDS}discovery_config")
    # 40 announcements 250 ms apart at start-up, then Fast DDS' own period: not set (the
    # announcement holds the participant's send lock, which a realtime publication waits for)
    assert disc.find(_DDS + "leaseAnnouncement") is None
    init = disc.find(_DDS + "initialAnnouncements")
    period = init.find(_DDS + "period")
    assert int(init.find(_DDS + "count").text) == 40
    assert (int(period.find(_DDS + "sec").text), int(period.find(_DDS + "nanosec").text)) == (0, 250_000_000)
    assert [e.tag for e in part.iter() if len(e) == 0] == [_DDS + "count", _DDS + "sec", _DDS + "nanosec"]
    (writer,) = root.iter(_DDS + "data_writer")
    assert writer.get("is_default_profile") == "true"
    hb = writer.find(f"{_DDS}times/{_DDS}heartbeat_period")
    assert (int(hb.find(_DDS + "sec").text), int(hb.find(_DDS + "nanosec").text)) == (0, 50_000_000)
    assert [e.tag for e in writer] == [_DDS + "times"]  # no QoS of its own: the node's wins
    assert not list(root.iter(_DDS + "data_reader"))


@pytest.mark.parametrize("broken", [False, True])
def test_fast_dds_loads_the_profile_without_an_error(tmp_path, broken):
    """A participant created with the profile: Fast DDS says nothing (a broken copy: it says
    XMLPARSER Error, so this test can fail)."""
    path = runner.FASTDDS_PROFILES
    if broken:
        path = tmp_path / "broken.xml"
        path.write_text(runner.FASTDDS_PROFILES.read_text().replace("<sec>0</sec>", "<sec>x</sec>"))
    env = {**os.environ, runner.FASTDDS_PROFILE_VARS[0]: str(path),
           "ROS_AUTOMATIC_DISCOVERY_RANGE": "OFF"}
    out = subprocess.run([sys.executable, "-c", _NODE], env=env, capture_output=True, text=True,
                         timeout=60)
    assert out.stdout.strip() == "up", out.stderr[-400:]
    assert ("XMLPARSER" in out.stderr) == broken, out.stderr[-400:]


@pytest.mark.parametrize("user_var", [None, *runner.FASTDDS_PROFILE_VARS])
def test_a_profile_file_of_the_users_own_wins(monkeypatch, user_var):
    for v in runner.FASTDDS_PROFILE_VARS:
        monkeypatch.delenv(v, raising=False)
    if user_var:
        monkeypatch.setenv(user_var, "/their/profile.xml")
    runner.use_project_dds_profile()
    got = os.environ.get(runner.FASTDDS_PROFILE_VARS[0])
    assert got == (str(runner.FASTDDS_PROFILES) if user_var is None else
                   "/their/profile.xml" if user_var == runner.FASTDDS_PROFILE_VARS[0] else None)


@pytest.mark.parametrize("value, said", [("", ""), ("0", ""), ("7", "4 DDS threads at SCHED_FIFO 7"),
                                         ("x", "PITCH_SIM_DDS_FIFO='x': allowed 0 (normal scheduling) "
                                               "to 99: ignored; DDS threads at normal scheduling")])
def test_the_readers_dds_threads_follow_the_environment(monkeypatch, value, said):
    from pitch_sim_pkg.nodes import realtime

    calls = []
    monkeypatch.setenv(realtime.READER_DDS_FIFO_ENV, value)
    monkeypatch.setattr(realtime, "process_threads", lambda: {1: "x", 2: "dds.ev.0", 3: "dds.shm.7000",
                                                              4: "dds.udp.7000", 5: "dds.shm.wdog"})
    monkeypatch.setattr(realtime.os, "sched_setscheduler", lambda tid, pol, prm: calls.append(tid))
    assert runner.raise_reader_dds_threads() == said
    assert calls == ([2, 3, 4, 5] if said.startswith("4") else [])
