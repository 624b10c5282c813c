"""pitch-graph: start the pitch_sim node graph as separate processes, with one parameter YAML.

    pitch-graph [SCENARIO_OR_YAML] [--mode realtime|lockstep] [--set node.param=value ...]
                [--no-record] [--bag-dir DIR] [--duration-s S] [--summary-json FILE]
                [--study-road [--record-s S] [--warmup-s S] [--seed N]] [--write-params FILE]
                [--foxglove [--foxglove-port PORT] [--foxglove-max-rate-hz HZ]]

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
import json
import os
import re
import shutil
import signal
import sys
import tempfile
from pathlib import Path
from typing import Any, Sequence

from pitch_sim_pkg.contract.parameters import (FOXGLOVE_DEFAULT_PORT, GRAPH_FOXGLOVE_PORT, VEHICLE_NODE,
                                               defaults, foxglove_node_specs, vehicle_node_own_specs)
from pitch_sim_pkg.contract.schema import option_type
from pitch_sim_pkg.core.params import ParameterError
from pitch_sim_pkg.launcher.config import (LAUNCHER_SECTION, MODES, NODE_ORDER, NODE_TOPICS,
                                           RECORDER_CONSUMER,
                                           ROAD_END_MARGIN_M, SCENARIOS, apply_study_road,
                                           bag_name, build_run, config_dir, graph_params,
                                           load_params_file, scenario_path, write_params_file)
from pitch_sim_pkg.launcher.report import METRICS_JSON, TIMING_JSON, report, summary_rows
from pitch_sim_pkg.launcher.supervise import (STOP_ORDER, Child, executable, stop_all, vehicle_cpu,
                                              wait_for_line, watch)
from pitch_sim_pkg.nodes.realtime import READER_DDS_FIFO, READER_DDS_FIFO_ENV
from pitch_sim_pkg.output import OneLineArgumentParser, UsageError

#: --duration-s is vehicle_node's duration_s: checked once, by its spec, as the option is parsed.
DURATION_S = next(p for p in vehicle_node_own_specs() if p.name == "duration_s")
FOXGLOVE_MAX_RATE_HZ = next(p for p in foxglove_node_specs() if p.name == "max_rate_hz")
FOXGLOVE_HOST = "127.0.0.1"  # pitch-foxglove's default host: the live view stays on this machine
FOXGLOVE_START_S = 20.0  # bounded wait for its server to listen (imports + DDS start-up)

#: The package's public names (tests, cli/run_cmd and scripts use them from here).
__all__ = ["LAUNCHER_SECTION", "MODES", "NODE_ORDER", "ROAD_END_MARGIN_M", "SCENARIOS",
           "STOP_ORDER", "Child", "apply_study_road", "bag_name", "build_run", "config_dir",
           "graph_params", "main", "make_parser",
           "run", "scenario_path", "summary_rows", "vehicle_cpu", "write_params_file", "check_paths"]


def recorder_command(args: argparse.Namespace, scenario: str, params: dict[str, dict[str, Any]],
                     mode: str, run_dir: Path, nodes: Sequence[str] = ()) -> tuple[Path, list[str]]:
    """(bag path, pitch-record command line) of a run; the run's parameters are written to
    ``run_dir/run_params.json`` for the bag (pitch-tables reads them). ``nodes``: the nodes the
    run starts; the recorder waits for the writers of the topics they publish (NODE_TOPICS)."""
    bag_dir = Path(args.bag_dir) if args.bag_dir else (
        Path(os.environ.get("PITCH_SIM_ROOT", ".")) / "bags")
    bag_dir.mkdir(parents=True, exist_ok=True)
    bag_path = bag_dir / bag_name(scenario, params, mode)
    params_json = run_dir / "run_params.json"
    params_json.write_text(json.dumps({"scenario": scenario, "mode": mode, "params": params},
                                      indent=1, default=str))
    # The recorder is a declared consumer in every mode: the vehicle starts stepping once it is
    # matched (the start is recorded as it happened) and, in lockstep, never outruns it.
    cmd = executable("pitch-record") + ["--output", str(bag_path), "--params-json", str(params_json),
                                        "--lockstep", "--consumer", RECORDER_CONSUMER]
    if args.record_topics:  # else every topic of the graph, /sprung/pitch included (RECORD_TOPICS)
        cmd += ["--topics", *args.record_topics]
    wait = [NODE_TOPICS[n] for n in nodes if n in NODE_TOPICS
            and (not args.record_topics or NODE_TOPICS[n] in args.record_topics)]
    if wait:
        cmd += ["--wait-for", *wait]
    return bag_path, cmd


def foxglove_child(args: argparse.Namespace, env: dict[str, str], cpus: set[int] | None) -> Child:
    """pitch-foxglove (the live view), started before the vehicle and listening when this returns;
    not a flow-control consumer: a browser never holds the simulation back."""
    cmd = executable("pitch-foxglove") + ["--ros-args", "-p", f"port:={args.foxglove_port}",
                                          "-p", f"max_rate_hz:={float(args.foxglove_max_rate_hz)!r}"]
    child = Child("pitch-foxglove", cmd, env, args.quiet, cpus)
    try:
        wait_for_line(child, rf"serving \d+ topics on ws://{re.escape(FOXGLOVE_HOST)}:{args.foxglove_port}\b",
                      FOXGLOVE_START_S)
    except UsageError:
        child.stop(2.0)
        raise
    print(f"pitch-graph: live view on ws://{FOXGLOVE_HOST}:{args.foxglove_port} "
          "(Foxglove: Open connection -> Foxglove WebSocket; layout docs/foxglove/)", flush=True)
    return child


def _first_line(exc: OSError) -> str:
    return exc.strerror or str(exc).splitlines()[0]


def check_writable_file(option: str, path: str) -> None:
    """UsageError (one line) unless ``path`` can be written as a file: not a directory, its
    directory there, opening it for writing works (tried, not guessed: root passes os.access).
    A file that did not exist is removed again."""
    p = Path(path)
    if p.is_dir():
        raise UsageError(f"{option} {path}: is a directory; give a file name")
    if not p.parent.is_dir():
        raise UsageError(f"{option} {path}: no such directory {str(p.parent)!r}")
    existed = p.exists()
    try:
        with open(p, "a", encoding="utf-8"):
            pass
    except OSError as exc:
        raise UsageError(f"{option} {path}: cannot write there ({_first_line(exc)})") from None
    if not existed:
        p.unlink()


def check_usable_dir(option: str, path: str) -> None:
    """UsageError (one line) unless ``path`` is (or can be made) a directory we can write in;
    it is created (the run would create it anyway)."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise UsageError(f"{option} {path}: exists and is not a directory")
    try:
        p.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=p):
            pass
    except OSError as exc:
        raise UsageError(f"{option} {path}: cannot write there ({_first_line(exc)})") from None


def check_paths(args: argparse.Namespace) -> None:
    """Every path of the command line checked before anything starts (a summary lost after a
    whole run, or a traceback at the end, is worse than an error now)."""
    if args.write_params:
        check_writable_file("--write-params", args.write_params)
        return  # a dry run writes nothing else
    if args.summary_json:
        check_writable_file("--summary-json", args.summary_json)
    for option, path in (("--run-dir", args.run_dir), ("--bag-dir", args.bag_dir)):
        if path:
            check_usable_dir(option, path)


def run(args: argparse.Namespace) -> int:
    """Merge and validate the scenario, start the graph, wait for its end, report; exit status."""
    scenario, params, settings = graph_params(args)
    check_paths(args)
    if args.write_params:
        # A dry run: the merged, validated file, e.g. for `ros2 launch ... params_file:=`.
        write_params_file(params, Path(args.write_params))
        print(f"pitch-graph: wrote the parameters of scenario {scenario} to {args.write_params}")
        return 0
    if args.run_dir:
        return run_graph(args, scenario, params, settings, Path(args.run_dir))
    run_dir = Path(tempfile.mkdtemp(prefix=f"pitch_graph_{scenario}_"))
    try:
        return run_graph(args, scenario, params, settings, run_dir)
    finally:  # a temporary run directory goes with the run (--run-dir keeps one)
        shutil.rmtree(run_dir, ignore_errors=True)


def graph_env(mode: str, base: dict[str, str] | None = None) -> dict[str, str]:
    """The nodes' environment: ``base`` (this process's) with unbuffered, uncoloured output and,
    in realtime, the readers' Fast DDS threads at SCHED_FIFO READER_DDS_FIFO (nodes/realtime.py;
    not in lockstep, where it slows the vehicle). A value the user set stays."""
    env = dict(os.environ if base is None else base)
    env.setdefault("PYTHONUNBUFFERED", "1")
    env.setdefault("RCUTILS_COLORIZED_OUTPUT", "0")
    if mode == "realtime":
        env.setdefault(READER_DDS_FIFO_ENV, str(READER_DDS_FIFO))
    return env


def launch_env(params_file: str, base: dict[str, str] | None = None) -> dict[str, str]:
    """What ``ros2 launch pitch_sim.launch.py`` adds to its nodes' environment: what
    :func:`graph_env` would change, for the vehicle's mode in ``params_file`` (its default,
    realtime, when the file does not set it). UsageError (one line) on an unreadable file."""
    base = dict(os.environ if base is None else base)
    vehicle = load_params_file(Path(params_file)).get(VEHICLE_NODE, {})
    mode = vehicle.get("mode", defaults(VEHICLE_NODE)["mode"])
    return {k: v for k, v in graph_env(str(mode), base).items() if base.get(k) != v}


def run_graph(args: argparse.Namespace, scenario: str, params: dict[str, dict[str, Any]],
              settings: dict[str, Any], run_dir: Path) -> int:
    """Start the graph of a validated scenario with ``run_dir`` for its files; wait, report."""
    mode = settings["mode"]
    if args.record_pitch:
        print("pitch-graph: --record-pitch is deprecated and does nothing: every bag holds "
              "/sprung/pitch", file=sys.stderr, flush=True)
    run_dir.mkdir(parents=True, exist_ok=True)
    params["metrics_node"]["summary_json"] = str(run_dir / METRICS_JSON)
    params["vehicle_node"]["timing_json"] = str(run_dir / TIMING_JSON)
    params_file = run_dir / "params.yaml"
    write_params_file(params, params_file)
    env = graph_env(mode)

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
            bag_path, cmd = recorder_command(args, scenario, params, mode, run_dir, nodes)
            children.append(Child("recorder", cmd, env, args.quiet, others))
        if args.foxglove:
            children.append(foxglove_child(args, env, others))
        for n in nodes:
            cpus = all_cpus if n == "vehicle_node" else others  # the vehicle pins its own threads
            children.append(Child(n, executable(n) + ["--ros-args", "--params-file", str(params_file)],
                                  env, args.quiet, cpus if others else None))
        status = watch(children, lambda: bool(stopping["signal"]))
    finally:
        stop_all(children, args.stop_timeout_s)
        signal.signal(signal.SIGINT, old_int)
        signal.signal(signal.SIGTERM, old_term)

    return report(scenario, mode, status, run_dir, bag_path, children, args.summary_json)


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
                   help="deprecated, a no-op: every bag holds /sprung/pitch")
    p.add_argument("--duration-s", type=option_type(DURATION_S),
                   help="simulated duration (ride) / longest stop (braking): vehicle_node."
                        f"{DURATION_S.name}, {DURATION_S.allowed_text()} s")
    p.add_argument("--study-road", action="store_true",
                   help="ride: the road (seed, period, spacing) and warm-up of the time-domain "
                        "study's case for road_profile_node.road and the speed, running "
                        "--warmup-s + --record-s (pitch-study ride --method time's row)")
    p.add_argument("--record-s", type=float,
                   help="with --study-road: measured seconds after the warm-up (default 120)")
    p.add_argument("--warmup-s", type=float,
                   help="with --study-road: settling seconds, not measured (default 5)")
    p.add_argument("--seed", type=int, help="with --study-road: road seed base (default 2008)")
    p.add_argument("--foxglove", action="store_true",
                   help="also start pitch-foxglove: the live view for Foxglove on ws://127.0.0.1:PORT")
    p.add_argument("--foxglove-port", type=option_type(GRAPH_FOXGLOVE_PORT), default=FOXGLOVE_DEFAULT_PORT,
                   help=f"with --foxglove: its TCP port (default {FOXGLOVE_DEFAULT_PORT})")
    p.add_argument("--foxglove-max-rate-hz", type=option_type(FOXGLOVE_MAX_RATE_HZ), default=0.0,
                   help="with --foxglove: most messages a second per 1 kHz topic (default 0: all)")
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
