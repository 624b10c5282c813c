"""Time-domain ride simulation: exact FOH discretization, stepper = batch = reference loop,
and convergence to the frequency-domain rms."""

import numpy as np
import pytest
import scipy.linalg as sl
from scipy import signal

from pitch_sim_pkg.core.frequency import rms_frequency
from pitch_sim_pkg.core.params import ParameterError, TUNING_NAMES, vehicle
from pitch_sim_pkg.core.ride_model import OUT, OUTPUT_NAMES, state_space
from pitch_sim_pkg.core.ride_sim import RideStepper, discretize, simulate, simulate_batch
from pitch_sim_pkg.core.road import FlatRoad, RoadRangeError, road_spec, synthesize
from pitch_sim_pkg.core.study import SPEEDS_KMH, study_roads
from pitch_sim_pkg.core.road import PAPER_ROADS


def test_phi_is_matrix_exponential():
    p = vehicle("I", "S2")
    d = discretize(p, 1e-3)
    assert np.allclose(d.Phi, sl.expm(state_space(p).A * 1e-3), rtol=1e-12, atol=1e-15)


def test_foh_recursion_matches_scipy_lsim_for_piecewise_linear_input():
    # lsim integrates exactly for an input linear between samples: an independent FOH.
    p = vehicle("III", "S4")
    ss = state_space(p)
    dt, n = 1e-3, 3000
    rng = np.random.default_rng(5)
    u = np.cumsum(rng.normal(scale=1e-4, size=(n, 2)), axis=0)
    x0 = rng.normal(scale=1e-3, size=8)
    t = np.arange(n) * dt
    _, _, xref = signal.lsim((ss.A, ss.B, np.eye(8), np.zeros((8, 2))), u, t, X0=x0, interp=True)
    d = discretize(p, dt)
    x = np.empty((n, 8))
    x[0] = x0
    for k in range(n - 1):
        x[k + 1] = d.Phi @ x[k] + d.G0 @ u[k] + d.G1 @ u[k + 1]
    assert np.allclose(x, xref, rtol=1e-9, atol=1e-13 * np.abs(xref).max())  # measured 1.2e-14·max abs


def test_stepper_equals_reference_loop_and_batch():
    p = vehicle("I", "S3")
    road = synthesize(road_spec("rough"), 200.0, 0.05, seed=4)
    V, T = 20.0, 3.0
    ref = simulate(p, V, road, T)
    st = RideStepper(p, 1e-3, road, V)
    for k in range(1, ref["x"].shape[0]):
        st.step()
        if k % 500 == 0 or k == ref["x"].shape[0] - 1:
            assert np.allclose(st.state, ref["x"][k], rtol=1e-9, atol=1e-13)
            assert np.allclose(st.outputs(), ref["y"][k], rtol=1e-8, atol=1e-9)
            assert st.distance == pytest.approx(ref["distance"][k], rel=1e-12)
    y = ref["y"][:-1]
    batch = simulate_batch([p, p], [V, V], [road, road], T)
    assert np.allclose(batch.rms[0], np.sqrt(np.mean(y ** 2, axis=0)), rtol=1e-9)
    assert np.allclose(batch.rms[0], batch.rms[1])


def test_stepper_fields():
    p = vehicle("II", "S2")
    road = synthesize(road_spec("B"), 100.0, 0.05, seed=1)
    st = RideStepper(p, 1e-3, road, 15.0)
    for _ in range(700):
        st.step()
    x = st.state
    assert st.bounce == x[0] and st.pitch == x[1] and st.unsprung_front == x[2] and st.unsprung_rear == x[3]
    assert st.bounce_rate == x[4] and st.pitch_rate == x[5]
    assert st.deflection_front == pytest.approx(x[2] - (x[0] - p.Lf * x[1]))
    assert st.deflection_rear == pytest.approx(x[3] - (x[0] + p.Lr * x[1]))
    assert st.road_front == pytest.approx(float(road.height(p.wheelbase + st.distance)))
    assert st.road_rear == pytest.approx(float(road.height(st.distance)))
    assert st.tire_load_front == pytest.approx(p.static_tire_front + p.ktf * (st.road_front - x[2]))
    assert st.tire_load_rear == pytest.approx(p.static_tire_rear + p.ktr * (st.road_rear - x[3]))
    y = st.outputs()
    assert y[OUT["bounce_accel"]] == st.bounce_accel and y[OUT["pitch_accel"]] == st.pitch_accel
    assert st.time_s == pytest.approx(0.7) and st.distance == pytest.approx(10.5)


def test_rest_on_flat_road_stays_static_and_tire_loads_are_static():
    p = vehicle("I", "S1")
    st = RideStepper(p)
    st.run(2000)
    assert st.state == (0.0,) * 8
    assert st.tire_load_front == p.static_tire_front and st.tire_load_rear == p.static_tire_rear
    assert st.bounce_accel == 0.0 and st.pitch_accel == 0.0


def test_speed_change_between_steps_and_road_end():
    p = vehicle("I", "S1")
    road = synthesize(road_spec("A"), 10.0, 0.05, seed=0)
    st = RideStepper(p, 1e-3, road, 1.0)
    st.run(100)
    st.speed = 3.0
    st.run(100)
    assert st.distance == pytest.approx(0.4)
    st.speed = 100.0
    with pytest.raises(RoadRangeError):
        st.run(1000)


def test_denormal_states_are_flushed():
    st = RideStepper(vehicle("I", "S1"))
    st._x = [1e-310] * 8
    st.run(1024)
    assert st.state == (0.0,) * 8


def test_bad_arguments():
    with pytest.raises(ParameterError):
        RideStepper(vehicle(), speed_mps=-1.0)
    with pytest.raises(ParameterError):
        discretize(vehicle(), 0.0)
    with pytest.raises(ParameterError):
        simulate_batch([vehicle()], [-3.0], [FlatRoad()], 1.0)


def test_time_domain_rms_within_3_percent_of_frequency_domain_configuration_I():
    # Every output, every tuning × road × speed of configuration I (75 cases), 40 s records on
    # roads whose period is the record length (study.py), after 5 s of settling.
    record, warm = 40.0, 5.0
    ps = [vehicle("I", t) for t in TUNING_NAMES]
    roads = study_roads(PAPER_ROADS, SPEEDS_KMH, max(p.wheelbase for p in ps), record, warm, seed=3)
    cases = [(p, r, v) for p in ps for r in PAPER_ROADS for v in SPEEDS_KMH]
    speeds = [v / 3.6 for _, _, v in cases]
    t = simulate_batch([c[0] for c in cases], speeds, [roads[(r, v)] for _, r, v in cases], record,
                       warmup_s=warm).rms
    f = rms_frequency([c[0] for c in cases], speeds, [road_spec(r) for _, r, _ in cases])
    err = np.abs(t / f - 1)
    worst = np.unravel_index(np.argmax(err), err.shape)
    assert err.max() < 0.03, (cases[worst[0]][1:], OUTPUT_NAMES[worst[1]], err.max())
