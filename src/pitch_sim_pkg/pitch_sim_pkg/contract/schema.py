"""The parameter schema: one :class:`Param` per ROS parameter, plain data, no rclpy.

Every node lists its parameters as ``Param`` specs (``contract.parameters``); the node declares
them (``nodes.ros_params.NodeParameters``), the launcher validates a scenario with them, the
docs table (``scripts/make_nodes_doc.py``) and ``pitch-tables`` read their defaults. Where a
core dataclass exists the specs are derived from its fields (:func:`params_from_dataclass`):
default, unit, range and description are written once, in the core.

A value is checked alone by :func:`check_param` (type, NaN, range, choices, an extra core
validator), then with the node's other values by the node's group check (the core object built
from them). Failures are the core's one-line ``ParameterError``.

Sentinel convention ("absent / derived from the other values")
---------------------------------------------------------------
The core says ``None`` (``csf=None``: from ``damping_ratio``; ``front_share=None``: the static
tire-load split; ``period_m=None``: the FFT length). A ROS parameter cannot hold None, so at the
ROS / YAML boundary the ONE sentinel is the type's empty value:

- a float parameter: NaN, written ``.nan`` (YAML: a params file, ``-p name:=.nan``,
  ``pitch-graph --set node.name=.nan``), the one float no real setting can take (every other
  float parameter rejects NaN);
- a string parameter: the empty string ``""``.

A parameter that has a sentinel says what it means in ``Param.absent`` (shown in the docs and
the descriptor); :func:`to_core` / :func:`from_core` convert between the sentinel and None, in
this module only. Numbers that are real values are not sentinels: ``demand_time_s = inf`` is a
demand that never comes (the core takes inf too), a rate of 0 Hz is "never". Integer parameters
have no sentinel; vehicle_node's ``cpu`` codes (-1: no pinning, -2: the last CPU) are choices
of an integer, documented with it.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Mapping, Sequence

from pitch_sim_pkg.core.params import FieldRange, ParameterError, as_bool, as_integer, as_number

#: The sentinel of a float parameter whose core value is None (see the module docstring).
ABSENT_FLOAT = math.nan
#: The sentinel of a string parameter whose core value is None.
ABSENT_STR = ""


@dataclass(frozen=True)
class Param:
    """One ROS parameter: name, default, a description, the unit and the allowed values.

    ``lo``/``hi`` bound a number (``lo_open``/``hi_open``: strict); ``choices`` list the allowed
    strings; ``check`` is an extra validator (usually a core constructor) raising ParameterError.
    ``kind`` is "float", "int", "str", "bool" or "str_array". ``absent`` (not empty): what the
    sentinel (NaN for a float, "" for a string) means; a float without it rejects NaN.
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
    absent: str = ""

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
        """'in (0, 2]', '>= 0', 'one of a, b', plus the sentinel's meaning, or ''."""
        text = ""
        if self.choices:
            text = "one of " + ", ".join(self.choices)
        elif self.kind in ("float", "int"):
            if self.lo == -math.inf and self.hi == math.inf:
                text = ""
            elif self.hi == math.inf:
                text = f"{'>' if self.lo_open else '>='} {self.lo:g}"
            elif self.lo == -math.inf:
                text = f"{'<' if self.hi_open else '<='} {self.hi:g}"
            else:
                text = (f"in {'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}"
                        f"{')' if self.hi_open else ']'}")
        if self.absent:
            sentinel = ".nan" if self.kind == "float" else "''"
            text = (text + "; " if text else "") + f"{sentinel}: {self.absent}"
        return text


def is_absent(p: Param, value: Any) -> bool:
    """True if ``value`` is ``p``'s sentinel (and ``p`` has one)."""
    if not p.absent:
        return False
    if p.kind == "float":
        return isinstance(value, float) and math.isnan(value)
    return value == ABSENT_STR


def to_core(p: Param, value: Any) -> Any:
    """The core's value for a parameter value: None for the sentinel, else the value."""
    return None if is_absent(p, value) else value


def from_core(p: Param, value: Any) -> Any:
    """The parameter value for a core value: the sentinel for None, else the value."""
    if value is None:
        return ABSENT_FLOAT if p.kind == "float" else ABSENT_STR
    return float(value) if p.kind == "float" else value


def _in_range(p: Param, v: float) -> bool:
    return (v > p.lo if p.lo_open else v >= p.lo) and (v < p.hi if p.hi_open else v <= p.hi)


def check_param(p: Param, value: Any) -> Any:
    """Check ``value`` for ``p`` alone; return it normalized (float for float params).

    Raises ParameterError with a sentence naming the value and the allowed range."""
    if is_absent(p, value):
        return value
    allowed = p.allowed_text()
    if p.kind == "float":
        v = as_number(p.name, value, p.unit)
        if math.isnan(v):
            raise ParameterError(f"{p.name} = nan is not a number" + (f" ({p.unit})" if p.unit else "")
                                 + (f"; must be {allowed}" if allowed else ""))
        if not _in_range(p, v):
            unit = f" {p.unit}" if p.unit else ""
            raise ParameterError(f"{p.name} = {v:g}{unit} is out of range: must be {allowed}")
        value = v
    elif p.kind == "int":
        try:
            value = as_integer(p.name, value)
        except ParameterError as exc:  # "= 'nan' is not an integer": say what is allowed too
            raise ParameterError(f"{exc}; must be {allowed}" if allowed else str(exc)) from None
        if not _in_range(p, value):
            unit = f" {p.unit}" if p.unit else ""
            raise ParameterError(f"{p.name} = {value}{unit} is out of range: must be {allowed}")
    elif p.kind == "str":
        if not isinstance(value, str):
            raise ParameterError(f"{p.name} = {value!r} is not a string")
        if p.choices is not None and value not in p.choices:
            raise ParameterError(f"{p.name} = {value!r} is not allowed; allowed: {', '.join(p.choices)}")
    elif p.kind == "bool":
        value = as_bool(p.name, value)
    elif p.kind == "str_array":
        # (a string is a sequence too: list('ab') would be ['a', 'b'])
        if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) and v for v in value):
            raise ParameterError(f"{p.name} = {value!r} must be a list of non-empty strings")
        value = list(value)
    if p.check is not None:
        p.check(value)
    return value


def parse_text(p: Param, text: str) -> Any:
    """A command-line word as ``p``'s kind ('2.5' -> 2.5 for a float, '7' -> 7 for an int); a
    word that is not one stays text, so :func:`check_param` names it ("= 'abc' is not a number")."""
    convert = {"float": float, "int": int}.get(p.kind)
    if convert is None:
        return text
    try:
        return convert(text)
    except ValueError:
        return text


def option_type(p: Param) -> Callable[[str], Any]:
    """argparse ``type=`` of an option whose value is ``p``: the word parsed (:func:`parse_text`)
    and checked by :func:`check_param`, so a bad option value gets the same sentence, with the
    allowed range, as a bad params-file or ROS value (one line through OneLineArgumentParser)."""
    def parse(text: str) -> Any:
        try:
            return check_param(p, parse_text(p, text))
        except ParameterError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
    parse.__name__ = p.kind  # argparse's fallback wording, should anything else escape
    return parse


def check_values(specs: Mapping[str, Param], values: Mapping[str, Any], owner: str) -> dict[str, Any]:
    """``values`` (e.g. a YAML section) checked and normalized against ``specs``; ParameterError
    naming ``owner`` for a name it does not have. ``use_sim_time`` (rclpy's own) passes as is."""
    out: dict[str, Any] = {}
    for name, value in values.items():
        if name == "use_sim_time":
            out[name] = value
            continue
        p = specs.get(name)
        if p is None:
            raise ParameterError(unknown_parameters_text(owner, [name], specs))
        out[name] = check_param(p, normalize_yaml_value(p, value))
    return out


def unknown_parameters_text(owner: str, names: Sequence[str], allowed: Iterable[str]) -> str:
    """The one line for parameters ``owner`` does not have: "metrics_node has no parameter
    'windw_s'; allowed: a, b, ..." (a YAML section, ``--set``, ``ros2 param set``). ``names``
    must not be empty: the line names every offending parameter."""
    if not names:
        raise ValueError("unknown_parameters_text needs the offending names")
    which = (f"parameter {names[0]!r}" if len(names) == 1
             else "parameters " + ", ".join(repr(n) for n in names))
    return f"{owner} has no {which}; allowed: " + ", ".join(sorted(allowed))


def spec_table(specs: Sequence[Param]) -> list[dict[str, Any]]:
    """Rows (name, type, default, unit, allowed, description) for docs/NODES.md."""
    return [{"name": p.name, "type": p.kind, "default": p.default, "unit": p.unit,
             "allowed": p.allowed_text(), "description": p.description
             + ("" if p.runtime else " (applies at the next start)")} for p in specs]


def normalize_yaml_value(p: Param, value: Any) -> Any:
    """A params-file value converted to the type ROS expects for ``p`` (YAML ``0`` for a float
    parameter would otherwise be rejected as an integer)."""
    if p.kind == "float" and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


def _kind(tp: Any) -> str:
    text = str(tp)
    if text.startswith("bool"):
        return "bool"
    if text.startswith("int"):
        return "int"
    if text.startswith("str"):
        return "str"
    return "float"


def field_default(cls: type, name: str) -> Any:
    """The default of field ``name`` of dataclass ``cls`` (a default written once, in the core)."""
    return {f.name: f.default for f in dataclasses.fields(cls)}[name]


def params_from_dataclass(cls: type, names: Sequence[str] | None = None, runtime: bool = True,
                          **extra: Mapping[str, Any]) -> list[Param]:
    """One Param per field of core dataclass ``cls`` (all fields, or ``names`` in that order):
    default, unit, range, description and the None sentinel from the field and its metadata
    (``core.params.field_meta``). ``extra[name]`` overrides single Param attributes (e.g. a
    finite ``hi`` for the descriptor)."""
    by_name = {f.name: f for f in dataclasses.fields(cls)}
    out = []
    for name in names or list(by_name):
        f = by_name[name]
        rng: FieldRange | None = f.metadata.get("range")
        kind = _kind(f.type)
        attrs: dict[str, Any] = {"description": f.metadata.get("doc", ""), "kind": kind,
                                 "runtime": runtime}
        if rng is not None:
            attrs.update(unit="" if rng.unit == "-" else rng.unit, lo=rng.lo, hi=rng.hi,
                         lo_open=not rng.lo_inc, hi_open=not rng.hi_inc, absent=rng.absent)
        attrs.update(extra.get(name, {}))
        p = Param(name, None, **attrs)
        out.append(dataclasses.replace(p, default=from_core(p, f.default)))
    return out
