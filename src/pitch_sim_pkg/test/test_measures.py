"""Suspension measures (Eqs. 5–19): identities as property tests, bounds, inverse."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from pitch_sim_pkg.core import measures as m
from pitch_sim_pkg.core.params import ParameterError, vehicle

stiff = st.floats(1e3, 5e6)
length = st.floats(0.2, 10.0)


@settings(max_examples=200, deadline=None)
@given(stiff, stiff, length, length)
def test_eq6_identity_coupled_equals_unconnected(ksf, ksr, Lf, Lr):
    kb, kp, a_k = m.eq6_coupled_parameters(ksf, ksr, Lf, Lr)
    assert np.allclose(m.coupled_stiffness_matrix(kb, kp, a_k), m.unconnected_stiffness_matrix(ksf, ksr, Lf, Lr),
                       rtol=1e-10, atol=0)


def test_eq6_identity_fails_for_wrong_coupled_parameters():
    kb, kp, a_k = m.eq6_coupled_parameters(3e5, 6e5, 3.6, 1.9)
    assert not np.allclose(m.coupled_stiffness_matrix(kb, 1.1 * kp, a_k), m.unconnected_stiffness_matrix(3e5, 6e5, 3.6, 1.9))
    assert not np.allclose(m.coupled_stiffness_matrix(kb, kp, -a_k), m.unconnected_stiffness_matrix(3e5, 6e5, 3.6, 1.9))


@settings(max_examples=200, deadline=None)
@given(stiff, stiff, length, length)
def test_psr_cpsr_identities(ksf, ksr, Lf, Lr):
    L = Lf + Lr
    D = m.load_distribution(Lf, Lr)
    pm = m.pitch_margin(ksf, ksr, D)
    kb, kp, a_k = m.eq6_coupled_parameters(ksf, ksr, Lf, Lr)
    assert pm == pytest.approx(a_k / L, abs=1e-12)
    assert m.psr(ksf, ksr) == pytest.approx(1 - (2 * pm + D) ** 2, abs=1e-12)
    assert m.psr(ksf, ksr) == pytest.approx(4 * kp / (kb * L ** 2), abs=1e-12)
    assert m.psr(ksf, ksr) == pytest.approx(np.sin(2 * m.beta(ksf, ksr)) ** 2, abs=1e-12)
    assert m.cpsr(ksf, ksr, D) == pytest.approx(m.psr(ksf, ksr) + 4 * pm ** 2, abs=1e-12)
    assert m.cpsr(ksf, ksr, D) == pytest.approx(4 * (kp + kb * a_k ** 2) / (kb * L ** 2), abs=1e-12)
    assert m.cpsr(ksf, ksr, D) == pytest.approx(m.cpsr_from_pm(pm, D), abs=1e-12)
    lo, hi = m.pm_bounds(D)
    assert lo - 1e-12 <= pm <= hi + 1e-12
    clo, chi = m.cpsr_bounds(D)
    assert clo - 1e-12 <= m.cpsr(ksf, ksr, D) <= chi + 1e-12
    assert 0 <= m.psr(ksf, ksr) <= 1 + 1e-12
    assert np.cos(2 * m.alpha(Lf, Lr)) == pytest.approx(D, abs=1e-12)
    assert m.alpha_from_d(D) == pytest.approx(m.alpha(Lf, Lr), abs=1e-9)


@settings(max_examples=200, deadline=None)
@given(st.floats(1e4, 5e6), st.floats(-0.95, 0.95), st.floats(0.0, 1.0))
def test_inverse_round_trip(kb, D, t):
    lo, hi = m.pm_bounds(D)
    pm = lo + t * (hi - lo)
    ksf, ksr = m.spring_rates_for_pm(kb, D, pm)
    assert ksf + ksr == pytest.approx(kb, rel=1e-12)
    if min(ksf, ksr) > 1e-6 * kb:
        assert m.pitch_margin(ksf, ksr, D) == pytest.approx(pm, abs=1e-9)


def test_inverse_at_the_bounds_gives_a_zero_spring():
    ksf, ksr = m.spring_rates_for_pm(9e5, 0.306, (1 - 0.306) / 2)
    assert ksf == pytest.approx(0.0, abs=1e-6) and ksr == pytest.approx(9e5)
    ksf, ksr = m.spring_rates_for_pm(9e5, 0.306, -(1 + 0.306) / 2)
    assert ksr == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize("args", [(9e5, 0.306, 0.4), (9e5, 0.306, -0.7), (9e5, 1.0, 0.0), (-1.0, 0.0, 0.0),
                                  (9e5, 0.0, float("nan"))])
def test_inverse_rejects_impossible_values(args):
    with pytest.raises(ParameterError, match="out of range"):
        m.spring_rates_for_pm(*args)


def test_vectorized():
    ksf = np.array([312.3e3, 222.3e3])
    ksr = np.array([587.7e3, 677.7e3])
    assert m.pitch_margin(ksf, ksr, 0.306) == pytest.approx([0.0, 0.1], abs=1e-12)
    assert m.unconnected_stiffness_matrix(ksf, ksr, 3.0, 2.0).shape == (2, 2, 2)


def test_suspension_measures_of_a_paper_vehicle():
    s = m.suspension_measures(vehicle("II", "S1"))
    assert s["pm"] == pytest.approx(0.0) and s["psr"] == pytest.approx(1.0) and s["cpsr"] == pytest.approx(1.0)
    assert s["f_front_hz"] == pytest.approx(s["f_rear_hz"])  # even load, equal springs


@pytest.mark.parametrize("config, tuning, pm", [("I", "S1", 0.1), ("II", "S4", -0.2), ("III", "S2", 0.0)])
def test_with_pitch_margin_keeps_kb_and_d_and_gives_that_pm(config, tuning, pm):
    base = vehicle(config, tuning)
    v = m.with_pitch_margin(base, pm)
    assert float(m.pitch_margin(v.ksf, v.ksr, v.D)) == pytest.approx(pm, abs=1e-12)
    assert v.kb == pytest.approx(base.kb, rel=1e-12) and v.D == base.D and v.tuning == "custom"
    lo, hi = m.pm_bounds(base.D)
    with pytest.raises(ParameterError, match="PM = .* is out of range"):
        m.with_pitch_margin(base, float(hi) + 0.01)
