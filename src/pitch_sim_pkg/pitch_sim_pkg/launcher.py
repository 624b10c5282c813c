"""pitch-graph: start the pitch_sim node graph as separate processes, with one parameter YAML.

    pitch-graph [SCENARIO_OR_YAML] [--mode realtime|lockstep] [--set node.param=value ...]
                [--no-record] [--bag-dir DIR] [--duration-s S] [--summary-json FILE]
                [--study-road [--record-s S] [--warmup-s S] [--seed N]] [--write-params FILE]

SCENARIO_OR_YAML is a scenario name (``braking``, ``ride``: ``config/<name>.yaml`` of the
package) or a path to a YAML in the ROS 2 params-file format (``node: {ros__parameters: ...}``;
the section ``pitch_graph`` holds the launcher's own settings). The launcher merges the file,
the mode and the ``--set`` overrides, validates every value with the nodes' own parameter specs
(a bad value: one line, exit 2, before anything starts), writes the merged params file into the
run directory and starts each node with ``--ros-args --params-file FILE``; the recorder
``pitch-record`` too unless ``--no-record``.

``--study-road`` (ride) drives the road of ``pitch-study ride --method time``'s case for the
scenario's road and speed (``core.study.study_road_params``: seed, period, spacing, length), for
its warm-up + record, with the metrics node (and the bag's stored parameters) skipping the
warm-up: ``pitch-tables`` on the bag then gives that study row.

``--write-params FILE`` only writes the merged, validated params file and exits: with
``ros2 launch pitch_sim_pkg pitch_sim.launch.py params_file:=FILE`` (Docker) the nodes get
exactly what pitch-graph would give them (``--study-road``, the ride's road length, the
consumers and ``use_sim_time``), which the scenario YAMLs alone do not say.

It forwards Ctrl-C (SIGINT/SIGTERM) to the nodes and stops them in order (vehicle first, so
the consumers see its last sample, the recorder last); it fails fast, naming the node, when one
dies; it ends by itself when the scenario ends (the vehicle node exits 0 at a stop or after the
duration) and prints the metrics summary (peak pitch, peak travel, stop time and distance, ...)
and the CPU time of every node.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import math
import os
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import yaml

from pitch_sim_pkg.cli.output import OneLineArgumentParser, UsageError, json_safe, render
from pitch_sim_pkg.core.params import ParameterError
from pitch_sim_pkg.nodes.conversions import ROAD_COVERAGE_MARGIN_M

SCENARIOS = ("braking", "ride")
MODES = ("realtime", "lockstep")
#: Nodes the launcher knows, in start order (the vehicle last: its consumers are up first).
NODE_ORDER = ("road_profile_node", "brake_node", "metrics_node", "vehicle_node")
LAUNCHER_SECTION = "pitch_graph"
METRICS_CONSUMER = "metrics_node"
RECORDER_CONSUMER = "recorder"
# Stop order: the vehicle first (so the consumers see its last sample), the recorder last.
STOP_ORDER = ("vehicle_node", "brake_node", "road_profile_node", "metrics_node", "recorder")


def config_dir() -> Path:
    """The package's config/ directory (source tree with --symlink-install, else share/)."""
    here = Path(__file__).resolve().parent.parent / "config"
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
        data = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise UsageError(f"cannot read {path}: {str(exc).splitlines()[0]}") from None
    if not isinstance(data, dict):
        raise UsageError(f"{path}: expected a mapping of node: {{ros__parameters: ...}}")
    out: dict[str, dict[str, Any]] = {}
    for node, body in data.items():
        if not isinstance(body, dict) or not isinstance(body.get("ros__parameters", {}), dict):
            raise UsageError(f"{path}: section {node!r} must hold ros__parameters: {{...}}")
        out[str(node)] = dict(body.get("ros__parameters") or {})
    return out


def node_specs() -> dict[str, dict[str, Any]]:
    """node -> {param name: Param} from the nodes' own modules (one source of truth)."""
    from pitch_sim_pkg.nodes import brake_node, metrics_node, road_profile_node
    from pitch_sim_pkg.nodes import vehicle_node
    from pitch_sim_pkg.nodes.ros_params import vehicle_param_specs

    return {
        "vehicle_node": {p.name: p for p in vehicle_param_specs() + vehicle_node.node_param_specs()},
        "road_profile_node": {p.name: p for p in road_profile_node.param_specs()},
        "brake_node": {p.name: p for p in brake_node.param_specs()},
        "metrics_node": {p.name: p for p in metrics_node.param_specs()},
    }


def parse_set(item: str) -> tuple[str, str, Any]:
    """``node.param=value`` -> (node, param, YAML-parsed value)."""
    if "=" not in item or "." not in item.split("=", 1)[0]:
        raise UsageError(f"--set {item!r}: expected node.param=value")
    key, text = item.split("=", 1)
    node, param = key.split(".", 1)
    try:
        value = yaml.safe_load(text) if text.strip() else ""
    except yaml.YAMLError:
        value = text
    return node, param, value


def validate(params: dict[str, dict[str, Any]]) -> None:
    """Check every node's values with its specs (and the group checks); ParameterError."""
    from pitch_sim_pkg.nodes import brake_node, road_profile_node
    from pitch_sim_pkg.nodes.ros_params import check_param, normalize_yaml_value, vehicle_from_values

    specs = node_specs()
    for node, values in params.items():
        if node not in specs:
            if node == "/**":
                continue
            raise ParameterError(f"unknown node {node!r} in the parameters; nodes: "
                                 + ", ".join(sorted(specs)) + " (and /** for all)")
        for name, value in list(values.items()):
            if name == "use_sim_time":
                continue
            p = specs[node].get(name)
            if p is None:
                raise ParameterError(f"{node} has no parameter {name!r}; allowed: "
                                     + ", ".join(sorted(specs[node])))
            value = normalize_yaml_value(p, value)
            values[name] = check_param(p, value)
            if p.kind == "float":
                values[name] = float(values[name])
    full = {n: {k: p.default for k, p in specs[n].items()} for n in specs}
    for n in full:
        full[n].update({k: v for k, v in params.get(n, {}).items() if k in full[n]})
    params_v = vehicle_from_values(full["vehicle_node"])
    pm = params.get("vehicle_node", {}).get("pitch_margin")
    if pm is not None:
        from pitch_sim_pkg.nodes.vehicle_node import _apply_pitch_margin

        _apply_pitch_margin(params_v, pm)  # the core's sentence for a PM out of bounds
    brake_node.actuation_from_values(full["brake_node"])
    road_profile_node._check_values(full["road_profile_node"])  # noqa: SLF001 - same package


def utc_stamp() -> str:
    return datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")


def bag_name(scenario: str, params: dict[str, dict[str, Any]], mode: str) -> str:
    """scenario_config_tuning_road_speed_mode_UTC, e.g. braking_I_S1_flat_100kmh_lockstep_20260101T000000Z."""
    v = params.get("vehicle_node", {})
    road = params.get("road_profile_node", {}).get("road", "flat")
    if v.get("road_input") == "flat":
        road = "flat"
    speed = float(v.get("initial_speed_kmh", 100.0))
    return (f"{scenario}_{v.get('config', 'I')}_{v.get('tuning', 'S1')}_{road}_{speed:g}kmh_"
            f"{mode}_{utc_stamp()}")


def _executable(name: str) -> list[str]:
    exe = shutil.which(name)
    if exe:
        return [exe]
    module = {"pitch-record": "pitch_sim_pkg.nodes.recorder_node"}.get(name, f"pitch_sim_pkg.nodes.{name}")
    return [sys.executable, "-m", module]


def die_with_parent() -> None:
    """Child pre-exec: SIGTERM when the launcher dies (no orphaned nodes), own process group."""
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


def vehicle_cpu(params: dict[str, dict[str, Any]], mode: str) -> int | None:
    """The CPU the realtime vehicle's stepping thread will have alone (vehicle_node ``cpu``),
    or None; the other nodes are then started off it."""
    from pitch_sim_pkg.nodes.pacing import CPU_NONE, resolve_cpu

    if mode != "realtime":
        return None
    try:
        return resolve_cpu(int(params.get("vehicle_node", {}).get("cpu", CPU_NONE)))
    except ValueError:
        return None  # the vehicle node says why and runs unpinned


class Child:
    """One node process: output prefixed with its name, rusage collected at exit."""

    def __init__(self, name: str, cmd: list[str], env: dict[str, str], quiet: bool,
                 cpus: set[int] | None = None) -> None:
        self.name = name
        self.cmd = cmd
        self.quiet = quiet
        self.lines: list[str] = []

        def pre_exec() -> None:
            die_with_parent()
            if cpus:
                os.sched_setaffinity(0, cpus)  # inherited by every thread the node starts

        self.proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, text=True, bufsize=1,
                                     start_new_session=True, preexec_fn=pre_exec)
        self.returncode: int | None = None
        self.cpu_s = math.nan
        self.t_start = time.monotonic()
        self.wall_s = math.nan
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            line = line.rstrip("\n")
            self.lines.append(line)
            if not self.quiet or "ERROR" in line or "WARN" in line:
                print(f"[{self.name}] {line}", flush=True)

    def poll(self) -> int | None:
        """Exit status if the process has ended (reaping it with its rusage), else None."""
        if self.returncode is not None:
            return self.returncode
        try:
            pid, status, usage = os.wait4(self.proc.pid, os.WNOHANG)
        except ChildProcessError:
            self.returncode = self.proc.poll() if self.proc.poll() is not None else -1
            return self.returncode
        if pid == 0:
            return None
        self.returncode = os.waitstatus_to_exitcode(status)
        self.proc.returncode = self.returncode
        self.cpu_s = usage.ru_utime + usage.ru_stime
        self.wall_s = time.monotonic() - self.t_start
        return self.returncode

    def signal(self, sig: int) -> None:
        if self.poll() is None:
            try:
                os.killpg(self.proc.pid, sig)
            except ProcessLookupError:
                pass

    def stop(self, timeout_s: float) -> int:
        """SIGINT, then SIGKILL after ``timeout_s``; returns the exit status.

        A child that has printed nothing yet may still be importing, where SIGINT raises a
        KeyboardInterrupt with a traceback: it gets SIGTERM instead, which ends it quietly
        before rclpy is up and cleanly (rclpy's handler) after."""
        self.signal(signal.SIGINT if self.lines else signal.SIGTERM)
        deadline = time.monotonic() + timeout_s
        while self.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
        if self.poll() is None:
            self.signal(signal.SIGKILL)
            while self.poll() is None:
                time.sleep(0.02)
        self.reader.join(timeout=2.0)
        return self.returncode  # type: ignore[return-value]


def build_run(args: argparse.Namespace) -> tuple[str, dict[str, dict[str, Any]], dict[str, Any]]:
    """(scenario name, node params, launcher settings) after merging file, mode and --set."""
    path = scenario_path(args.scenario)
    params = load_params_file(path)
    settings = params.pop(LAUNCHER_SECTION, {})
    scenario = str(settings.get("scenario", path.stem))
    for node in NODE_ORDER:
        params.setdefault(node, {})
    v = params["vehicle_node"]
    if args.mode:
        v["mode"] = args.mode
    mode = v.setdefault("mode", "realtime")
    if args.duration_s is not None:
        if not (args.duration_s > 0 and math.isfinite(args.duration_s)):
            raise UsageError(f"--duration-s {args.duration_s:g} must be > 0")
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
    # (the recorder reports progress only in lockstep mode)
    consumers = [METRICS_CONSUMER] + ([RECORDER_CONSUMER] if record and mode == "lockstep" else [])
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
        travel = float(v.get("initial_speed_kmh", 100.0)) / 3.6 * float(v.get("duration_s", 60.0))
        r.setdefault("length_m", _wheelbase(v) + travel + 2.0 * float(r.get("spacing_m", 0.05))
                     + ROAD_END_MARGIN_M)
    validate(params)
    settings = dict(settings, scenario=scenario, mode=mode, record=record, source=str(path))
    return scenario, params, settings


#: Road beyond the study's (or road_for_run's) end: the lockstep vehicle waits for
#: ROAD_COVERAGE_MARGIN_M of road ahead of its front axle, so the road must reach past the last
#: step; twice that, for the step's own travel.
ROAD_END_MARGIN_M = 2.0 * ROAD_COVERAGE_MARGIN_M


def _wheelbase(v: dict[str, Any]) -> float:
    from pitch_sim_pkg.nodes.ros_params import vehicle_from_values

    return vehicle_from_values({k: val for k, val in v.items() if k in _vehicle_field_names()}).wheelbase


def study_road_options(settings: dict[str, Any], args: argparse.Namespace) -> tuple[float, float, int] | None:
    """(record_s, warmup_s, seed) of a --study-road run (the options over the scenario's
    ``pitch_graph`` settings ``study_road``, ``record_s``, ``warmup_s``, ``seed``; defaults the
    study's 120 s, 5 s, 2008), or None without --study-road."""
    from pitch_sim_pkg.core import study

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

    try:  # ranges: study_road_params and the nodes' parameter specs check them
        return (float(pick("record_s", study.RECORD_S)), float(pick("warmup_s", study.WARMUP_S)),
                int(pick("seed", study.DEFAULT_SEED)))
    except (TypeError, ValueError) as exc:
        raise UsageError(f"study road settings (record_s, warmup_s, seed): {exc}") from None


def apply_study_road(params: dict[str, dict[str, Any]], user_set: set[tuple[str, str]],
                     record_s: float, warmup_s: float, seed: int) -> Any:
    """Set the road node, the vehicle's duration and the metrics' warm-up to those of the
    time-domain study's case (road_profile_node.road, vehicle_node.initial_speed_kmh), as
    ``core.study.study_road_params`` gives them; returns that StudyRoad. The road node then
    synthesizes the study's samples (plus ROAD_END_MARGIN_M of the same periodic profile)."""
    from pitch_sim_pkg.core import study

    specs = node_specs()
    v, r = params["vehicle_node"], params["road_profile_node"]
    road = str(r.get("road", specs["road_profile_node"]["road"].default))
    if road in ("flat", "custom", "file"):
        raise UsageError(f"--study-road needs road_profile_node.road = one of the study's road "
                         f"classes (smooth, medium, rough or A..H), not {road!r}")
    speed = float(v.get("initial_speed_kmh", specs["vehicle_node"]["initial_speed_kmh"].default))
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


def _vehicle_field_names() -> tuple[str, ...]:
    from pitch_sim_pkg.core.params import FIELD_NAMES

    return FIELD_NAMES


def lockstep_record_topics() -> list[str]:
    """What a lockstep run records by default: every graph topic but /sprung/pitch (its samples
    are in /vehicle/state_batch, step for step) and the flow-control chatter. One message per
    step is what limits a Python recorder (~100 us of CPU each): without it lockstep reaches
    >= 10x real time with zero loss (docs/NODES.md)."""
    from pitch_sim_pkg.nodes import conversions as cv

    return [t for t in cv.GRAPH_TOPICS if t not in (cv.PITCH_TOPIC, cv.PROGRESS_TOPIC)]


def write_params_file(params: dict[str, dict[str, Any]], path: Path) -> None:
    # rclpy applies the matching sections in file order: the wildcard first, so that a node's own
    # value wins (written last, "/**: use_sim_time: false" turned it off for every consumer)
    order = sorted(params, key=lambda node: node != "/**")
    body = {node: {"ros__parameters": params[node]} for node in order}
    path.write_text(yaml.safe_dump(body, sort_keys=False), encoding="utf-8")


def summary_rows(metrics: dict[str, Any], timing: dict[str, Any], children: list[Child]) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []

    def row(name: str, value: Any, unit: str = "") -> None:
        rows.append({"measure": name, "value": value, "unit": unit})

    b = metrics.get("braking") or {}
    r = metrics.get("ride") or {}
    row("simulated time", metrics.get("sim_time_s"), "s")
    if b.get("demand_time") is not None:
        row("peak pitch (nose-down)", b.get("peak_pitch"), "rad")
        row("peak travel", b.get("peak_travel"), "m")
        row("stop time", b.get("stop_time"), "s")
        row("stop distance", b.get("stop_distance"), "m")
        row("max deceleration", b.get("max_decel"), "m/s^2")
    if r:
        row("rms pitch accel", r.get("rms_pitch_accel"), "rad/s^2")
        row("rms vertical accel (5 pts)", r.get("rms_vertical_accel"), "m/s^2")
        row("DLC front", r.get("dlc_front"))
        row("DLC rear", r.get("dlc_rear"))
        row("rms travel front", r.get("rms_travel_front"), "m")
        row("rms travel rear", r.get("rms_travel_rear"), "m")
        if b.get("demand_time") is None:
            row("peak pitch (nose-down)", r.get("peak_pitch"), "rad")
            row("peak travel front", r.get("peak_travel_front"), "m")
            row("peak travel rear", r.get("peak_travel_rear"), "m")
    row("samples missed by metrics", metrics.get("samples_missed"))
    if "pitch_samples_missed" in metrics:  # pitch_source = topic: samples without their /sprung/pitch
        row("/sprung/pitch samples missed by metrics", metrics["pitch_samples_missed"])
    row("stale road / brake steps", f"{metrics.get('stale_road_steps')} / {metrics.get('stale_brake_steps')}")
    if timing:
        row("real-time factor", timing.get("rtf"))
        if "within_deadline_pct" in timing:
            row("steps within 1 ms of deadline", timing.get("within_deadline_pct"), "%")
    for c in children:
        row(f"CPU {c.name}", (c.cpu_s / c.wall_s * 100.0) if c.wall_s and c.wall_s > 0 else None,
            "% of a core")
    return [{k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in r_.items()}
            for r_ in rows]


def graph_params(args: argparse.Namespace) -> tuple[str, dict[str, dict[str, Any]], dict[str, Any]]:
    """build_run() plus what every node of the graph gets: the parameters pitch-graph starts
    the nodes with, but for the run's own summary paths."""
    scenario, params, settings = build_run(args)
    # Every consumer runs on the simulation clock the vehicle publishes.
    params.setdefault("/**", {}).setdefault("use_sim_time", False)
    for node in ("metrics_node", "brake_node", "road_profile_node"):
        params[node].setdefault("use_sim_time", True)
    return scenario, params, settings


def run(args: argparse.Namespace) -> int:
    scenario, params, settings = graph_params(args)
    if args.write_params:
        # A dry run: the merged, validated file, e.g. for `ros2 launch ... params_file:=`.
        write_params_file(params, Path(args.write_params))
        print(f"pitch-graph: wrote the parameters of scenario {scenario} to {args.write_params}")
        return 0
    mode = settings["mode"]
    run_dir = Path(args.run_dir) if args.run_dir else Path(tempfile.mkdtemp(prefix=f"pitch_graph_{scenario}_"))
    run_dir.mkdir(parents=True, exist_ok=True)
    metrics_json = run_dir / "metrics_summary.json"
    timing_json = run_dir / "vehicle_timing.json"
    params["metrics_node"]["summary_json"] = str(metrics_json)
    params["vehicle_node"]["timing_json"] = str(timing_json)
    params_file = run_dir / "params.yaml"
    write_params_file(params, params_file)
    env = dict(os.environ)
    env.setdefault("PYTHONUNBUFFERED", "1")
    env.setdefault("RCUTILS_COLORIZED_OUTPUT", "0")

    nodes = [n for n in NODE_ORDER if settings.get(f"start_{n}", True)]
    print(f"pitch-graph: scenario {scenario} ({settings['source']}), mode {mode}, "
          f"nodes {', '.join(nodes)}{' + recorder' if settings['record'] else ''}; "
          f"params {params_file}; ROS_DOMAIN_ID={env.get('ROS_DOMAIN_ID', '0')}", flush=True)
    children: list[Child] = []
    stopping = {"signal": 0}
    # Realtime with vehicle_node.cpu: that CPU is the stepping thread's alone; everything else
    # (the other nodes, the recorder, this launcher's output readers) runs on the rest.
    all_cpus = set(os.sched_getaffinity(0))
    cpu = vehicle_cpu(params, mode)
    others = all_cpus - {cpu} if cpu is not None else None
    if others:
        os.sched_setaffinity(0, others)
        print(f"pitch-graph: CPU {cpu} for the vehicle's stepping thread, CPUs {sorted(others)} "
              "for the rest", flush=True)

    def on_signal(signum: int, _frame: Any) -> None:
        stopping["signal"] = signum

    old_int = signal.signal(signal.SIGINT, on_signal)
    old_term = signal.signal(signal.SIGTERM, on_signal)
    bag_path = None
    status = 0
    try:
        if settings["record"]:
            bag_dir = Path(args.bag_dir) if args.bag_dir else (
                Path(os.environ.get("PITCH_SIM_ROOT", ".")) / "bags")
            bag_dir.mkdir(parents=True, exist_ok=True)
            bag_path = bag_dir / bag_name(scenario, params, mode)
            params_json = run_dir / "run_params.json"
            params_json.write_text(json.dumps({"scenario": scenario, "mode": mode,
                                               "params": params}, indent=1, default=str))
            cmd = _executable("pitch-record") + ["--output", str(bag_path), "--params-json",
                                                 str(params_json)]
            if mode == "lockstep":
                cmd += ["--lockstep", "--consumer", RECORDER_CONSUMER]
            if args.record_topics:
                cmd += ["--topics", *args.record_topics]
            elif mode == "lockstep" and not args.record_pitch:
                cmd += ["--topics", *lockstep_record_topics()]
            children.append(Child("recorder", cmd, env, args.quiet, others))
        for n in nodes:
            cpus = all_cpus if n == "vehicle_node" else others  # the vehicle pins its own threads
            children.append(Child(n, _executable(n) + ["--ros-args", "--params-file", str(params_file)],
                                  env, args.quiet, cpus if others else None))
        by_name = {c.name: c for c in children}
        vehicle = by_name.get("vehicle_node")
        while True:
            if stopping["signal"]:
                print("pitch-graph: interrupted; stopping the graph", flush=True)
                status = 130
                break
            if vehicle is not None and vehicle.poll() is not None:
                if vehicle.returncode == 0:
                    break  # the scenario ended
                print(f"pitch-graph: node vehicle_node died (exit status {vehicle.returncode}); "
                      "stopping the graph", file=sys.stderr, flush=True)
                status = 1
                break
            dead = [c for c in children if c is not vehicle and c.poll() is not None]
            if dead:
                c = dead[0]
                print(f"pitch-graph: node {c.name} died (exit status {c.returncode}); "
                      "stopping the graph", file=sys.stderr, flush=True)
                tail = "\n".join(c.lines[-5:])
                if tail:
                    print(tail, file=sys.stderr, flush=True)
                status = 1
                break
            time.sleep(0.05)
    finally:
        for name in STOP_ORDER:
            for c in children:
                if c.name == name:
                    c.stop(timeout_s=args.stop_timeout_s)
        for c in children:
            c.stop(timeout_s=args.stop_timeout_s)
        signal.signal(signal.SIGINT, old_int)
        signal.signal(signal.SIGTERM, old_term)

    metrics = _read_json(metrics_json)
    timing = _read_json(timing_json)
    result = {"scenario": scenario, "mode": mode, "status": status, "run_dir": str(run_dir),
              "bag": str(bag_path) if bag_path else None, "metrics": metrics, "vehicle_timing": timing,
              "cpu_percent": {c.name: (c.cpu_s / c.wall_s * 100.0 if c.wall_s and c.wall_s > 0 else None)
                              for c in children},
              "cpu_s": {c.name: c.cpu_s for c in children},
              "exit_status": {c.name: c.returncode for c in children}}
    if metrics or timing:
        print(render(summary_rows(metrics, timing, children), "table",
                     title=f"pitch-graph: {scenario} ({mode}) summary"), flush=True)
    if bag_path:
        print(f"pitch-graph: bag {bag_path}", flush=True)
    if args.summary_json:
        Path(args.summary_json).write_text(json.dumps(json_safe(result), indent=1), encoding="utf-8")
    if status == 0 and not metrics:
        print("pitch-graph: the metrics node wrote no summary", file=sys.stderr)
        status = 1
    return status


def _read_json(path: Path) -> dict[str, Any]:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}


def make_parser() -> argparse.ArgumentParser:
    p = OneLineArgumentParser(prog="pitch-graph", description=__doc__.split("\n\n")[0])
    p.add_argument("scenario", nargs="?", default="braking",
                   help=f"scenario name ({', '.join(SCENARIOS)}) or params YAML (default braking)")
    p.add_argument("--mode", choices=MODES, help="vehicle mode (default: the scenario's)")
    p.add_argument("--set", action="append", metavar="NODE.PARAM=VALUE",
                   help="override one parameter (repeatable), e.g. vehicle_node.tuning=S3")
    p.add_argument("--no-record", action="store_true", help="do not start pitch-record")
    p.add_argument("--bag-dir", help="directory of the bag (default bags/ of the project)")
    p.add_argument("--record-topics", nargs="+", metavar="TOPIC", help="record only these topics")
    p.add_argument("--record-pitch", action="store_true",
                   help="lockstep: record /sprung/pitch too (slower; its samples are in the state batches)")
    p.add_argument("--duration-s", type=float, help="simulated duration (ride) / longest stop (braking)")
    p.add_argument("--study-road", action="store_true",
                   help="ride: the road (seed, period, spacing) and warm-up of the time-domain "
                        "study's case for road_profile_node.road and the speed, running "
                        "--warmup-s + --record-s (pitch-study ride --method time's row)")
    p.add_argument("--record-s", type=float,
                   help="with --study-road: measured seconds after the warm-up (default 120)")
    p.add_argument("--warmup-s", type=float,
                   help="with --study-road: settling seconds, not measured (default 5)")
    p.add_argument("--seed", type=int, help="with --study-road: road seed base (default 2008)")
    p.add_argument("--summary-json", help="write the run's summary (metrics, timing, CPU) here")
    p.add_argument("--run-dir", help="directory for the merged params file and summaries")
    p.add_argument("--quiet", action="store_true", help="show only warnings and errors of the nodes")
    p.add_argument("--write-params", metavar="FILE",
                   help="write the merged parameters the nodes would get to FILE and exit (for "
                        "ros2 launch ... params_file:=FILE; the recorder is not part of it)")
    p.add_argument("--stop-timeout-s", type=float, default=10.0, help=argparse.SUPPRESS)
    return p


def main(argv: list[str] | None = None) -> None:
    args = make_parser().parse_args(argv)
    try:
        status = run(args)
    except (UsageError, ParameterError) as exc:
        print(f"pitch-graph: {exc}", file=sys.stderr)
        status = 2
    sys.exit(status)


if __name__ == "__main__":
    main()
