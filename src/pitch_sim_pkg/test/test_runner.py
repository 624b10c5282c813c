"""runner: SIGINT/SIGTERM become a stop request (a flag and callbacks), nothing shut down."""

import os
import signal

import pytest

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
