"""pitch-tables: the paper's results computed offline from recorded bags.

    pitch-tables BAG_OR_DIR... [--section ride|tables|braking] [--format table|json|csv|markdown]
                 [--plot DIR]

Each bag says what produced it (the run parameters stored by ``pitch-record --params-json``), so
``pitch-tables`` needs nothing but the bags: it reads the vehicle-state samples (rosbags, no ROS),
and reduces them with the core's own measure functions (``ride_measures.ride_metrics_from_samples``,
``braking_sim.braking_metrics``, ``study.tables_rows``), so the rows have the same keys and, for
the same run, the same numbers as ``pitch-study ride --method time`` / ``pitch-study braking``.

- ride rows: one per ride bag (config, tuning, road, speed_kmh, pm, rms_vertical, ...).
- Tables 4–6 (NCA, NCD, NCST): per configuration, only when every tuning's 15 road × speed cases
  and S1's are there; otherwise the missing cases are listed on stderr (nothing is invented).
- braking rows (Fig. 12): one per braking bag (config, tuning, psr, pm, peak_pitch, ...).

Bad input (a path that is not a bag, an empty or truncated file, a bag of another project, a bag
without the parameters of its run) is one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from pitch_sim_pkg import bags
from pitch_sim_pkg.cli.plotting import plot_ride_vs_speed
from pitch_sim_pkg.cli.plotting_braking import plot_fig12
from pitch_sim_pkg.contract.clock import STEP_S
from pitch_sim_pkg.core import measures
from pitch_sim_pkg.core.braking_sim import braking_metrics
from pitch_sim_pkg.core.braking_study import ROW_KEYS
from pitch_sim_pkg.core.measures import pitch_margin
from pitch_sim_pkg.core.params import TUNING_NAMES, ParameterError, VehicleParams, vehicle
from pitch_sim_pkg.core.ride_measures import ride_metrics_from_samples
from pitch_sim_pkg.core.road import PAPER_ROADS, ROAD_ALIASES
from pitch_sim_pkg.core.study import RIDE_KEYS, SPEEDS_KMH, tables_rows
from pitch_sim_pkg.contract.parameters import (BRAKE_NODE, METRICS_NODE, ROAD_NODE, VEHICLE_NODE,
                                               defaults, vehicle_from_values)
from pitch_sim_pkg.output import FORMATS, OneLineArgumentParser, UsageError, emit, render

SECTIONS = ("ride", "tables", "braking")
BRAKE_TYPE = "pitch_msgs_pkg/msg/BrakeCommand"


@dataclasses.dataclass
class RunSpec:
    """What produced a bag, from its stored run parameters."""

    scenario: str  # "ride" or "braking"
    params: VehicleParams
    road: str
    speed_kmh: float
    warmup_s: float  # ride: samples before this simulation time are not measured
    duration_s: float | None  # ride: measured record length after the warm-up (None: to the end)
    demand_time_s: float | None  # braking: time of the brake demand (s)
    stop_speed_mps: float
    raw: dict


def _paper_road_name(name: str) -> str:
    """"B" -> "medium" (the paper's names, as pitch-study's rows use them); others unchanged."""
    back = {cls: paper for paper, cls in ROAD_ALIASES.items()}
    return back.get(name.upper(), name) if len(name) == 1 else name


def run_spec(info: bags.BagInfo) -> RunSpec:
    """The RunSpec of a bag; BagError if the bag does not say what produced it.

    Reads what ``pitch-graph`` stores (``{"scenario", "mode", "params": {node: {param: value}}}``:
    the vehicle from vehicle_node's values via ``contract.parameters.vehicle_from_values``, the road from
    road_profile_node, the demand time from brake_node), or a flat form (``scenario``,
    ``vehicle`` = VehicleParams.to_dict(), ``road``, ``speed_kmh``, ``demand_time_s``,
    ``warmup_s``, ``duration_s`` = the measured seconds after the warm-up) written by tools and
    tests. The graph's ride window: metrics_node's ``warmup_s`` to vehicle_node's ``duration_s``."""
    raw = dict(info.params)
    if not raw:
        raise bags.BagError(f"{info.path}: no run parameters stored in the bag (recorded without "
                            f"--params-json?): cannot tell which case it is")
    nodes = raw.get("params") if isinstance(raw.get("params"), Mapping) else {}
    vnode = dict(nodes.get("vehicle_node", {}))
    scenario = str(raw.get("scenario", "")).lower()
    veh = raw.get("vehicle")
    try:
        if isinstance(veh, Mapping):
            params = VehicleParams.from_dict(dict(veh))
        elif vnode:
            params = vehicle_from_values(vnode)
        elif raw.get("config") and raw.get("tuning"):
            params = vehicle(str(raw["config"]), str(raw["tuning"]))
        else:
            raise bags.BagError(f"{info.path}: the run parameters name no vehicle")
    except ParameterError as exc:
        raise bags.BagError(f"{info.path}: bad vehicle in the run parameters: {exc}") from None
    # pitch-graph stores what the scenario set: the rest is the nodes' defaults
    node = {n: defaults(n, nodes.get(n, {})) if nodes else {}
            for n in (VEHICLE_NODE, ROAD_NODE, BRAKE_NODE)}
    speed = raw.get("speed_kmh", node[VEHICLE_NODE].get("initial_speed_kmh"))
    road = raw.get("road")
    if road is None:
        road = "flat" if vnode.get("road_input") == "flat" else node[ROAD_NODE].get("road", "flat")
    demand = raw.get("demand_time_s", node[BRAKE_NODE].get("demand_time_s"))
    if demand is not None and not math.isfinite(float(demand)):
        demand = None
    metrics = defaults(METRICS_NODE, nodes.get(METRICS_NODE, {}))  # the node's, where not stored
    stop_speed = raw.get("stop_speed_mps", vnode.get("stop_speed_mps", metrics["stop_speed_mps"]))
    kind = "braking" if "brak" in scenario else "ride" if "ride" in scenario else ""
    if not kind:
        kind = "braking" if demand is not None else "ride"
    # The warm-up is the metrics node's (pitch-graph --study-road sets it); the vehicle's
    # duration_s counts from t = 0, so the measured record is what follows the warm-up.
    warmup = float(raw.get("warmup_s", metrics["warmup_s"]))
    duration = (float(raw["duration_s"]) if "duration_s" in raw else
                float(vnode["duration_s"]) - warmup if "duration_s" in vnode else None)
    return RunSpec(scenario=kind, params=params, road=_paper_road_name(str(road)),
                   speed_kmh=float(speed) if speed is not None else math.nan,
                   warmup_s=warmup, duration_s=duration,
                   demand_time_s=None if demand is None else float(demand),
                   stop_speed_mps=float(stop_speed), raw=raw)


def _demand_from_bag(bag: Path, info: bags.BagInfo) -> float | None:
    """The brake demand time recorded on a BrakeCommand topic (first finite one), if any."""
    topics = [t for t, ty in info.topics.items() if ty == BRAKE_TYPE]
    if not topics:
        return None
    table = bags.read_topics(bag, topics).get(topics[0])
    if table is None or "demand_time" not in table:
        return None
    finite = np.asarray(table["demand_time"], float)
    finite = finite[np.isfinite(finite)]
    return float(finite[0]) if finite.size else None


def ride_row(spec: RunSpec, states: Mapping[str, np.ndarray]) -> dict[str, Any]:
    """A ride row (pitch-study ride's keys) from a bag's vehicle-state samples."""
    # The window of ride_sim.simulate_batch: samples k = warmup/dt .. (warmup + duration)/dt − 1
    # (the run's last sample, k = (warmup + duration)/dt, is not measured).
    step = np.asarray(states["step"], dtype=np.int64)
    dt = STEP_S
    k0 = int(round(spec.warmup_s / dt))
    sel = step >= k0
    if spec.duration_s is not None:
        sel &= step < k0 + int(round(spec.duration_s / dt))
    if not np.any(sel):
        raise bags.BagError(f"no samples after the warm-up of {spec.warmup_s:g} s")
    m = ride_metrics_from_samples(*(np.asarray(states[k], float)[sel] for k in (
        "bounce_accel", "pitch_accel", "tire_load_front", "tire_load_rear",
        "deflection_front", "deflection_rear")), spec.params)
    p = spec.params
    row = {"config": p.config, "tuning": p.tuning, "road": spec.road,
           "speed_kmh": float(spec.speed_kmh), "pm": float(pitch_margin(p.ksf, p.ksr, p.D))}
    row.update({k: m[k] for k in RIDE_KEYS})
    row.update({f"rms_point_{i}": x for i, x in enumerate(m["rms_vertical_points"])})
    return row


def braking_row(spec: RunSpec, states: Mapping[str, np.ndarray], demand_time_s: float) -> dict:
    """A braking row (pitch-study braking's keys) from a bag's vehicle-state samples."""
    p = spec.params
    t = np.asarray(states["stamp_ns"], dtype=np.int64) * 1e-9  # exact k·1 ms from integer ns
    m = braking_metrics(t, *(np.asarray(states[k], float) for k in (
        "speed", "distance", "pitch", "deflection_front", "deflection_rear", "accel_x")),
        demand_time_s, p, stop_speed_mps=spec.stop_speed_mps)
    row = {"config": p.config, "tuning": p.tuning, "psr": float(measures.psr(p.ksf, p.ksr)),
           "pm": float(measures.pitch_margin(p.ksf, p.ksr, p.D))}
    row.update({k: m[k] for k in ROW_KEYS[4:]})
    return row


@dataclasses.dataclass
class BagResults:
    ride: list[dict]
    braking: list[dict]
    notes: list[str]  # duplicates and other remarks (stderr)


def partial_run(spec: RunSpec, states: Mapping[str, np.ndarray]) -> str | None:
    """Why a bag's run ended before its scenario's end (one phrase), else None: a ride run's
    samples stop before warm-up + duration; a braking run never stopped and ends before its
    duration (or its duration is not stored)."""
    step = np.asarray(states["step"], dtype=np.int64)
    last = int(step.max())
    end = None if spec.duration_s is None else int(round((spec.warmup_s + spec.duration_s) / STEP_S))
    if spec.scenario == "braking":
        speed = float(np.asarray(states["speed"], float)[np.argmax(step)])
        if speed >= spec.stop_speed_mps and (end is None or last < end):
            return (f"the run ends at {last * STEP_S:g} s at {speed:.3g} m/s, before the stop "
                    f"(below {spec.stop_speed_mps:g} m/s)")
        return None
    if end is not None and last < end - 1:
        return f"the run ends at {last * STEP_S:g} s of its {end * STEP_S:g} s"
    return None


def _bag_row(bag: Path) -> tuple[str, tuple, dict, int]:
    """(section, case key, row, start ns) of one bag; BagError/ParameterError if it cannot be
    tabled. A partial run's row carries ``partial`` (why)."""
    info = bags.validate(bag, require_any_of=bags.STATE_TYPES)
    spec = run_spec(info)
    states = bags.vehicle_states(bag)
    if spec.scenario == "braking":
        demand = _demand_from_bag(bag, info)
        demand = spec.demand_time_s if demand is None else demand
        if demand is None:
            raise bags.BagError("no brake demand time (no BrakeCommand, none in the run parameters)")
        row = braking_row(spec, states, demand)
        section, key = "braking", (row["config"], row["tuning"])
    else:
        row = ride_row(spec, states)
        section, key = "ride", (row["config"], row["tuning"], row["road"], row["speed_kmh"])
    why = partial_run(spec, states)
    if why is not None:
        row["partial"] = why
    return section, key, row, info.start_ns


def rows_from_bags(paths: Sequence[str | os.PathLike]) -> BagResults:
    """Ride and braking rows of every readable bag under `paths`; a bag that cannot be tabled
    is skipped, named in ``notes`` with the reason. BagError when none could be tabled (the
    reason itself when there was one bag). Of two bags of one case a complete run wins over a
    partial one, then the newest."""
    found = bags.find_bags(paths)
    store: dict[str, dict[tuple, tuple[tuple[bool, int], dict]]] = {"ride": {}, "braking": {}}
    notes: list[str] = []
    skipped: list[str] = []
    for bag in found:
        try:
            section, key, row, start_ns = _bag_row(bag)
        except (ParameterError, bags.BagError) as exc:
            text = str(exc)
            skipped.append(text if text.startswith(str(bag)) else f"{bag}: {text}")
            continue
        if "partial" in row:
            notes.append(f"pitch-tables: {bag}: partial run ({row['partial']}): flagged in its "
                         "row, not in Tables 4-6")
        rank = ("partial" not in row, start_ns)
        cases = store[section]
        if key in cases:
            notes.append(f"pitch-tables: {bag}: case {'/'.join(map(str, key))} also in another "
                         f"bag; keeping the complete, then the newest")
            if cases[key][0] > rank:
                continue
        cases[key] = (rank, row)
    if not any(store.values()):
        if len(skipped) == 1:
            raise bags.BagError(skipped[0])
        raise bags.BagError(f"no bag could be tabled ({len(skipped)} skipped): " + "; ".join(skipped))
    notes[:0] = [f"pitch-tables: skipped {text}" for text in skipped]
    return BagResults([r for _, r in store["ride"].values()],
                      [r for _, r in store["braking"].values()], notes)


def tables_from_rows(ride_rows: Sequence[dict]) -> tuple[list[dict], list[str]]:
    """Tables 4–6 rows for each configuration whose cases are complete, and one line per
    (configuration, tuning) saying which cases are missing for a complete table."""
    needed = {(r, float(v)) for r in PAPER_ROADS for v in SPEEDS_KMH}
    ride_rows = [r for r in ride_rows if "partial" not in r]  # a partial run is no case
    have: dict[tuple[str, str], set] = {}
    for r in ride_rows:
        have.setdefault((r["config"], r["tuning"]), set()).add((r["road"], float(r["speed_kmh"])))
    out: list[dict] = []
    missing: list[str] = []
    for config in dict.fromkeys(c for c, _ in have):
        complete = []
        for tuning in TUNING_NAMES:
            cases = have.get((config, tuning), set())
            lack = sorted(needed - cases)
            if lack and not cases:
                missing.append(f"pitch-tables: configuration {config} tuning {tuning}: missing "
                               f"all {len(needed)} cases")
            elif lack:
                what = ", ".join(f"{r} {v:g} km/h" for r, v in lack)
                missing.append(f"pitch-tables: configuration {config} tuning {tuning}: missing "
                               f"{len(lack)} of {len(needed)} cases ({what})")
            else:
                complete.append(tuning)
        if "S1" not in complete:
            if complete:
                missing.append(f"pitch-tables: configuration {config}: no Tables 4-6 without all "
                               f"S1 cases (the normalization)")
            continue
        sel = [r for r in ride_rows if r["config"] == config and r["tuning"] in complete
               and (r["road"], float(r["speed_kmh"])) in needed]
        out += tables_rows(sel)
    return out, missing


def _plot(results: BagResults, directory: str) -> list[str]:
    written = []
    if os.path.exists(directory) and not os.path.isdir(directory):
        raise UsageError(f"--plot {directory!r} exists and is not a directory")
    os.makedirs(directory, exist_ok=True)
    if results.braking:
        written.append(plot_fig12(results.braking, os.path.join(directory, "fig12_from_bags.png")))
    if results.ride:
        written.append(plot_ride_vs_speed(results.ride, os.path.join(directory, "ride_from_bags.png")))
    return written


def make_parser() -> argparse.ArgumentParser:
    p = OneLineArgumentParser(prog="pitch-tables", description=__doc__.split("\n\n")[0])
    p.add_argument("paths", nargs="+", metavar="BAG_OR_DIR",
                   help="bag directories, .mcap files, or directories holding bags")
    p.add_argument("--section", choices=SECTIONS,
                   help="print only this section (then JSON is one list of rows, as pitch-study)")
    p.add_argument("--format", choices=FORMATS, default="table", help="output format (default table)")
    p.add_argument("--plot", metavar="DIR", help="write figures (PNG) to DIR")
    return p


def run(args: argparse.Namespace) -> int:
    results = rows_from_bags(args.paths)
    for note in results.notes:
        print(note, file=sys.stderr)
    tables, missing = tables_from_rows(results.ride) if results.ride else ([], [])
    sections = {"ride": results.ride, "tables": tables, "braking": results.braking}
    titles = {"ride": "Ride results from bags", "tables": "Tables 4-6 (NCA, NCD, NCST) from bags",
              "braking": "Braking results (Fig. 12) from bags"}
    if args.section in (None, "tables"):
        for line in missing:
            print(line, file=sys.stderr)
    chosen = [args.section] if args.section else [s for s in SECTIONS if sections[s]]
    if args.format == "json" and not args.section:
        # One object of sections; each section is exactly pitch-study's JSON list of rows.
        print(json.dumps({s: json.loads(render(sections[s], "json")) for s in chosen}, indent=1))
    else:
        for i, s in enumerate(chosen):
            if i and args.format in ("table", "markdown"):
                print()
            emit(sections[s], args.format,
                 title=titles[s] if args.format in ("table", "markdown") else None)
    if args.plot:
        for path in _plot(results, args.plot):
            print(f"pitch-tables: wrote {path}", file=sys.stderr)
    return 0


def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    try:
        return run(args)
    except (bags.BagError, UsageError, ParameterError) as exc:
        print(f"pitch-tables: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"pitch-tables: {exc.filename or ''}: {exc.strerror}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
