"""pitch-graph's configuration: scenario YAML merging, ``--set``, the study road, validation.

A scenario (``config/<name>.yaml`` or a path) is a ROS 2 params file; the section
``pitch_graph`` holds the launcher's own settings. :func:`build_run` merges the file, the mode
and the ``--set`` overrides, applies ``--study-road`` (or the ride's ``road_for_run`` length) and
validates every value with the nodes' parameter schema (``contract.parameters.check_scenario``:
each value alone, each node's values together, the core objects built once). The merged file is
written with :func:`write_params_file`.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

import yaml

from pitch_sim_pkg import bags
from pitch_sim_pkg.contract import parameters as cp
from pitch_sim_pkg.core import study
from pitch_sim_pkg.contract.schema import Param, check_values
from pitch_sim_pkg.contract.topics import (BRAKE_TOPIC, METRICS_TOPIC, ROAD_COVERAGE_MARGIN_M,
                                          ROAD_TOPIC)
from pitch_sim_pkg.core.params import ParameterError, yaml_load
from pitch_sim_pkg.output import UsageError

SCENARIOS = ("braking", "ride")
MODES = cp.MODES
#: Nodes the launcher knows, in start order (the vehicle last: its consumers are up first).
NODE_ORDER = (cp.ROAD_NODE, cp.BRAKE_NODE, cp.METRICS_NODE, cp.VEHICLE_NODE)
#: The topic each of the other nodes publishes: the recorder waits for their writers too before
#: it says ready (a short lockstep run could otherwise end before it discovered /road/profile).
NODE_TOPICS = {cp.ROAD_NODE: ROAD_TOPIC, cp.BRAKE_NODE: BRAKE_TOPIC, cp.METRICS_NODE: METRICS_TOPIC}
LAUNCHER_SECTION = "pitch_graph"
METRICS_CONSUMER = "metrics_node"
RECORDER_CONSUMER = "recorder"
#: Road beyond the study's (or road_for_run's) end: the lockstep vehicle waits for
#: ROAD_COVERAGE_MARGIN_M of road ahead of its front axle, so the road must reach past the last
#: step; twice that, for the step's own travel.
ROAD_END_MARGIN_M = 2.0 * ROAD_COVERAGE_MARGIN_M


def config_dir() -> Path:
    """The package's config/ directory (source tree with --symlink-install, else share/)."""
    here = Path(__file__).resolve().parents[2] / "config"
    if here.is_dir():
        return here
    root = os.environ.get("PITCH_SIM_ROOT")
    if root and (Path(root) / "src/pitch_sim_pkg/config").is_dir():
        return Path(root) / "src/pitch_sim_pkg/config"
    prefix = Path(sys.prefix)
    for cand in [Path(p) / "share/pitch_sim_pkg/config" for p in os.environ.get("AMENT_PREFIX_PATH", "").split(":") if p] + [prefix / "share/pitch_sim_pkg/config"]:
        if cand.is_dir():
            return cand
    return here


def scenario_path(name_or_path: str) -> Path:
    """A scenario name or a YAML path -> the YAML file (UsageError if missing)."""
    if name_or_path in SCENARIOS:
        p = config_dir() / f"{name_or_path}.yaml"
    else:
        p = Path(name_or_path)
    if not p.is_file():
        raise UsageError(f"scenario {name_or_path!r}: no such scenario or YAML file "
                         f"(scenarios: {', '.join(SCENARIOS)})")
    return p


def load_params_file(path: Path) -> dict[str, dict[str, Any]]:
    """node -> parameters of a ROS 2 params file (UsageError on a malformed one)."""
    try:
        data = yaml_load(path.read_text(encoding="utf-8")) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise UsageError(f"cannot read {path}: {str(exc).splitlines()[0]}") from None
    if not isinstance(data, dict):
        raise UsageError(f"{path}: expected a mapping of node: {{ros__parameters: ...}}")
    out: dict[str, dict[str, Any]] = {}
    for node, body in data.items():
        if not isinstance(body, dict) or not isinstance(body.get("ros__parameters", {}), dict):
            raise UsageError(f"{path}: section {node!r} must hold ros__parameters: {{...}}")
        # rclpy reads only ros__parameters: any other key's values would be dropped silently
        stray = [str(k) for k in body if k != "ros__parameters"]
        if stray:
            raise UsageError(f"{path}: section {node!r} has key {stray[0]!r} outside ros__parameters "
                             f"(write {node}: {{ros__parameters: {{{stray[0]}: ...}}}})")
        out[str(node)] = dict(body.get("ros__parameters") or {})
    return out


def parse_set(item: str) -> tuple[str, str, Any]:
    """``node.param=value`` -> (node, param, YAML-parsed value)."""
    if "=" not in item or "." not in item.split("=", 1)[0]:
        raise UsageError(f"--set {item!r}: expected node.param=value")
    key, text = item.split("=", 1)
    node, param = key.split(".", 1)
    try:
        value = yaml_load(text) if text.strip() else ""
    except yaml.YAMLError:
        value = text
    return node, param, value


def validate(params: dict[str, dict[str, Any]]) -> None:
    """Check every node's values with its specs and the group checks (ParameterError); the
    values are normalized in place (e.g. YAML ``0`` for a float parameter becomes 0.0)."""
    for node, values in cp.check_scenario(params).items():
        params[node] = values


def launcher_specs(nodes: tuple[str, ...] = NODE_ORDER) -> dict[str, Param]:
    """The ``pitch_graph`` section of a scenario file (read by the launchers only), checked like a
    node's values: each key known, each value of its type (a YAML ``record: "no"`` is text, not
    false). The ranges of record_s, warmup_s and seed are the study's own
    (``core.study.check_record``), checked where the study road is built."""
    specs = [
        Param("scenario", "", "the scenario's name (bag names, the summary)", kind="str"),
        Param("record", True, "start pitch-record (--no-record: not)", kind="bool"),
        Param("road_for_run", False, "ride: road length = wheelbase + V * duration (+ margin)",
              kind="bool"),
        Param("study_road", False, "the time-domain study's road (record_s, warmup_s, seed)",
              kind="bool"),
        Param("record_s", study.RECORD_S, "with study_road: measured seconds after the warm-up",
              unit="s"),
        Param("warmup_s", study.WARMUP_S, "with study_road: settling seconds, not measured",
              unit="s"),
        Param("seed", study.DEFAULT_SEED, "with study_road: road seed base", kind="int"),
    ] + [Param(f"start_{n}", True, f"start {n}", kind="bool") for n in nodes]
    return {p.name: p for p in specs}


def launcher_settings(path: Path, section: dict[str, Any]) -> dict[str, Any]:
    """The scenario file's ``pitch_graph`` section checked like a node's values (every key known,
    every value of its type: :func:`launcher_specs`); UsageError naming the file and the key."""
    try:
        return check_values(launcher_specs(), section, LAUNCHER_SECTION)
    except ParameterError as exc:
        raise UsageError(f"{path}: {exc}") from None


def bag_name(scenario: str, params: dict[str, dict[str, Any]], mode: str) -> str:
    """scenario_config_tuning_road_speed_mode_UTC, e.g.
    braking_I_S1_flat_100kmh_lockstep_20260101T000000Z (``bags.bag_name``)."""
    v = params.get(cp.VEHICLE_NODE, {})
    road = params.get(cp.ROAD_NODE, {}).get("road", cp.defaults(cp.ROAD_NODE)["road"])
    if v.get("road_input") == "flat":
        road = "flat"
    d = cp.defaults(cp.VEHICLE_NODE, v)
    return bags.bag_name(scenario, d["config"], d["tuning"], road, float(d["initial_speed_kmh"]), mode)


def build_run(args: argparse.Namespace) -> tuple[str, dict[str, dict[str, Any]], dict[str, Any]]:
    """(scenario name, node params, launcher settings) after merging file, mode and --set."""
    path = scenario_path(args.scenario)
    params = load_params_file(path)
    settings = launcher_settings(path, params.pop(LAUNCHER_SECTION, {}))
    scenario = str(settings.get("scenario", path.stem))
    for node in NODE_ORDER:
        params.setdefault(node, {})
    v = params["vehicle_node"]
    if args.mode:
        v["mode"] = args.mode
    mode = v.setdefault("mode", cp.defaults(cp.VEHICLE_NODE)["mode"])
    if args.duration_s is not None:  # checked by its spec as the option was parsed
        v["duration_s"] = float(args.duration_s)
    user_set: set[tuple[str, str]] = set()
    for item in args.set or []:
        node, name, value = parse_set(item)
        if node not in params and node != "/**":
            raise UsageError(f"--set {item!r}: unknown node {node!r}; nodes: {', '.join(NODE_ORDER)}")
        params.setdefault(node, {})[name] = value
        user_set.add((node, name))
    mode = v.get("mode", mode)
    record = settings.get("record", True) and not args.no_record
    # Flow control and the end-of-run drain: the vehicle knows its consumers.
    # (the recorder is one in every mode: the vehicle starts once it is matched)
    # (not in a --write-params file: ros2 launch starts no recorder, its vehicle must not wait)
    consumers = [METRICS_CONSUMER] + (
        [RECORDER_CONSUMER] if record and not getattr(args, "write_params", None) else [])
    params["metrics_node"].setdefault("consumer_name", METRICS_CONSUMER)
    if mode == "lockstep":
        v.setdefault("batch_size", 50)  # fewer, larger messages: what lets consumers keep up
    v.setdefault("consumers", ",".join(consumers))
    study = study_road_options(settings, args)
    if study is not None:
        # The time-domain study's road, duration and warm-up of this (road, speed) case.
        case = apply_study_road(params, user_set, *study)
        settings = dict(settings, study_road=True, record_s=case.record_s, warmup_s=case.warmup_s,
                        seed=study[2])
    elif settings.get("road_for_run", False):
        # A ride on a synthesized road: the same samples as the library's road_for_run().
        r = params["road_profile_node"]
        d = cp.defaults(cp.VEHICLE_NODE, v)
        travel = float(d["initial_speed_kmh"]) / 3.6 * float(d["duration_s"])
        spacing = float(cp.defaults(cp.ROAD_NODE, r)["spacing_m"])
        r.setdefault("length_m", _wheelbase(v) + travel + 2.0 * spacing + ROAD_END_MARGIN_M)
    validate(params)
    settings = dict(settings, scenario=scenario, mode=mode, record=record, source=str(path))
    return scenario, params, settings


def _wheelbase(v: dict[str, Any]) -> float:
    return cp.vehicle_from_values(v).wheelbase


def study_road_options(settings: dict[str, Any], args: argparse.Namespace) -> tuple[float, float, int] | None:
    """(record_s, warmup_s, seed) of a --study-road run (the options over the scenario's
    ``pitch_graph`` settings ``study_road``, ``record_s``, ``warmup_s``, ``seed``; defaults the
    study's 120 s, 5 s, 2008), or None without --study-road."""
    if not (getattr(args, "study_road", False) or settings.get("study_road", False)):
        for opt in ("record_s", "warmup_s", "seed"):
            if getattr(args, opt, None) is not None:
                raise UsageError(f"--{opt.replace('_', '-')} needs --study-road")
        return None
    if getattr(args, "duration_s", None) is not None:
        raise UsageError("--duration-s with --study-road: the run lasts --warmup-s + --record-s "
                         "(give --record-s, the measured seconds after the warm-up)")

    def pick(name: str, default: Any) -> Any:
        got = getattr(args, name, None)
        return settings.get(name, default) if got is None else got

    # types: the section's specs (launcher_settings) or argparse; ranges: study_road_params
    return (float(pick("record_s", study.RECORD_S)), float(pick("warmup_s", study.WARMUP_S)),
            int(pick("seed", study.DEFAULT_SEED)))


def apply_study_road(params: dict[str, dict[str, Any]], user_set: set[tuple[str, str]],
                     record_s: float, warmup_s: float, seed: int) -> Any:
    """Set the road node, the vehicle's duration and the metrics' warm-up to those of the
    time-domain study's case (road_profile_node.road, vehicle_node.initial_speed_kmh), as
    ``core.study.study_road_params`` gives them; returns that StudyRoad. The road node then
    synthesizes the study's samples (plus ROAD_END_MARGIN_M of the same periodic profile)."""
    v, r = params["vehicle_node"], params["road_profile_node"]
    road = str(cp.defaults(cp.ROAD_NODE, r)["road"])
    if road in ("flat", "custom", "file"):
        raise UsageError(f"--study-road needs road_profile_node.road = one of the study's road "
                         f"classes (smooth, medium, rough or A..H), not {road!r}")
    speed = float(cp.defaults(cp.VEHICLE_NODE, v)["initial_speed_kmh"])
    case = study.study_road_params(road, speed, _wheelbase(v), record_s, warmup_s, seed)
    values = {("road_profile_node", "seed"): case.seed,
              ("road_profile_node", "spacing_m"): case.spacing_m,
              ("road_profile_node", "length_m"): case.length_m + ROAD_END_MARGIN_M,
              ("road_profile_node", "period_m"): case.period_m,
              ("vehicle_node", "end"): "duration",
              ("vehicle_node", "duration_s"): case.duration_s,
              ("metrics_node", "warmup_s"): case.warmup_s}
    for (node, name), value in values.items():
        if (node, name) in user_set and params[node][name] != value:
            raise UsageError(f"--set {node}.{name}={params[node][name]!r}: --study-road sets it "
                             f"to {value!r} (the study's case {road} {speed:g} km/h)")
        params[node][name] = value
    return case



def write_params_file(params: dict[str, dict[str, Any]], path: Path) -> None:
    """``params`` (node -> values) as a ROS 2 params file at ``path``."""
    # rclpy applies the matching sections in file order: the wildcard first, so that a node's own
    # value wins (written last, "/**: use_sim_time: false" turned it off for every consumer)
    order = sorted(params, key=lambda node: node != "/**")
    body = {node: {"ros__parameters": params[node]} for node in order}
    path.write_text(yaml.safe_dump(body, sort_keys=False), encoding="utf-8")


def graph_params(args: argparse.Namespace) -> tuple[str, dict[str, dict[str, Any]], dict[str, Any]]:
    """build_run() plus what every node of the graph gets: the parameters pitch-graph starts
    the nodes with, but for the run's own summary paths."""
    scenario, params, settings = build_run(args)
    # Every consumer runs on the simulation clock the vehicle publishes.
    params.setdefault("/**", {}).setdefault("use_sim_time", False)
    for node in ("metrics_node", "brake_node", "road_profile_node"):
        params[node].setdefault("use_sim_time", True)
    return scenario, params, settings
