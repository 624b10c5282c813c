"""Vehicle parameters: the paper's configurations I–III, tunings S1–S5, and validation.

Everything is SI (m, kg, N, s, rad). The paper (Cao, Rakheja & Su 2008, Sec. 3, Tables 1–3)
gives the sprung mass ``ms``, its pitch inertia ``Is``, the bump stiffness ``kb = ksf + ksr``,
the load distribution ``D = cos 2α = (Lf − Lr)/L`` and the spring rates of the five tunings.
Every other value is a documented assumption (``../shared/MODEL.md``, "Values the paper does not
give"): a default here, overridable per field.

``VehicleParams`` is frozen and validates itself on construction, so the library, the nodes'
set-parameters callbacks, the CLI and the YAML loader reject the same values with the same
one-line sentence (a ``ParameterError``).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import re
from dataclasses import dataclass, field, fields
from typing import Any, Mapping

import yaml

G_STANDARD = 9.81  # m/s^2


class ParameterError(ValueError):
    """An impossible parameter value; the message is one line naming the value and the range."""


def as_number(name: str, value: Any, unit: str = "-") -> float:
    """``value`` as a float if it is a number: an int or a float (numpy's too), never a bool (a
    YAML ``true`` is not 1), a string (``'3'`` from a YAML file is text) or a list. The ONE type
    check of every number a user gives (vehicle files, params files, ``--set``, ROS parameters,
    command-line options): ParameterError "name = 'abc' is not a number (unit)" otherwise."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParameterError(f"{name} = {value!r} is not a number ({unit or '-'})")
    return float(value)


def as_integer(name: str, value: Any) -> int:
    """``value`` as an int if it is an integer (never a bool, a float such as 2.7 or a string);
    else ParameterError "name = 2.7 is not an integer"."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ParameterError(f"{name} = {value!r} is not an integer")
    return int(value)


def as_bool(name: str, value: Any) -> bool:
    """``value`` if it is a bool (YAML true/false); a string such as 'no' or a number is not
    (``bool('no')`` is True): ParameterError "name = 'no' is not a boolean (true or false)"."""
    if not isinstance(value, bool):
        raise ParameterError(f"{name} = {value!r} is not a boolean (true or false)")
    return value


@dataclass(frozen=True)
class Configuration:
    """A vehicle configuration of the paper (Sec. 3): what Tables 1–3 hold fixed."""

    name: str
    ms: float  # sprung mass (kg)
    Is: float  # sprung-mass pitch inertia about the c.g. (kg m^2)
    kb: float  # bump stiffness ksf + ksr (N/m)
    D: float  # load distribution cos 2α = (Lf − Lr)/L (-)


#: The paper's three configurations (Sec. 3). I: typical truck, more load on the front axle
#: geometry (Lf/Lr = 1.88); II: even load (Lf = Lr); III: front-heavy (Lf/Lr = 0.67).
CONFIGURATIONS: dict[str, Configuration] = {
    "I": Configuration("I", ms=15753.0, Is=175034.0, kb=900e3, D=0.306),
    "II": Configuration("II", ms=10932.6, Is=116689.0, kb=624.6e3, D=0.0),
    "III": Configuration("III", ms=10932.6, Is=116689.0, kb=624.6e3, D=-0.2),
}

#: Spring rates (ksf, ksr) in N/m of tunings S1–S5 per configuration, as printed in Tables 1–3.
TUNINGS: dict[str, dict[str, tuple[float, float]]] = {
    "I": {
        "S1": (312.3e3, 587.7e3),
        "S2": (222.3e3, 677.7e3),
        "S3": (132.3e3, 767.7e3),
        "S4": (402.3e3, 497.7e3),
        "S5": (492.3e3, 407.7e3),
    },
    "II": {
        "S1": (312.3e3, 312.3e3),
        "S2": (222.3e3, 402.3e3),
        "S3": (132.3e3, 492.3e3),
        "S4": (402.3e3, 222.3e3),
        "S5": (492.3e3, 132.3e3),
    },
    "III": {
        "S1": (374.76e3, 249.84e3),
        "S2": (312.3e3, 312.3e3),
        "S3": (249.84e3, 374.76e3),
        "S4": (437.22e3, 187.38e3),
        "S5": (499.68e3, 124.92e3),
    },
}

CONFIG_NAMES: tuple[str, ...] = tuple(CONFIGURATIONS)
TUNING_NAMES: tuple[str, ...] = ("S1", "S2", "S3", "S4", "S5")


def _doc(text: str) -> dict[str, str]:
    return {"doc": text}


@dataclass(frozen=True)
class VehicleParams:
    """All parameters of the pitch-plane truck (ride model Eq. 1 and braking model Eq. 20).

    Construct with :func:`vehicle` (a paper configuration and tuning plus overrides) or directly.
    Derived quantities (``Lf``, ``Lr``, ``kb``, damping rates, static loads) are properties, so a
    ``dataclasses.replace`` never leaves them stale.
    """

    config: str = field(default="custom", metadata=_doc("label of the configuration (I, II, III or custom)"))
    tuning: str = field(default="custom", metadata=_doc("label of the tuning (S1..S5 or custom)"))
    ms: float = field(default=15753.0, metadata=_doc("sprung mass (kg)"))
    Is: float = field(default=175034.0, metadata=_doc("sprung-mass pitch inertia about the c.g. (kg m^2)"))
    D: float = field(default=0.306, metadata=_doc("load distribution cos 2α = (Lf − Lr)/L (-), |D| < 1"))
    wheelbase: float = field(default=5.5, metadata=_doc("wheelbase L = Lf + Lr (m); assumption"))
    ksf: float = field(default=312.3e3, metadata=_doc("front suspension spring rate (N/m)"))
    ksr: float = field(default=587.7e3, metadata=_doc("rear suspension spring rate (N/m)"))
    damping_ratio: float = field(default=0.2, metadata=_doc("suspension damping ratio ζ, c = 2ζ√(k·m_axle) (-)"))
    csf: float | None = field(default=None, metadata=_doc("front suspension damping (N s/m); None: from damping_ratio"))
    csr: float | None = field(default=None, metadata=_doc("rear suspension damping (N s/m); None: from damping_ratio"))
    muf: float = field(default=700.0, metadata=_doc("front unsprung mass (kg); assumption"))
    mur: float = field(default=1100.0, metadata=_doc("rear unsprung mass (kg); assumption"))
    ktf: float = field(default=1.8e6, metadata=_doc("front tire vertical stiffness (N/m); assumption"))
    ktr: float = field(default=3.5e6, metadata=_doc("rear tire vertical stiffness (N/m); assumption"))
    ctf: float = field(default=3e3, metadata=_doc("front tire damping (N s/m), braking model only; assumption"))
    ctr: float = field(default=6e3, metadata=_doc("rear tire damping (N s/m), braking model only; assumption"))
    h: float = field(default=1.5, metadata=_doc("sprung c.g. height above the road (m); assumption"))
    rf: float = field(default=0.5, metadata=_doc("front rolling radius (m); assumption"))
    rr: float = field(default=0.5, metadata=_doc("rear rolling radius (m); assumption"))
    Iwf: float = field(default=20.0, metadata=_doc("front axle wheel spin inertia (kg m^2); assumption"))
    Iwr: float = field(default=40.0, metadata=_doc("rear axle wheel spin inertia (kg m^2); assumption"))
    tire_B: float = field(default=10.0, metadata=_doc("Magic Formula stiffness factor B (-); assumption"))
    tire_C: float = field(default=1.65, metadata=_doc("Magic Formula shape factor C (-); assumption"))
    tire_mu: float = field(default=0.8, metadata=_doc("Magic Formula peak friction μ (-); assumption"))
    tire_E: float = field(default=0.3, metadata=_doc("Magic Formula curvature factor E (-); assumption"))
    g: float = field(default=G_STANDARD, metadata=_doc("gravitational acceleration (m/s^2)"))

    def __post_init__(self) -> None:
        validate(self)

    # --- geometry (MODEL.md: Lf = L cos²α = L(1 + D)/2, Lr = L sin²α = L(1 − D)/2) ---
    @property
    def Lf(self) -> float:
        """Sprung c.g. to front axle (m)."""
        return self.wheelbase * (1.0 + self.D) / 2.0

    @property
    def Lr(self) -> float:
        """Sprung c.g. to rear axle (m)."""
        return self.wheelbase * (1.0 - self.D) / 2.0

    @property
    def kb(self) -> float:
        """Bump stiffness ksf + ksr (N/m)."""
        return self.ksf + self.ksr

    @property
    def sprung_share_front(self) -> float:
        """Sprung mass carried by the front axle, ms·Lr/L (kg)."""
        return self.ms * self.Lr / self.wheelbase

    @property
    def sprung_share_rear(self) -> float:
        """Sprung mass carried by the rear axle, ms·Lf/L (kg)."""
        return self.ms * self.Lf / self.wheelbase

    @property
    def damping_front(self) -> float:
        """Front suspension damping csf (N s/m): explicit, or 2ζ√(ksf·ms·Lr/L)."""
        if self.csf is not None:
            return self.csf
        return 2.0 * self.damping_ratio * math.sqrt(self.ksf * self.sprung_share_front)

    @property
    def damping_rear(self) -> float:
        """Rear suspension damping csr (N s/m): explicit, or 2ζ√(ksr·ms·Lf/L)."""
        if self.csr is not None:
            return self.csr
        return 2.0 * self.damping_ratio * math.sqrt(self.ksr * self.sprung_share_rear)

    @property
    def total_mass(self) -> float:
        """ms + muf + mur (kg)."""
        return self.ms + self.muf + self.mur

    @property
    def static_suspension_front(self) -> float:
        """Static front suspension force ms·g·Lr/L (N)."""
        return self.sprung_share_front * self.g

    @property
    def static_suspension_rear(self) -> float:
        """Static rear suspension force ms·g·Lf/L (N)."""
        return self.sprung_share_rear * self.g

    @property
    def static_tire_front(self) -> float:
        """Static front tire load (ms·Lr/L + muf)·g (N)."""
        return self.static_suspension_front + self.muf * self.g

    @property
    def static_tire_rear(self) -> float:
        """Static rear tire load (ms·Lf/L + mur)·g (N)."""
        return self.static_suspension_rear + self.mur * self.g

    # --- conversions ---
    def replace(self, **changes: Any) -> "VehicleParams":
        """A copy with some fields changed (validated); unknown names raise ParameterError."""
        _check_names(changes)
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict of every field (YAML/JSON/ROS-parameter friendly)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "VehicleParams":
        """Build from a mapping. ``config``/``tuning`` naming a paper case fill the paper's values
        first; every other key overrides one field. Unknown keys raise ParameterError."""
        data = dict(data)
        _check_names(data)
        config = data.pop("config", None)
        tuning = data.pop("tuning", None)
        if config is not None and str(config) in CONFIGURATIONS:
            return vehicle(str(config), tuning if tuning is not None else "S1", **data)
        base = cls(**{k: _coerce(k, v) for k, v in data.items()})
        labels = {}
        if config is not None:
            labels["config"] = str(config)
        if tuning is not None:
            labels["tuning"] = str(tuning)
        return dataclasses.replace(base, **labels) if labels else base


FIELD_NAMES: tuple[str, ...] = tuple(f.name for f in fields(VehicleParams))
FIELD_DOCS: dict[str, str] = {f.name: f.metadata.get("doc", "") for f in fields(VehicleParams)}
_LABELS = ("config", "tuning")
_OPTIONAL = ("csf", "csr")


def _check_names(data: Mapping[str, Any]) -> None:
    for key in data:
        if key not in FIELD_NAMES:
            raise ParameterError(
                f"unknown vehicle parameter {key!r}; allowed: {', '.join(FIELD_NAMES)}")


def _coerce(name: str, value: Any) -> Any:
    if name in _LABELS:
        return str(value)
    if value is None and name in _OPTIONAL:
        return None
    return as_number(name, value, _RANGES[name][4])


# (name, lower bound, inclusive?, upper bound, inclusive?, unit) for every numeric field.
_RANGES: dict[str, tuple[float, bool, float, bool, str]] = {
    "ms": (0.0, False, math.inf, False, "kg"),
    "Is": (0.0, False, math.inf, False, "kg m^2"),
    "D": (-1.0, False, 1.0, False, "-"),
    "wheelbase": (0.0, False, math.inf, False, "m"),
    "ksf": (0.0, False, math.inf, False, "N/m"),
    "ksr": (0.0, False, math.inf, False, "N/m"),
    "damping_ratio": (0.0, True, math.inf, False, "-"),
    "csf": (0.0, True, math.inf, False, "N s/m"),
    "csr": (0.0, True, math.inf, False, "N s/m"),
    "muf": (0.0, False, math.inf, False, "kg"),
    "mur": (0.0, False, math.inf, False, "kg"),
    "ktf": (0.0, False, math.inf, False, "N/m"),
    "ktr": (0.0, False, math.inf, False, "N/m"),
    "ctf": (0.0, True, math.inf, False, "N s/m"),
    "ctr": (0.0, True, math.inf, False, "N s/m"),
    "h": (0.0, False, math.inf, False, "m"),
    "rf": (0.0, False, math.inf, False, "m"),
    "rr": (0.0, False, math.inf, False, "m"),
    "Iwf": (0.0, False, math.inf, False, "kg m^2"),
    "Iwr": (0.0, False, math.inf, False, "kg m^2"),
    "tire_B": (0.0, False, math.inf, False, "-"),
    "tire_C": (0.0, False, math.inf, False, "-"),
    "tire_mu": (0.0, False, math.inf, False, "-"),
    "tire_E": (-math.inf, False, 1.0, True, "-"),
    "g": (0.0, False, math.inf, False, "m/s^2"),
}

#: Public view of the allowed ranges, e.g. for ROS ParameterDescriptors: name -> (lo, hi, unit).
FIELD_RANGES: dict[str, tuple[float, float, str]] = {
    k: (lo, hi, unit) for k, (lo, _, hi, _, unit) in _RANGES.items()
}


def _range_text(lo: float, lo_inc: bool, hi: float, hi_inc: bool) -> str:
    if hi == math.inf:
        return f"must be {'>=' if lo_inc else '>'} {lo:g}"
    if lo == -math.inf:
        return f"must be {'<=' if hi_inc else '<'} {hi:g}"
    return f"must be in {'[' if lo_inc else '('}{lo:g}, {hi:g}{']' if hi_inc else ')'}"


@dataclass(frozen=True)
class FieldRange:
    """The allowed values of one numeric dataclass field: ``lo``/``hi`` with inclusive flags.

    An excluded infinite bound means "finite"; ``hi = inf`` included allows +inf (e.g. "never").
    ``absent`` (not empty) says what ``None`` means for the field (then None is allowed)."""

    unit: str = "-"
    lo: float = -math.inf
    lo_inc: bool = False
    hi: float = math.inf
    hi_inc: bool = False
    absent: str = ""


def field_meta(doc: str, rng: FieldRange) -> dict[str, Any]:
    """Dataclass field metadata: the description and the allowed values (read by the core's
    own check, :func:`check_fields`, and by the parameter schema of the nodes and CLIs)."""
    return {"doc": doc, "range": rng}


def range_text(r: FieldRange) -> str:
    """'>= 0', 'finite and > 0', 'in [0, 1]', ... for error messages and docs."""
    if r.hi == math.inf:
        text = f"{'>=' if r.lo_inc else '>'} {r.lo:g}"
        return text if r.hi_inc else "finite and " + text
    if r.lo == -math.inf:
        return f"{'<=' if r.hi_inc else '<'} {r.hi:g}"
    return f"in {'[' if r.lo_inc else '('}{r.lo:g}, {r.hi:g}{']' if r.hi_inc else ')'}"


def check_field(name: str, value: Any, r: FieldRange) -> float | None:
    """``value`` as a float if ``r`` allows it (None if absent and allowed); else ParameterError
    with one line naming the value, the unit and the range."""
    if value is None and r.absent:
        return None
    v = as_number(name, value, r.unit)
    if math.isnan(v):
        raise ParameterError(f"{name} = nan {r.unit} is not a number")
    ok = (v >= r.lo if r.lo_inc else v > r.lo) and (v <= r.hi if r.hi_inc else v < r.hi)
    if not ok:
        extra = f" (or None: {r.absent})" if r.absent else ""
        raise ParameterError(f"{name} = {v:g} {r.unit} is out of range: must be {range_text(r)}{extra}")
    return v


def check_fields(obj: Any) -> None:
    """Check every field of dataclass ``obj`` that has a :class:`FieldRange` in its metadata."""
    for f in fields(obj):
        r = f.metadata.get("range")
        if r is not None:
            check_field(f.name, getattr(obj, f.name), r)


def field_range(name: str) -> FieldRange:
    """The allowed values of numeric VehicleParams field ``name`` (``_RANGES``) as a FieldRange;
    csf/csr may be None (from damping_ratio)."""
    lo, lo_inc, hi, hi_inc, unit = _RANGES[name]
    return FieldRange(unit, lo, lo_inc, hi, hi_inc,
                      absent="from damping_ratio" if name in _OPTIONAL else "")


def check_value(name: str, value: Any) -> None:
    """Raise ParameterError if ``value`` is not allowed for field ``name`` (one field alone)."""
    if name in _LABELS:
        if not isinstance(value, str) or not value:
            raise ParameterError(f"{name} = {value!r} must be a non-empty string")
        return
    if name in _OPTIONAL and value is None:
        return
    lo, lo_inc, hi, hi_inc, unit = _RANGES[name]
    v = as_number(name, value, unit)
    ok = math.isfinite(v) and (v >= lo if lo_inc else v > lo) and (v <= hi if hi_inc else v < hi)
    if not ok:
        raise ParameterError(f"{name} = {v:g} {unit} is out of range: {_range_text(lo, lo_inc, hi, hi_inc)}")


def validate(p: VehicleParams) -> None:
    """Raise ParameterError for the first impossible value of ``p``."""
    for name in FIELD_NAMES:
        check_value(name, getattr(p, name))


def vehicle(config: str = "I", tuning: str = "S1", **overrides: Any) -> VehicleParams:
    """The paper's configuration ``config`` (I, II, III) with tuning ``tuning`` (S1..S5).

    ``overrides`` replace single fields (e.g. ``wheelbase=6.0`` or ``ksf=3e5``); spring rates
    given explicitly relabel the tuning as ``custom`` unless ``tuning`` says otherwise.
    """
    if config not in CONFIGURATIONS:
        raise ParameterError(
            f"unknown configuration {config!r}; allowed: {', '.join(CONFIG_NAMES)}")
    if tuning not in TUNINGS[config] and not ("ksf" in overrides and "ksr" in overrides):
        raise ParameterError(
            f"unknown tuning {tuning!r}; allowed: {', '.join(TUNING_NAMES)} "
            "(or give both ksf and ksr)")
    _check_names(overrides)
    c = CONFIGURATIONS[config]
    ksf, ksr = TUNINGS[config].get(tuning, (None, None))
    values: dict[str, Any] = dict(config=config, tuning=tuning, ms=c.ms, Is=c.Is, D=c.D,
                                  ksf=ksf, ksr=ksr)
    values.update({k: _coerce(k, v) for k, v in overrides.items()})
    if ("ksf" in overrides or "ksr" in overrides) and "tuning" not in overrides \
            and (values["ksf"], values["ksr"]) != TUNINGS[config].get(tuning):
        values["tuning"] = "custom"
    return VehicleParams(**values)


def all_paper_vehicles() -> list[VehicleParams]:
    """The 15 paper cases in order I S1..S5, II S1..S5, III S1..S5."""
    return [vehicle(c, t) for c in CONFIG_NAMES for t in TUNING_NAMES]


class _Loader(yaml.SafeLoader):
    """yaml.safe_load's loader, but numbers as YAML 1.2 (and ROS's params-file parser) read them:
    ``3e5`` and ``1.0e5`` are floats (PyYAML's YAML 1.1 makes them strings, which the number
    check then rightly rejects: a user's ``ksf: 3e5`` would be "not a number")."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(\.[0-9]+|[0-9][0-9_]*(\.[0-9_]*)?)([eE][-+]?[0-9]+)?$"),
    list("-+.0123456789"))


def yaml_load(text: Any) -> Any:
    """Parse YAML text (or an open file) as every user file and ``--set`` value is parsed:
    safe, numbers as :class:`_Loader` reads them."""
    return yaml.load(text, Loader=_Loader)


def read_yaml_mapping(path: str, what: str) -> dict[str, Any]:
    """The mapping at the top of the YAML file ``path`` ({} when empty); ParameterError naming
    ``what`` ("vehicle file", "design-space file") when it cannot be read or is not a mapping."""
    try:
        with open(path, encoding="utf-8") as fh:
            data = yaml_load(fh)
    except OSError as exc:
        raise ParameterError(f"cannot read {what} {path!r}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise ParameterError(f"{what} {path!r} is not valid YAML: {str(exc).splitlines()[0]}") from None
    data = {} if data is None else data
    if not isinstance(data, dict):
        raise ParameterError(f"{what} {path!r} must hold a mapping of key: value")
    return data


def load_yaml(path: str) -> VehicleParams:
    """Read a vehicle from YAML (keys: config, tuning and/or any field). Errors: ParameterError."""
    data = read_yaml_mapping(path, "vehicle file")
    if "vehicle" in data and isinstance(data["vehicle"], dict):
        data = data["vehicle"]
    return VehicleParams.from_dict(data)


def save_yaml(p: VehicleParams, path: str) -> None:
    """Write every field of ``p`` to YAML (loadable by :func:`load_yaml`, same values)."""
    with open(path, "w", encoding="utf-8") as fh:
        yaml.safe_dump({"vehicle": p.to_dict()}, fh, sort_keys=False)
