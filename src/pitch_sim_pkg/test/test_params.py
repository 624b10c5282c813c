"""Vehicle parameters: the paper's values, validation with one-line errors, YAML round trip."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, strategies as st

from pitch_sim_pkg.core import params as vp
from pitch_sim_pkg.core.params import ParameterError, VehicleParams, vehicle


def test_paper_configurations_and_geometry():
    p = vehicle("I", "S1")
    assert (p.ms, p.Is, p.kb) == (15753.0, 175034.0, pytest.approx(900e3))
    assert p.Lf / p.Lr == pytest.approx(1.88, abs=0.005)  # the paper's Lf/Lr of configuration I
    assert p.Lf + p.Lr == pytest.approx(p.wheelbase)
    assert (p.Lf - p.Lr) / p.wheelbase == pytest.approx(p.D)
    assert vehicle("III", "S1").Lf / vehicle("III", "S1").Lr == pytest.approx(0.67, abs=0.005)
    for c in vp.CONFIG_NAMES:
        for t in vp.TUNING_NAMES:
            q = vehicle(c, t)
            assert q.kb == pytest.approx(vp.CONFIGURATIONS[c].kb, rel=1e-9)  # kb held per config


def test_damping_ratio_defines_damping_per_axle_share():
    p = vehicle("II", "S3")
    zeta_f = p.damping_front / (2 * math.sqrt(p.ksf * p.ms * p.Lr / p.wheelbase))
    assert zeta_f == pytest.approx(0.2)
    assert p.replace(csf=1234.0).damping_front == 1234.0
    # a derived value never goes stale after a change of spring rate
    assert p.replace(ksf=2 * p.ksf).damping_front == pytest.approx(p.damping_front * math.sqrt(2))


def test_static_loads_balance_the_weight():
    p = vehicle("I", "S2")
    assert p.static_tire_front + p.static_tire_rear == pytest.approx(p.total_mass * p.g)
    # moment balance about the c.g.: front share × Lf = rear share × Lr
    assert p.static_suspension_front * p.Lf == pytest.approx(p.static_suspension_rear * p.Lr)


@pytest.mark.parametrize("change, words", [
    (dict(ms=-1.0), "ms = -1 kg is out of range: must be > 0"),
    (dict(Is=0.0), "Is = 0 kg m^2 is out of range"),
    (dict(wheelbase=float("nan")), "wheelbase = nan m is out of range"),
    (dict(ksr=float("inf")), "ksr = inf N/m is out of range"),
    (dict(D=1.0), "D = 1 - is out of range: must be in (-1, 1)"),
    (dict(D=-1.5), "D = -1.5"),
    (dict(damping_ratio=-0.1), "damping_ratio = -0.1"),
    (dict(tire_mu="lots"), "tire_mu = 'lots' is not a number (-)"),
    (dict(ms=True), "ms = True is not a number (kg)"),  # a YAML true is not 1 kg
    (dict(ksf="3e5"), "ksf = '3e5' is not a number (N/m)"),  # text, even if it reads as one
    (dict(h=[1.5]), "h = [1.5] is not a number (m)"),
    (dict(csf=False), "csf = False is not a number (N s/m)"),
    (dict(colour=1.0), "unknown vehicle parameter 'colour'"),
])
def test_impossible_values_are_rejected_in_one_line(change, words):
    with pytest.raises(ParameterError) as err:
        vehicle("I", "S1", **change)
    assert words in str(err.value)
    assert "\n" not in str(err.value)


def test_unknown_configuration_and_tuning():
    with pytest.raises(ParameterError, match="unknown configuration 'IV'; allowed: I, II, III"):
        vehicle("IV")
    with pytest.raises(ParameterError, match="unknown tuning 'S9'"):
        vehicle("I", "S9")
    custom = vehicle("I", "S9", ksf=3e5, ksr=6e5)  # explicit rates make any label acceptable
    assert (custom.ksf, custom.ksr) == (3e5, 6e5)
    assert vehicle("I", "S1", ksf=3e5, ksr=6e5).tuning == "custom"


def test_yaml_round_trip(tmp_path):
    p = vehicle("III", "S4", wheelbase=6.1, csr=9000.0)
    path = tmp_path / "v.yaml"
    vp.save_yaml(p, str(path))
    assert vp.load_yaml(str(path)) == p


def test_yaml_errors_are_one_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("vehicle:\n  config: I\n  spring: 3\n")
    with pytest.raises(ParameterError, match="unknown vehicle parameter 'spring'"):
        vp.load_yaml(str(bad))
    bad.write_text("[1, 2")
    with pytest.raises(ParameterError, match="is not valid YAML"):
        vp.load_yaml(str(bad))
    with pytest.raises(ParameterError, match="cannot read vehicle file"):
        vp.load_yaml(str(tmp_path / "missing.yaml"))
    bad.write_text("- 1\n- 2\n")
    with pytest.raises(ParameterError, match="must hold a mapping"):
        vp.load_yaml(str(bad))


def test_from_dict_partial_override_keeps_paper_values():
    p = VehicleParams.from_dict({"config": "II", "tuning": "S2", "h": 1.2})
    assert p.h == 1.2 and p.ksf == vp.TUNINGS["II"]["S2"][0] and p.ms == 10932.6


@given(name=st.sampled_from([n for n in vp.FIELD_NAMES if n not in ("config", "tuning", "csf", "csr")]),
       value=st.floats(allow_nan=True, allow_infinity=True))
def test_check_value_agrees_with_the_published_ranges(name, value):
    lo, hi, _ = vp.FIELD_RANGES[name]
    try:
        vp.check_value(name, value)
        accepted = True
    except ParameterError:
        accepted = False
    if not math.isfinite(value) or value < lo or value > hi:
        assert not accepted
    elif lo < value < hi:
        assert accepted


@pytest.mark.parametrize("rng, good, bad, text", [
    (vp.FieldRange("s", 0.0, True), (0.0, 3.0), (-1.0, math.inf, math.nan), "must be finite and >= 0"),
    (vp.FieldRange("s", 0.0, True, math.inf, True), (0.0, math.inf), (-1.0, -math.inf), "must be >= 0"),
    (vp.FieldRange("-", 0.0, True, 1.0, True), (0.0, 1.0), (1.5, -0.1), "must be in [0, 1]"),
    (vp.FieldRange("m/s", 0.0, False), (1e-9,), (0.0,), "must be finite and > 0")])
def test_field_range_check_names_value_unit_and_range(rng, good, bad, text):
    for v in good:
        assert vp.check_field("x", v, rng) == v
    for v in bad:
        with pytest.raises(ParameterError, match=r"^x = \S+ " + rng.unit.replace("-", r"\-")):
            vp.check_field("x", v, rng)
    if bad[0] == bad[0]:  # not NaN: the range sentence
        with pytest.raises(ParameterError, match=text.replace("[", r"\[").replace("]", r"\]")):
            vp.check_field("x", bad[0], rng)
    with pytest.raises(ParameterError, match="not a number"):
        vp.check_field("x", "1", rng)


def test_none_only_where_the_field_says_what_it_means():
    assert vp.check_field("x", None, vp.FieldRange(absent="derived")) is None
    with pytest.raises(ParameterError):
        vp.check_field("x", None, vp.FieldRange())
    assert vp.field_range("csf").absent and not vp.field_range("ksf").absent
    assert vp.field_range("D") == vp.FieldRange("-", -1.0, False, 1.0, False)


def test_one_type_check_for_every_number():
    assert vp.as_number("x", 3) == 3.0 and isinstance(vp.as_number("x", 3), float)
    assert vp.as_number("x", np.float32(0.5)) == 0.5 and vp.as_number("x", np.int64(2)) == 2.0
    for bad in (True, np.bool_(False), "1", None, [1.0], {"a": 1}):
        with pytest.raises(ParameterError, match=r"^y = .* is not a number \(s\)$"):
            vp.as_number("y", bad, "s")
    assert vp.as_integer("n", np.int64(7)) == 7
    for bad in (True, 2.7, 2.0, "7"):
        with pytest.raises(ParameterError, match="is not an integer"):
            vp.as_integer("n", bad)
    assert vp.as_bool("b", False) is False
    for bad in ("no", "false", 0, 1, None):
        with pytest.raises(ParameterError, match=r"is not a boolean \(true or false\)"):
            vp.as_bool("b", bad)


@pytest.mark.parametrize("text, value", [
    ("3e5", 3e5), ("1.0e5", 1e5), ("-2.5E-3", -2.5e-3), ("3.0e+5", 3e5), (".5", 0.5), ("7", 7),
    ("'3e5'", "3e5"), ("true", True), ("1.2.3", "1.2.3"), ("e5", "e5"), (".nan", None)])
def test_user_yaml_reads_numbers_as_yaml_1_2_and_ros_do(text, value):
    """PyYAML (YAML 1.1) makes 3e5 a string; a user's ksf: 3e5 is a number (as rcl reads it)."""
    got = vp.yaml_load(text)
    if value is None:
        assert math.isnan(got)
    else:
        assert got == value and type(got) is type(value)


def test_a_vehicle_file_with_a_bool_or_text_for_a_number_is_rejected(tmp_path):
    for text, words in [("ms: true\n", "ms = True is not a number (kg)"),
                        ("vehicle: {ksf: '312300'}\n", "ksf = '312300' is not a number (N/m)")]:
        (tmp_path / "v.yaml").write_text(text)
        with pytest.raises(ParameterError) as err:
            vp.load_yaml(str(tmp_path / "v.yaml"))
        assert str(err.value) == words
    (tmp_path / "v.yaml").write_text("config: I\ntuning: S1\nksf: 3.0e5\nksr: 6e5\n")
    assert vp.load_yaml(str(tmp_path / "v.yaml")).ksf == 3e5  # exponents without a sign: numbers
