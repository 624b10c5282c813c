"""pacing: absolute deadlines (no drift by construction) and timing statistics."""

import pytest

from pitch_sim_pkg.nodes.pacing import Pacer, TimingStats


def test_deadlines_are_absolute():
    p = Pacer(period_ns=1_000_000, spin_ns=0)
    assert p.deadline_ns(1000) - p.deadline_ns(0) == 1_000_000_000
    # an overdue step returns its own deadline, not "now + period": a late step never
    # shifts the later ones
    p.restart(k0=50)
    assert p.wait_until(10) == p.deadline_ns(10)
    assert p.deadline_ns(50) <= p.wait_until(50)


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
