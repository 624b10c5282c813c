"""Online statistics against numpy on the same samples (and the core's batch measures)."""

import math

import numpy as np
import pytest

from pitch_sim_pkg.core import braking_sim as bs
from pitch_sim_pkg.core import ride_measures as rm
from pitch_sim_pkg.core.online_stats import (OnlineBrakingStats, OnlineRideStats, point_offsets)
from pitch_sim_pkg.core.params import ParameterError, vehicle

LF, LR, SF, SR = 3.5915, 1.9085, 60e3, 90e3


def _samples(n, seed=1):
    rng = np.random.default_rng(seed)
    za = rng.normal(0, 0.5, n)
    pa = rng.normal(0, 0.2, n)
    ff = SF * (1 + rng.normal(0, 0.1, n))
    fr = SR * (1 + rng.normal(0, 0.1, n))
    df = 0.01 + np.cumsum(rng.normal(0, 1e-4, n))
    dr = -0.02 + np.cumsum(rng.normal(0, 1e-4, n))
    ph = np.cumsum(rng.normal(0, 1e-4, n))
    return za, pa, ff, fr, df, dr, ph


def _numpy_measures(za, pa, ff, fr, df, dr, ph, d0f, d0r):
    xp = np.array(point_offsets(LF, LR))
    a = za[:, None] - xp[None, :] * pa[:, None]
    pts = np.sqrt(np.mean(a ** 2, axis=0))
    return {
        "rms_pitch_accel": np.sqrt(np.mean(pa ** 2)),
        "rms_vertical_accel_points": pts,
        "rms_vertical_accel": np.sqrt(np.sum(pts ** 2) / 5),
        "dlc_front": np.sqrt(np.mean(((ff - SF) / SF) ** 2)),
        "dlc_rear": np.sqrt(np.mean(((fr - SR) / SR) ** 2)),
        "rms_travel_front": np.sqrt(np.mean(df ** 2)),
        "rms_travel_rear": np.sqrt(np.mean(dr ** 2)),
        "peak_pitch": np.max(ph),
        "peak_travel_front": np.max(np.abs(df - d0f)),
        "peak_travel_rear": np.max(np.abs(dr - d0r)),
    }


def _feed(stats, arrays, upto=None):
    for vals in zip(*(a[:upto] for a in arrays)):
        stats.update(*(float(v) for v in vals))


def _assert_close(got, want, rel=1e-10):
    for k, v in want.items():
        np.testing.assert_allclose(got[k], v, rtol=rel, atol=1e-15, err_msg=k)


def test_point_offsets_span_front_to_rear_mount():
    xp = point_offsets(LF, LR)
    assert xp[0] == pytest.approx(LF) and xp[-1] == pytest.approx(-LR)
    assert np.allclose(np.diff(xp), -(LF + LR) / 4)


def test_cumulative_equals_numpy():
    arrays = _samples(3000)
    s = OnlineRideStats(LF, LR, SF, SR, window_samples=500)
    _feed(s, arrays)
    want = _numpy_measures(*arrays, arrays[4][0], arrays[5][0])
    got = s.cumulative()
    _assert_close(got, want)
    assert got["sample_count"] == 3000
    assert got["duration"] == pytest.approx(3.0)


@pytest.mark.parametrize("n", [1, 7, 499, 500, 501, 1234, 2000])
def test_window_equals_numpy_on_last_samples(n):
    w = 500
    arrays = _samples(n, seed=n)
    s = OnlineRideStats(LF, LR, SF, SR, window_samples=w)
    _feed(s, arrays)
    last = [a[-w:] for a in arrays]
    want = _numpy_measures(*last, arrays[4][0], arrays[5][0])  # travel from the run's first sample
    got = s.windowed()
    _assert_close(got, want, rel=1e-9)
    assert got["sample_count"] == min(n, w)


def test_window_sums_do_not_drift_after_large_values():
    # A huge burst followed by small values: a plain running difference would keep the rounding
    # error of the burst; the periodic exact re-sum removes it.
    w = 100
    s = OnlineRideStats(LF, LR, SF, SR, window_samples=w)
    for _ in range(w):
        s.update(1e6, 0.0, SF, SR, 0.0, 0.0, 0.0)
    for _ in range(3 * w):
        s.update(1e-3, 0.0, SF, SR, 0.0, 0.0, 0.0)
    pts = s.windowed()["rms_vertical_accel_points"]
    assert pts[0] == pytest.approx(1e-3, rel=1e-9)


def test_empty_stats_are_nan_not_zero():
    s = OnlineRideStats(LF, LR, SF, SR, window_samples=10)
    c = s.cumulative()
    assert c["sample_count"] == 0 and math.isnan(c["rms_pitch_accel"]) and math.isnan(c["peak_pitch"])


def test_agrees_with_core_batch_measures():
    p = vehicle("I", "S1")
    rng = np.random.default_rng(5)
    n = 2000
    za, pa = rng.normal(0, 0.5, n), rng.normal(0, 0.2, n)
    ff = p.static_tire_front * (1 + rng.normal(0, 0.1, n))
    fr = p.static_tire_rear * (1 + rng.normal(0, 0.1, n))
    df, dr = rng.normal(0, 0.01, n), rng.normal(0, 0.01, n)
    batch = rm.ride_metrics_from_samples(za, pa, ff, fr, df, dr, p)
    s = OnlineRideStats(p.Lf, p.Lr, p.static_tire_front, p.static_tire_rear, window_samples=n)
    for vals in zip(za, pa, ff, fr, df, dr, np.zeros(n)):
        s.update(*map(float, vals))
    c = s.cumulative()
    assert c["rms_vertical_accel"] == pytest.approx(batch["rms_vertical"], rel=1e-9)
    assert c["rms_pitch_accel"] == pytest.approx(batch["rms_pitch_accel"], rel=1e-9)
    assert c["dlc_front"] == pytest.approx(batch["dlc_front"], rel=1e-9)
    assert c["dlc_rear"] == pytest.approx(batch["dlc_rear"], rel=1e-9)
    assert c["rms_travel_front"] == pytest.approx(batch["travel_front"], rel=1e-9)
    assert c["rms_travel_rear"] == pytest.approx(batch["travel_rear"], rel=1e-9)
    np.testing.assert_allclose(c["rms_vertical_accel_points"], batch["rms_vertical_points"], rtol=1e-9)


@pytest.mark.parametrize("bad", [dict(Lf=-1.0), dict(static_front=0.0), dict(window_samples=0),
                                 dict(Lr=math.nan)])
def test_bad_construction_is_rejected(bad):
    args = dict(Lf=LF, Lr=LR, static_front=SF, static_rear=SR, window_samples=10)
    args.update(bad)
    with pytest.raises(ParameterError):
        OnlineRideStats(**args)


def test_braking_stats_stop_time_distance_and_decel():
    b = OnlineBrakingStats(stop_speed_mps=1.0)
    b.set_demand(0.0)
    dt, v, x, a = 1e-3, 10.0, 0.0, -5.0
    k = 0
    b.update(0.0, v, x, 0.0, 0.0, 0.0, 0.0)
    while not b.stopped:
        k += 1
        v += a * dt
        x += v * dt
        b.update(k * dt, v, x, a, 0.0, 0.0, 0.0)
    # 10 - 5 t = 1 at t = 1.8 (interpolated crossing)
    assert b.stop_time == pytest.approx(1.8, abs=1e-9)
    # the loop's x is Σ v·dt with v after the update: the exact -2.5·t·dt below the continuous value
    assert b.stop_distance == pytest.approx(10 * 1.8 - 2.5 * 1.8 ** 2 - 2.5 * 1.8 * dt, abs=1e-9)
    assert b.max_decel == pytest.approx(5.0)


def test_braking_stats_without_demand_never_stop():
    b = OnlineBrakingStats()
    for k in range(10):
        b.update(k * 1e-3, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert not b.stopped and math.isnan(b.summary()["peak_pitch"])
    with pytest.raises(ParameterError):
        OnlineBrakingStats(stop_speed_mps=0.0)


@pytest.mark.parametrize("demand", [0.0, 0.3, 0.3005])
def test_braking_stats_equal_core_braking_metrics(demand):
    p = vehicle("I", "S1")
    rng = np.random.default_rng(3)
    n = 4000
    t = np.arange(n) * 1e-3
    v = np.maximum(20.0 - 6.0 * np.maximum(t - demand - 0.2, 0.0), 0.0)
    x = np.cumsum(v) * 1e-3
    ax = np.gradient(v, t)
    ph = np.cumsum(rng.normal(0, 1e-4, n))
    df, dr = np.cumsum(rng.normal(0, 1e-4, n)), np.cumsum(rng.normal(0, 1e-4, n))
    want = bs.braking_metrics(t, v, x, ph, df, dr, ax, demand, p, stop_speed_mps=1.0)
    b = OnlineBrakingStats(1.0)
    b.set_demand(demand)
    late = OnlineBrakingStats(1.0)  # learns the demand 100 samples after it
    for i, vals in enumerate(zip(t, v, x, ax, ph, df, dr)):
        b.update(*map(float, vals))
        late.update(*map(float, vals))
        if i == int(demand * 1000) + 100:
            late.set_demand(demand)
    got = b.summary()
    assert late.summary() == got
    for key in ("peak_pitch", "peak_travel", "travel_front", "travel_rear", "max_decel",
                "stop_time", "stop_distance"):
        assert got[key] == pytest.approx(want[key], rel=1e-12, abs=1e-15), key
