"""Brake actuation: the pressure program of Sec. 6, the torque split, and validation."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from hypothesis import given, strategies as st

from pitch_sim_pkg.core import brake_actuation as ba
from pitch_sim_pkg.core.brake_actuation import BrakeActuation, phase, pressure_kpa, torques_nm
from pitch_sim_pkg.core.params import ParameterError, vehicle

MSG = Path(__file__).resolve().parents[2] / "pitch_msgs_pkg" / "msg" / "BrakeCommand.msg"


def test_paper_program_points():
    act = BrakeActuation(demand_time_s=2.0)
    assert pressure_kpa(0.0, act) == 0.0
    assert pressure_kpa(2.0 + 0.75, act) == 0.0  # end of reaction + lag
    assert pressure_kpa(2.0 + 0.75 + 0.125, act) == pytest.approx(86.0, rel=1e-12)
    assert pressure_kpa(3.0, act) == pytest.approx(172.0, rel=1e-12)
    assert pressure_kpa(100.0, act) == 172.0
    assert [phase(t, act) for t in (1.9, 2.0, 2.7, 2.8, 3.0, 50.0)] == [0, 1, 1, 2, 3, 3]


def test_never_brake():
    for d in (math.inf, None):
        act = BrakeActuation(demand_time_s=d)
        assert not act.brakes
        assert pressure_kpa(1e6, act) == 0.0
        assert phase(1e6, act) == ba.PHASE_IDLE
        assert torques_nm(1e6, act, vehicle()) == (0.0, 0.0)
        assert math.isnan(ba.demand_time_or_nan(act))


def test_phase_numbers_match_message_constants():
    text = MSG.read_text()
    for name in ("PHASE_IDLE", "PHASE_REACTION_LAG", "PHASE_RISE", "PHASE_HOLD"):
        line = next(ln for ln in text.splitlines() if f" {name}=" in ln)
        assert int(line.split("=")[1].split()[0]) == getattr(ba, name)


def test_static_load_split_and_gain():
    p = vehicle("I", "S1")
    act = BrakeActuation()
    tf, tr = torques_nm(5.0, act, p)
    assert tf + tr == pytest.approx(98.2 * 172.0, rel=1e-12)
    share = p.static_tire_front / (p.static_tire_front + p.static_tire_rear)
    assert tf / (tf + tr) == pytest.approx(share, rel=1e-12)
    # The static tire loads sum to the total weight.
    assert p.static_tire_front + p.static_tire_rear == pytest.approx(p.total_mass * p.g, rel=1e-12)


def test_custom_numbers():
    act = BrakeActuation(demand_time_s=1.0, reaction_lag_s=0.5, rise_time_s=1.0,
                         target_pressure_kpa=100.0, torque_gain_nm_per_kpa=10.0, front_share=0.25)
    tf, tr = torques_nm(2.0, act, vehicle())
    assert (tf, tr) == pytest.approx((125.0, 375.0), rel=1e-12)
    assert act.max_torque_nm == 1000.0


@given(t=st.floats(-10, 100), d=st.floats(0, 10), lag=st.floats(0, 2), rise=st.floats(1e-3, 2))
def test_pressure_bounded_monotone(t, d, lag, rise):
    act = BrakeActuation(demand_time_s=d, reaction_lag_s=lag, rise_time_s=rise)
    p1, p2 = pressure_kpa(t, act), pressure_kpa(t + 0.01, act)
    assert 0.0 <= p1 <= p2 <= 172.0


@pytest.mark.parametrize("kwargs, word", [
    (dict(target_pressure_kpa=-1.0), "target_pressure_kpa"),
    (dict(torque_gain_nm_per_kpa=math.nan), "torque_gain_nm_per_kpa"),
    (dict(rise_time_s=0.0), "rise_time_s"),
    (dict(reaction_lag_s=-0.1), "reaction_lag_s"),
    (dict(front_share=1.5), "front_share"),
    (dict(front_share=-0.1), "front_share"),
    (dict(demand_time_s=-1.0), "demand_time_s"),
    (dict(demand_time_s=math.nan), "demand_time_s"),
    (dict(target_pressure_kpa="a lot"), "target_pressure_kpa"),
])
def test_bad_input(kwargs, word):
    with pytest.raises(ParameterError) as err:
        BrakeActuation(**kwargs)
    msg = str(err.value)
    assert word in msg and "\n" not in msg
