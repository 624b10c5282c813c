"""Design-space exploration of a truck's suspension: sample spring/damping designs, evaluate them
over load cases, road seeds and parameter uncertainty, and pick the Pareto front (issue 14).

Pure and ROS-free; where the cases run (serially or on Dask) is ``pitch_sim_pkg.engine``'s
business: :func:`evaluate_batch` is the task, a pure function of its cases.

The pieces, with the paper's names (MODEL.md):

- **Design space** (:class:`DesignSpace`): ranges of the spring rates ``ksf``, ``ksr`` (N/m) or
  of ``pm`` (pitch margin) and ``kb`` (bump stiffness ksf + ksr, N/m) at the vehicle's load
  distribution D; optionally the damping ratios ``damping_ratio_front``/``_rear`` (otherwise the
  damping follows the springs with the vehicle's ``damping_ratio``, as in the paper). Points are
  drawn with a scrambled, seeded Sobol sequence (``scipy.stats.qmc``) or read from a CSV
  (columns ``ksf,ksr[,csf,csr]``).
- **Load cases** (:class:`LoadCase`): the vehicle with a payload (mass, position ahead of the
  sprung c.g., height: a point mass, so ms, Is, D, h and the static loads follow), or another
  vehicle YAML. The springs are the design; PM, PSR, CPSR are reported at the nominal vehicle.
- **Uncertainty** (:class:`Uncertainty`): ``draws`` Monte Carlo draws of relative spreads on
  vehicle fields (value·(1 + spread·z), z standard normal clipped to ±3). Draw m of load case j
  uses ``SeedSequence([seed, j, m])``: the seed belongs to the case, never to a worker, and every
  candidate (and the baseline) sees the same draws (common random numbers).
- **Objectives** (all minimized): ``nca_vertical``, ``nca_pitch``, ``ncd``, ``ncst`` (Σ over the
  roads × speeds of the ride rms, as in Tables 4–6, divided by the same sum of the *baseline*
  tuning under the same load case, road seed and draw), ``peak_pitch`` (rad), ``peak_travel``
  (m), ``stop_distance`` (m) of a stop with the braking program (flat road, batch RK4).
  Over the load cases × road seeds × draws each objective has a mean, p5 and p95; the
  ``rank`` statistic is the point's value for the front and the constraints.
- **Front**: the feasible points no other feasible point dominates (:func:`pareto_front`);
  **recommended**: the knee (the front point nearest the ideal point after scaling every objective
  to [0, 1] over the front) or the smallest weighted sum of those scaled objectives.
- **Refinement** (:func:`refine`, optional): differential evolution (scipy) over the free
  variables' bounds, started from the best evaluated designs, minimizing :class:`Score`: the
  weighted sum of the objectives scaled as the recommendation scales them (frozen at the
  sample's front; equal weights without ``--weights``), constraints as a feasibility-first
  penalty (:meth:`Score.energy`). Each generation's whole population is one ``evaluate`` call
  (one engine map); its designs join the evaluated points.
"""

from __future__ import annotations

import csv
import math
import operator
import os
import re
import warnings
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np
from scipy.optimize import differential_evolution
from scipy.stats import qmc

from pitch_sim_pkg.core import study
from pitch_sim_pkg.core.brake_actuation import BrakeActuation
from pitch_sim_pkg.core.braking_batch import simulate_stops
from pitch_sim_pkg.core.braking_model import BrakingOptions
from pitch_sim_pkg.core.measures import cpsr, pitch_margin, pm_bounds, psr, spring_rates_for_pm
from pitch_sim_pkg.core.params import (FIELD_NAMES, ParameterError, VehicleParams, as_bool,
                                       as_number, load_yaml, read_yaml_mapping)
from pitch_sim_pkg.core.road import PAPER_ROADS, road_spec

RIDE_OBJECTIVES: tuple[str, ...] = ("nca_vertical", "nca_pitch", "ncd", "ncst")
BRAKING_OBJECTIVES: tuple[str, ...] = ("peak_pitch", "peak_travel", "stop_distance")
OBJECTIVES: tuple[str, ...] = RIDE_OBJECTIVES + BRAKING_OBJECTIVES
#: Quantities a constraint may name besides the objectives (at the nominal vehicle).
MEASURES: tuple[str, ...] = ("pm", "psr", "cpsr")
STATISTICS: tuple[str, ...] = ("mean", "p5", "p95")
DEFAULT_OBJECTIVES: tuple[str, ...] = RIDE_OBJECTIVES
MAX_SAMPLES = 10_000_000
# Design variables: never perturbed by the uncertainty (they are what is being chosen).
_DESIGN_FIELDS = ("ksf", "ksr", "csf", "csr", "config", "tuning")
# Ride sums of one case, in normalized_cumulative's order (vertical, pitch, DLC, travel).
_RIDE_SUMS = ("sum_vertical", "sum_pitch", "sum_dlc", "sum_travel")
_ROAD_SEED_STRIDE = 10_000  # road seed r of the time domain: study seed + r·stride


# --- the parts of a study -----------------------------------------------------------------
@dataclass(frozen=True)
class Point:
    """One design: spring rates (N/m) and either explicit damping (N s/m), damping ratios (-),
    or neither (damping follows the springs with the vehicle's damping_ratio)."""

    ksf: float
    ksr: float
    csf: float | None = None
    csr: float | None = None
    zeta_front: float | None = None
    zeta_rear: float | None = None

    def apply(self, v: VehicleParams) -> VehicleParams:
        """``v`` with this design's springs and damping."""
        csf, csr = self.csf, self.csr
        if self.zeta_front is not None:
            csf = 2.0 * self.zeta_front * math.sqrt(self.ksf * v.sprung_share_front)
        if self.zeta_rear is not None:
            csr = 2.0 * self.zeta_rear * math.sqrt(self.ksr * v.sprung_share_rear)
        return v.replace(ksf=float(self.ksf), ksr=float(self.ksr), csf=csf, csr=csr)


@dataclass(frozen=True)
class Bound:
    """A range [lo, hi] of one design variable (lo == hi: fixed)."""

    name: str
    lo: float
    hi: float


@dataclass(frozen=True)
class DesignSpace:
    """Ranges of (ksf, ksr) or (pm, kb), and optionally of the front/rear damping ratios."""

    bounds: tuple[Bound, ...]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(b.name for b in self.bounds)

    @property
    def free(self) -> tuple[Bound, ...]:
        """The variables with a range (lo < hi): the dimensions of sampling and refinement."""
        return tuple(b for b in self.bounds if b.hi > b.lo)

    def sobol(self, n: int, seed: int) -> np.ndarray:
        """(n, len(free)) values of the free variables from a scrambled Sobol sequence seeded
        with ``seed``: the first n of the sequence (so ``sobol(n + k)[n:]`` continues it)."""
        check_samples(n)
        free = self.free
        if not free:
            return np.empty((n, 0))
        with warnings.catch_warnings():  # n need not be a power of 2 for our use
            warnings.simplefilter("ignore", UserWarning)
            u = qmc.Sobol(d=len(free), scramble=True, seed=int(seed)).random(n)
        return np.column_stack([b.lo + (b.hi - b.lo) * u[:, i] for i, b in enumerate(free)])

    def points(self, n: int, seed: int, vehicle: VehicleParams) -> list[Point]:
        """``n`` designs from a scrambled Sobol sequence seeded with ``seed`` (fixed variables
        take no dimension), the (pm, kb) form converted at ``vehicle``'s D."""
        return self.to_points(self.sobol(n, seed), vehicle)

    def to_points(self, X: np.ndarray, vehicle: VehicleParams) -> list[Point]:
        """The designs of rows of free-variable values ``X`` (n, len(free)), the fixed
        variables at their value, the (pm, kb) form converted at ``vehicle``'s D."""
        X = np.atleast_2d(np.asarray(X, float))
        n = len(X)
        cols: dict[str, np.ndarray] = {}
        i = 0
        for b in self.bounds:
            if b.hi > b.lo:
                cols[b.name] = X[:, i]
                i += 1
            else:
                cols[b.name] = np.full(n, b.lo)
        if "pm" in cols:
            ksf, ksr = spring_rates_for_pm(cols["kb"], vehicle.D, cols["pm"])
        else:
            ksf, ksr = cols["ksf"], cols["ksr"]
        zf, zr = cols.get("damping_ratio_front"), cols.get("damping_ratio_rear")
        return [Point(float(ksf[k]), float(ksr[k]),
                      zeta_front=None if zf is None else float(zf[k]),
                      zeta_rear=None if zr is None else float(zr[k])) for k in range(n)]

    def vector(self, pt: Point, vehicle: VehicleParams) -> np.ndarray | None:
        """The free-variable values of design ``pt`` (the inverse of :meth:`to_points`), or
        None when ``pt`` is not in this space: outside a range or a fixed value, or of another
        form (explicit damping, or damping ratios the space does not have / lacks)."""
        if pt.csf is not None or pt.csr is not None:
            return None
        values = {"ksf": pt.ksf, "ksr": pt.ksr, "kb": pt.ksf + pt.ksr,
                  "pm": float(pitch_margin(pt.ksf, pt.ksr, vehicle.D)),
                  "damping_ratio_front": pt.zeta_front, "damping_ratio_rear": pt.zeta_rear}
        names = self.names
        if (pt.zeta_front is None) != ("damping_ratio_front" not in names) or \
                (pt.zeta_rear is None) != ("damping_ratio_rear" not in names):
            return None
        out = []
        for b in self.bounds:
            x = float(values[b.name])
            tol = 1e-9 * max(abs(b.lo), abs(b.hi), 1.0)  # the pm/kb round trip's rounding
            if not b.lo - tol <= x <= b.hi + tol:
                return None
            if b.hi > b.lo:
                out.append(min(max(x, b.lo), b.hi))
        return np.array(out)


@dataclass(frozen=True)
class LoadCase:
    """A named vehicle the designs are evaluated on (springs and damping replaced)."""

    name: str
    vehicle: VehicleParams


@dataclass(frozen=True)
class Uncertainty:
    """Monte Carlo over relative spreads (1-σ, fractions) of vehicle fields; draws = 0: none."""

    draws: int = 0
    seed: int = 1
    spread: tuple[tuple[str, float], ...] = ()

    @property
    def n(self) -> int:
        """Draws per (load case, road seed): at least the nominal one."""
        return max(1, self.draws)

    def vehicle(self, v: VehicleParams, load_index: int, draw: int) -> VehicleParams:
        """Draw ``draw`` of load case ``load_index`` (the nominal ``v`` when there are no draws)."""
        if self.draws == 0 or not self.spread:
            return v
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, load_index, draw]))
        z = np.clip(rng.standard_normal(len(self.spread)), -3.0, 3.0)
        return v.replace(**{name: float(getattr(v, name)) * (1.0 + s * float(zi))
                            for (name, s), zi in zip(self.spread, z)})


@dataclass(frozen=True)
class RideScenario:
    """Ride on roads × speeds, frequency domain (exact) or time domain (study.py's roads)."""

    method: str = "freq"
    roads: tuple[str, ...] = PAPER_ROADS
    speeds_kmh: tuple[float, ...] = study.SPEEDS_KMH
    record_s: float = study.RECORD_S
    warmup_s: float = study.WARMUP_S
    road_seeds: int = 1


@dataclass(frozen=True)
class BrakingScenario:
    """A straight stop on a flat road with one program (braking_batch)."""

    actuation: BrakeActuation = BrakeActuation()
    options: BrakingOptions = BrakingOptions()
    initial_speed_mps: float = 100.0 / 3.6


@dataclass(frozen=True)
class Constraint:
    """``name op limit``, e.g. ``ncd < 1`` (op one of <, <=, >, >=)."""

    name: str
    op: str
    limit: float

    def violation(self, value: float) -> float:
        """How far ``value`` is outside (0 when satisfied), relative to |limit| (or absolute)."""
        if not math.isfinite(value):
            return math.inf
        if _OPS[self.op](value, self.limit):
            return 0.0
        return abs(value - self.limit) / (abs(self.limit) if self.limit else 1.0)

    def __str__(self) -> str:
        return f"{self.name} {self.op} {self.limit:g}"


_OPS = {"<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge}


@dataclass(frozen=True)
class Study:
    """Everything an exploration needs except the points (picklable: sent with every task)."""

    vehicle: VehicleParams
    loads: tuple[LoadCase, ...]
    baseline: Point
    objectives: tuple[str, ...] = DEFAULT_OBJECTIVES
    constraints: tuple[Constraint, ...] = ()
    ride: RideScenario = RideScenario()
    braking: BrakingScenario = BrakingScenario()
    uncertainty: Uncertainty = Uncertainty()
    rank: str = "mean"

    @property
    def needed(self) -> set[str]:
        """Objective names the objectives and constraints need."""
        return set(self.objectives) | {c.name for c in self.constraints if c.name in OBJECTIVES}

    @property
    def needs_ride(self) -> bool:
        return bool(self.needed & set(RIDE_OBJECTIVES))

    @property
    def needs_braking(self) -> bool:
        return bool(self.needed & set(BRAKING_OBJECTIVES))

    @property
    def road_seeds(self) -> int:
        return self.ride.road_seeds if self.needs_ride and self.ride.method == "time" else 1

    @property
    def samples_per_point(self) -> int:
        """Load cases × road seeds × draws: the evaluations behind one point's statistics."""
        return len(self.loads) * self.road_seeds * self.uncertainty.n


# --- validation and parsing ---------------------------------------------------------------
def check_samples(n: Any) -> int:
    """``--samples``: an integer in [1, MAX_SAMPLES]."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= MAX_SAMPLES:
        raise ParameterError(f"samples = {n!r} is out of range: must be an integer in [1, {MAX_SAMPLES}]")
    return int(n)


def check_objectives(names: Iterable[str]) -> tuple[str, ...]:
    """Objective names, each one of OBJECTIVES, at least one, no repeats."""
    out = tuple(dict.fromkeys(str(n).strip() for n in names if str(n).strip()))
    if not out:
        raise ParameterError(f"no objective given; allowed: {', '.join(OBJECTIVES)}")
    for n in out:
        if n not in OBJECTIVES:
            raise ParameterError(f"unknown objective {n!r}; allowed: {', '.join(OBJECTIVES)}")
    return out


_CONSTRAINT_RE = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(<=|>=|<|>)\s*(\S+)\s*$")


def parse_constraint(text: str) -> Constraint:
    """``"ncd < 1"`` → Constraint; the name must be an objective or pm, psr, cpsr."""
    m = _CONSTRAINT_RE.match(str(text))
    if not m:
        raise ParameterError(f"constraint {text!r} is not of the form 'name < limit' "
                             "(operators <, <=, >, >=)")
    name, op, lim = m.groups()
    if name not in OBJECTIVES + MEASURES:
        raise ParameterError(f"constraint {text!r} names unknown quantity {name!r}; allowed: "
                             f"{', '.join(OBJECTIVES + MEASURES)}")
    try:
        limit = float(lim)
    except ValueError:
        raise ParameterError(f"constraint {text!r}: limit {lim!r} is not a number") from None
    if not math.isfinite(limit):
        raise ParameterError(f"constraint {text!r}: limit must be finite")
    return Constraint(name, op, limit)


def _range(name: str, value: Any, unit: str) -> Bound:
    """A YAML range [lo, hi] (or one number: fixed), finite, not empty."""
    vals = value if isinstance(value, (list, tuple)) else [value, value]
    if len(vals) != 2:
        raise ParameterError(f"space.{name} = {value!r} must be [low, high] ({unit}) or one number")
    try:
        lo, hi = (as_number(f"space.{name}", v, unit) for v in vals)
    except ParameterError:
        raise ParameterError(f"space.{name} = {value!r} is not a pair of numbers ({unit})") from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ParameterError(f"space.{name} = [{lo:g}, {hi:g}] {unit} is unbounded: give finite limits")
    if lo > hi:
        raise ParameterError(f"space.{name} = [{lo:g}, {hi:g}] {unit} is empty: low must be <= high")
    return Bound(name, lo, hi)


def design_space(spec: Mapping[str, Any] | None, vehicle: VehicleParams) -> DesignSpace:
    """Validate the ``space`` mapping of a design-space YAML against ``vehicle`` (for PM bounds)."""
    spec = dict(spec or {})
    allowed = ("ksf", "ksr", "pm", "kb", "damping_ratio_front", "damping_ratio_rear")
    for k in spec:
        if k not in allowed:
            raise ParameterError(f"unknown design variable space.{k}; allowed: {', '.join(allowed)}")
    springs = [k for k in ("ksf", "ksr") if k in spec]
    pmkb = [k for k in ("pm", "kb") if k in spec]
    if springs and pmkb:
        raise ParameterError("space gives both spring rates and pm/kb: give ksf and ksr, or pm and kb")
    if not springs and not pmkb:
        raise ParameterError("the design space is empty: give ranges of ksf and ksr (N/m), or pm and kb")
    given = springs or pmkb
    pair = ("ksf", "ksr") if springs else ("pm", "kb")
    missing = [k for k in pair if k not in given]
    if missing:
        raise ParameterError(f"the design space is unbounded: space.{missing[0]} is missing "
                             f"(give both {pair[0]} and {pair[1]})")
    bounds = []
    for k in pair:
        b = _range(k, spec[k], "-" if k == "pm" else "N/m")
        if k != "pm" and b.lo <= 0.0:
            raise ParameterError(f"space.{k} = [{b.lo:g}, {b.hi:g}] N/m is out of range: must be > 0")
        bounds.append(b)
    if pmkb:
        lo, hi = (float(x) for x in pm_bounds(vehicle.D))
        b = bounds[0]
        if b.lo <= lo:
            raise ParameterError(f"space.pm = [{b.lo:g}, {b.hi:g}] is outside the PM bounds "
                                 f"({lo:.4g}, {hi:.4g}) at D = {vehicle.D:g}: lower bound {lo:.4g}")
        if b.hi >= hi:
            raise ParameterError(f"space.pm = [{b.lo:g}, {b.hi:g}] is outside the PM bounds "
                                 f"({lo:.4g}, {hi:.4g}) at D = {vehicle.D:g}: upper bound {hi:.4g}")
    for k in ("damping_ratio_front", "damping_ratio_rear"):
        if k in spec:
            b = _range(k, spec[k], "-")
            if b.lo < 0.0:
                raise ParameterError(f"space.{k} = [{b.lo:g}, {b.hi:g}] is out of range: must be >= 0")
            bounds.append(b)
    return DesignSpace(tuple(bounds))


def payload_vehicle(v: VehicleParams, mass_kg: float, x_m: float = 0.0,
                    h_m: float | None = None) -> VehicleParams:
    """``v`` carrying a point payload of ``mass_kg`` at ``x_m`` ahead of the sprung c.g. and
    height ``h_m`` (default the c.g. height): new ms, c.g. (so D and the static loads), Is
    (parallel axes) and h."""
    m, x = as_number("payload_kg", mass_kg, "kg"), as_number("payload_x_m", x_m, "m")
    if not (math.isfinite(m) and m >= 0.0):
        raise ParameterError(f"payload_kg = {m:g} kg is out of range: must be >= 0")
    if not math.isfinite(x):
        raise ParameterError(f"payload_x_m = {x:g} m must be finite")
    hp = v.h if h_m is None else as_number("payload_h_m", h_m, "m")
    if not (math.isfinite(hp) and hp > 0.0):
        raise ParameterError(f"payload_h_m = {hp:g} m is out of range: must be > 0")
    ms = v.ms + m
    shift = m * x / ms  # the c.g. moves forward by this much
    lf, lr = v.Lf - shift, v.Lr + shift
    if not (lf > 0.0 and lr > 0.0):
        raise ParameterError(f"payload {m:g} kg at {x:g} m puts the c.g. outside the wheelbase")
    Is = v.Is + v.ms * shift ** 2 + m * (x - shift) ** 2
    return v.replace(ms=ms, Is=Is, D=(lf - lr) / v.wheelbase, h=(v.ms * v.h + m * hp) / ms)


def load_cases(spec: Sequence[Mapping[str, Any]] | None, vehicle: VehicleParams,
               base_dir: str = ".") -> tuple[LoadCase, ...]:
    """The ``loads`` list of a design-space YAML: payloads on ``vehicle``, or vehicle files
    (relative to ``base_dir``); none: the vehicle itself."""
    if not spec:
        return (LoadCase("nominal", vehicle),)
    if not isinstance(spec, (list, tuple)):
        raise ParameterError("loads must be a list of {name, payload_kg, payload_x_m} or {name, vehicle}")
    out = []
    for i, item in enumerate(spec):
        if not isinstance(item, Mapping):
            raise ParameterError(f"loads[{i}] must be a mapping")
        name = str(item.get("name", f"load{i}"))
        unknown = set(item) - {"name", "payload_kg", "payload_x_m", "payload_h_m", "vehicle"}
        if unknown:
            raise ParameterError(f"loads[{i}] has unknown key {sorted(unknown)[0]!r}; allowed: name, "
                                 "payload_kg, payload_x_m, payload_h_m, vehicle")
        if "vehicle" in item:
            path = os.path.join(base_dir, str(item["vehicle"]))
            out.append(LoadCase(name, load_yaml(path)))
        else:
            out.append(LoadCase(name, payload_vehicle(vehicle, item.get("payload_kg", 0.0),
                                                      item.get("payload_x_m", 0.0),
                                                      item.get("payload_h_m"))))
    return tuple(out)


def uncertainty(spec: Mapping[str, Any] | None) -> Uncertainty:
    """The ``uncertainty`` mapping: draws (int >= 0), seed (int >= 0), spread {field: fraction}."""
    if not spec:
        return Uncertainty()
    draws, seed = spec.get("draws", 0), spec.get("seed", 1)
    for name, val in (("draws", draws), ("seed", seed)):
        if isinstance(val, bool) or not isinstance(val, int) or val < 0:
            raise ParameterError(f"uncertainty.{name} = {val!r} is out of range: must be an integer >= 0")
    spread = []
    for name, s in dict(spec.get("spread") or {}).items():
        if name not in FIELD_NAMES or name in _DESIGN_FIELDS:
            raise ParameterError(f"uncertainty.spread.{name}: not an uncertain vehicle field "
                                 "(any numeric vehicle field except ksf, ksr, csf, csr)")
        f = as_number(f"uncertainty.spread.{name}", s)
        if not (math.isfinite(f) and 0.0 <= f < 1.0 / 3.0):
            raise ParameterError(f"uncertainty.spread.{name} = {f:g} is out of range: must be in "
                                 "[0, 0.333) (a relative 1-sigma, clipped at 3 sigma)")
        spread.append((str(name), f))
    return Uncertainty(int(draws), int(seed), tuple(spread))


def read_space_yaml(path: str) -> dict[str, Any]:
    """The mapping of a design-space YAML (keys space, loads, ride, braking, objectives,
    constraints, uncertainty, samples, seed)."""
    data = read_yaml_mapping(path, "design-space file")
    allowed = ("space", "loads", "ride", "braking", "objectives", "constraints", "uncertainty",
               "samples", "seed")
    for k in data:
        if k not in allowed:
            raise ParameterError(f"unknown key {k!r} in {path!r}; allowed: {', '.join(allowed)}")
    return data


def ride_scenario(spec: Mapping[str, Any] | None, method: str | None = None) -> RideScenario:
    """The ``ride`` mapping: method, roads, speeds_kmh, record_s, warmup_s, road_seeds."""
    spec = dict(spec or {})
    method = method or spec.get("method", "freq")
    if method not in study.METHODS:
        raise ParameterError(f"ride method {method!r} is not one of {', '.join(study.METHODS)}")
    roads = tuple(str(r) for r in spec.get("roads", PAPER_ROADS))
    for r in roads:
        road_spec(r)
    speeds = tuple(study.check_speed_kmh(v) for v in spec.get("speeds_kmh", study.SPEEDS_KMH))
    if not roads or not speeds:
        raise ParameterError("ride needs at least one road and one speed")
    record_s = as_number("ride.record_s", spec.get("record_s", study.RECORD_S), "s")
    warmup_s = as_number("ride.warmup_s", spec.get("warmup_s", study.WARMUP_S), "s")
    study.check_record(record_s, warmup_s)
    seeds = spec.get("road_seeds", 1)
    if isinstance(seeds, bool) or not isinstance(seeds, int) or not 1 <= seeds <= 1000:
        raise ParameterError(f"ride.road_seeds = {seeds!r} is out of range: must be an integer in [1, 1000]")
    return RideScenario(method, roads, speeds, record_s, warmup_s, seeds)


def braking_scenario(spec: Mapping[str, Any] | None) -> BrakingScenario:
    """The ``braking`` mapping: initial_speed_kmh, target_pressure_kpa, reaction_lag_s,
    rise_time_s, front_share, gravity_term."""
    spec = dict(spec or {})
    allowed = ("initial_speed_kmh", "target_pressure_kpa", "reaction_lag_s", "rise_time_s",
               "front_share", "gravity_term")
    for k in spec:
        if k not in allowed:
            raise ParameterError(f"unknown braking option {k!r}; allowed: {', '.join(allowed)}")
    v = study.check_speed_kmh(spec.get("initial_speed_kmh", 100.0))
    act = BrakeActuation(**{k: spec[k] for k in ("target_pressure_kpa", "reaction_lag_s",
                                                 "rise_time_s", "front_share") if k in spec})
    gravity = as_bool("braking.gravity_term", spec.get("gravity_term", False))
    return BrakingScenario(act, BrakingOptions(gravity_term=gravity),
                           v / 3.6)


def read_points_csv(path: str) -> list[Point]:
    """Designs from a CSV with a header: columns ksf, ksr (N/m) and optionally csf, csr (N s/m)."""
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.DictReader(fh))
    except OSError as exc:
        raise ParameterError(f"cannot read points file {path!r}: {exc.strerror}") from None
    if not rows:
        raise ParameterError(f"points file {path!r} is empty: give a header ksf,ksr[,csf,csr] and rows")
    cols = set(rows[0])
    if not {"ksf", "ksr"} <= cols:
        raise ParameterError(f"points file {path!r} needs columns ksf,ksr[,csf,csr]; has {', '.join(sorted(cols))}")
    out = []
    for i, r in enumerate(rows, start=2):
        vals = {}
        for k in ("ksf", "ksr", "csf", "csr"):
            text = (r.get(k) or "").strip()
            if not text and k in ("csf", "csr"):
                continue
            try:
                x = float(text)
            except ValueError:
                raise ParameterError(f"points file {path!r} line {i}: {k} = {text!r} is not a number") from None
            lo_ok = x > 0.0 if k in ("ksf", "ksr") else x >= 0.0
            if not (math.isfinite(x) and lo_ok):
                raise ParameterError(f"points file {path!r} line {i}: {k} = {x:g} is out of range: "
                                     f"must be {'> 0' if k in ('ksf', 'ksr') else '>= 0'} and finite")
            vals[k] = x
        out.append(Point(**vals))
    return out


# --- the cases and their evaluation (the engine's task) -----------------------------------
#: A case: (point index (-1: the baseline), the design, load index, road seed index, draw).
Case = tuple[int, Point, int, int, int]


def cases(st: Study, points: Sequence[Point]) -> list[Case]:
    """Every evaluation of a run, the baseline's first, then point by point."""
    out = []
    for p, pt in [(-1, st.baseline)] + list(enumerate(points)):
        for j in range(len(st.loads)):
            for r in range(st.road_seeds):
                for m in range(st.uncertainty.n):
                    out.append((p, pt, j, r, m))
    return out


def _case_vehicle(st: Study, c: Case) -> VehicleParams:
    _, pt, j, _, m = c
    return pt.apply(st.uncertainty.vehicle(st.loads[j].vehicle, j, m))


def _ride_sums(st: Study, vehicles: Sequence[VehicleParams], seeds: Sequence[int]) -> np.ndarray:
    """(cases, 4) ride sums over roads × speeds, summed in normalized_cumulative's order."""
    sc = st.ride
    per = len(sc.roads) * len(sc.speeds_kmh)
    out = np.empty((len(vehicles), 4))
    groups: dict[int, list[int]] = {}
    for i, r in enumerate(seeds):
        groups.setdefault(r, []).append(i)
    for r, idx in groups.items():
        triples = [(vehicles[i], road, v) for i in idx for road in sc.roads for v in sc.speeds_kmh]
        rows = study.ride_rows(triples, sc.method, record_s=sc.record_s, warmup_s=sc.warmup_s,
                               seed=study.DEFAULT_SEED + _ROAD_SEED_STRIDE * r)
        for n, i in enumerate(idx):
            s = 0.0
            for row in rows[n * per:(n + 1) * per]:
                s = s + np.array([row["rms_vertical"], row["rms_pitch_accel"],
                                  row["dlc_front"] + row["dlc_rear"],
                                  row["travel_front"] + row["travel_rear"]])
            out[i] = s
    return out


def evaluate_batch(st: Study, batch: Sequence[Case]) -> list[dict[str, float]]:
    """The raw results of a batch of cases, one dict per case: the ride sums (sum_vertical,
    sum_pitch, sum_dlc, sum_travel; SI) and/or the braking objectives. Pure: a case's result
    depends on the case alone, never on the batch it is in or the worker that runs it."""
    vehicles = [_case_vehicle(st, c) for c in batch]
    out: list[dict[str, float]] = [{} for _ in batch]
    if st.needs_ride:
        sums = _ride_sums(st, vehicles, [c[3] for c in batch])
        for d, s in zip(out, sums):
            d.update(zip(_RIDE_SUMS, map(float, s)))
    if st.needs_braking:
        b = st.braking
        for d, m in zip(out, simulate_stops(vehicles, b.actuation, b.options, b.initial_speed_mps)):
            d.update({k: float(m[k]) for k in BRAKING_OBJECTIVES})
    return out


#: The batch braking costs ~0.4 ms a step for the call plus ~1 µs a step per case (here, loaded
#: machine): below a few hundred cases a batch spends most of its time in numpy's call overhead.
BRAKING_MIN_BATCH = 256


def min_batch(st: Study) -> int:
    """Fewest cases a task should hold for the vectorized evaluations to pay off."""
    return BRAKING_MIN_BATCH if st.needs_braking else 1


#: Seconds per ride case (one vehicle on one road at one speed) on one core here, measured by
#: bench/bench_explore.py on the shared 2-core machine: frequency domain; time domain per step.
FREQ_RIDE_CASE_S = 1.5e-3
TIME_RIDE_CASE_STEP_S = 3e-6
BRAKING_STOP_S = 0.03  # a stop from 100 km/h in a batch of >= BRAKING_MIN_BATCH


def case_cost_s(st: Study) -> float:
    """Rough seconds a case (a design on one load case, road seed and draw) costs, for batch sizing."""
    cost = 0.0
    if st.needs_ride:
        n = len(st.ride.roads) * len(st.ride.speeds_kmh)
        if st.ride.method == "freq":
            cost += FREQ_RIDE_CASE_S * n
        else:
            cost += TIME_RIDE_CASE_STEP_S * n * (st.ride.record_s + st.ride.warmup_s) / 1e-3
    if st.needs_braking:
        cost += BRAKING_STOP_S * (st.braking.initial_speed_mps / (100.0 / 3.6))
    return cost


# --- from raw results to points, front and recommendation --------------------------------
def _objective_values(st: Study, raw: dict[str, float], base: dict[str, float]) -> dict[str, float]:
    out = {}
    for k, s in zip(RIDE_OBJECTIVES, _RIDE_SUMS):
        if s in raw:
            out[k] = raw[s] / base[s]
    for k in BRAKING_OBJECTIVES:
        if k in raw:
            out[k] = raw[k]
    return out


def point_rows(st: Study, points: Sequence[Point], cs: Sequence[Case],
               results: Sequence[dict[str, float]]) -> list[dict[str, Any]]:
    """One row per point: ksf, ksr, csf, csr (N/m, N s/m at the nominal vehicle), pm, psr, cpsr,
    every needed objective at the rank statistic, their mean/p5/p95 when a point has more than
    one evaluation, ``feasible`` and ``violation`` (Σ of the constraints' relative excesses)."""
    base = {(c[2], c[3], c[4]): r for c, r in zip(cs, results) if c[0] == -1}
    vals: list[dict[str, list[float]]] = [{} for _ in points]
    for c, r in zip(cs, results):
        if c[0] < 0:
            continue
        for k, v in _objective_values(st, r, base[(c[2], c[3], c[4])]).items():
            vals[c[0]].setdefault(k, []).append(v)
    names = [k for k in OBJECTIVES if k in st.needed]
    robust = st.samples_per_point > 1
    rows = []
    for pt, v in zip(points, vals):
        nominal = pt.apply(st.vehicle)
        row: dict[str, Any] = {
            "ksf": nominal.ksf, "ksr": nominal.ksr,
            "csf": float(nominal.damping_front), "csr": float(nominal.damping_rear),
            "pm": float(pitch_margin(nominal.ksf, nominal.ksr, nominal.D)),
            "psr": float(psr(nominal.ksf, nominal.ksr)),
            "cpsr": float(cpsr(nominal.ksf, nominal.ksr, nominal.D))}
        stats = {}
        for k in names:
            a = np.array(v[k])
            stats[k] = {"mean": float(np.mean(a)), "p5": float(np.percentile(a, 5)),
                        "p95": float(np.percentile(a, 95))}
            row[k] = stats[k][st.rank]
        if robust:
            for k in names:
                row.update({f"{k}_{s}": stats[k][s] for s in STATISTICS})
        viol = sum(c.violation(row[c.name]) for c in st.constraints)
        row["feasible"] = bool(viol == 0.0 and all(math.isfinite(row[k]) for k in st.objectives))
        row["violation"] = float(viol)
        rows.append(row)
    return rows


def pareto_front(F: np.ndarray) -> np.ndarray:
    """Indices (ascending) of the non-dominated rows of ``F`` (n, k), all objectives minimized:
    no other row is <= in every objective and < in one. Rows equal to a front row are kept too.
    Lexicographic order first, so a row can only be dominated by an earlier one and the front
    only grows: O(n·|front|)."""
    F = np.asarray(F, float)
    if F.ndim != 2:
        raise ParameterError("pareto_front needs a 2-d array (points, objectives)")
    order = np.lexsort(F.T[::-1])
    front = np.empty((len(F), F.shape[1]))
    idx: list[int] = []
    for i in order:
        f = F[i]
        if idx:
            G = front[:len(idx)]
            if np.any(np.all(G <= f, axis=1) & np.any(G < f, axis=1)):
                continue
        front[len(idx)] = f
        idx.append(int(i))
    return np.array(sorted(idx), dtype=int)


def _scaling(F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lo, span) scaling every column of ``F`` to [0, 1] (span 1 where a column is constant)."""
    lo, hi = F.min(axis=0), F.max(axis=0)
    return lo, np.where(hi > lo, hi - lo, 1.0)


def recommend(F: np.ndarray, weights: Sequence[float] | None = None) -> int:
    """Row of ``F`` (a front, minimized) recommended: each objective scaled to [0, 1] over ``F``;
    then the smallest weighted sum with ``weights``, or the knee: nearest the ideal point (0, …)."""
    F = np.asarray(F, float)
    lo, span = _scaling(F)
    S = (F - lo) / span
    if weights is not None:
        return int(np.argmin(S @ np.asarray(weights, float)))
    return int(np.argmin(np.sqrt((S ** 2).sum(axis=1))))


def parse_weights(text: str, objectives: Sequence[str]) -> list[float]:
    """``"nca_pitch=1,ncd=2"`` → one weight >= 0 per objective (missing ones 0)."""
    w = dict.fromkeys(objectives, 0.0)
    for part in str(text).split(","):
        if not part.strip():
            continue
        name, _, val = part.partition("=")
        name = name.strip()
        if name not in w:
            raise ParameterError(f"weight for {name!r}: not one of the objectives ({', '.join(objectives)})")
        try:
            f = float(val)
        except ValueError:
            raise ParameterError(f"weight {part.strip()!r} is not name=number") from None
        if not (math.isfinite(f) and f >= 0.0):
            raise ParameterError(f"weight {name} = {f:g} is out of range: must be >= 0 and finite")
        w[name] = f
    if not any(w.values()):
        raise ParameterError("weights are all 0: give at least one positive weight")
    return list(w.values())


@dataclass(frozen=True)
class Outcome:
    """Rows of every point, the indices of the front, the recommended index (-1 if none)."""

    points: list[dict[str, Any]]
    front: list[int]
    recommended: int
    least_violating: list[int] = field(default_factory=list)


def select(st: Study, rows: Sequence[dict[str, Any]], weights: Sequence[float] | None = None) -> Outcome:
    """The front of the feasible rows under the study's objectives, and the recommendation; with
    no feasible row, an empty front and the five least-violating rows."""
    feas = [i for i, r in enumerate(rows) if r["feasible"]]
    if not feas:
        order = sorted(range(len(rows)), key=lambda i: rows[i]["violation"])
        return Outcome(list(rows), [], -1, order[:5])
    F = np.array([[rows[i][k] for k in st.objectives] for i in feas])
    front = [feas[i] for i in pareto_front(F)]
    best = front[recommend(np.array([[rows[i][k] for k in st.objectives] for i in front]), weights)]
    return Outcome(list(rows), front, best)


# --- the optimizer refinement ------------------------------------------------------------
#: Fewest designs a generation of differential evolution can have (scipy's minimum).
MIN_POPSIZE = 5
#: Designs a generation by default, per free design variable (scipy's default multiplier).
POPSIZE_PER_VARIABLE = 15


@dataclass(frozen=True)
class Score:
    """The scalar the refinement minimises, the recommendation's own: the study's objectives (at
    the rank statistic) scaled as :func:`recommend` scales them, (f − lo)/span, with lo and span
    frozen at the initial sample's front, summed with the ``--weights`` (equal weights without:
    the sum of the normalized objectives)."""

    objectives: tuple[str, ...]
    weights: tuple[float, ...]
    lo: tuple[float, ...]
    span: tuple[float, ...]

    def value(self, row: Mapping[str, Any]) -> float:
        """The weighted sum of ``row``'s scaled objectives (nan if one is not finite)."""
        f = np.array([row[k] for k in self.objectives], float)
        if not np.all(np.isfinite(f)):
            return math.nan
        return float(((f - np.array(self.lo)) / np.array(self.span)) @ np.array(self.weights))

    def energy(self, row: Mapping[str, Any]) -> float:
        """What differential evolution minimises: Deb's feasibility rules as one number (the
        constraints as a penalty). Feasible designs in (−π/2, π/2) by score, then infeasible
        ones in (π/2, π) by violation, then designs with a non-finite objective or violation
        (π). DE only compares energies, so this monotone encoding changes none of its choices."""
        if row["feasible"]:
            return math.atan(self.value(row))
        v, s = float(row["violation"]), self.value(row)
        if v > 0.0 and math.isfinite(v) and math.isfinite(s):
            return math.pi / 2 + math.atan(v)
        return math.pi


def score(st: Study, rows: Sequence[dict[str, Any]], weights: Sequence[float] | None = None) -> Score:
    """The refinement's :class:`Score` for ``rows`` (the initial sample): scaled over their
    front (over every row with finite objectives when none is feasible)."""
    idx = select(st, rows).front or [i for i, r in enumerate(rows)
                                      if all(math.isfinite(r[k]) for k in st.objectives)]
    if idx:
        lo, span = _scaling(np.array([[rows[i][k] for k in st.objectives] for i in idx], float))
    else:
        lo, span = np.zeros(len(st.objectives)), np.ones(len(st.objectives))
    w = tuple(map(float, weights)) if weights is not None else (1.0,) * len(st.objectives)
    return Score(tuple(st.objectives), w, tuple(map(float, lo)), tuple(map(float, span)))


def check_refine(generations: int, popsize: int) -> None:
    """``--refine`` generations × ``--refine-popsize`` designs: popsize >= MIN_POPSIZE and at
    most MAX_SAMPLES designs in all (the limit of a sample)."""
    if popsize < MIN_POPSIZE:
        raise ParameterError(f"refine_popsize = {popsize} is out of range: must be >= {MIN_POPSIZE}")
    if generations * popsize > MAX_SAMPLES:
        raise ParameterError(f"refine = {generations} generations × refine_popsize = {popsize} is "
                             f"{generations * popsize} designs: must be at most {MAX_SAMPLES}")


def default_popsize(space: DesignSpace) -> int:
    """Designs a generation when none is given: 15 per free variable, at least MIN_POPSIZE."""
    return max(MIN_POPSIZE, POPSIZE_PER_VARIABLE * len(space.free))


@dataclass(frozen=True)
class Refinement:
    """What :func:`refine` evaluated: its designs and their rows in evaluation order, and the
    generations run."""

    points: list[Point]
    rows: list[dict[str, Any]]
    generations: int
    popsize: int


def _start(space: DesignSpace, vehicle: VehicleParams, sc: Score, points: Sequence[Point],
           rows: Sequence[dict[str, Any]], popsize: int, seed: int) -> tuple[np.ndarray, list]:
    """The first generation: the ``popsize`` lowest-energy evaluated designs that lie in the
    space, then (if too few) the Sobol sequence of ``seed`` continued past the sample. Returns
    the (popsize, d) values and their known rows (None: not yet evaluated)."""
    ranked = sorted(range(len(rows)), key=lambda i: sc.energy(rows[i]))
    X: list[np.ndarray] = []
    known: list[dict[str, Any] | None] = []
    for i in ranked:
        x = space.vector(points[i], vehicle)
        if x is not None and len(X) < popsize:
            X.append(x)
            known.append(rows[i])
    k = popsize - len(X)
    if k:
        X.extend(space.sobol(len(points) + k, seed)[len(points):])
        known.extend([None] * k)
    return np.array(X, float), known


def refine(space: DesignSpace, vehicle: VehicleParams, sc: Score,
           evaluate: Callable[[list[Point]], list[dict[str, Any]]], points: Sequence[Point],
           rows: Sequence[dict[str, Any]], generations: int, popsize: int, seed: int) -> Refinement:
    """Differential evolution (scipy, ``best1bin``) of :meth:`Score.energy` over the space's
    free variables, started from the best evaluated designs (:func:`_start`): ``generations``
    generations of ``popsize`` designs, each generation ONE call ``evaluate(designs) -> rows``
    (vectorized, deferred updating; no polishing, which would evaluate designs one by one;
    tol = 0, so every generation runs unless the energies are all equal). Seeded by ``seed``:
    the same rows give the same designs. The first generation costs only the designs not yet
    evaluated, and the best design never gets worse than the best of ``rows`` in the space."""
    check_refine(generations, popsize)
    free = space.free
    if not free:
        raise ParameterError("refinement needs a design variable with a range (low < high) in the space")
    x0, known = _start(space, vehicle, sc, points, rows, popsize, seed)
    out_points: list[Point] = []
    out_rows: list[dict[str, Any]] = []
    span = np.array([b.hi - b.lo for b in free])
    first = True

    def energies(xt: np.ndarray) -> np.ndarray:
        nonlocal first
        X = np.atleast_2d(np.asarray(xt, float).T)  # scipy sends (d, S)
        got: list[dict[str, Any] | None] = [None] * len(X)
        if first and X.shape == x0.shape and np.all(np.abs(X - x0) <= 1e-9 * span):
            got = list(known)  # the start: its evaluated rows (scipy rescales x0: rounding)
        first = False
        todo = [i for i, r in enumerate(got) if r is None]
        if todo:
            pts = space.to_points(X[todo], vehicle)
            new = evaluate(pts)
            out_points.extend(pts)
            out_rows.extend(new)
            for i, r in zip(todo, new):
                got[i] = r
        return np.array([sc.energy(r) for r in got])

    res = differential_evolution(energies, [(b.lo, b.hi) for b in free], maxiter=generations,
                                 init=x0, rng=int(seed), tol=0.0, atol=0.0, polish=False,
                                 vectorized=True, updating="deferred")
    return Refinement(out_points, out_rows, int(res.nit), popsize)
