"""runner: SIGINT/SIGTERM become a stop request (a flag and callbacks), nothing shut down; --help."""

import os
import signal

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
    stop = StopRequest().install()
    calls = []
    stop.on_stop(lambda: calls.append("loop"))
    assert not stop.requested and calls == []
    os.kill(os.getpid(), signum)  # the handler runs in this (main) thread before kill returns
    assert stop.requested and calls == ["loop"]


def test_a_callback_registered_after_the_request_runs_at_once(restore_handlers):
    stop = StopRequest().install()
    os.kill(os.getpid(), signal.SIGINT)
    calls = []
    stop.on_stop(lambda: calls.append(1))
    assert calls == [1]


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
