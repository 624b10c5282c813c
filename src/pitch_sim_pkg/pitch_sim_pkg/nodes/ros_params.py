"""The rclpy adapter of the parameter schema: declare a node's ``Param`` specs, validate changes.

The specs themselves, their checks and the sentinel convention are ROS-free
(``contract.schema``, ``contract.parameters``). :class:`NodeParameters` declares them on a node
with ``ParameterDescriptor`` s (description with the unit, ranges where both bounds are finite)
and installs ONE on-set-parameters callback shared by all nodes: a value is checked alone
(``check_param``) and then with the node's other values (the group check builds the core object,
e.g. the whole ``VehicleParams``). The core decides validity: the reason returned to the caller
is the core's one-line ``ParameterError`` sentence, and the old value is kept.

An integer for a double parameter (``-p window_s:=1``, ``ros2 param set ... window_s 1``) is
taken as that double, as ROS users expect (rclpy would reject it: at start-up with an
InvalidParameterTypeException traceback). Any other type mismatch at start-up is one line,
"window_s = 'abc': expected a double, got a string", and exit status 2.
"""

from __future__ import annotations

import math
import re
from typing import Any, Callable, Sequence

import yaml

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.exceptions import InvalidParameterTypeException, ParameterNotDeclaredException
from rclpy.parameter import Parameter

from pitch_sim_pkg.contract.schema import Param, check_param, unknown_parameters_text
from pitch_sim_pkg.core.params import ParameterError

_TYPE_NAMES = {ParameterType.PARAMETER_DOUBLE: "a double", ParameterType.PARAMETER_INTEGER: "an integer",
               ParameterType.PARAMETER_STRING: "a string", ParameterType.PARAMETER_BOOL: "a boolean",
               ParameterType.PARAMETER_STRING_ARRAY: "a string array"}

_TYPES = {"float": ParameterType.PARAMETER_DOUBLE, "int": ParameterType.PARAMETER_INTEGER,
          "str": ParameterType.PARAMETER_STRING, "bool": ParameterType.PARAMETER_BOOL,
          "str_array": ParameterType.PARAMETER_STRING_ARRAY}
#: rclpy's Parameter.Type names (in its InvalidParameterTypeException text) -> descriptor types.
_TYPE_BY_NAME = {"double": ParameterType.PARAMETER_DOUBLE, "integer": ParameterType.PARAMETER_INTEGER,
                 "string": ParameterType.PARAMETER_STRING, "bool": ParameterType.PARAMETER_BOOL,
                 "string_array": ParameterType.PARAMETER_STRING_ARRAY}


class UndeclaredParameters(ParameterNotDeclaredException):
    """A change of parameters the node does not have, as one line naming them and the allowed
    ones. rclpy's own exception says "Invalid access to undeclared parameter(s): []" (its list
    is an exhausted generator); its parameter service answers ``str(exc)`` as the reason, so
    ``ros2 param set`` prints this line instead."""

    def __init__(self, text: str) -> None:
        Exception.__init__(self, text)  # not ParameterException's "msg: [names]" form


def check_declared(node: Any, parameters: Sequence[Any]) -> None:
    """Raise UndeclaredParameters (one line: the names ``node`` does not have, and those it
    has) if a change names a parameter ``node`` has not declared."""
    unknown = [prm.name for prm in parameters if not node.has_parameter(prm.name)]
    if unknown:
        allowed = node.list_parameters([], 0).names  # depth 0: every declared name
        raise UndeclaredParameters(unknown_parameters_text(node.get_name(), unknown, allowed))


def startup_names(argv: Sequence[str], node_name: str) -> list[str]:
    """The parameter names a command line sets for ``node_name`` at start-up: ``-p NAME:=V`` or
    ``--param`` (``node:NAME:=V`` only for that node) in each ``--ros-args`` block, and the keys
    of ``--params-file`` sections named after the node (``node``, ``/node``); wildcard sections
    (``/**``) are shared by many nodes and are not looked at. An unreadable file is rclpy's to
    refuse."""
    names: list[str] = []
    in_ros = False
    for i, tok in enumerate(argv):
        if tok == "--ros-args":
            in_ros = True
        elif tok == "--":
            in_ros = False
        elif in_ros and tok in ("-p", "--param") and i + 1 < len(argv) and ":=" in argv[i + 1]:
            target, _, name = argv[i + 1].partition(":=")[0].rpartition(":")
            if target in ("", node_name):
                names.append(name)
        elif in_ros and tok == "--params-file" and i + 1 < len(argv):
            names += _params_file_names(argv[i + 1], node_name)
    return names


def _params_file_names(path: str, node_name: str) -> list[str]:
    try:
        with open(path, encoding="utf-8") as fh:
            data = yaml.safe_load(fh)
    except (OSError, yaml.YAMLError):
        return []
    names: list[str] = []
    for section, body in (data or {}).items() if isinstance(data, dict) else ():
        if str(section).lstrip("/") == node_name and isinstance(body, dict):
            names += _flat_keys(body.get("ros__parameters") or {}, "")
    return names


def _flat_keys(tree: Any, prefix: str) -> list[str]:
    """A params-file's nested keys as ROS names them (``a: {b: 1}`` is ``a.b``)."""
    if not isinstance(tree, dict):
        return [prefix[:-1]]
    return [k for key, sub in tree.items() for k in _flat_keys(sub, f"{prefix}{key}.")]


#: The process's command line as rclpy.init got it (runner.init_quietly); None: not a node
#: process (a test), nothing to check.
_STARTUP_ARGV: list[str] | None = None


def remember_startup_argv(argv: Sequence[str]) -> None:
    """Keep the command line rclpy.init gets, for NodeParameters' start-up name check."""
    global _STARTUP_ARGV
    _STARTUP_ARGV = list(argv)


def check_startup_names(node: Any, argv: Sequence[str]) -> None:
    """Raise ParameterError (one line, as a run-time change would get) if the command line sets a
    parameter ``node`` does not have: rclpy alone ignores it, and a misspelt ``-p`` silently ran
    with the default."""
    unknown = [n for n in startup_names(argv, node.get_name()) if not node.has_parameter(n)]
    if unknown:
        allowed = node.list_parameters([], 0).names
        raise ParameterError(unknown_parameters_text(node.get_name(), unknown, allowed))


def refuse_undeclared(node: Any) -> None:
    """Install :func:`check_declared` as ``node``'s pre-set callback (a node without
    NodeParameters, e.g. the recorder: ``ros2 param set`` names what it has)."""
    def pre_set(parameters: list) -> list:
        check_declared(node, parameters)
        return parameters
    node.add_pre_set_parameters_callback(pre_set)


def descriptor(p: Param) -> ParameterDescriptor:
    """The ParameterDescriptor of ``p``: type, description with unit and allowed values, ranges."""
    desc = ParameterDescriptor(name=p.name, type=_TYPES[p.kind], description=p.describe())
    if p.choices:
        desc.additional_constraints = "one of: " + ", ".join(p.choices)
    if p.kind == "float" and math.isfinite(p.lo) and math.isfinite(p.hi) and not p.absent:
        # (a range would make rclpy reject the NaN sentinel before our check sees it)
        desc.floating_point_range = [FloatingPointRange(from_value=float(p.lo), to_value=float(p.hi))]
    if p.kind == "int" and math.isfinite(p.lo) and math.isfinite(p.hi):
        desc.integer_range = [IntegerRange(from_value=int(p.lo), to_value=int(p.hi), step=1)]
    return desc


class NodeParameters:
    """Declares ``specs`` on ``node`` and validates every later change.

    ``group_check(values)`` (optional) validates the node's values together and returns the
    core object they describe (kept as ``built``: the node uses it, it is not built again), or
    raises ParameterError; ``on_change(names)`` is called after a successful change. ``values``
    always holds the current, valid values.

    ``more(values)`` (optional) gives specs whose defaults depend on the values of ``specs``
    (the vehicle's fields follow its config and tuning): they are declared after ``specs``,
    which are read back with the public API (the values given at start, or the defaults).
    """

    def __init__(self, node: Any, specs: Sequence[Param],
                 group_check: Callable[[dict[str, Any]], Any] | None = None,
                 on_change: Callable[[list[str]], None] | None = None,
                 more: Callable[[dict[str, Any]], Sequence[Param]] | None = None) -> None:
        self.node = node
        self.specs: dict[str, Param] = {}
        self.group_check = group_check
        self.on_change = on_change
        self.values: dict[str, Any] = {}
        self.built: Any = None
        self._declare(specs)
        if more is not None:
            self._declare(more(dict(self.values)))
        if _STARTUP_ARGV is not None:  # before the node says anything: one line, exit 2
            check_startup_names(node, _STARTUP_ARGV)
        # installed after every declaration: declaring never runs it on half the values
        node.add_pre_set_parameters_callback(self._pre_set)
        node.add_on_set_parameters_callback(self._on_set)

    def _declared(self, p: Param, default: Any) -> Any:
        """``declare_parameter`` with a start-up value of the wrong type (``-p``,
        ``--params-file``) as one ParameterError line instead of rclpy's traceback."""
        try:
            return self.node.declare_parameter(p.name, default, descriptor(p)).value
        except InvalidParameterTypeException as exc:
            m = re.search(r"to '(.*)' of type '(\w+)'", str(exc))
            value, kind = (m.group(1), m.group(2).lower()) if m else ("?", "another type")
            got = _TYPE_NAMES.get(_TYPE_BY_NAME.get(kind), f"a {kind}")
            hint = f" (write {value}.0)" if p.kind == "float" and kind == "integer" else ""
            raise ParameterError(f"{p.name} = {value}: expected {_TYPE_NAMES[_TYPES[p.kind]]}"
                                 f"{hint}, got {got}") from None

    def _pre_set(self, parameters: list) -> list:
        """rclpy's pre-set callback (before its own declared-check): a parameter the node does
        not have is refused with one line naming it (UndeclaredParameters); an integer for one
        of our double parameters is taken as that double."""
        check_declared(self.node, parameters)
        return [Parameter(prm.name, Parameter.Type.DOUBLE, float(prm.value))
                if prm.type_ == Parameter.Type.INTEGER and prm.name in self.specs
                and self.specs[prm.name].kind == "float" else prm for prm in parameters]

    def _declare(self, specs: Sequence[Param]) -> None:
        for p in specs:
            self.specs[p.name] = p
            default = p.default
            if p.kind == "str_array" and not default:
                default = Parameter.Type.STRING_ARRAY  # an empty list needs an explicit type
            value = self._declared(p, default)
            self.values[p.name] = (list(value) if value else []) if p.kind == "str_array" else value

    def check_all(self) -> None:
        """Validate the declared (start-up) values; raise ParameterError for the first bad one."""
        for name, p in self.specs.items():
            self.values[name] = check_param(p, self.values[name])
        if self.group_check is not None:
            self.built = self.group_check(dict(self.values))

    def _on_set(self, parameters: list) -> Any:
        candidate = dict(self.values)
        changed = []
        try:
            for prm in parameters:
                p = self.specs.get(prm.name)
                if p is None:
                    continue  # use_sim_time and other rclpy-owned parameters
                candidate[prm.name] = check_param(p, prm.value)
                changed.append(prm.name)
            built = self.built
            if changed and self.group_check is not None:
                built = self.group_check(candidate)
        except ParameterError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.values = candidate
        self.built = built
        later = [n for n in changed if not self.specs[n].runtime]
        if later:
            self.node.get_logger().warning(
                f"parameter(s) {', '.join(later)} accepted; they apply at the next start of the node")
        if changed and self.on_change is not None:
            self.on_change(changed)
        return SetParametersResult(successful=True, reason="")
