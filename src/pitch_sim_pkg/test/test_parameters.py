"""contract.parameters: each node's specs derived from the core, the core objects built from a
node's values, a scenario validated once."""

import dataclasses
import math

import numpy as np
import pytest

from pitch_sim_pkg.contract import parameters as cp
from pitch_sim_pkg.contract.schema import check_param, to_core
from pitch_sim_pkg.core import measures
from pitch_sim_pkg.core import params as vp
from pitch_sim_pkg.core import road as rd
from pitch_sim_pkg.core.brake_actuation import BrakeActuation
from pitch_sim_pkg.core.braking_model import BrakingOptions
from pitch_sim_pkg.core.params import ParameterError


def _specs(node, **kw):
    return cp.node_specs(**kw)[node]


def test_every_vehicle_field_is_a_parameter_with_its_unit():
    specs = {p.name: p for p in cp.vehicle_param_specs()}
    assert set(specs) == set(vp.FIELD_NAMES)
    assert specs["ms"].unit == "kg" and specs["ms"].lo == 0.0 and specs["ms"].lo_open
    assert math.isnan(specs["csf"].default) and specs["csf"].absent  # None: from damping_ratio
    assert "kg" in specs["ms"].describe()


@pytest.mark.parametrize("config, tuning", [("I", "S1"), ("II", "S3"), ("III", "S5")])
def test_vehicle_defaults_follow_config_and_tuning(config, tuning):
    values = cp.defaults(cp.VEHICLE_NODE, {"config": config, "tuning": tuning})
    assert cp.vehicle_from_values(values) == vp.vehicle(config, tuning)


@pytest.mark.parametrize("name, value, text", [
    ("ms", -1.0, "ms = -1 kg is out of range"), ("ms", math.nan, "not a number"),
    ("D", 1.0, "D = 1"), ("config", "IV", "unknown configuration"), ("tuning", "S9", "unknown tuning"),
    ("csf", -5.0, "csf = -5")])
def test_bad_vehicle_values_get_the_core_sentence(name, value, text):
    with pytest.raises(ParameterError, match=text.replace("(", r"\(")):
        check_param(_specs(cp.VEHICLE_NODE)[name], value)


def test_vehicle_from_values():
    assert cp.vehicle_from_values({"config": "II", "tuning": "S3"}) == vp.vehicle("II", "S3")
    v = cp.vehicle_from_values({"config": "I", "tuning": "S1", "ksf": 3e5})
    assert v.ksf == 3e5 and v.tuning == "custom"
    v = cp.vehicle_from_values({"config": "I", "tuning": "S1", "csf": math.nan, "wheelbase": 6.0})
    assert v.csf is None and v.wheelbase == 6.0
    with pytest.raises(ParameterError):
        cp.vehicle_from_values({"config": "I", "tuning": "S1", "ms": -1.0})


def test_pitch_margin_sets_the_spring_rates_at_the_same_kb_and_d():
    base = vp.vehicle("II", "S2")
    assert cp.vehicle_from_values({"config": "II", "tuning": "S2", "pitch_margin": math.nan}) == base
    v = cp.vehicle_from_values({"config": "II", "tuning": "S2", "pitch_margin": 0.1})
    assert float(measures.pitch_margin(v.ksf, v.ksr, v.D)) == pytest.approx(0.1, abs=1e-12)
    assert v.kb == pytest.approx(base.kb, rel=1e-12) and v.D == base.D and v.tuning == "custom"
    assert v == measures.with_pitch_margin(base, 0.1)  # the one core function
    with pytest.raises(ParameterError, match="PM = 0.9 is out of range"):
        cp.vehicle_from_values({"config": "II", "tuning": "S2", "pitch_margin": 0.9})


def test_brake_specs_are_the_brake_actuation_fields_with_the_cores_defaults():
    specs = _specs(cp.BRAKE_NODE)
    fields = [f.name for f in dataclasses.fields(BrakeActuation)]
    assert list(specs)[:len(fields)] == fields
    assert cp.actuation_from_values(cp.defaults(cp.BRAKE_NODE)) == BrakeActuation()
    never = cp.actuation_from_values(dict(cp.defaults(cp.BRAKE_NODE), demand_time_s=math.inf))
    assert not never.brakes
    split = cp.actuation_from_values(dict(cp.defaults(cp.BRAKE_NODE), front_share=0.3))
    assert split.front_share == 0.3


def test_braking_options_are_derived_once():
    opts = BrakingOptions()
    v, m = _specs(cp.VEHICLE_NODE), _specs(cp.METRICS_NODE)
    assert v["stop_speed_mps"].default == m["stop_speed_mps"].default == opts.stop_speed_mps
    assert v["gravity_term"].default is opts.gravity_term
    assert v["stop_speed_mps"].lo == 0.0 and v["stop_speed_mps"].lo_open


def test_road_period_sentinel_is_the_fft_length():
    values = dict(cp.defaults(cp.ROAD_NODE), road="B", length_m=50.0, seed=3)
    road, label, *_ = cp.road_from_values(values)
    assert label == "B" and to_core(_specs(cp.ROAD_NODE)["period_m"], values["period_m"]) is None
    lib = rd.synthesize(rd.road_spec("B"), 50.0, values["spacing_m"], 3, 0.0, period_m=None)
    assert np.array_equal(road.elevation, lib.elevation)
    with pytest.raises(ParameterError, match="segment_length_m"):
        cp.check_road_values(dict(values, segment_length_m=0.01))


def test_a_scenario_is_checked_value_by_value_and_node_by_node():
    out = cp.check_scenario({"vehicle_node": {"ms": 20000, "config": "II"},
                             "brake_node": {"rise_time_s": 1}, "/**": {"use_sim_time": True}})
    assert out["vehicle_node"]["ms"] == 20000.0 and isinstance(out["vehicle_node"]["ms"], float)
    for params, text in [
            ({"vehicle_node": {"bogus": 1}}, "vehicle_node has no parameter 'bogus'"),
            ({"nonode": {}}, "unknown node 'nonode'"),
            ({"brake_node": {"rise_time_s": 0.0}}, "rise_time_s = 0 s"),
            ({"vehicle_node": {"pitch_margin": 0.9}}, "PM = 0.9"),
            ({"road_profile_node": {"road": "file"}}, "profile_file")]:
        with pytest.raises(ParameterError, match=text):
            cp.check_scenario(params)


# --- the vehicle node's group check ----------------------------------------------------------
def test_consumer_names():
    assert cp.consumer_names(" metrics_node, recorder ,,") == ("metrics_node", "recorder")
    assert cp.consumer_names("") == ()


def test_vehicle_node_check_fits_every_period_in_the_lead_in_lockstep_with_consumers():
    values = cp.defaults(cp.VEHICLE_NODE, {"mode": "lockstep", "consumers": "metrics_node",
                                           "max_lead_steps": 100, "batch_size": 200})
    with pytest.raises(ParameterError, match="batch_size = 200 is a message every 200 steps, more "
                       "than max_lead_steps = 100"):
        cp.vehicle_node_check(values)
    with pytest.raises(ParameterError, match="state_rate_hz = 5 is a message every 200 steps"):
        cp.vehicle_node_check(dict(values, batch_size=10, state_rate_hz=5.0))
    # state off (0 Hz) has no period; realtime, or no consumers: no lead to fit in
    assert cp.vehicle_node_check(dict(values, batch_size=10, state_rate_hz=0.0)) == vp.vehicle("I", "S1")
    assert cp.vehicle_node_check(dict(values, mode="realtime")) == vp.vehicle("I", "S1")
    assert cp.vehicle_node_check(dict(values, consumers=" ")) == vp.vehicle("I", "S1")
    with pytest.raises(ParameterError, match="ms = -1 kg"):  # then the vehicle's own check
        cp.vehicle_node_check(dict(values, mode="realtime", ms=-1.0))
