"""Fixed-step braking simulation: equilibrium, ride-model equivalence, agreement with scipy's
stiff adaptive solver, physical bounds, standstill, and the stepper/simulate_stop contract."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pitch_sim_pkg.core import braking_model as bm
from pitch_sim_pkg.core import ride_sim
from pitch_sim_pkg.core.brake_actuation import BrakeActuation, torques_nm
from pitch_sim_pkg.core.braking_model import BrakingOptions
from pitch_sim_pkg.core.braking_sim import (BrakingStepper, braking_metrics, reference_stop,
                                            simulate_stop)
from pitch_sim_pkg.core.params import ParameterError, all_paper_vehicles, vehicle
from pitch_sim_pkg.core.road import road_for_run

P = vehicle("I", "S1")
PAIRS = all_paper_vehicles()


def test_equilibrium_without_brake_for_10_s():
    for p in (P, vehicle("III", "S4", rf=0.51)):  # rf not a power of 2: ω·r rounds
        s = BrakingStepper(p, initial_speed_mps=20.0)
        worst = 0.0
        for _ in range(10000):
            s.step(0.0, 0.0)
            y = s.state
            dev = np.abs(np.delete(y, [bm.IX, bm.IV, bm.IWF, bm.IWR]))
            worst = max(worst, float(dev.max()), abs(y[bm.IV] - 20.0),
                        abs(y[bm.IWF] - 20.0 / p.rf), abs(y[bm.IWR] - 20.0 / p.rr))
        assert worst < 1e-9
        assert s.distance == pytest.approx(200.0, rel=1e-12)
        assert s.time_s == pytest.approx(10.0, rel=1e-12)


def test_reproduces_ride_model_without_brake_and_tire_damping():
    """Zero torque, ctf = ctr = 0, a random (ISO class C) road at constant speed: the braking
    model's vertical response equals the ride model's (ride_sim: exact FOH of Eq. 1)."""
    p = vehicle("I", "S2", ctf=0.0, ctr=0.0)
    V, T = 20.0, 8.0
    road = road_for_run("rough", V * T + 10.0, p.wheelbase, seed=7)
    ref = ride_sim.simulate(p, V, road, T)
    s = BrakingStepper(p, initial_speed_mps=V, road=road)
    x0 = ref["x"][0]  # the ride sim starts settled on the road under the axles
    y = s.state
    y[[bm.IZS, bm.IPHI, bm.IZUF, bm.IZUR]] = x0[:4]
    s.set_state(y)
    n = len(ref["t"]) - 1
    got = np.empty((n + 1, 4))
    got[0] = x0[:4]
    for k in range(n):
        s.step(0.0, 0.0)
        got[k + 1] = (s.bounce, s.pitch, s.unsprung_front, s.unsprung_rear)
    want = ref["x"][:, :4]
    assert s.speed == V
    for j in range(4):
        err = np.max(np.abs(got[:, j] - want[:, j]))
        rms = np.sqrt(np.mean(want[:, j] ** 2))
        assert rms > 1e-4  # the road really excites it
        assert err < 2e-3 * rms, (j, err, rms)


@pytest.mark.parametrize("p", PAIRS, ids=lambda p: f"{p.config}-{p.tuning}")
def test_fixed_step_agrees_with_radau(p):
    """1 ms RK4 with the slip floor vs scipy Radau (rtol 1e-8) on plain Eq. 20 (no floor)."""
    fixed = simulate_stop(p).metrics()
    r = reference_stop(p, method="Radau", rtol=1e-8, atol=1e-10)
    ref = braking_metrics(r["t"], r["speed"], r["distance"], r["pitch"], r["deflection_front"],
                          r["deflection_rear"], r["accel_x"], 0.0, p)
    # measured over the 15 cases: peaks <= 2.1e-6, max_decel 1.3e-8; stop time/distance <= 1.6e-4
    # (the slip floor below ~8 m/s is the remaining gap)
    rel = {"peak_pitch": 2e-5, "peak_travel": 2e-5, "stop_time": 2e-3, "stop_distance": 2e-3, "max_decel": 1e-7}
    for key, tol in rel.items():
        assert fixed[key] == pytest.approx(ref[key], rel=tol), key


def test_regularization_changes_nothing_above_the_floor():
    """Auto floor vs no floor with the same stepper: bit-identical while V > floor."""
    act = BrakeActuation()
    a = BrakingStepper(P)
    b = BrakingStepper(P, BrakingOptions(slip_floor_mps=0.0))
    floor = a.slip_floor_mps
    assert 5.0 < floor < 10.0 and b.slip_floor_mps == 0.0
    k = 0
    while True:
        tf, tr = torques_nm(k * a.dt, act, P)
        # every stage speed stays above the floor if the step starts 0.1 m/s above it
        if a.speed < floor + 0.1:
            break
        a.step(tf, tr)
        b.step(tf, tr)
        assert np.array_equal(a.state, b.state)
        k += 1
    assert k > 10000


def test_deceleration_bounded_by_friction():
    for act in (BrakeActuation(), BrakeActuation(target_pressure_kpa=1500.0)):  # the 2nd locks
        h = simulate_stop(P, act, run_to_standstill=True, max_time_s=16.0)
        bound = P.tire_mu * (h.tire_load_front + h.tire_load_rear) / P.total_mass
        assert np.all(-h.accel_x <= bound * (1 + 1e-12) + 1e-12)
    # the high pressure really saturates the tires (wheels lock at some point)
    assert np.any(h.wheel_speed_front == 0.0)
    assert np.max(-h.accel_x) > 0.9 * P.tire_mu * P.g


def test_steady_pitch_matches_quasi_static():
    for p in (P, vehicle("II", "S3"), vehicle("III", "S5")):
        h = simulate_stop(p)
        m = h.metrics()
        fx_end = h.brake_force_front[-1] + h.brake_force_rear[-1]
        # the measured steady force, the torque-based prediction and the metric agree
        tf, tr = torques_nm(10.0, BrakeActuation(), p)
        assert fx_end == pytest.approx(bm.steady_brake_force(p, tf, tr), rel=3e-6)  # measured 2.4e-7
        assert m["steady_brake_force"] == pytest.approx(fx_end, rel=2e-3)
        assert h.pitch[-1] == pytest.approx(bm.quasi_static_pitch(p, fx_end), rel=1e-2)
        assert h.pitch[-1] == pytest.approx(m["quasi_static_pitch"], rel=1e-2)
        # without the tire correction the steady pitch is Fx·h/kp (rigid tires): smaller
        assert m["quasi_static_pitch_rigid"] < m["quasi_static_pitch"]


def test_standstill_holds_without_creep():
    h = simulate_stop(P, run_to_standstill=True, max_time_s=25.0)
    assert np.all(h.speed >= 0.0)
    assert np.all(h.wheel_speed_front >= 0.0) and np.all(h.wheel_speed_rear >= 0.0)
    rest = np.nonzero(h.speed == 0.0)[0]
    assert rest.size > 1000
    i = rest[0]
    assert np.all(h.speed[i:] == 0.0)
    assert np.ptp(h.distance[i:]) == 0.0
    assert np.all(h.wheel_speed_front[i:] == 0.0)
    assert np.all(np.isfinite(h.pitch)) and np.max(np.abs(h.pitch)) < 0.05
    # at rest the braking force vanishes and the body settles back toward level
    assert abs(h.pitch[-1]) < 0.1 * np.max(h.pitch)


def test_simulate_stop_is_the_documented_stepper_loop():
    act = BrakeActuation(demand_time_s=0.5)
    road = road_for_run("medium", 300.0, P.wheelbase, seed=3)
    h = simulate_stop(P, act, road=road)
    s = BrakingStepper(P, road=road)
    pitch, speed = [s.pitch], [s.speed]
    k = 0
    while True:
        s.step(*torques_nm(k * s.dt, act, P))
        k += 1
        pitch.append(s.pitch)
        speed.append(s.speed)
        if s.stopped:
            break
    assert np.array_equal(h.pitch, pitch) and np.array_equal(h.speed, speed)
    assert h.speed[-1] < 1.0 <= h.speed[-2]
    assert h.t[0] == 0.0 and h.t[1] == s.dt


def test_metrics_from_arrays_equal_history_metrics():
    h = simulate_stop(P, BrakeActuation(demand_time_s=1.0))
    m = braking_metrics(h.t, h.speed, h.distance, h.pitch, h.deflection_front, h.deflection_rear,
                        h.accel_x, 1.0, P)
    assert m == h.metrics()
    # stop time from the demand, interpolated to V = 1 m/s
    assert 13.0 < m["stop_time"] < 17.0
    assert m["peak_travel"] == max(m["travel_front"], m["travel_rear"])
    assert m["max_decel"] <= P.tire_mu * P.g


def test_gravity_term_stops_later_peaks_barely_change():
    a = simulate_stop(P).metrics()
    b = simulate_stop(P, options=BrakingOptions(gravity_term=True)).metrics()
    assert b["stop_time"] > a["stop_time"] * 1.01
    assert b["peak_pitch"] == pytest.approx(a["peak_pitch"], rel=5e-3)  # measured 5.5e-4


def test_stepper_accessors_consistent():
    s = BrakingStepper(P)
    for k in range(1500):
        s.step(*torques_nm(k * s.dt, BrakeActuation(), P))
    d = s.sample()
    assert d["speed"] == s.speed and d["pitch"] == s.pitch and d["step"] == 1500
    assert s.tire_load_front + s.tire_load_rear == pytest.approx(P.total_mass * P.g, rel=3e-3)  # measured 3e-4
    assert s.accel_x == pytest.approx(-(s.brake_force_front + s.brake_force_rear) / P.total_mass, rel=1e-12)
    assert 0.0 < s.slip_front < 0.1 and 0.0 < s.slip_rear < 0.1
    assert s.brake_torque_front > 0 and s.road_front == 0.0
    assert s.deflection_front == pytest.approx(s.unsprung_front - (s.bounce - P.Lf * s.pitch))
    assert not s.stopped


def test_subnormal_guard_flushes_tiny_values():
    s = BrakingStepper(P, initial_speed_mps=10.0)
    y = s.state
    y[bm.IZS] = 1e-300
    y[bm.IVPHI] = -1e-310
    s.set_state(y)
    for _ in range(64):
        s.step(0.0, 0.0)
    assert s.bounce == 0.0 and s.pitch_rate == 0.0


def test_road_replaceable_between_steps():
    s = BrakingStepper(P, initial_speed_mps=10.0)
    s.step(0.0, 0.0)
    s.road = road_for_run("rough", 50.0, P.wheelbase, seed=1)
    for _ in range(500):
        s.step(0.0, 0.0)
    assert s.road_front != 0.0 and abs(s.bounce) > 0.0


@pytest.mark.parametrize("call, word", [
    (lambda: simulate_stop(P, initial_speed_mps=0.0), "speed"),
    (lambda: simulate_stop(P, initial_speed_mps=-5.0), "speed"),
    (lambda: simulate_stop(P, initial_speed_mps=math.nan), "speed"),
    (lambda: BrakingStepper(P, dt_s=0.0), "dt_s"),
    (lambda: BrakingStepper(P, initial_speed_mps=-1.0), "initial_speed_mps"),
    (lambda: BrakingStepper(P).step(math.nan, 0.0), "torques"),
    (lambda: BrakingStepper(P).step(-1.0, 0.0), "torques"),
    (lambda: simulate_stop(P, max_time_s=0.0), "max_time_s"),
])
def test_bad_input(call, word):
    with pytest.raises(ParameterError, match=word):
        call()


def test_half_step_changes_nothing_visible():
    a = simulate_stop(P).metrics()
    b = simulate_stop(P, dt_s=5e-4).metrics()
    # measured: peaks <= 2.7e-7, max_decel 8e-11, stop_time 4.4e-5
    for key, tol in (("peak_pitch", 3e-6), ("peak_travel", 3e-6), ("stop_time", 5e-4), ("max_decel", 1e-9)):
        assert b[key] == pytest.approx(a[key], rel=tol), key
