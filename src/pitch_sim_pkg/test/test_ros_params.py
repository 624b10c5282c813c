"""ros_params: specs from the core, checks with one-line reasons, vehicle from values."""

import math

import pytest

from pitch_sim_pkg.core import params as vp
from pitch_sim_pkg.core.params import ParameterError
from pitch_sim_pkg.nodes.ros_params import (AUTO_DAMPING, Param, check_param, spec_table,
                                            vehicle_from_values, vehicle_param_specs)


def test_every_vehicle_field_is_a_parameter_with_its_unit():
    specs = {p.name: p for p in vehicle_param_specs()}
    assert set(specs) == set(vp.FIELD_NAMES)
    assert specs["ms"].unit == "kg" and specs["ms"].lo == 0.0 and specs["ms"].lo_open
    assert specs["csf"].default == AUTO_DAMPING
    assert "kg" in specs["ms"].describe()


@pytest.mark.parametrize("name, value, text", [
    ("ms", -1.0, "ms = -1 kg is out of range"), ("ms", math.nan, "not a number"),
    ("D", 1.0, "D = 1"), ("config", "IV", "unknown configuration"), ("tuning", "S9", "unknown tuning"),
    ("csf", -5.0, "csf = -5")])
def test_bad_vehicle_values_get_the_core_sentence(name, value, text):
    p = {s.name: s for s in vehicle_param_specs()}[name]
    with pytest.raises(ParameterError, match=text.replace("(", r"\(")):
        check_param(p, value)


def test_generic_checks():
    p = Param("x", 1.0, "a length", unit="m", lo=0.0, hi=2.0, lo_open=True)
    assert check_param(p, 1) == 1.0 and isinstance(check_param(p, 1), float)
    for bad in (0.0, 2.5, math.nan, "a", True):
        with pytest.raises(ParameterError):
            check_param(p, bad)
    c = Param("m", "a", "mode", kind="str", choices=("a", "b"))
    with pytest.raises(ParameterError, match="allowed: a, b"):
        check_param(c, "z")
    i = Param("n", 1, "count", kind="int", lo=1, hi=5)
    with pytest.raises(ParameterError):
        check_param(i, 0)
    assert spec_table([p])[0]["allowed"] == "in (0, 2]"


def test_vehicle_from_values():
    assert vehicle_from_values({"config": "II", "tuning": "S3"}) == vp.vehicle("II", "S3")
    v = vehicle_from_values({"config": "I", "tuning": "S1", "ksf": 3e5})
    assert v.ksf == 3e5 and v.tuning == "custom"
    v = vehicle_from_values({"config": "I", "tuning": "S1", "csf": AUTO_DAMPING, "wheelbase": 6.0})
    assert v.csf is None and v.wheelbase == 6.0
    with pytest.raises(ParameterError):
        vehicle_from_values({"config": "I", "tuning": "S1", "ms": -1.0})
