"""Absolute-deadline pacing of a fixed-step loop, and timing statistics of its publications.

Step k is due at ``t0 + k·period`` (a monotonic clock, integer nanoseconds), never at "the
previous step + period": a late step does not push the later ones back, so the loop cannot
drift, and after a stall it catches up by running the overdue steps back to back. To wake on
time without burning a core, :meth:`Pacer.wait_until` sleeps until ``spin_ns`` before the
deadline (the kernel's sleep overshoot is ~50–100 µs here) and spin-waits the rest
(TOOLCHAIN.md: ``create_timer(0.001)`` drifts; this does not).

On a virtual machine a sleeping CPU goes idle (HLT) and the host may resume it milliseconds
late: measured here, a bare Python loop at SCHED_FIFO that sleeps 0.8 ms per 1 ms step woke
> 1 ms late on 0.1–0.5 % of the steps, the same loop busy-waiting on a CPU of its own on none
(max 35 µs). Hence the vehicle's ``cpu`` parameter: the stepping thread gets a CPU to itself
(:func:`isolate_calling_thread`) and busy-waits the whole period (``spin_ns >= period_ns``).
"""

from __future__ import annotations

import math
import os
import threading
import time
from typing import Any

_monotonic_ns = time.monotonic_ns
_sleep = time.sleep


class Pacer:
    """Deadlines ``t0 + k·period_ns`` on ``time.monotonic_ns``."""

    def __init__(self, period_ns: int = 1_000_000, spin_ns: int = 200_000) -> None:
        self.period_ns = int(period_ns)
        self.spin_ns = int(spin_ns)
        self.t0_ns = _monotonic_ns()
        # The same instant on the wall clock (CLOCK_REALTIME): another process can turn a
        # step's simulation stamp into its deadline (latency stamp -> receipt).
        self.t0_wall_ns = time.time_ns() - (_monotonic_ns() - self.t0_ns)
        # When the last wait's sleep returned (-1: it did not sleep, the step was due already):
        # the instant bench/pacing_floor.c calls "woke", so both loops' late sleeps compare.
        self.slept_ns = -1

    def restart(self, k0: int = 0) -> None:
        """Let step ``k0`` be due now."""
        self.slept_ns = -1
        now = _monotonic_ns()
        self.t0_ns = now - k0 * self.period_ns
        self.t0_wall_ns = time.time_ns() - (_monotonic_ns() - self.t0_ns)

    def deadline_ns(self, k: int) -> int:
        return self.t0_ns + k * self.period_ns

    def wait_until(self, k: int) -> int:
        """Block until step ``k`` is due (return at once if overdue); returns the deadline (ns)."""
        deadline = self.t0_ns + k * self.period_ns
        now = _monotonic_ns()
        left = deadline - now - self.spin_ns
        if left > 0:
            _sleep(left * 1e-9)
            self.slept_ns = _monotonic_ns()
        else:
            self.slept_ns = -1
        while _monotonic_ns() < deadline:
            pass
        return deadline


class RealtimePacing:
    """The realtime pacing of a ``core.sim_loop.SimLoop`` (its ``Pacing``): sample k due at
    t0 + k·period (:class:`Pacer`), each /sprung/pitch publication timed (:class:`TimingStats`:
    deadline -> woken up -> published)."""

    def __init__(self, period_ns: int = 1_000_000, spin_ns: int = 200_000) -> None:
        self.pacer = Pacer(period_ns, spin_ns)
        self.timing = TimingStats()
        self._deadline = self.pacer.deadline_ns(0)
        self._woke: int | None = None

    @property
    def t0_wall_ns(self) -> int:
        return self.pacer.t0_wall_ns

    def start(self) -> None:
        """Sample 0 is due now (it is published without a wait: no wake-up time)."""
        self.pacer.restart(0)
        self._deadline, self._woke = self.pacer.deadline_ns(0), None

    def wait(self, step: int) -> None:
        self._deadline = self.pacer.wait_until(step)
        self._woke = _monotonic_ns()

    def published(self, step: int) -> None:  # noqa: ARG002 - protocol
        self.timing.record(self._deadline, _monotonic_ns(), self._woke, self.pacer.slept_ns)

    def summary(self) -> dict[str, Any]:
        """TimingStats.summary(), and step 0's deadline on time.monotonic_ns (``t0_monotonic_ns``:
        the misses' clock)."""
        return {**self.timing.summary(), "t0_monotonic_ns": self.pacer.t0_ns}


# --- a CPU of its own for the stepping thread ------------------------------------------------------
#: ``cpu`` parameter values besides a CPU number.
CPU_NONE = -1  # no pinning
CPU_AUTO = -2  # the highest CPU of the affinity mask, if the mask has at least two


def resolve_cpu(value: int, allowed: set[int] | None = None) -> int | None:
    """The CPU the stepping thread gets to itself, or None (no pinning).

    ``allowed`` defaults to this process's affinity mask. Raises ValueError naming the value and
    the allowed CPUs if ``value`` is a CPU outside the mask, or the mask has no other CPU left.
    """
    cpus = set(os.sched_getaffinity(0) if allowed is None else allowed)
    if value == CPU_NONE:
        return None
    if value == CPU_AUTO:
        return max(cpus) if len(cpus) >= 2 else None
    if value not in cpus or len(cpus) < 2:
        raise ValueError(f"cpu {value} cannot be given to the stepping thread alone: allowed CPUs "
                         f"{sorted(cpus)} (at least two, one left for the rest)")
    return value


def isolate_calling_thread(cpu: int) -> set[int]:
    """Pin the calling thread to ``cpu`` and every other thread of this process off it.

    Returns the CPUs left for the rest (the other threads and, under pitch-graph, the other
    nodes). Threads created later inherit their creator's mask.
    """
    others = set(os.sched_getaffinity(0)) - {cpu}
    for tid in other_thread_ids():
        try:
            os.sched_setaffinity(tid, others)
        except OSError:
            pass  # a thread that ended meanwhile
    os.sched_setaffinity(0, {cpu})
    return others


def other_thread_ids() -> list[int]:
    """The kernel thread ids of this process's threads but the calling one (Linux)."""
    me = threading.get_native_id()
    return [int(n) for n in os.listdir("/proc/self/task") if int(n) != me]


class _Histogram:
    """Counts of durations (ns) in bins of ``bin_ns`` up to ``n_bins`` (then one overflow bin),
    the exact maximum and how many exceeded ``limit_ns``."""

    __slots__ = ("bin_ns", "n_bins", "counts", "max", "over", "sum", "_limit")

    def __init__(self, bin_ns: int, n_bins: int, limit_ns: int) -> None:
        self.bin_ns, self.n_bins = bin_ns, n_bins
        self.counts = [0] * (n_bins + 1)
        self.max = self.over = self.sum = 0
        self._limit = limit_ns

    def add(self, ns: int) -> None:
        if ns < 0:
            ns = 0
        b = ns // self.bin_ns
        self.counts[b if b < self.n_bins else self.n_bins] += 1
        if ns > self.max:
            self.max = ns
        if ns > self._limit:
            self.over += 1
        self.sum += ns

    def quantile_us(self, q: float) -> float:
        total = sum(self.counts)
        if total == 0:
            return math.nan
        target = q * total
        acc = 0
        for i, c in enumerate(self.counts):
            acc += c
            if acc >= target:
                return (i + 0.5) * self.bin_ns / 1000.0
        return math.inf


class TimingStats:
    """Histogram statistics of publication lateness and publish intervals (O(1) per step).

    Bins of ``bin_ns`` (10 µs) up to ``max_ns`` (50 ms), an overflow count and exact maxima:
    p50/p99 to within one bin, no allocation per step. With the wake-up instants, also the
    wake-up lateness alone and the publication's own time (woken up -> published): a miss can be
    put on the OS (woke late) or on the publish, and the publications held for longer than
    ``held_ns`` (a lock, the GIL, a stall) are counted well before they add up to a miss.

    With the instants the sleeps returned, also ``slept_late``: the sleeps that returned more
    than ``deadline_ns`` after their step's deadline. That is the C floor's ``woke_late``
    (bench/pacing_floor.c: the same sleep, timed the same way), the OS's or the host's share
    counted alike in both loops; "woken up" (after the spin, with the GIL) also counts a
    wait that lost the GIL, and the catch-up steps after a stall, which do not sleep.
    """

    def __init__(self, bin_ns: int = 10_000, max_ns: int = 50_000_000, deadline_ns: int = 1_000_000,
                 max_misses: int = 1000, held_ns: int = 500_000) -> None:
        n = max_ns // bin_ns
        self.late = _Histogram(bin_ns, n, deadline_ns)  # deadline -> published
        self.wake = _Histogram(bin_ns, n, deadline_ns)  # deadline -> woken up
        self.publish = _Histogram(bin_ns, n, held_ns)  # woken up -> published
        self.interval = _Histogram(bin_ns, n, 2**62)  # published -> next published
        self.count = 0
        self.slept_late = 0
        self._last_pub = 0
        # The first max_misses misses as (deadline, woken up, published) on time.monotonic_ns:
        # a scheduler trace on the same clock tells what held each one (bench/trace_sched.py).
        self.misses: list[tuple[int, int, int]] = []
        # The same of the first max_misses publications held longer than held_ns: far more
        # frequent than misses, the same causes (a lock, the GIL), so a short trace has some.
        self.holds: list[tuple[int, int, int]] = []
        self._deadline_ns, self._max_misses, self._held_ns = deadline_ns, max_misses, held_ns

    def record(self, deadline_ns: int, published_ns: int, woke_ns: int | None = None,
               slept_ns: int = -1) -> None:
        """One publication: its deadline, when it was published, when its wait ended (None: no
        wait) and when its sleep returned (-1: no sleep), all ns on one monotonic clock."""
        if slept_ns >= 0 and slept_ns - deadline_ns > self._deadline_ns:
            self.slept_late += 1
        if woke_ns is not None:
            self.wake.add(woke_ns - deadline_ns)
            held = published_ns - woke_ns
            self.publish.add(held)
            if held > self._held_ns and len(self.holds) < self._max_misses:
                self.holds.append((deadline_ns, woke_ns, published_ns))
        late = published_ns - deadline_ns
        self.late.add(late)
        if late > self._deadline_ns and len(self.misses) < self._max_misses:
            self.misses.append((deadline_ns, -1 if woke_ns is None else woke_ns, published_ns))
        if self.count:
            self.interval.add(published_ns - self._last_pub)
        self._last_pub = published_ns
        self.count += 1

    def summary(self) -> dict[str, Any]:
        """Counts, % within the deadline, lateness, wake-up, publication (woken up -> published;
        ``publish_held``: how many took longer than ``held_ns``), the late sleeps
        (``slept_late``) and publish-interval p50/p99/max (µs), the first misses (``misses_ns``:
        [deadline, woken up or -1, published], monotonic ns) and the first held publications
        (``holds_ns``, the same)."""
        n, late, wake, iv, pub = self.count, self.late, self.wake, self.interval, self.publish
        return {
            "published": n,
            "missed": late.over,  # published later than deadline_ns after the step's deadline
            "within_deadline_pct": 100.0 * (n - late.over) / n if n else math.nan,
            "lateness_mean_us": late.sum / n / 1000.0 if n else math.nan,
            "lateness_p50_us": late.quantile_us(0.5),
            "lateness_p99_us": late.quantile_us(0.99),
            "lateness_max_us": late.max / 1000.0,
            "interval_p50_us": iv.quantile_us(0.5),
            "interval_p99_us": iv.quantile_us(0.99),
            "interval_max_us": iv.max / 1000.0,
            "woke_late": wake.over,
            "slept_late": self.slept_late,
            "wake_p50_us": wake.quantile_us(0.5),
            "wake_p99_us": wake.quantile_us(0.99),
            "wake_max_us": wake.max / 1000.0,
            "publish_p50_us": pub.quantile_us(0.5),
            "publish_p99_us": pub.quantile_us(0.99),
            "publish_max_us": pub.max / 1000.0,
            "publish_held": pub.over,
            "misses_ns": [list(m) for m in self.misses],
            "holds_ns": [list(m) for m in self.holds],
        }
