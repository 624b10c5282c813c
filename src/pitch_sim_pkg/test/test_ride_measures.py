"""Ride measures from plain sample arrays."""

import numpy as np
import pytest

from pitch_sim_pkg.core.params import ParameterError, vehicle
from pitch_sim_pkg.core.ride_measures import ride_metrics_from_rms, ride_metrics_from_samples
from pitch_sim_pkg.core.ride_model import OUT
from pitch_sim_pkg.core.ride_sim import simulate
from pitch_sim_pkg.core.road import road_spec, synthesize


def test_sinusoids_closed_form():
    p = vehicle("I", "S1")
    t = np.arange(100000) * 1e-3  # 100 s: whole periods of 1 and 2 Hz
    a = 0.3 * np.sin(2 * np.pi * 1.0 * t)
    b = 0.1 * np.sin(2 * np.pi * 2.0 * t)
    sf, sr = p.static_tire_front, p.static_tire_rear
    m = ride_metrics_from_samples(a, b, sf * (1 + 0.2 * np.cos(t)), sr + 0.0 * t, 0.01 + 0 * t, -0.02 + 0 * t, p)
    # a and b are orthogonal: rms² at xp is 0.3²/2 + xp²·0.1²/2.
    xp = np.linspace(p.Lf, -p.Lr, 5)
    expect = np.sqrt(0.045 + xp ** 2 * 0.005)
    # measured: exact to 2e-16 (whole periods)
    assert np.allclose(m["rms_vertical_points"], expect, rtol=1e-12)
    assert m["rms_vertical"] == pytest.approx(np.sqrt(np.mean(expect ** 2)), rel=1e-12)
    assert m["rms_pitch_accel"] == pytest.approx(0.1 / np.sqrt(2), rel=1e-12)
    assert m["dlc_front"] == pytest.approx(0.2 * np.sqrt(np.mean(np.cos(t) ** 2)), rel=1e-9)
    assert m["dlc_rear"] == 0.0
    assert m["travel_front"] == pytest.approx(0.01) and m["travel_rear"] == pytest.approx(0.02)
    assert m["samples"] == t.size


def test_from_samples_equals_from_rms_of_a_simulation():
    p = vehicle("II", "S3")
    road = synthesize(road_spec("C"), 150.0, 0.05, seed=9)
    sim = simulate(p, 25.0, road, 4.0)
    y = sim["y"]
    m1 = ride_metrics_from_samples(y[:, OUT["bounce_accel"]], y[:, OUT["pitch_accel"]],
                                   p.static_tire_front + y[:, OUT["tire_force_front"]],
                                   p.static_tire_rear + y[:, OUT["tire_force_rear"]],
                                   y[:, OUT["travel_front"]], y[:, OUT["travel_rear"]], p)
    m2 = ride_metrics_from_rms(np.sqrt(np.mean(y ** 2, axis=0)), p)
    for k in m2:
        assert np.allclose(m1[k], m2[k], rtol=1e-9), k


def test_bad_inputs():
    p = vehicle()
    with pytest.raises(ParameterError, match="differ in length"):
        ride_metrics_from_samples([1, 2], [1], [1, 2], [1, 2], [1, 2], [1, 2], p)
    with pytest.raises(ParameterError, match="at least one"):
        ride_metrics_from_samples([], [], [], [], [], [], p)
