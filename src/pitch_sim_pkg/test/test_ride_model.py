"""Ride model (Eq. 1): matrices, state space, outputs, natural frequencies."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from pitch_sim_pkg.core import measures
from pitch_sim_pkg.core.params import vehicle
from pitch_sim_pkg.core.ride_model import (OUT, OUTPUT_NAMES, damping_ratios, matrices, natural_frequencies,
                                           point_positions, state_space, static_response)


@pytest.mark.parametrize("config", ["I", "II", "III"])
def test_matrices_symmetric_and_body_block_is_eq3(config):
    p = vehicle(config, "S2")
    m = matrices(p)
    for a in (m.M, m.C, m.K):
        assert np.allclose(a, a.T)
    assert np.allclose(m.K[:2, :2], measures.unconnected_stiffness_matrix(p.ksf, p.ksr, p.Lf, p.Lr))
    # Off-diagonal bounce–pitch term is kb·a_k (Eq. 3).
    assert m.K[0, 1] == pytest.approx(p.kb * float(measures.coupling_coordinate(p.ksf, p.ksr, p.Lf, p.Lr)))
    assert np.all(np.linalg.eigvalsh(m.K) > 0)


def test_equations_of_motion_by_forces():
    # Independent: evaluate the four force balances of MODEL.md at a random state.
    p = vehicle("I", "S3")
    rng = np.random.default_rng(0)
    q, qd, u = rng.normal(size=4), rng.normal(size=4), rng.normal(size=2)
    zs, ph, zuf, zur = q
    df, dr = zs - p.Lf * ph - zuf, zs + p.Lr * ph - zur
    ddf, ddr = qd[0] - p.Lf * qd[1] - qd[2], qd[0] + p.Lr * qd[1] - qd[3]
    Ff = -(p.ksf * df + p.damping_front * ddf)
    Fr = -(p.ksr * dr + p.damping_rear * ddr)
    acc = np.array([(Ff + Fr) / p.ms, (-p.Lf * Ff + p.Lr * Fr) / p.Is,
                    (-Ff - p.ktf * (zuf - u[0])) / p.muf, (-Fr - p.ktr * (zur - u[1])) / p.mur])
    ss = state_space(p)
    xdot = ss.A @ np.concatenate([q, qd]) + ss.B @ u
    assert np.allclose(xdot[:4], qd) and np.allclose(xdot[4:], acc)


def test_outputs_definitions():
    p = vehicle("II", "S4")
    ss = state_space(p)
    rng = np.random.default_rng(1)
    x, u = rng.normal(size=8), rng.normal(size=2)
    y = ss.Cy @ x + ss.Dy @ u
    qdd = (ss.A @ x + ss.B @ u)[4:]
    xp = point_positions(p)
    assert xp[0] == pytest.approx(p.Lf) and xp[-1] == pytest.approx(-p.Lr)
    for i in range(5):
        assert y[i] == pytest.approx(qdd[0] - xp[i] * qdd[1])
    assert y[OUT["pitch_accel"]] == pytest.approx(qdd[1])
    assert y[OUT["bounce_accel"]] == pytest.approx(qdd[0])
    assert y[OUT["tire_force_front"]] == pytest.approx(p.ktf * (u[0] - x[2]))
    assert y[OUT["tire_force_rear"]] == pytest.approx(p.ktr * (u[1] - x[3]))
    assert y[OUT["travel_front"]] == pytest.approx(x[2] - (x[0] - p.Lf * x[1]))
    assert y[OUT["travel_rear"]] == pytest.approx(x[3] - (x[0] + p.Lr * x[1]))
    assert len(OUTPUT_NAMES) == ss.Cy.shape[0] == 11


@settings(max_examples=30, deadline=None)
@given(st.floats(-0.1, 0.1), st.floats(-0.1, 0.1))
def test_static_response_is_rigid_and_force_free(hf, hr):
    p = vehicle("III", "S5")
    x = static_response(p, [hf, hr])
    ss = state_space(p)
    y = ss.Cy @ x + ss.Dy @ np.array([hf, hr])
    assert np.allclose(y, 0.0, atol=1e-9)  # no acceleration, tire force or deflection at rest
    if hf == hr:
        assert np.allclose(x[:4], [hf, 0, hf, hf])


def test_natural_frequencies_against_state_matrix():
    p = vehicle("I", "S1")
    undamped = natural_frequencies(p)
    A0 = state_space(p.replace(damping_ratio=0.0)).A
    lam = np.linalg.eigvals(A0)
    assert np.allclose(np.sort(np.abs(lam.imag))[::2] / (2 * np.pi), undamped, rtol=1e-9)
    assert np.all(np.linalg.eigvals(state_space(p).A).real < 0)  # damped model is stable
    assert 0.5 < undamped[0] < 1.5 and 7 < undamped[2] < 12  # body modes ~1 Hz, wheel hop ~10 Hz
    zeta = damping_ratios(p)
    assert np.all((zeta > 0.05) & (zeta < 0.5))


def test_decoupled_body_modes_when_pm_zero_and_rigid_tires():
    # PM = 0 and very stiff tires: bounce and pitch decouple; f = √(kb/ms) and √(kp'/Is).
    p = vehicle("II", "S1", ktf=1e12, ktr=1e12, muf=1.0, mur=1.0)
    f = natural_frequencies(p)[:2]
    fb = np.sqrt(p.kb / p.ms) / (2 * np.pi)
    fp = np.sqrt((p.ksf * p.Lf ** 2 + p.ksr * p.Lr ** 2) / p.Is) / (2 * np.pi)
    assert np.allclose(sorted(f), sorted([fb, fp]), rtol=2e-5)  # measured 1.6e-6 (tires 1e12 N/m, not rigid)
