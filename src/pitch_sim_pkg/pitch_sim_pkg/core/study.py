"""The random-road study of the paper (Sec. 3–5, Tables 4–6) and a continuous PM sweep.

Cases: 3 configurations × 5 tunings × 3 roads (smooth/medium/rough = ISO 8608 A/B/C) × 5 speeds
(30, 50, 70, 90, 110 km/h) = 225, by either method:

- ``freq``: the exact frequency-domain rms (``frequency.py``);
- ``time``: the FOH time-domain simulation (``ride_sim.py``) at 1 ms over ``record_s`` (120 s)
  after ``warmup_s`` (5 s) of settling. Each (road, speed) pair drives a synthesized road whose
  period equals the distance covered in the record (V·record_s; seed ``seed + 100·road index +
  speed index``, spacing 0.01 m), so the record holds every frequency bin exactly once. The
  indices belong to the case, not to the list it is run in (:func:`study_road_params`), so one
  case run alone (``pitch-study ride --road medium --speed-kmh 70``, or through the node graph)
  drives the same road as in the whole study.

Names from the paper (Sec. 3–5), computed per vehicle configuration:

- NCA (normalized cumulative acceleration, Table 4): Σ over the 15 road × speed cases of the rms
  vertical (5-point summary) or pitch acceleration, divided by the same sum for tuning S1.
- NCD (normalized cumulative DLC, Table 5): Σ over the 15 cases and both axles of the dynamic
  load coefficient (rms dynamic tire load / static load), divided by that of S1.
- NCST (normalized cumulative suspension travel, Table 6): the same with rms suspension travel.

S1 is the PM = 0 tuning of every configuration, so the PM sweep normalizes by PM = 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterable, Sequence

import numpy as np

from . import paper
from .frequency import rms_frequency
from .measures import cpsr, pitch_margin, pm_bounds, psr, spring_rates_for_pm
from .params import CONFIG_NAMES, TUNING_NAMES, ParameterError, VehicleParams, as_number, vehicle
from .ride_measures import ride_metrics_from_rms
from .ride_sim import DT_DEFAULT, simulate_batch
from .road import PAPER_ROADS, ROAD_CLASSES, SampledRoad, road_class, road_spec, synthesize

SPEEDS_KMH: tuple[float, ...] = (30.0, 50.0, 70.0, 90.0, 110.0)
METHODS: tuple[str, ...] = ("freq", "time")
RECORD_S = 120.0
WARMUP_S = 5.0
STUDY_SPACING_M = 0.01
DEFAULT_SEED = 2008

#: Keys of a ride row (besides the labels config, tuning, road, speed_kmh).
RIDE_KEYS: tuple[str, ...] = ("rms_vertical", "rms_pitch_accel", "dlc_front", "dlc_rear",
                              "travel_front", "travel_rear")


def check_speed_kmh(v: float) -> float:
    """A study speed (km/h) must be finite and > 0 (a random road needs motion)."""
    f = as_number("speed", v, "km/h")
    if not (np.isfinite(f) and 0.0 < f <= 300.0):
        raise ParameterError(f"speed = {f:g} km/h is out of range: must be in (0, 300]")
    return f


def paper_cases(configs: Iterable[str] = CONFIG_NAMES, tunings: Iterable[str] = TUNING_NAMES,
                roads: Iterable[str] = PAPER_ROADS, speeds_kmh: Iterable[float] = SPEEDS_KMH,
                base: VehicleParams | None = None) -> list[tuple[VehicleParams, str, float]]:
    """(vehicle, road name, speed km/h) cases in the paper's order. With ``base`` (e.g. a YAML
    vehicle), its fields other than ms, Is, D, ksf, ksr override the paper's defaults."""
    configs, tunings, roads = list(configs), list(tunings), list(roads)
    speeds = [check_speed_kmh(v) for v in speeds_kmh]
    for r in roads:
        road_spec(r)
    extra = {}
    if base is not None:
        extra = {k: v for k, v in base.to_dict().items()
                 if k not in ("config", "tuning", "ms", "Is", "D", "ksf", "ksr")}
    out = []
    for c in configs:
        for t in tunings:
            p = vehicle(c, t, **extra)
            for r in roads:
                for v in speeds:
                    out.append((p, r, v))
    return out


@dataclass(frozen=True)
class StudyRoad:
    """The synthesized road of one (road, speed) case of the time-domain study: the arguments of
    ``road.synthesize(road_spec(road), length_m, spacing_m, seed, 0.0, period_m=period_m)``
    (metres; the road node's parameters of the same names), and the run's ``warmup_s`` and
    ``record_s`` (s): the case runs warmup_s + record_s and is measured over the last record_s."""

    road: str
    speed_kmh: float
    seed: int
    length_m: float
    spacing_m: float
    period_m: float
    warmup_s: float
    record_s: float

    @property
    def duration_s(self) -> float:
        """Simulated time of the case: warm-up + record (s)."""
        return self.warmup_s + self.record_s


def check_record(record_s: float, warmup_s: float, seed: int = DEFAULT_SEED) -> None:
    """ParameterError unless record_s > 0, warmup_s >= 0 (finite, s) and seed >= 0 (an int)."""
    for name, val, lo_open in (("record_s", record_s, True), ("warmup_s", warmup_s, False)):
        f = as_number(name, val, "s")
        if not (np.isfinite(f) and (f > 0.0 if lo_open else f >= 0.0)):
            raise ParameterError(f"{name} = {f:g} s is out of range: must be "
                                 f"{'> 0' if lo_open else '>= 0'} and finite")
    if not (isinstance(seed, (int, np.integer)) and seed >= 0):
        raise ParameterError(f"seed = {seed!r} is out of range: must be an integer >= 0")


def case_indices(road: str, speed_kmh: float) -> tuple[int, int]:
    """(road index, speed index) of a case, for its seed: the road's ISO 8608 class position
    (smooth/A 0, medium/B 1, rough/C 2, D 3, ...) and the speed's position in SPEEDS_KMH (0..4),
    or 5 + the speed rounded to km/h for another speed (its road still differs from any other
    case's with the same seed: its period differs)."""
    ri = list(ROAD_CLASSES).index(road_class(road))
    v = check_speed_kmh(speed_kmh)
    si = SPEEDS_KMH.index(v) if v in SPEEDS_KMH else len(SPEEDS_KMH) + int(round(v))
    return ri, si


def study_road_params(road: str, speed_kmh: float, front_start: float,
                      record_s: float = RECORD_S, warmup_s: float = WARMUP_S,
                      seed: int = DEFAULT_SEED, spacing_m: float = STUDY_SPACING_M) -> StudyRoad:
    """The road of case (``road``, ``speed_kmh``) in the time-domain study (module docstring):
    period V·record_s, covering road distances 0 .. front_start + V·(warmup_s + record_s) plus
    4 samples (front_start: the largest front-axle start, i.e. wheelbase, of the vehicles that
    drive it), seed ``seed + 100·road index + speed index`` (:func:`case_indices`).
    ``study_roads`` and ``pitch-graph --study-road`` both take their roads from here."""
    check_record(record_s, warmup_s, seed)
    ri, si = case_indices(road, speed_kmh)
    V = check_speed_kmh(speed_kmh) / 3.6
    return StudyRoad(road=str(road), speed_kmh=float(speed_kmh), seed=int(seed) + 100 * ri + si,
                     length_m=front_start + V * (record_s + warmup_s) + 4 * spacing_m,
                     spacing_m=float(spacing_m), period_m=V * record_s,
                     warmup_s=float(warmup_s), record_s=float(record_s))


def study_roads(road_names: Sequence[str], speeds_kmh: Sequence[float], front_start: float,
                record_s: float = RECORD_S, warmup_s: float = WARMUP_S, seed: int = DEFAULT_SEED,
                spacing_m: float = STUDY_SPACING_M) -> dict[tuple[str, float], SampledRoad]:
    """One periodic road per (road, speed) for the time-domain study (:func:`study_road_params`)."""
    out = {}
    for r in road_names:
        spec = road_spec(r)
        for v in speeds_kmh:
            c = study_road_params(r, v, front_start, record_s, warmup_s, seed, spacing_m)
            out[(r, v)] = synthesize(spec, c.length_m, c.spacing_m, c.seed, 0.0,
                                     period_m=c.period_m)
    return out


def ride_rows(cases: Sequence[tuple[VehicleParams, str, float]], method: str = "freq",
              record_s: float = RECORD_S, warmup_s: float = WARMUP_S, seed: int = DEFAULT_SEED,
              dt_s: float = DT_DEFAULT, progress: Callable[[int], None] | None = None) -> list[dict]:
    """One flat row per case: config, tuning, road, speed_kmh, pm, the RIDE_KEYS measures and
    rms_point_0..4 (SI). ``progress`` (time method) receives step counts."""
    if method not in METHODS:
        raise ParameterError(f"method {method!r} is not one of {', '.join(METHODS)}")
    if not cases:
        return []
    params = [c[0] for c in cases]
    speeds = np.array([check_speed_kmh(c[2]) / 3.6 for c in cases])
    if method == "freq":
        rms = rms_frequency(params, speeds, [road_spec(c[1]) for c in cases])
    else:
        names = list(dict.fromkeys(c[1] for c in cases))
        spds = list(dict.fromkeys(c[2] for c in cases))
        fs = max(p.wheelbase for p in params)
        roads = study_roads(names, spds, fs, record_s, warmup_s, seed)
        rms = simulate_batch(params, speeds, [roads[(c[1], c[2])] for c in cases], record_s,
                             dt_s=dt_s, warmup_s=warmup_s, progress=progress).rms
    rows = []
    for (p, r, v), row in zip(cases, rms):
        m = ride_metrics_from_rms(row, p)
        out = {"config": p.config, "tuning": p.tuning, "road": r, "speed_kmh": float(v),
               "pm": float(pitch_margin(p.ksf, p.ksr, p.D))}
        out.update({k: m[k] for k in RIDE_KEYS})
        out.update({f"rms_point_{i}": x for i, x in enumerate(m["rms_vertical_points"])})
        rows.append(out)
    return rows


def normalized_cumulative(rows: Sequence[dict], reference: str = "S1") -> list[dict]:
    """NCA vertical/pitch, NCD, NCST per (config, tuning) from ride rows, each normalized by the
    ``reference`` tuning of the same configuration (which must be present)."""
    sums: dict[tuple[str, str], np.ndarray] = {}
    for r in rows:
        key = (r["config"], r["tuning"])
        vec = np.array([r["rms_vertical"], r["rms_pitch_accel"], r["dlc_front"] + r["dlc_rear"],
                        r["travel_front"] + r["travel_rear"]])
        sums[key] = sums.get(key, 0.0) + vec
    out = []
    for (c, t), s in sums.items():
        if (c, reference) not in sums:
            raise ParameterError(f"normalization needs tuning {reference} of configuration {c}")
        ref = sums[(c, reference)]
        n = s / ref
        out.append({"config": c, "tuning": t, "nca_vertical": float(n[0]), "nca_pitch": float(n[1]),
                    "ncd": float(n[2]), "ncst": float(n[3])})
    return out


def tables_rows(rows: Sequence[dict], with_paper: bool = True) -> list[dict]:
    """Tables 4–6 recomputed (config, tuning, pm, psr, cpsr, nca_vertical, nca_pitch, ncd, ncst)
    with the paper's printed values beside (paper_*), for the paper's configurations."""
    out = []
    for r in normalized_cumulative(rows):
        p = vehicle(r["config"], r["tuning"]) if r["config"] in paper.TABLE_4 else None
        row = {"config": r["config"], "tuning": r["tuning"]}
        if p is not None:
            row.update(pm=float(pitch_margin(p.ksf, p.ksr, p.D)), psr=float(psr(p.ksf, p.ksr)),
                       cpsr=float(cpsr(p.ksf, p.ksr, p.D)))
        row.update({k: r[k] for k in ("nca_vertical", "nca_pitch", "ncd", "ncst")})
        if with_paper and p is not None and r["tuning"] in paper.TABLE_4[r["config"]]:
            v, pt = paper.TABLE_4[r["config"]][r["tuning"]]
            row.update(paper_nca_vertical=float(v), paper_nca_pitch=float(pt),
                       paper_ncd=float(paper.TABLE_5[r["config"]][r["tuning"]]),
                       paper_ncst=float(paper.TABLE_6[r["config"]][r["tuning"]]))
        out.append(row)
    return out


def run_tables(method: str = "freq", progress: Callable[[int], None] | None = None,
               base: VehicleParams | None = None, **kw) -> tuple[list[dict], list[dict]]:
    """The whole study: (ride rows of the 225 cases, Tables 4–6 rows)."""
    rows = ride_rows(paper_cases(base=base), method, progress=progress, **kw)
    return rows, tables_rows(rows)


def pm_sweep(base: VehicleParams, n_points: int = 41, roads: Sequence[str] = PAPER_ROADS,
             speeds_kmh: Sequence[float] = SPEEDS_KMH) -> list[dict]:
    """NCA vertical/pitch, NCD, NCST (frequency domain) as functions of PM for ``base``'s ms, Is,
    D, wheelbase and kb, at ``n_points`` PMs evenly inside the open interval of PM bounds,
    normalized by the PM = 0 tuning (the paper's S1). Rows: pm, psr, cpsr, ksf, ksr, nca_*,
    ncd, ncst (plus config and a tuning label "PM=…")."""
    if not (isinstance(n_points, int) and 1 <= n_points <= 2001):
        raise ParameterError(f"n_points = {n_points!r} is out of range: must be an integer in [1, 2001]")
    lo, hi = (float(b) for b in pm_bounds(base.D))
    pms = np.linspace(lo, hi, n_points + 2)[1:-1]
    speeds = [check_speed_kmh(v) for v in speeds_kmh]

    def tuned(pm: float, label: str) -> VehicleParams:
        ksf, ksr = spring_rates_for_pm(base.kb, base.D, pm)
        return base.replace(ksf=float(ksf), ksr=float(ksr), tuning=label)

    vehicles = [tuned(0.0, "S1")] + [tuned(float(pm), f"PM={pm:+.4f}") for pm in pms]
    cases = [(p, r, v) for p in vehicles for r in roads for v in speeds]
    rows = ride_rows(cases, "freq")
    norm = {r["tuning"]: r for r in normalized_cumulative(rows)}
    out = []
    for p, pm in zip(vehicles[1:], pms):
        r = norm[p.tuning]
        out.append({"config": base.config, "pm": float(pm), "psr": float(psr(p.ksf, p.ksr)),
                    "cpsr": float(cpsr(p.ksf, p.ksr, p.D)), "ksf": p.ksf, "ksr": p.ksr,
                    "nca_vertical": r["nca_vertical"], "nca_pitch": r["nca_pitch"],
                    "ncd": r["ncd"], "ncst": r["ncst"]})
    return out
