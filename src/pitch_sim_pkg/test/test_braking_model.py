"""Eq. 20 right-hand side: against an independent total-force implementation, closed forms and
the model's invariants."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pitch_sim_pkg.core import braking_model as bm
from pitch_sim_pkg.core import ride_model
from pitch_sim_pkg.core.braking_model import BrakingOptions, eq20_rhs, eq20_outputs
from pitch_sim_pkg.core.params import ParameterError, all_paper_vehicles, vehicle

P = vehicle("I", "S1")


def reference_rhs(y, u, p, gravity_term=False):
    """MODEL.md's Eq. 20 written with TOTAL forces (static + dynamic), nothing shared with bm."""
    x, V, zs, vzs, phi, vphi, zuf, vuf, zur, vur, wf, wr = y
    tbf, tbr, z0f, slf, z0r, slr = u
    g, L = p.g, p.wheelbase
    Lf, Lr = L * (1 + p.D) / 2, L * (1 - p.D) / 2
    csf = 2 * p.damping_ratio * math.sqrt(p.ksf * p.ms * Lr / L)
    csr = 2 * p.damping_ratio * math.sqrt(p.ksr * p.ms * Lf / L)
    df, dr = zuf - (zs - Lf * phi), zur - (zs + Lr * phi)
    ddf, ddr = vuf - (vzs - Lf * vphi), vur - (vzs + Lr * vphi)
    ff = p.ms * g * Lr / L + p.ksf * df + csf * ddf
    fr = p.ms * g * Lf / L + p.ksr * dr + csr * ddr
    fzf0 = (p.ms * Lr / L + p.muf) * g
    fzr0 = (p.ms * Lf / L + p.mur) * g
    fzf = max(0.0, fzf0 + p.ktf * (z0f - zuf) + p.ctf * (slf * V - vuf))
    fzr = max(0.0, fzr0 + p.ktr * (z0r - zur) + p.ctr * (slr * V - vur))

    def mf(s, fz):
        bs = p.tire_B * s
        return p.tire_mu * fz * math.sin(p.tire_C * math.atan(bs - p.tire_E * (bs - math.atan(bs))))

    fxf = mf((V - wf * p.rf) / V, fzf)
    fxr = mf((V - wr * p.rr) / V, fzr)
    M = p.ms + p.muf + p.mur
    ax = (-(fxf + fxr) + (p.ms * g * phi if gravity_term else 0.0)) / M
    return np.array([
        V, ax,
        vzs, (ff + fr - p.ms * g) / p.ms,
        vphi, (-ff * Lf + fr * Lr + fxf * (p.h + zs - z0f) + fxr * (p.h + zs - z0r)) / p.Is,
        vuf, (-ff + fzf - p.muf * g) / p.muf,
        vur, (-fr + fzr - p.mur * g) / p.mur,
        (fxf * p.rf - tbf) / p.Iwf, (fxr * p.rr - tbr) / p.Iwr,
    ])


def random_case(rng, V):
    y = np.zeros(bm.N_STATE)
    y[bm.IX] = rng.uniform(0, 100)
    y[bm.IV] = V
    y[[bm.IZS, bm.IZUF, bm.IZUR]] = rng.normal(0, 0.01, 3)
    y[bm.IPHI] = rng.normal(0, 0.01)
    y[[bm.IVZS, bm.IVPHI, bm.IVZUF, bm.IVZUR]] = rng.normal(0, 0.1, 4)
    slip = rng.uniform(-0.05, 0.3, 2)
    y[bm.IWF] = V * (1 - slip[0]) / P.rf
    y[bm.IWR] = V * (1 - slip[1]) / P.rr
    u = np.array([rng.uniform(0, 2e4), rng.uniform(0, 2e4), rng.normal(0, 0.01), rng.normal(0, 0.02),
                  rng.normal(0, 0.01), rng.normal(0, 0.02)])
    return y, u


@pytest.mark.parametrize("gravity", [False, True])
def test_matches_total_force_form(gravity):
    rng = np.random.default_rng(1)
    opts = BrakingOptions(gravity_term=gravity)
    for p in (P, vehicle("III", "S5"), vehicle("II", "S2", h=1.1, rf=0.52, Iwr=55.0)):
        for _ in range(50):
            y, u = random_case(rng, rng.uniform(10.0, 40.0))  # above any slip floor
            got = eq20_rhs(y, u, p, opts, dt_s=None)
            want = reference_rhs(y, u, p, gravity)
            scale = np.maximum(np.abs(want), 1e-6)
            assert np.all(np.abs(got - want) <= 1e-9 * scale + 1e-9), (got - want)


def test_static_equilibrium_is_exact():
    for p in all_paper_vehicles():
        y = bm.initial_state(p, 25.0)
        d = eq20_rhs(y, np.zeros(6), p)
        assert d[bm.IX] == 25.0
        assert np.all(np.abs(d[1:]) < 1e-12)


def test_tire_cannot_pull_the_road():
    y = bm.initial_state(P, 20.0)
    y[bm.IZUF] = 0.2  # front axle lifted far above the road: tire spring would pull
    y[bm.IWF] = 0.9 * 20.0 / P.rf  # braking slip, but no load -> no force
    out = eq20_outputs(y, np.zeros(6), P)
    assert out["fzf"] == 0.0 and out["fxf"] == 0.0
    d = eq20_rhs(y, np.zeros(6), P)
    # The axle only feels its suspension and gravity (static tire load removed).
    ff = P.ksf * (0.2) + 0.0
    assert d[bm.IVZUF] == pytest.approx((-P.static_tire_front - ff) / P.muf, rel=1e-12)


def test_magic_formula_peak():
    s = np.linspace(0, 1, 200001)
    f = bm.magic_formula(s, 1e4, P)
    assert np.max(f) == pytest.approx(P.tire_mu * 1e4, rel=1e-8)
    s_peak = s[np.argmax(f)]
    assert 0.1 < s_peak < 0.2  # MODEL.md: peak near 15 % slip
    assert bm.magic_formula(0.0, 1e4, P) == 0.0
    # initial slope μ·B·C
    assert bm.magic_formula(1e-7, 1.0, P) / 1e-7 == pytest.approx(bm.slip_stiffness_per_load(P), rel=1e-5)


def test_braking_moment_arm_includes_bounce_and_road():
    """φ̈ depends on zs and z0 through the arm h + zs − z0 of each tire force."""
    y, u = bm.initial_state(P, 20.0), np.zeros(6)
    y[bm.IWF] = y[bm.IWR] = 0.95 * 20.0 / P.rf
    out = eq20_outputs(y, u, P, dt_s=None)
    base = eq20_rhs(y, u, P, dt_s=None)[bm.IVPHI]
    u2 = u.copy()
    u2[bm.IN_Z0F] = 0.01  # road up 1 cm under the front; compensate the tire load change
    y2 = y.copy()
    y2[bm.IZUF] = 0.01
    y2[bm.IZS] = y2[bm.IZUR] = 0.0
    # Move the front axle with the road so Fzf is unchanged; the suspension compresses by 1 cm.
    d2 = eq20_rhs(y2, u2, P, dt_s=None)[bm.IVPHI]
    expect = (-P.Lf * P.ksf * 0.01 - out["fxf"] * 0.01) / P.Is
    assert d2 - base == pytest.approx(expect, rel=1e-9)


def test_nose_down_under_braking():
    y = bm.initial_state(P, 20.0)
    y[bm.IWF] = y[bm.IWR] = 0.97 * 20.0 / P.rf
    d = eq20_rhs(y, np.zeros(6), P)
    assert d[bm.IVPHI] > 0  # braking forces pitch the nose down (φ > 0)
    assert d[bm.IV] < 0


def test_slip_floor_holds_denominator():
    floor = bm.auto_slip_floor(P, 1e-3)
    y = bm.initial_state(P, 2.0)
    y[bm.IWF] = 1.8 / P.rf  # V − ω r = 0.2 m/s
    out = eq20_outputs(y, np.zeros(6), P, dt_s=1e-3)
    assert out["sf"] == pytest.approx(0.2 / floor, rel=1e-12)
    plain = eq20_outputs(y, np.zeros(6), P, dt_s=None)
    assert plain["sf"] == pytest.approx(0.1, rel=1e-12)
    # Above the floor the two are the same equations.
    y = bm.initial_state(P, floor * 1.5)
    y[bm.IWF] = 0.9 * floor * 1.5 / P.rf
    a = eq20_rhs(y, np.ones(6), P, dt_s=1e-3)
    b = eq20_rhs(y, np.ones(6), P, dt_s=None)
    assert np.array_equal(a, b)


@pytest.mark.parametrize("p", all_paper_vehicles()[::4], ids=lambda p: f"{p.config}{p.tuning}")
def test_auto_floor_keeps_wheel_mode_stable(p):
    """∂ω̇/∂ω at low speed (below the floor) times dt stays inside RK4's region (−2.785, 0) even
    with 40 % more load than static on the axle."""
    dt = 1e-3
    for idx, izu in ((bm.IWF, bm.IZUF), (bm.IWR, bm.IZUR)):
        y = bm.initial_state(p, 0.5)
        kt = p.ktf if idx == bm.IWF else p.ktr
        fz0 = p.static_tire_front if idx == bm.IWF else p.static_tire_rear
        y[izu] = -0.4 * fz0 / kt
        eps = 1e-7
        y1 = y.copy()
        y1[idx] += eps
        lam = (eq20_rhs(y1, np.zeros(6), p, dt_s=dt)[idx] - eq20_rhs(y, np.zeros(6), p, dt_s=dt)[idx]) / eps
        assert -2.785 < lam * dt < 0


def test_friction_rules_at_standstill():
    y = bm.initial_state(P, 0.0)
    d = eq20_rhs(y, np.array([5e3, 5e3, 0, 0, 0, 0]), P)
    assert d[bm.IV] == 0.0 and d[bm.IWF] == 0.0 and d[bm.IWR] == 0.0
    # gravity term with a nose-down pitch and the brake on: still no creep
    y[bm.IPHI] = 0.01
    d = eq20_rhs(y, np.array([5e3, 5e3, 0, 0, 0, 0]), P, BrakingOptions(gravity_term=True))
    assert d[bm.IV] == 0.0


def test_quasi_static_pitch_against_static_solve():
    """The corrected quasi-static pitch = the fixed point of the 4-DOF static problem
    K q = [0, Fx·(h + zs), 0, 0] (suspension and tires, the arm growing with the bounce)."""
    for p in all_paper_vehicles():
        K = ride_model.matrices(p).K
        fx = 3e4
        q = np.zeros(4)
        for _ in range(100):
            q = np.linalg.solve(K, np.array([0.0, fx * (p.h + q[0]), 0.0, 0.0]))
        assert bm.quasi_static_pitch(p, fx) == pytest.approx(q[1], rel=1e-10)
        kp = p.wheelbase ** 2 * p.ksf * p.ksr / p.kb
        assert bm.quasi_static_pitch(p, fx, tire_correction=False) == pytest.approx(fx * p.h / kp, rel=1e-12)


def test_steady_brake_force_includes_wheel_inertia():
    f = bm.steady_brake_force(P, 6e3, 1e4)
    a = f / P.total_mass
    fxf = (6e3 - P.Iwf * a / P.rf) / P.rf
    fxr = (1e4 - P.Iwr * a / P.rr) / P.rr
    assert f == pytest.approx(fxf + fxr, rel=1e-12)


@pytest.mark.parametrize("kwargs, word", [
    (dict(slip_floor_mps=-1.0), "slip_floor_mps"),
    (dict(slip_floor_mps=math.nan), "slip_floor_mps"),
    (dict(stop_speed_mps=0.0), "stop_speed_mps"),
    (dict(gravity_term="yes"), "gravity_term"),
    (dict(standstill_speed_mps=math.inf), "standstill_speed_mps"),
])
def test_bad_options(kwargs, word):
    with pytest.raises(ParameterError, match=word):
        BrakingOptions(**kwargs)


def test_bad_initial_speed():
    for v in (-1.0, math.nan, math.inf):
        with pytest.raises(ParameterError, match="speed"):
            bm.initial_state(P, v)
