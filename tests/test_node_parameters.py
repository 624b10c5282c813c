"""Every parameter of every node rejects a bad value with a reason, keeps its old value, and the
node keeps running (rcl_interfaces/srv/SetParameters from this test process)."""

import math
import os

import pytest

from graph_helpers import InProcessNode
from procs import RosProcess

from pitch_sim_pkg.core.params import vehicle

pytestmark = pytest.mark.ros

NODES = ("vehicle_node", "road_profile_node", "brake_node", "metrics_node")


def _specs():
    from pitch_sim_pkg.contract.parameters import node_specs

    return node_specs()


def bad_values(p):
    """Bad values for one Param spec (at least one per parameter)."""
    out = []
    if p.kind == "float":
        if not p.absent:  # NaN is the sentinel of a parameter with an "absent" meaning
            out.append(math.nan)
        if math.isfinite(p.lo):
            out.append(p.lo if p.lo_open else p.lo - 1.0)
        elif math.isfinite(p.hi):
            out.append(p.hi if p.hi_open else p.hi + 1.0)
        out.append("text")  # wrong type
    elif p.kind == "int":
        out.append(int(p.lo) - 1 if math.isfinite(p.lo) else int(p.hi) + 1)
        out.append(1.5)
    elif p.kind == "str":
        out.append("bogus-choice" if p.choices or p.check else 7)
        if p.choices or p.check:
            out.append(7)
    elif p.kind == "bool":
        out.append("yes")
    elif p.kind == "str_array":
        out.append(3)
    return out


# The named bad values of the issue, with a fragment of the core's reason.
NAMED = [
    ("vehicle_node", "ms", -1.0, "ms = -1"),  # negative mass
    ("vehicle_node", "pitch_margin", 0.9, "out of range"),  # PM out of bounds
    ("vehicle_node", "Is", math.nan, "nan"),
    ("vehicle_node", "config", "IV", "unknown configuration"),
    ("brake_node", "rise_time_s", 0.0, "rise_time_s"),  # zero rise time
    ("vehicle_node", "tuning", "S9", "unknown tuning"),
    ("road_profile_node", "road", "Z", "not allowed"),
    ("brake_node", "front_share", 1.5, "front_share"),
]


def _to_msg(name, value):
    from rclpy.parameter import Parameter

    if isinstance(value, bool):
        return Parameter(name, Parameter.Type.BOOL, value).to_parameter_msg()
    if isinstance(value, float):
        return Parameter(name, Parameter.Type.DOUBLE, value).to_parameter_msg()
    if isinstance(value, int):
        return Parameter(name, Parameter.Type.INTEGER, value).to_parameter_msg()
    return Parameter(name, Parameter.Type.STRING, value).to_parameter_msg()


@pytest.fixture(scope="module")
def graph(ros_domain):
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain), PYTHONUNBUFFERED="1")
    procs = {n: RosProcess([n], env=env) for n in NODES}
    try:
        with InProcessNode("param_test") as t:
            yield t, procs
    finally:
        for p in procs.values():
            p.stop()


def _set(t, node, name, value):
    from rcl_interfaces.srv import SetParameters

    req = SetParameters.Request()
    req.parameters = [_to_msg(name, value)]
    res = t.call(SetParameters, f"/{node}/set_parameters", req, timeout_s=30)
    return res.results[0]


def _get(t, node, name):
    from rcl_interfaces.srv import GetParameters
    from rclpy.parameter import parameter_value_to_python

    req = GetParameters.Request()
    req.names = [name]
    res = t.call(GetParameters, f"/{node}/get_parameters", req, timeout_s=30)
    return parameter_value_to_python(res.values[0])


def _set_each(t, node, pairs):
    """One SetParameters request for every (name, value): the service sets each on its own
    (rclpy's set_parameters_atomically([param]) per entry) and answers one result per entry."""
    from rcl_interfaces.srv import SetParameters

    req = SetParameters.Request()
    req.parameters = [_to_msg(name, value) for name, value in pairs]
    res = t.call(SetParameters, f"/{node}/set_parameters", req, timeout_s=30)
    assert len(res.results) == len(pairs), res
    return res.results


def _get_all(t, node, names):
    from rcl_interfaces.srv import GetParameters
    from rclpy.parameter import parameter_value_to_python

    req = GetParameters.Request()
    req.names = list(names)
    res = t.call(GetParameters, f"/{node}/get_parameters", req, timeout_s=30)
    assert len(res.values) == len(names), res
    return dict(zip(names, (parameter_value_to_python(v) for v in res.values)))


def _same(a, b):
    return (a == b) or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))


@pytest.mark.parametrize("node", NODES)
def test_every_parameter_rejects_bad_values(graph, node):
    t, procs = graph
    specs = _specs()[node]
    before = _get_all(t, node, list(specs))
    cases = []
    for name, p in specs.items():
        values = bad_values(p)
        assert values, name
        cases += [(name, bad) for bad in values]
    # All bad values in one request (each set on its own, against the old value: none is
    # accepted, asserted per value), then every value read back at once: a rejected set
    # never changes a parameter, so one read after them says what one after each would.
    for (name, bad), r in zip(cases, _set_each(t, node, cases)):
        assert not r.successful, f"{node}.{name} = {bad!r} was accepted"
        assert r.reason, f"{node}.{name} = {bad!r}: rejected without a reason"
    after = _get_all(t, node, list(specs))
    for name in specs:
        assert _same(after[name], before[name]), f"{node}.{name} changed"
    checked = len(cases)
    assert procs[node].proc.poll() is None, f"{node} died:\n{procs[node].output[-2000:]}"
    print(f"{node}: {len(specs)} parameters, {checked} bad values rejected")


@pytest.mark.parametrize("node, name, bad, reason", NAMED)
def test_named_bad_values_are_rejected_with_the_core_reason(graph, node, name, bad, reason):
    t, procs = graph
    before = _get(t, node, name)
    r = _set(t, node, name, bad)
    assert not r.successful
    assert reason in r.reason, r.reason
    assert _same(_get(t, node, name), before)
    assert procs[node].proc.poll() is None


def test_a_valid_change_is_accepted(graph):
    t, _ = graph
    r = _set(t, "metrics_node", "publish_rate_hz", 5.0)
    assert r.successful, r.reason
    assert _get(t, "metrics_node", "publish_rate_hz") == 5.0
    r = _set(t, "vehicle_node", "ksf", 3.0e5)  # valid; applies at the next start
    assert r.successful, r.reason


def test_the_absent_sentinel_is_accepted_where_it_has_a_meaning(graph):
    """NaN means "absent" (contract.schema): the brake's static split, csf from damping_ratio."""
    t, _ = graph
    for node, name in (("brake_node", "front_share"), ("vehicle_node", "csf")):
        r = _set(t, node, name, 0.4 if name == "front_share" else 2.0e4)
        assert r.successful, r.reason
        r = _set(t, node, name, math.nan)
        assert r.successful, r.reason
        assert math.isnan(_get(t, node, name))


def test_vehicle_defaults_follow_the_config_and_tuning_given_at_start(graph, ros_domain):
    """config/tuning are declared first and read back (public API): the other fields' defaults
    are that paper case's."""
    t, _ = graph
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain), PYTHONUNBUFFERED="1")
    with RosProcess(["vehicle_node", "--ros-args", "-r", "__node:=vehicle_iii", "-p", "config:=III",
                     "-p", "tuning:=S4"], env=env) as p:
        p.wait_for(r"vehicle III S4", timeout_s=60)
        want = vehicle("III", "S4")
        for name in ("ms", "Is", "D", "ksf", "ksr"):
            assert _get(t, "vehicle_iii", name) == getattr(want, name), name
