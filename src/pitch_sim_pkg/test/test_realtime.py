"""nodes/realtime.py: the OS side of a realtime run, each refusal one line naming what to grant
(a stand-in logger and stand-in OS calls: no privileges needed, nothing changed in this process)."""

from __future__ import annotations

import errno
import os
import subprocess
import sys

import pytest

from pitch_sim_pkg.nodes import realtime
from pitch_sim_pkg.nodes.pacing import CPU_NONE


class _Log:
    def __init__(self) -> None:
        self.lines: list[tuple[str, str]] = []

    def info(self, text: str) -> None:
        self.lines.append(("info", text))

    def warning(self, text: str) -> None:
        self.lines.append(("warning", text))


def _refused(*_args) -> None:
    raise OSError(errno.EPERM, "Operation not permitted")


@pytest.fixture
def sched(monkeypatch):
    """Records the SCHED_FIFO requests as (tid, priority) instead of making them."""
    calls: list[tuple[int, int]] = []
    monkeypatch.setattr(realtime.os, "sched_setscheduler",
                        lambda tid, policy, param: calls.append((tid, param.sched_priority)))
    monkeypatch.setattr(realtime.os, "setpriority", lambda *a: calls.append(("nice", a[2])))
    return calls


def test_no_cpu_no_pinning_and_nothing_said():
    log = _Log()
    assert realtime.isolate_stepping_thread(CPU_NONE, log) is None and log.lines == []


def test_a_cpu_outside_the_mask_runs_unpinned_with_one_warning():
    log = _Log()
    assert realtime.isolate_stepping_thread(4095, log) is None
    assert len(log.lines) == 1 and log.lines[0][0] == "warning"
    assert log.lines[0][1].startswith("running unpinned: cpu 4095 cannot be given to the stepping "
                                      "thread alone: allowed CPUs")


def test_a_cpu_of_its_own_is_said_with_the_cpus_left(monkeypatch):
    monkeypatch.setattr(realtime, "resolve_cpu", lambda value: 3)
    monkeypatch.setattr(realtime, "isolate_calling_thread", lambda cpu: {2, 0, 1})
    log = _Log()
    assert realtime.isolate_stepping_thread(-2, log) == 3
    assert log.lines == [("info", "stepping thread alone on CPU 3 (busy-waiting between steps); "
                                  "other threads on CPUs [0, 1, 2]")]
    monkeypatch.setattr(realtime, "isolate_calling_thread", _refused)
    assert realtime.isolate_stepping_thread(-2, log) is None
    assert log.lines[-1] == ("warning", "running unpinned: [Errno 1] Operation not permitted")


def test_sched_fifo_for_the_stepping_thread_and_just_below_for_its_helpers(sched):
    log = _Log()
    realtime.raise_priority(-10, 10, False, [4321, 4322], log)
    assert sched == [("nice", -10), (0, 10), (4321, 9), (4322, 9)]
    assert log.lines == [("info", "stepping thread at SCHED_FIFO 10, its 2 other threads "
                                  "(executor, DDS) at 9")]
    sched.clear()
    realtime.raise_priority(0, 1, False, [4321], log)  # nice 0: unchanged; never below 1
    assert sched == [(0, 1), (4321, 1)]
    assert log.lines[-1] == ("info", "stepping thread at SCHED_FIFO 1, its 1 other threads "
                                     "(executor, DDS) at 1")


def test_on_an_isolated_cpu_only_the_helpers_at_sched_fifo(sched):
    log = _Log()
    realtime.raise_priority(0, 10, True, [4321, 4322], log)
    assert sched == [(4321, 10), (4322, 10)]  # the stepping thread (0) stays as it is
    assert log.lines == [("info", "stepping thread at normal scheduling on its own CPU "
                                  "(busy-waiting SCHED_FIFO would be throttled); its 2 other "
                                  "threads (executor, DDS) at 10 SCHED_FIFO")]
    realtime.raise_priority(0, 0, False, [4321], log)  # 0: normal scheduling, nothing said
    assert sched == [(4321, 10), (4322, 10)] and len(log.lines) == 1


def test_a_helper_that_ended_meanwhile_is_skipped(monkeypatch, sched):
    def setsched(tid, policy, param):
        if tid == 4321:
            raise ProcessLookupError(errno.ESRCH, "No such process")
        sched.append((tid, param.sched_priority))
    monkeypatch.setattr(realtime.os, "sched_setscheduler", setsched)
    log = _Log()
    realtime.raise_priority(0, 10, False, [4321, 4322], log)
    assert sched == [(0, 10), (4322, 9)] and log.lines[-1][0] == "info"


def test_each_refusal_is_one_warning_naming_what_to_grant(monkeypatch):
    monkeypatch.setattr(realtime.os, "setpriority", _refused)
    monkeypatch.setattr(realtime.os, "sched_setscheduler", _refused)
    log = _Log()
    realtime.raise_priority(-10, 10, False, [4321], log)
    assert log.lines == [
        ("warning", "could not raise the scheduling priority: nice -10 not permitted (Operation "
                    "not permitted; grant CAP_SYS_NICE, e.g. Docker --cap-add SYS_NICE): normal "
                    "niceness"),
        ("warning", "could not raise the scheduling priority: SCHED_FIFO 10 not permitted "
                    "(Operation not permitted; grant CAP_SYS_NICE or an rtprio limit, e.g. "
                    "`ulimit -r 10`, Docker --cap-add SYS_NICE --ulimit rtprio=99): normal "
                    "scheduling")]


def test_enter_realtime_pins_then_raises_then_quiets(monkeypatch):
    order = []
    monkeypatch.setattr(realtime, "isolate_stepping_thread",
                        lambda cpu, log: order.append(("cpu", cpu)) or 1)
    monkeypatch.setattr(realtime, "raise_priority",
                        lambda *a: order.append(("priority", a[:4])))
    monkeypatch.setattr(realtime, "quiet_interpreter", lambda: order.append(("gc",)))
    monkeypatch.setattr(realtime, "other_thread_ids", lambda: [99])
    assert realtime.enter_realtime(-2, -10, 10, _Log()) == 1
    assert order == [("cpu", -2), ("priority", (-10, 10, True, [99])), ("gc",)]


def test_quiet_interpreter_freezes_and_disables_the_gc():
    # in a child: the test process keeps its GC
    code = ("import gc, sys\nfrom pitch_sim_pkg.nodes.realtime import quiet_interpreter\n"
            "quiet_interpreter()\nprint(gc.isenabled(), gc.get_freeze_count() > 0, "
            "sys.getswitchinterval())")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                          env=os.environ)
    assert done.returncode == 0, done.stderr
    enabled, frozen, interval_s = done.stdout.split()
    assert (enabled, frozen) == ("False", "True")
    assert float(interval_s) == pytest.approx(realtime.SWITCH_INTERVAL_S, rel=1e-6)  # (kept in microseconds)


# --- the readers' Fast DDS threads -----------------------------------------------------------------
THREADS = {10: "metrics_node", 11: "dds.shm.7003", 12: "dds.ev.0", 13: "dds.udp.26667",
           14: "metrics_node", 15: "dds.shm.wdog"}


def test_only_fast_dds_threads_are_picked():
    assert realtime.dds_thread_ids(THREADS) == [11, 12, 13, 15]


def test_dds_threads_go_to_fifo_at_the_priority_given(sched):
    assert realtime.raise_dds_threads(1, THREADS) == "4 DDS threads at SCHED_FIFO 1"
    assert sched == [(11, 1), (12, 1), (13, 1), (15, 1)]


def test_priority_zero_leaves_them_alone(sched):
    assert realtime.raise_dds_threads(0, THREADS) == ""
    assert sched == []


def test_a_refusal_is_one_line_naming_what_to_grant(monkeypatch):
    monkeypatch.setattr(realtime.os, "sched_setscheduler", _refused)
    line = realtime.raise_dds_threads(1, THREADS)
    assert line.startswith("DDS threads at normal scheduling: SCHED_FIFO 1 not permitted "
                           "(Operation not permitted; grant CAP_SYS_NICE")
    assert "\n" not in line and "PITCH_SIM_DDS_FIFO=0" in line


def test_this_process_has_its_threads_by_name():
    threads = realtime.process_threads()
    assert threads and os.getpid() in threads  # the main thread's id is the process id


@pytest.mark.parametrize("raw, expected", [("", 0), ("0", 0), (" 5 ", 5), ("99", 99)])
def test_the_environment_sets_the_readers_priority(raw, expected):
    assert realtime.reader_dds_priority({realtime.READER_DDS_FIFO_ENV: raw}) == expected


def test_unset_is_normal_scheduling():
    assert realtime.reader_dds_priority({}) == 0


@pytest.mark.parametrize("raw", ["-1", "100", "high", "1.5"])
def test_a_bad_environment_value_is_named_with_the_range(raw):
    with pytest.raises(ValueError, match=rf"PITCH_SIM_DDS_FIFO='{raw}': allowed 0 .* to 99"):
        realtime.reader_dds_priority({realtime.READER_DDS_FIFO_ENV: raw})
