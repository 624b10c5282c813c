"""nodes.ros_params: the rclpy adapter, on a stand-in node (no DDS): descriptors, the two-stage
declaration, one on-set callback that keeps the old value on a bad one."""

import math
from types import SimpleNamespace

import pytest
import rclpy
from rcl_interfaces.srv import SetParameters
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.parameter import Parameter

from pitch_sim_pkg.contract.parameters import (metrics_node_specs, vehicle_from_values, vehicle_label_specs,
                                               vehicle_specs_after_labels)
from pitch_sim_pkg.contract.schema import Param
from pitch_sim_pkg.core.params import ParameterError, vehicle
from pitch_sim_pkg.nodes.ros_params import (NodeParameters, UndeclaredParameters,
                                             check_startup_names, descriptor, refuse_undeclared,
                                             startup_names)


class FakeNode:
    """What NodeParameters uses of an rclpy Node; ``given`` are the start-up overrides."""

    def __init__(self, given=None):
        self.given = dict(given or {})
        self.declared = []
        self.callbacks = []
        self.warnings = []

    def declare_parameter(self, name, default, desc):
        assert not self.callbacks, "declared after the on-set callback was installed"
        self.declared.append((name, default, desc))
        return SimpleNamespace(value=self.given.get(name, default))

    def add_on_set_parameters_callback(self, cb):
        self.callbacks.append(cb)

    def add_pre_set_parameters_callback(self, cb):
        self.pre = cb

    def has_parameter(self, name):
        return name in [n for n, *_ in self.declared]

    def get_logger(self):
        return SimpleNamespace(warning=self.warnings.append)


def _vehicle_params(node):
    return NodeParameters(node, vehicle_label_specs(), group_check=vehicle_from_values,
                          more=vehicle_specs_after_labels)  # as vehicle_node does


def test_the_defaults_follow_the_config_and_tuning_given_at_start():
    node = FakeNode({"config": "II", "tuning": "S4"})
    prm = _vehicle_params(node)
    assert [n for n, *_ in node.declared[:2]] == ["config", "tuning"] and len(node.callbacks) == 1
    prm.check_all()
    assert prm.built == vehicle("II", "S4")  # built once, by the group check
    defaults = {n: d for n, d, _ in node.declared}
    assert defaults["ms"] == vehicle("II", "S4").ms and defaults["ksf"] == vehicle("II", "S4").ksf


def test_a_bad_change_is_rejected_with_the_core_reason_and_the_old_value_kept():
    node = FakeNode()
    prm = _vehicle_params(node)
    prm.check_all()
    before = dict(prm.values)
    (cb,) = node.callbacks
    r = cb([SimpleNamespace(name="pitch_margin", value=0.9)])
    assert not r.successful and "PM = 0.9 is out of range" in r.reason
    assert prm.values == before  # (the same objects: NaN defaults compare equal by identity)
    r = cb([SimpleNamespace(name="pitch_margin", value=0.1), SimpleNamespace(name="use_sim_time", value=True)])
    assert r.successful and prm.values["pitch_margin"] == 0.1
    assert prm.built.tuning == "custom" and node.warnings  # a vehicle field: applies at the next start


def test_descriptor_ranges_only_where_both_bounds_are_finite_and_no_sentinel():
    d = descriptor(Param("x", 1.0, "a length", unit="m", lo=0.0, hi=2.0))
    assert [(r.from_value, r.to_value) for r in d.floating_point_range] == [(0.0, 2.0)]
    assert "(m)" in d.description
    assert not descriptor(Param("y", 1.0, "a length", lo=0.0)).floating_point_range
    # rclpy would reject the NaN sentinel by range before the schema could accept it
    assert not descriptor(Param("p", math.nan, "a period", lo=0.0, hi=1.0, absent="none")).floating_point_range
    assert descriptor(Param("n", 1, "count", kind="int", lo=1, hi=5)).integer_range[0].to_value == 5


class OverridesNode(FakeNode):
    """FakeNode with start-up values (``-p``), type-checked at declaration as rclpy does."""

    def __init__(self, **given):
        super().__init__()
        self.given = {n: Parameter(n, value=v) for n, v in given.items()}

    def declare_parameter(self, name, default, desc):
        self.declared.append((name, default, desc))
        prm = self.given.get(name)
        if prm is not None and prm.type_.value != desc.type:  # what rclpy does
            raise InvalidParameterTypeException(prm, Parameter.Type(desc.type).name)
        return SimpleNamespace(value=default if prm is None else prm.value)


def test_an_integer_for_a_double_at_start_is_one_line_and_at_run_time_that_double():
    with pytest.raises(ParameterError) as err:
        NodeParameters(OverridesNode(window_s=1), metrics_node_specs())
    assert str(err.value) == "window_s = 1: expected a double (write 1.0), got an integer"
    node = OverridesNode(ack_every_steps=5)
    prm = NodeParameters(node, metrics_node_specs())
    prm.check_all()
    assert prm.values["ack_every_steps"] == 5
    # at run time an integer is that double (ros2 param set metrics_node publish_rate_hz 20)
    (changed,) = node.pre([Parameter("publish_rate_hz", value=20)])
    assert changed.type_ == Parameter.Type.DOUBLE and changed.value == 20.0
    (kept,) = node.pre([Parameter("ack_every_steps", value=7)])
    assert kept.type_ == Parameter.Type.INTEGER


@pytest.mark.parametrize("given, words", [
    ({"window_s": "abc"}, "window_s = abc: expected a double, got a string"),
    ({"window_s": True}, "window_s = True: expected a double, got a boolean"),
    ({"ack_every_steps": 2.5}, "ack_every_steps = 2.5: expected an integer, got a double"),
    ({"summary_json": 5}, "summary_json = 5: expected a string, got an integer"),
])
def test_another_type_mismatch_at_start_is_one_line(given, words):
    with pytest.raises(ParameterError) as err:
        NodeParameters(OverridesNode(**given), metrics_node_specs())
    assert str(err.value) == words


@pytest.fixture
def context():
    """An rclpy context of this process (nodes, no other process, no waiting on DDS)."""
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    ctx.try_shutdown()


def _set_via_service(node, **values):
    """What `ros2 param set` gets back: rclpy's parameter service callback, called directly."""
    req = SetParameters.Request(parameters=[Parameter(n, value=v).to_parameter_msg()
                                            for n, v in values.items()])
    return node._parameter_service._set_parameters_callback(req, SetParameters.Response()).results


def test_an_undeclared_parameter_is_named_with_the_allowed_ones(context):
    """rclpy alone answers "Invalid access to undeclared parameter(s): []" (issue 16)."""
    node = rclpy.create_node("metrics_node", context=context)
    try:
        NodeParameters(node, metrics_node_specs()).check_all()
        (r,) = _set_via_service(node, windw_s=2.0)
        assert not r.successful and "\n" not in r.reason and "[]" not in r.reason
        assert r.reason.startswith("metrics_node has no parameter 'windw_s'; allowed: ack_every_steps, ")
        assert ", use_sim_time, " in r.reason and r.reason.endswith("window_s")
        with pytest.raises(UndeclaredParameters, match=r"^metrics_node has no parameters 'a', 'b'; allowed: "):
            node.set_parameters_atomically([Parameter("a", value=1), Parameter("b", value=2)])
        (ok,) = _set_via_service(node, window_s=2.0)  # a declared one still goes through
        assert ok.successful and node.get_parameter("window_s").value == 2.0
    finally:
        node.destroy_node()


def test_a_node_without_a_schema_names_its_parameters_too(context):
    node = rclpy.create_node("recorder", context=context)  # as Recorder and Replay do
    try:
        refuse_undeclared(node)
        (r,) = _set_via_service(node, duration_s=5.0)
        assert r.reason.startswith("recorder has no parameter 'duration_s'; allowed: ")
        assert r.reason.endswith("use_sim_time") and "[]" not in r.reason  # rclpy's own names
    finally:
        node.destroy_node()


# --- start-up names: a misspelt -p is refused, not run with the default -------------------------
def test_startup_names_from_p_and_the_nodes_own_params_file_sections(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("metrics_node:\n  ros__parameters:\n    window_s: 2.0\n    a: {b: 1}\n"
                 "/metrics_node:\n  ros__parameters: {windw_s: 1.0}\n"
                 "/**:\n  ros__parameters: {anything: 1}\n"
                 "brake_node:\n  ros__parameters: {lease_s: 1.0}\n")
    argv = ["metrics_node", "-p", "x:=1", "--ros-args", "-p", "bogus:=1", "--param",
            "metrics_node:window_s:=3.0", "-p", "brake_node:lease_s:=1.0", "-r", "a:=b",
            "--params-file", str(f), "--", "-p", "after:=1", "--ros-args", "-p", "again:=2"]
    assert startup_names(argv, "metrics_node") == ["bogus", "window_s", "window_s", "a.b",
                                                   "windw_s", "again"]
    assert startup_names(["n", "--ros-args", "--params-file", str(tmp_path / "none.yaml")], "n") == []


def test_a_start_up_name_the_node_lacks_is_one_line(context):
    node = rclpy.create_node("metrics_node", context=context)
    try:
        NodeParameters(node, metrics_node_specs())
        check_startup_names(node, ["m", "--ros-args", "-p", "window_s:=2.0", "-p", "use_sim_time:=true"])
        with pytest.raises(ParameterError, match=r"^metrics_node has no parameter 'windw_s'; "
                           r"allowed: ack_every_steps, .*window_s$"):
            check_startup_names(node, ["m", "--ros-args", "-p", "windw_s:=2.0"])
    finally:
        node.destroy_node()
