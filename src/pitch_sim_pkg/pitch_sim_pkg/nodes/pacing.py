"""Absolute-deadline pacing of a fixed-step loop, and timing statistics of its publications.

Step k is due at ``t0 + k·period`` (a monotonic clock, integer nanoseconds), never at "the
previous step + period": a late step does not push the later ones back, so the loop cannot
drift, and after a stall it catches up by running the overdue steps back to back. To wake on
time without burning a core, :meth:`Pacer.wait_until` sleeps until ``spin_ns`` before the
deadline (the kernel's sleep overshoot is ~50–100 µs here) and spin-waits the rest
(TOOLCHAIN.md: ``create_timer(0.001)`` drifts; this does not).
"""

from __future__ import annotations

import math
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

    def restart(self, k0: int = 0) -> None:
        """Let step ``k0`` be due now."""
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
        while _monotonic_ns() < deadline:
            pass
        return deadline


class TimingStats:
    """Histogram statistics of publication lateness and publish intervals (O(1) per step).

    Bins of ``bin_ns`` (10 µs) up to ``max_ns`` (50 ms), an overflow count and exact maxima:
    p50/p99 to within one bin, no allocation per step.
    """

    def __init__(self, bin_ns: int = 10_000, max_ns: int = 50_000_000, deadline_ns: int = 1_000_000) -> None:
        self.bin_ns = bin_ns
        self.n_bins = max_ns // bin_ns
        self.late = [0] * (self.n_bins + 1)
        self.interval = [0] * (self.n_bins + 1)
        self.deadline_ns = deadline_ns
        self.count = 0
        self.missed = 0  # published later than deadline_ns after the step's deadline
        self.late_max = 0
        self.interval_max = 0
        self.late_sum = 0
        self._last_pub = 0

    def record(self, deadline_ns: int, published_ns: int) -> None:
        late = published_ns - deadline_ns
        if late < 0:
            late = 0
        b = late // self.bin_ns
        self.late[b if b < self.n_bins else self.n_bins] += 1
        if late > self.late_max:
            self.late_max = late
        if late > self.deadline_ns:
            self.missed += 1
        self.late_sum += late
        if self.count:
            iv = published_ns - self._last_pub
            b = iv // self.bin_ns
            self.interval[b if b < self.n_bins else self.n_bins] += 1
            if iv > self.interval_max:
                self.interval_max = iv
        self._last_pub = published_ns
        self.count += 1

    def _quantile_us(self, hist: list, q: float) -> float:
        total = sum(hist)
        if total == 0:
            return math.nan
        target = q * total
        acc = 0
        for i, c in enumerate(hist):
            acc += c
            if acc >= target:
                return (i + 0.5) * self.bin_ns / 1000.0
        return math.inf

    def summary(self) -> dict[str, Any]:
        """Counts, % within the deadline, lateness and publish-interval p50/p99/max (µs)."""
        n = self.count
        return {
            "published": n,
            "missed": self.missed,
            "within_deadline_pct": 100.0 * (n - self.missed) / n if n else math.nan,
            "lateness_mean_us": self.late_sum / n / 1000.0 if n else math.nan,
            "lateness_p50_us": self._quantile_us(self.late, 0.5),
            "lateness_p99_us": self._quantile_us(self.late, 0.99),
            "lateness_max_us": self.late_max / 1000.0,
            "interval_p50_us": self._quantile_us(self.interval, 0.5),
            "interval_p99_us": self._quantile_us(self.interval, 0.99),
            "interval_max_us": self.interval_max / 1000.0,
        }
