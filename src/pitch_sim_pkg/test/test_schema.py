"""contract.schema: checks with one-line reasons (params files, ROS values, command-line options), the one sentinel convention, specs derived
from a core dataclass."""

import argparse
import dataclasses
import math

import pytest

from pitch_sim_pkg.contract.schema import (ABSENT_FLOAT, ABSENT_STR, Param, check_param,
                                           check_values, field_default, from_core, is_absent,
                                           normalize_yaml_value, option_type,
                                           params_from_dataclass, spec_table, to_core,
                                           unknown_parameters_text)
from pitch_sim_pkg.core.brake_actuation import BrakeActuation
from pitch_sim_pkg.core.braking_model import BrakingOptions
from pitch_sim_pkg.core.params import ParameterError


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


def test_the_sentinel_is_nan_for_a_float_and_empty_for_a_string():
    share = Param("share", ABSENT_FLOAT, "a share", lo=0.0, hi=1.0, absent="the static split")
    assert check_param(share, math.nan) is not None and is_absent(share, math.nan)
    assert to_core(share, math.nan) is None and to_core(share, 0.25) == 0.25
    assert math.isnan(from_core(share, None)) and from_core(share, 0.5) == 0.5
    assert "nan: the static split" in share.allowed_text()
    with pytest.raises(ParameterError, match="share = 1.5"):
        check_param(share, 1.5)  # the sentinel does not widen the range
    plain = dataclasses.replace(share, absent="")
    with pytest.raises(ParameterError, match="nan"):
        check_param(plain, math.nan)  # no absent meaning: NaN is an error as always
    assert not is_absent(plain, math.nan)
    path = Param("out", ABSENT_STR, "output file", kind="str", absent="don't write")
    assert to_core(path, "") is None and to_core(path, "a.json") == "a.json"
    assert from_core(path, None) == ""


def test_specs_from_a_core_dataclass_accept_exactly_what_the_core_accepts():
    specs = {p.name: p for p in params_from_dataclass(BrakeActuation)}
    assert set(specs) == {f.name for f in dataclasses.fields(BrakeActuation)}
    core = BrakeActuation()
    for name, p in specs.items():
        default = to_core(p, p.default)
        assert default == getattr(core, name), name  # each default written once, in the core
    assert specs["rise_time_s"].unit == "s" and specs["torque_gain_nm_per_kpa"].unit == "N m/kPa"
    assert specs["front_share"].absent and not specs["rise_time_s"].absent
    for name in ("reaction_lag_s", "rise_time_s", "target_pressure_kpa", "front_share"):
        for v in (-1.0, -1e-9, 0.0, 0.5, 1.0, 1.5, math.inf, math.nan):
            try:
                BrakeActuation(**{name: v})
                core_ok = True
            except ParameterError:
                core_ok = False
            try:
                check_param(specs[name], v)
                schema_ok = not (math.isnan(v) and specs[name].absent)  # NaN there is None
            except ParameterError:
                schema_ok = False
            assert schema_ok == core_ok, (name, v)


def test_bool_fields_and_overrides():
    (g,) = params_from_dataclass(BrakingOptions, ("gravity_term",), runtime=False)
    assert g.kind == "bool" and g.default is False and not g.runtime
    (d,) = params_from_dataclass(BrakeActuation, ("demand_time_s",), demand_time_s={"absent": ""})
    assert check_param(d, math.inf) == math.inf  # inf: a demand that never comes
    with pytest.raises(ParameterError):
        check_param(d, math.nan)
    assert field_default(BrakingOptions, "stop_speed_mps") == BrakingOptions().stop_speed_mps


def test_check_values_normalizes_and_names_unknown_parameters():
    specs = {"x": Param("x", 1.0, "a length", unit="m", lo=0.0)}
    out = check_values(specs, {"x": 2, "use_sim_time": True}, "some_node")
    assert out == {"x": 2.0, "use_sim_time": True} and isinstance(out["x"], float)
    with pytest.raises(ParameterError, match="some_node has no parameter 'y'; allowed: x"):
        check_values(specs, {"y": 1.0}, "some_node")
    assert normalize_yaml_value(specs["x"], 0) == 0.0 and normalize_yaml_value(specs["x"], True) is True


def test_unknown_parameters_are_named_never_an_empty_list():
    assert unknown_parameters_text("n", ["y"], ["b", "a"]) == "n has no parameter 'y'; allowed: a, b"
    assert unknown_parameters_text("n", ["y", "z"], ["a"]) == "n has no parameters 'y', 'z'; allowed: a"
    with pytest.raises(ValueError, match="needs the offending names"):
        unknown_parameters_text("n", [], ["a"])


@pytest.mark.parametrize("kind, value, words", [
    ("float", "abc", "t = 'abc' is not a number (s)"),
    ("float", True, "t = True is not a number (s)"),
    ("float", [1, 2], "t = [1, 2] is not a number (s)"),
    ("float", math.nan, "t = nan is not a number (s); must be in (0, 10]"),
    ("int", 2.5, "t = 2.5 is not an integer; must be in (0, 10]"),
    ("int", True, "t = True is not an integer; must be in (0, 10]"),
    ("int", 11, "t = 11 s is out of range: must be in (0, 10]"),
    ("bool", "no", "t = 'no' is not a boolean (true or false)"),
    ("bool", 1, "t = 1 is not a boolean (true or false)"),
    ("str_array", "ab", "t = 'ab' must be a list of non-empty strings"),  # not ['a', 'b']
    ("str_array", 3, "t = 3 must be a list of non-empty strings"),
])
def test_a_value_of_the_wrong_type_is_one_clear_sentence(kind, value, words):
    p = Param("t", None, "a test value", unit="s", kind=kind, lo=0.0, lo_open=True, hi=10.0)
    with pytest.raises(ParameterError) as err:
        check_param(p, value)
    assert str(err.value) == words


def test_an_option_is_checked_as_its_param_is():
    p = Param("duration_s", 1.0, "how long", unit="s", lo=0.0, lo_open=True, hi=1e6)
    parse = option_type(p)
    assert parse("2.5") == 2.5 and parse("1e3") == 1000.0
    for text, words in [("nan", "duration_s = nan is not a number (s); must be in (0, 1e+06]"),
                        ("inf", "duration_s = inf s is out of range: must be in (0, 1e+06]"),
                        ("-1", "duration_s = -1 s is out of range"),
                        ("1e300", "duration_s = 1e+300 s is out of range"),
                        ("soon", "duration_s = 'soon' is not a number (s)")]:
        with pytest.raises(argparse.ArgumentTypeError) as err:
            parse(text)
        assert str(err.value).startswith(words), err.value
    n = option_type(Param("chunk", 4, "bytes per chunk", unit="bytes", kind="int", lo=1, hi=1e8))
    assert n("4096") == 4096
    with pytest.raises(argparse.ArgumentTypeError, match="chunk = '4.5' is not an integer"):
        n("4.5")
