"""Batch braking (core/braking_batch.py) against the scalar stepper's stops, case by case."""

import math

import pytest

from pitch_sim_pkg.core.brake_actuation import BrakeActuation
from pitch_sim_pkg.core.braking_batch import METRIC_KEYS, braking_rows, simulate_stops
from pitch_sim_pkg.core.braking_model import BrakingOptions
from pitch_sim_pkg.core.braking_sim import simulate_stop
from pitch_sim_pkg.core.braking_study import ROW_KEYS, braking_row
from pitch_sim_pkg.core.params import ParameterError, vehicle


def _assert_close(batch: dict, scalar: dict, rel: float = 1e-9) -> None:
    for key in METRIC_KEYS:
        a, b = batch[key], scalar[key]
        if math.isnan(b):
            assert math.isnan(a), key
        else:
            assert a == pytest.approx(b, rel=rel, abs=1e-15), key


# Vehicles that differ in every constant the batch holds per case (different stops, slip floors,
# damping, tire split); one batch must reproduce each one's own scalar stop.
MIXED = [vehicle("I", "S3"), vehicle("II", "S5", damping_ratio=0.35), vehicle("III", "S4", h=1.9),
         vehicle("I", "S2", csf=9e3, csr=14e3, tire_mu=0.5, Iwr=80.0)]


def test_paper_stops_equal_scalar_stepper():
    batch = simulate_stops(MIXED[:2])
    for p, m in zip(MIXED[:2], batch):
        _assert_close(m, simulate_stop(p).metrics())


@pytest.mark.parametrize("act,opt,v0", [
    (BrakeActuation(demand_time_s=0.3034, rise_time_s=0.1, front_share=0.7), BrakingOptions(), 12.0),
    (BrakeActuation(target_pressure_kpa=300.0), BrakingOptions(gravity_term=True, stop_speed_mps=0.5), 9.0),
])
def test_other_programs_and_options_equal_scalar(act, opt, v0):
    batch = simulate_stops(MIXED, act, opt, v0)
    for p, m in zip(MIXED, batch):
        _assert_close(m, simulate_stop(p, act, opt, v0).metrics())


def test_no_stop_within_max_time_gives_nan_like_scalar():
    weak = BrakeActuation(target_pressure_kpa=5.0)
    m = simulate_stops(MIXED[:1], weak, initial_speed_mps=20.0, max_time_s=2.0)[0]
    ref = simulate_stop(MIXED[0], weak, initial_speed_mps=20.0, max_time_s=2.0).metrics()
    assert math.isnan(ref["stop_time"]) and math.isnan(m["stop_time"])
    _assert_close(m, ref)


def test_case_result_does_not_depend_on_batch_company():
    alone = simulate_stops([MIXED[1]], initial_speed_mps=6.0)[0]
    with_others = simulate_stops(MIXED, initial_speed_mps=6.0)[1]
    assert alone == with_others


def test_rows_match_braking_study_rows():
    rows = braking_rows(MIXED[:1], initial_speed_mps=6.0)
    ref, _ = braking_row(MIXED[0], initial_speed_mps=6.0)
    assert list(rows[0]) == list(ROW_KEYS)
    for k in ROW_KEYS[2:]:
        assert rows[0][k] == pytest.approx(ref[k], rel=1e-9, abs=1e-15)


@pytest.mark.parametrize("kw,match", [
    ({"vehicles": []}, "empty"),
    ({"dt_s": 0.02}, "dt_s"),
    ({"initial_speed_mps": 0.0}, "initial speed"),
    ({"max_time_s": math.inf}, "max_time_s"),
    ({"actuation": BrakeActuation(demand_time_s=None)}, "demand"),
])
def test_bad_inputs_one_line(kw, match):
    args = {"vehicles": MIXED[:1], **kw}
    with pytest.raises(ParameterError, match=match) as exc:
        simulate_stops(**args)
    assert "\n" not in str(exc.value)
