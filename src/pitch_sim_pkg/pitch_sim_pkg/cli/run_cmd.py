"""Run the study's cases through the real node graph (lockstep), one bag per case.

    pitch-study run --through-graph braking [--config I ...] [--tuning S1 ...] [--speed-kmh 100]
                    [--road flat] [--duration-s S] [--bag-dir DIR] [--jobs N] [--format ...]
    pitch-study run --through-graph ride [--config ...] [--tuning ...] [--road smooth medium rough]
                    [--speed-kmh 30 50 70 90 110] [--record-s 120] [--warmup-s 5] [--seed 2008]
                    [--bag-dir DIR] [--jobs N]

Each selected case is one ``pitch-graph SCENARIO --mode lockstep`` run (deterministic, lossless:
the recorder is a declared consumer of the vehicle), which writes one bag into DIR (default
``bags/study_<scenario>_<UTC>``). The cases run on the Dask engine of ``pitch-study explore``
(``pitch_sim_pkg.engine``): by default an embedded LocalCluster of ``--jobs`` worker processes
(default 1), or the cluster at ``--scheduler ADDRESS`` / ``$DASK_SCHEDULER_ADDRESS``
(``--scheduler none``: in this process). Each task is one case: on its worker it claims a ROS
domain of that host (a lock file in /tmp over ids 101..200, ``$ROS_DOMAIN_ID`` tried first), so
graphs running at once on one host never share a domain, runs the graph, writes the bag into
DIR (a path every worker sees) and returns the case's row, computed from the bag with
``pitch-tables``' code. Rows are printed in case order; ``pitch-tables DIR`` regenerates them
(and Tables 4–6 once every case is there) at any time.

Defaults: braking: the 15 configuration/tuning pairs at 100 km/h on a flat road (the scenario's
own values); ride: all 225 cases (3 configurations × 5 tunings × 3 roads × 5 speeds), each on the
road of ``pitch-study ride --method time``'s case (``pitch-graph --study-road``: the same seed,
period and warm-up), so the bags give that command's rows and Tables 4–6 exactly. A ride case
runs ``--warmup-s`` (default 5 s) + ``--record-s`` (default 120 s) and is measured over the
record; for ride, ``--duration-s`` is the same as ``--record-s`` (the measured seconds after the
warm-up); for braking it is the longest stop.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

from tqdm import tqdm

from pitch_sim_pkg import bags
from pitch_sim_pkg import engine as eng
from pitch_sim_pkg.cli import tables
from pitch_sim_pkg.contract.parameters import RUN_DURATION_S
from pitch_sim_pkg.contract.schema import option_type
from pitch_sim_pkg.core import study
from pitch_sim_pkg.core.params import CONFIG_NAMES, TUNING_NAMES, ParameterError
from pitch_sim_pkg.core.road import PAPER_ROADS, road_spec
from pitch_sim_pkg.core.study import SPEEDS_KMH, check_speed_kmh
from pitch_sim_pkg.output import FORMATS, OneLineArgumentParser, UsageError, emit
from pitch_sim_pkg.domain_lock import claim_domain
from pitch_sim_pkg.procutil import die_with_parent

SCENARIOS = ("ride", "braking")
#: Domains for graph runs started here; the tests' fixture uses 1..100, so no overlap.
DOMAIN_RANGE = range(101, 201)
MAX_JOBS = 16
#: A graph case is one task (it runs for seconds to minutes: scheduling costs nothing next to it).
CASES_PER_TASK = 1
#: How long a --scheduler address is tried before the run stops, exit 2 (engine.engine's default).
SCHEDULER_TIMEOUT_S = 10.0


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``run`` on ``subparsers`` (pitch-study's) and set ``func``."""
    p = subparsers.add_parser(
        "run", help="run study cases through the real node graph, one bag per case",
        description=__doc__.split("\n\n")[0])
    p.add_argument("--through-graph", required=True, choices=SCENARIOS, metavar="{ride,braking}",
                   help="which study to run through pitch-graph (lockstep)")
    p.add_argument("--config", nargs="+", help="configurations (default: I II III)")
    p.add_argument("--tuning", nargs="+", help="tunings (default: S1..S5)")
    p.add_argument("--road", nargs="+", help="roads (ride default: smooth medium rough; "
                   "braking default: flat)")
    p.add_argument("--speed-kmh", nargs="+", type=float,
                   help="speeds in km/h (ride default: 30 50 70 90 110; braking: 100)")
    p.add_argument("--duration-s", type=option_type(RUN_DURATION_S),
                   help=RUN_DURATION_S.describe() + " (ride: = --record-s)")
    p.add_argument("--record-s", type=float,
                   help="ride: measured seconds per case after the warm-up (default 120, as "
                        "pitch-study ride --method time)")
    p.add_argument("--warmup-s", type=float,
                   help="ride: settling seconds before the record (default 5, as pitch-study ride)")
    p.add_argument("--seed", type=int, help="ride: road seed base (default 2008, as pitch-study ride)")
    p.add_argument("--bag-dir", help="directory of the bags (default bags/study_<scenario>_<UTC>)")
    p.add_argument("--jobs", type=int, default=1,
                   help="graphs run at once: the embedded cluster's worker processes (default 1)")
    p.add_argument("--scheduler", help="Dask scheduler address for a cluster (tcp://host:8786; default "
                   "$DASK_SCHEDULER_ADDRESS, else an embedded cluster of --jobs workers); none: "
                   "in this process")
    p.add_argument("--format", choices=FORMATS, default="table", help="output format of the rows")
    p.set_defaults(func=run)
    return p


def cases(args: argparse.Namespace) -> list[dict[str, Any]]:
    """The selected cases: dicts of config, tuning, road, speed_kmh (validated)."""
    configs = args.config or list(CONFIG_NAMES)
    tunings = args.tuning or list(TUNING_NAMES)
    for c in configs:
        if c not in CONFIG_NAMES:
            raise UsageError(f"--config {c!r} is not one of {', '.join(CONFIG_NAMES)}")
    for t in tunings:
        if t not in TUNING_NAMES:
            raise UsageError(f"--tuning {t!r} is not one of {', '.join(TUNING_NAMES)}")
    ride = args.through_graph == "ride"
    roads = args.road or (list(PAPER_ROADS) if ride else ["flat"])
    for r in roads:
        if r != "flat":
            road_spec(r)  # ParameterError names the allowed roads
        elif ride:
            raise UsageError("--road flat: a ride on a flat road has no input; choose a road "
                             "class (smooth, medium, rough or A..H)")
    speeds = [check_speed_kmh(v) for v in (args.speed_kmh or (SPEEDS_KMH if ride else [100.0]))]
    return [{"config": c, "tuning": t, "road": r, "speed_kmh": v}
            for c in configs for t in tunings for r in roads for v in speeds]


def graph_options(args: argparse.Namespace) -> list[str]:
    """pitch-graph's options for every case: ride: ``--study-road`` with the record, warm-up and
    seed (the study's defaults; --duration-s is --record-s); braking: ``--duration-s``."""
    if args.through_graph == "braking":
        for opt in ("record_s", "warmup_s", "seed"):
            if getattr(args, opt, None) is not None:
                raise UsageError(f"--{opt.replace('_', '-')} is for the ride study only")
        return [] if args.duration_s is None else ["--duration-s", repr(float(args.duration_s))]
    record = args.record_s
    if args.duration_s is not None:
        if record is not None and record != args.duration_s:
            raise UsageError(f"--duration-s {args.duration_s:g} and --record-s {record:g} differ: "
                             "for ride both are the measured seconds after the warm-up")
        record = args.duration_s
    record = study.RECORD_S if record is None else record
    warmup = study.WARMUP_S if args.warmup_s is None else args.warmup_s
    seed = study.DEFAULT_SEED if args.seed is None else args.seed
    study.check_record(record, warmup, seed)  # before any graph starts: one line, exit 2
    # repr: the exact floats (the road's period is V * record_s)
    return ["--study-road", "--record-s", repr(float(record)), "--warmup-s", repr(float(warmup)),
            "--seed", str(int(seed))]


def graph_command(scenario: str, case: dict[str, Any], bag_dir: Path,
                  options: list[str] | tuple[str, ...] = ()) -> list[str]:
    """The pitch-graph command line of one case (lockstep, recording into bag_dir) with
    ``options`` (:func:`graph_options`)."""
    return ["pitch-graph", scenario, "--mode", "lockstep", "--bag-dir", str(bag_dir), "--quiet",
            "--set", f"vehicle_node.config={case['config']}",
            "--set", f"vehicle_node.tuning={case['tuning']}",
            "--set", f"vehicle_node.initial_speed_kmh={case['speed_kmh']!r}",
            "--set", f"road_profile_node.road={case['road']}", *options]


def run_graph_cases(scenario: str, bag_dir: str, options: list[str],
                    batch: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """A task of the engine (on a worker): each case of ``batch`` through its own graph on a ROS
    domain claimed on this host; one result per case: the case, the exit status, the last line
    of the graph's output, the bag and the row computed from it (None when the run failed)."""
    out = []
    for case in batch:
        first = os.environ.get("ROS_DOMAIN_ID", "")
        domain, lock = claim_domain(ids=DOMAIN_RANGE, first=int(first) if first.isdigit() else None)
        try:
            with tempfile.TemporaryDirectory(prefix="pitch_study_run_") as tmp:
                summary = Path(tmp) / "summary.json"
                env = dict(os.environ, ROS_DOMAIN_ID=str(domain),
                           ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1")
                # die_with_parent: a killed worker (or pitch-study) takes its graph along
                done = subprocess.run(
                    graph_command(scenario, case, Path(bag_dir), options)
                    + ["--summary-json", str(summary), "--run-dir", tmp],
                    env=env, capture_output=True, text=True, stdin=subprocess.DEVNULL,
                    preexec_fn=die_with_parent)
                bag = json.loads(summary.read_text())["bag"] if summary.is_file() else None
        finally:
            lock.close()
        tail = (done.stderr.strip() or done.stdout.strip()).splitlines()
        result = {"case": case, "rc": done.returncode, "last": tail[-1] if tail else "",
                  "bag": bag, "row": None}
        if done.returncode == 0 and bag:
            try:
                rows = tables.rows_from_bags([bag])
                result["row"] = (rows.braking if scenario == "braking" else rows.ride)[0]
            except (bags.BagError, IndexError) as exc:
                result.update(rc=1, last=f"{bag}: {exc}")
        out.append(result)
    return out


def run(args: argparse.Namespace) -> int:
    selected = cases(args)
    options = graph_options(args)
    if not (isinstance(args.jobs, int) and 1 <= args.jobs <= MAX_JOBS):
        raise UsageError(f"--jobs {args.jobs} is out of range: must be in 1..{MAX_JOBS}")
    scenario = args.through_graph
    root = Path(os.environ.get("PITCH_SIM_ROOT", "."))
    bag_dir = Path(args.bag_dir) if args.bag_dir else root / "bags" / f"study_{scenario}_{bags.utc_stamp()}"
    if bag_dir.exists() and not bag_dir.is_dir():
        raise UsageError(f"--bag-dir {bag_dir} exists and is not a directory")
    bag_dir.mkdir(parents=True, exist_ok=True)
    bar = None
    if sys.stderr.isatty():
        bar = tqdm(total=len(selected), desc=f"{scenario} through the graph", unit="case",
                   file=sys.stderr)

    def progress(done: int, _total: int) -> None:
        if bar is not None:
            bar.update(done - bar.n)

    task = functools.partial(run_graph_cases, scenario, str(bag_dir.resolve()), options)
    try:
        with eng.engine(args.scheduler, n_workers=min(args.jobs, len(selected)),
                        timeout_s=SCHEDULER_TIMEOUT_S) as engine:
            results = engine.map_batches(task, selected, CASES_PER_TASK, progress)
    except eng.EngineError as exc:
        raise UsageError(str(exc)) from None
    finally:
        if bar is not None:
            bar.close()
    failed = [r for r in results if r["row"] is None]
    for r in failed:
        c = r["case"]
        print(f"pitch-study run: case {c['config']}/{c['tuning']} {c['road']} {c['speed_kmh']:g} "
              f"km/h: exit {r['rc']}: {r['last']}", file=sys.stderr)
    rows = [r["row"] for r in results if r["row"] is not None]
    if rows:
        emit(rows, args.format, title=f"{scenario} through the graph ({len(rows)} bags)"
             if args.format in ("table", "markdown") else None)
    print(f"pitch-study run: {len(rows)} bag(s) in {bag_dir}; `pitch-tables {bag_dir}` "
          f"regenerates the tables", file=sys.stderr)
    return 1 if failed else 0


def main(argv: list[str] | None = None) -> int:
    """Standalone entry (``python -m pitch_sim_pkg.cli.run_cmd ...``), same as pitch-study run."""
    parser = OneLineArgumentParser(prog="pitch-study")
    sub = parser.add_subparsers(dest="command", required=True)
    add_parser(sub)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (UsageError, ParameterError, bags.BagError) as exc:
        print(f"pitch-study: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
