"""ROS parameters of the pitch_sim nodes: specs with units and ranges, descriptors, validation.

Every node lists its parameters as :class:`Param` specs (plain data, importable without rclpy,
so the launcher and the docs can use them). :class:`NodeParameters` declares them on a node with
``ParameterDescriptor`` s (description with the unit, ranges where both bounds are finite) and
installs ONE on-set-parameters callback shared by all nodes: a value is checked alone (type,
NaN, range, choices, the core's own validator) and then with the node's other values (e.g. the
whole ``VehicleParams`` built from them). The core decides validity: the reason returned to the
caller is the core's one-line ``ParameterError`` sentence, and the old value is kept.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

from pitch_sim_pkg.core import params as vp
from pitch_sim_pkg.core.params import ParameterError


@dataclass(frozen=True)
class Param:
    """One ROS parameter: name, default, a description, the unit and the allowed values.

    ``lo``/``hi`` bound a number (``lo_open``/``hi_open``: strict); ``choices`` list the allowed
    strings; ``check`` is an extra validator (usually a core constructor) raising ParameterError.
    ``kind`` is "float", "int", "str", "bool" or "str_array".
    """

    name: str
    default: Any
    description: str
    unit: str = ""
    kind: str = "float"
    lo: float = -math.inf
    hi: float = math.inf
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[str, ...] | None = None
    check: Callable[[Any], None] | None = None
    runtime: bool = True  # False: a valid change is stored but applies at the next start

    def describe(self) -> str:
        """Description with unit and allowed values, for the descriptor and the docs."""
        text = self.description
        if self.unit:
            text += f" ({self.unit})"
        allowed = self.allowed_text()
        if allowed:
            text += f"; {allowed}"
        if not self.runtime:
            text += "; applies at the next start"
        return text

    def allowed_text(self) -> str:
        if self.choices:
            return "one of " + ", ".join(self.choices)
        if self.kind in ("float", "int"):
            if self.lo == -math.inf and self.hi == math.inf:
                return ""
            if self.hi == math.inf:
                return f"{'>' if self.lo_open else '>='} {self.lo:g}"
            if self.lo == -math.inf:
                return f"{'<' if self.hi_open else '<='} {self.hi:g}"
            return f"in {'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}{')' if self.hi_open else ']'}"
        return ""


def check_param(p: Param, value: Any) -> Any:
    """Check ``value`` for ``p`` alone; return it normalized (float for float params).

    Raises ParameterError with a sentence naming the value and the allowed range."""
    if p.kind == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(f"{p.name} = {value!r} is not a number ({p.unit or '-'})")
        v = float(value)
        if math.isnan(v):
            raise ParameterError(f"{p.name} = nan is not a number ({p.unit or '-'})")
        ok = (v > p.lo if p.lo_open else v >= p.lo) and (v < p.hi if p.hi_open else v <= p.hi)
        if not ok:
            raise ParameterError(f"{p.name} = {v:g} {p.unit} is out of range: must be {p.allowed_text()}")
        value = v
    elif p.kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParameterError(f"{p.name} = {value!r} is not an integer")
        if not ((value > p.lo if p.lo_open else value >= p.lo)
                and (value < p.hi if p.hi_open else value <= p.hi)):
            raise ParameterError(f"{p.name} = {value} is out of range: must be {p.allowed_text()}")
    elif p.kind == "str":
        if not isinstance(value, str):
            raise ParameterError(f"{p.name} = {value!r} is not a string")
        if p.choices is not None and value not in p.choices:
            raise ParameterError(f"{p.name} = {value!r} is not allowed; allowed: {', '.join(p.choices)}")
    elif p.kind == "bool":
        if not isinstance(value, bool):
            raise ParameterError(f"{p.name} = {value!r} is not a boolean")
    elif p.kind == "str_array":
        value = list(value)
        if not all(isinstance(v, str) and v for v in value):
            raise ParameterError(f"{p.name} = {value!r} must be a list of non-empty strings")
    if p.check is not None:
        p.check(value)
    return value


def spec_table(specs: Sequence[Param]) -> list[dict[str, Any]]:
    """Rows (name, type, default, unit, allowed, description) for docs/NODES.md."""
    return [{"name": p.name, "type": p.kind, "default": p.default, "unit": p.unit,
             "allowed": p.allowed_text(), "description": p.description
             + ("" if p.runtime else " (applies at the next start)")} for p in specs]


# --- the vehicle's parameters, straight from core.params -----------------------------------------
#: Sentinel of csf/csr meaning "from damping_ratio" (a ROS parameter cannot be None).
AUTO_DAMPING = -1.0


def _check_config(value: str) -> None:
    vp.vehicle(value)  # the core's sentence for an unknown configuration


def _check_tuning(value: str) -> None:
    if value != "custom" and value not in vp.TUNING_NAMES:
        raise ParameterError(f"unknown tuning {value!r}; allowed: {', '.join(vp.TUNING_NAMES)} "
                             "(or custom with explicit ksf and ksr)")


def _field_check(name: str) -> Callable[[Any], None]:
    def check(value: Any) -> None:
        if name in ("csf", "csr") and value == AUTO_DAMPING:
            return
        vp.check_value(name, value)
    return check


def vehicle_param_specs(base: vp.VehicleParams | None = None) -> list[Param]:
    """One Param per VehicleParams field, defaults from ``base`` (default: configuration I, S1)."""
    base = base or vp.vehicle("I", "S1")
    out = [
        Param("config", base.config, "vehicle configuration of the paper (Sec. 3)", kind="str",
              check=_check_config, runtime=False),
        Param("tuning", base.tuning, "suspension tuning of the paper (Tables 1-3), or custom "
              "(explicit ksf, ksr)", kind="str", check=_check_tuning, runtime=False),
    ]
    for name in vp.FIELD_NAMES:
        if name in ("config", "tuning"):
            continue
        lo, hi, unit = vp.FIELD_RANGES[name]
        default = getattr(base, name)
        doc = vp.FIELD_DOCS[name].rsplit(" (", 1)[0]
        if name in ("csf", "csr"):
            default = AUTO_DAMPING if default is None else float(default)
            doc += "; -1: from damping_ratio"
            out.append(Param(name, default, doc, unit=unit, check=_field_check(name), runtime=False))
            continue
        lo_inc, hi_inc = vp._RANGES[name][1], vp._RANGES[name][3]  # noqa: SLF001 - same module family
        out.append(Param(name, float(default), doc, unit=unit, lo=lo, hi=hi, lo_open=not lo_inc,
                         hi_open=not hi_inc, check=_field_check(name), runtime=False))
    return out


def vehicle_from_values(values: Mapping[str, Any]) -> vp.VehicleParams:
    """The VehicleParams a vehicle node's parameter values describe (validated by the core).

    The configuration and tuning fill the paper's values; every field that differs from them is
    an override (so explicit spring rates give a custom tuning)."""
    config = values.get("config", "I")
    tuning = values.get("tuning", "S1")
    base = vp.vehicle(config, tuning if tuning in vp.TUNING_NAMES else "S1")
    overrides: dict[str, Any] = {}
    for name in vp.FIELD_NAMES:
        if name in ("config", "tuning") or name not in values:
            continue
        v = values[name]
        if name in ("csf", "csr"):
            v = None if v == AUTO_DAMPING else float(v)
        if v != getattr(base, name):
            overrides[name] = v
    if tuning not in vp.TUNING_NAMES and not ("ksf" in overrides and "ksr" in overrides):
        # custom tuning named but the rates equal the base's: still explicit rates
        overrides.setdefault("ksf", base.ksf)
        overrides.setdefault("ksr", base.ksr)
    return vp.vehicle(config, tuning, **overrides)


class NodeParameters:
    """Declares ``specs`` on ``node`` and validates every later change.

    ``group_check(values)`` (optional) validates the node's values together (e.g. builds the
    VehicleParams) and raises ParameterError; ``on_change(names)`` is called after a successful
    change. ``values`` always holds the current, valid values.
    """

    def __init__(self, node: Any, specs: Sequence[Param],
                 group_check: Callable[[dict[str, Any]], None] | None = None,
                 on_change: Callable[[list[str]], None] | None = None) -> None:
        from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                        ParameterType)

        types = {"float": ParameterType.PARAMETER_DOUBLE, "int": ParameterType.PARAMETER_INTEGER,
                 "str": ParameterType.PARAMETER_STRING, "bool": ParameterType.PARAMETER_BOOL,
                 "str_array": ParameterType.PARAMETER_STRING_ARRAY}
        self.node = node
        self.specs = {p.name: p for p in specs}
        self.group_check = group_check
        self.on_change = on_change
        self.values: dict[str, Any] = {}
        for p in specs:
            desc = ParameterDescriptor(name=p.name, type=types[p.kind], description=p.describe())
            if p.choices:
                desc.additional_constraints = "one of: " + ", ".join(p.choices)
            if p.kind == "float" and math.isfinite(p.lo) and math.isfinite(p.hi):
                desc.floating_point_range = [FloatingPointRange(from_value=float(p.lo), to_value=float(p.hi))]
            if p.kind == "int" and math.isfinite(p.lo) and math.isfinite(p.hi):
                desc.integer_range = [IntegerRange(from_value=int(p.lo), to_value=int(p.hi), step=1)]
            default = p.default
            if p.kind == "str_array" and not default:
                from rclpy.parameter import Parameter

                default = Parameter.Type.STRING_ARRAY  # an empty list needs an explicit type
                value = node.declare_parameter(p.name, default, desc).value
                self.values[p.name] = list(value) if value else []
                continue
            self.values[p.name] = node.declare_parameter(p.name, default, desc).value
        node.add_on_set_parameters_callback(self._on_set)

    def check_all(self) -> None:
        """Validate the declared (start-up) values; raise ParameterError for the first bad one."""
        for name, p in self.specs.items():
            self.values[name] = check_param(p, self.values[name])
        if self.group_check is not None:
            self.group_check(dict(self.values))

    def _on_set(self, parameters: list) -> Any:
        from rcl_interfaces.msg import SetParametersResult

        candidate = dict(self.values)
        changed = []
        try:
            for prm in parameters:
                p = self.specs.get(prm.name)
                if p is None:
                    continue  # use_sim_time and other rclpy-owned parameters
                candidate[prm.name] = check_param(p, prm.value)
                changed.append(prm.name)
            if changed and self.group_check is not None:
                self.group_check(candidate)
        except ParameterError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.values = candidate
        later = [n for n in changed if not self.specs[n].runtime]
        if later:
            self.node.get_logger().warning(
                f"parameter(s) {', '.join(later)} accepted; they apply at the next start of the node")
        if changed and self.on_change is not None:
            self.on_change(changed)
        return SetParametersResult(successful=True, reason="")


def normalize_yaml_value(p: Param, value: Any) -> Any:
    """A params-file value converted to the type ROS expects for ``p`` (YAML ``0`` for a float
    parameter would otherwise be rejected as an integer)."""
    if p.kind == "float" and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value
