"""The braking study (Fig. 12): all 15 pairs, row keys, the paper's PSR trend."""

from __future__ import annotations

import math

import pytest

from pitch_sim_pkg.core import measures
from pitch_sim_pkg.core.brake_actuation import BrakeActuation
from pitch_sim_pkg.core.braking_study import (ROW_KEYS, braking_row, fig12_view, run_study,
                                              study_vehicles, trend_violations)
from pitch_sim_pkg.core.params import ParameterError, vehicle

REQUIRED = ("config", "tuning", "psr", "pm", "peak_pitch", "peak_travel", "travel_front",
            "travel_rear", "max_decel", "stop_time", "stop_distance")


@pytest.fixture(scope="module")
def rows():
    return run_study()[0]


def test_all_15_pairs_with_required_keys(rows):
    assert len(rows) == 15
    assert [(r["config"], r["tuning"]) for r in rows] == [(c, t) for c in ("I", "II", "III")
                                                          for t in ("S1", "S2", "S3", "S4", "S5")]
    for r in rows:
        assert set(REQUIRED) <= set(r) and tuple(r) == ROW_KEYS
        assert all(math.isfinite(r[k]) for k in REQUIRED[2:])
        p = vehicle(r["config"], r["tuning"])
        assert r["psr"] == pytest.approx(float(measures.psr(p.ksf, p.ksr)))
        assert r["pm"] == pytest.approx(float(measures.pitch_margin(p.ksf, p.ksr, p.D)))
        assert r["peak_travel"] == max(r["travel_front"], r["travel_rear"])
        # a damped second-order response to a ramp overshoots, but less than twice
        assert r["quasi_static_pitch"] < r["peak_pitch"] < 2 * r["quasi_static_pitch"]
        assert 0 < r["max_decel"] < p.tire_mu * p.g


def test_fig12_trend_peak_pitch_and_travel_fall_as_psr_rises(rows):
    assert trend_violations(rows, "peak_pitch", 0.05) == []
    assert trend_violations(rows, "peak_travel", 0.05) == []


def test_trend_check_can_fail():
    fake = [{"config": "I", "tuning": "S1", "psr": 0.5, "peak_pitch": 0.01},
            {"config": "I", "tuning": "S2", "psr": 0.9, "peak_pitch": 0.02},
            {"config": "I", "tuning": "S3", "psr": 0.92, "peak_pitch": 0.03}]  # gap < 0.05: ignored
    assert trend_violations(fake) == [("I", "S1", "S2"), ("I", "S1", "S3")]


def test_fig12_view_sorted_by_psr(rows):
    view = fig12_view(rows)
    assert list(view) == ["I", "II", "III"]
    for v in view.values():
        assert list(v["psr"]) == sorted(v["psr"]) and len(v["tuning"]) == 5


def test_stop_is_the_same_for_equal_mass_and_torque(rows):
    """Stop time and distance depend on mass and torque, barely on the tuning (< 0.1 %)."""
    for cfg in ("I", "II", "III"):
        times = [r["stop_time"] for r in rows if r["config"] == cfg]
        assert max(times) / min(times) - 1 < 1e-3


def test_row_of_custom_actuation_and_selection():
    vs = study_vehicles(["II"], ["S3"])
    assert [(v.config, v.tuning) for v in vs] == [("II", "S3")]
    soft, _ = braking_row(vs[0], BrakeActuation(target_pressure_kpa=86.0))
    full, _ = braking_row(vs[0])
    assert soft["peak_pitch"] == pytest.approx(0.5 * full["peak_pitch"], rel=0.05)
    assert soft["stop_time"] > 1.8 * (full["stop_time"] - 1.0)


def test_empty_selection_rejected():
    with pytest.raises(ParameterError):
        run_study([])
