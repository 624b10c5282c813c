"""pacing: absolute deadlines (no drift by construction) and timing statistics."""

import os
import threading
import time

import pytest

from pitch_sim_pkg.nodes.pacing import (CPU_AUTO, CPU_NONE, Pacer, RealtimePacing, TimingStats,
                                        isolate_calling_thread, other_thread_ids, resolve_cpu)


def test_deadlines_are_absolute():
    p = Pacer(period_ns=1_000_000, spin_ns=0)
    assert p.deadline_ns(1000) - p.deadline_ns(0) == 1_000_000_000
    # an overdue step returns its own deadline, not "now + period": a late step never
    # shifts the later ones
    p.restart(k0=50)
    assert p.wait_until(10) == p.deadline_ns(10)
    assert p.deadline_ns(50) <= p.wait_until(50)


def test_the_pacer_says_when_its_sleep_returned():
    p = Pacer(period_ns=1_000_000, spin_ns=200_000)
    p.restart(0)
    before = time.monotonic_ns()
    deadline = p.wait_until(5)  # 5 ms ahead: it sleeps until 0.2 ms before, then spins
    assert before < p.slept_ns <= deadline <= time.monotonic_ns()
    p.restart(k0=50)
    p.wait_until(10)  # overdue: no sleep
    assert p.slept_ns == -1


def test_timing_stats_count_late_sleeps_not_catch_up_steps():
    t = TimingStats(deadline_ns=1_000_000)
    t.record(10_000_000, 11_300_000, 11_250_000, 11_200_000)  # slept 1.2 ms late: the OS
    t.record(11_000_000, 11_350_000, 11_300_000, -1)  # the catch-up step after it: no sleep
    t.record(12_000_000, 13_500_000, 13_400_000, 11_800_000)  # slept on time, lost the spin
    t.record(13_000_000, 14_000_000, 14_000_000, 14_000_000)  # exactly 1 ms: not late
    s = t.summary()
    assert s["slept_late"] == 1 and s["woke_late"] == 2 and s["missed"] == 2


def test_timing_stats_quantiles_and_misses():
    t = TimingStats(bin_ns=10_000, deadline_ns=1_000_000)
    for k in range(1000):
        late = 2_000_000 if k % 100 == 0 else 100_000
        t.record(k * 1_000_000, k * 1_000_000 + late)
    s = t.summary()
    assert s["published"] == 1000 and s["missed"] == 10
    assert s["within_deadline_pct"] == pytest.approx(99.0)
    assert s["lateness_p50_us"] == pytest.approx(105.0)
    assert s["lateness_max_us"] == pytest.approx(2000.0)
    assert s["interval_p50_us"] == pytest.approx(1005.0)


def test_timing_stats_split_wake_up_from_publish():
    t = TimingStats(bin_ns=10_000, deadline_ns=1_000_000)
    for k in range(100):
        d = k * 1_000_000
        woke = d + (3_000_000 if k == 7 else 5_000)  # one late wake-up (the OS)
        t.record(d, woke + (1_500_000 if k == 50 else 40_000), woke)  # one slow publish
    s = t.summary()
    assert s["missed"] == 2 and s["woke_late"] == 1
    assert s["wake_max_us"] == pytest.approx(3000.0)
    assert s["wake_p50_us"] == pytest.approx(5.0)
    # the publication's own time, woken up -> published: one held (> 0.5 ms), the slow one
    assert s["publish_held"] == 1 and s["publish_max_us"] == pytest.approx(1500.0)
    assert s["publish_p50_us"] == pytest.approx(45.0)
    assert s["holds_ns"] == [[50_000_000, 50_005_000, 51_505_000]]
    # each miss with its instants, for a scheduler trace on the same clock
    assert s["misses_ns"] == [[7_000_000, 10_000_000, 10_040_000], [50_000_000, 50_005_000, 51_505_000]]


def test_timing_stats_keep_the_first_misses_only():
    t = TimingStats(deadline_ns=1_000_000, max_misses=3)
    for k in range(10):
        t.record(k * 10_000_000, k * 10_000_000 + 1_000_001)  # every one just late
    t.record(100_000_000, 101_000_000)  # exactly 1 ms: on time
    assert t.summary()["missed"] == 10
    assert t.summary()["misses_ns"] == [[k * 10_000_000, -1, k * 10_000_000 + 1_000_001] for k in range(3)]


def test_resolve_cpu():
    assert resolve_cpu(CPU_NONE, {0, 1}) is None
    assert resolve_cpu(CPU_AUTO, {0, 1, 3}) == 3
    assert resolve_cpu(CPU_AUTO, {0}) is None  # one CPU: nothing left for the rest
    assert resolve_cpu(1, {0, 1}) == 1
    with pytest.raises(ValueError, match=r"cpu 5 .*allowed CPUs \[0, 1\]"):
        resolve_cpu(5, {0, 1})
    with pytest.raises(ValueError, match="at least two"):
        resolve_cpu(0, {0})


def test_isolate_calling_thread_pins_it_alone():
    allowed = os.sched_getaffinity(0)
    if len(allowed) < 2:
        pytest.skip("needs two CPUs")
    cpu = max(allowed)
    seen: dict[str, set[int]] = {}
    started, done = threading.Event(), threading.Event()

    def other() -> None:
        started.set()
        done.wait(10.0)
        seen["other"] = os.sched_getaffinity(0)

    def stepping() -> None:
        th = threading.Thread(target=other)
        th.start()
        started.wait(10.0)
        seen["returned"] = isolate_calling_thread(cpu)
        seen["me"] = os.sched_getaffinity(0)
        done.set()
        th.join(10.0)

    # In a thread of its own, so that the test process's other threads get their masks back.
    th = threading.Thread(target=stepping)
    try:
        th.start()
        th.join(10.0)
    finally:
        for name in os.listdir("/proc/self/task"):
            try:
                os.sched_setaffinity(int(name), allowed)
            except OSError:
                pass
    assert seen["me"] == {cpu}
    assert seen["other"] == allowed - {cpu} == seen["returned"]


def test_other_thread_ids_are_every_thread_but_the_callers():
    started, done = threading.Event(), threading.Event()
    th = threading.Thread(target=lambda: (started.set(), done.wait(10.0)))
    th.start()
    try:
        started.wait(10.0)
        ids = other_thread_ids()
        assert th.native_id in ids and threading.get_native_id() not in ids
        assert sorted(ids + [threading.get_native_id()]) == sorted(
            int(n) for n in os.listdir("/proc/self/task"))
    finally:
        done.set()
        th.join(10.0)


def test_realtime_pacing_waits_for_each_deadline_and_times_every_publication():
    p = RealtimePacing(period_ns=2_000_000, spin_ns=0)
    p.start()
    t0 = time.monotonic_ns()
    p.published(0)  # sample 0: no wait, so no wake-up time
    for k in (1, 2, 3):
        p.wait(k)
        assert time.monotonic_ns() >= p.pacer.deadline_ns(k)
        p.published(k)
    assert time.monotonic_ns() - t0 >= 3 * 2_000_000 - 1_000_000  # ~3 periods passed
    s = p.summary()
    assert s["published"] == 4 and s["lateness_mean_us"] >= 0.0
    assert sum(p.timing.wake.counts) == 3  # the three waits, not sample 0
    assert p.t0_wall_ns == p.pacer.t0_wall_ns
