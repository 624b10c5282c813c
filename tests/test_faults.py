"""The fault suite: a table of faults, each with what is done, the expected clear message and
the checks (docs/RELIABILITY.md).

Four groups, all with real processes:
- CLI faults (bad arguments of every tool, bad parameter sets given to pitch-graph, truncated and
  foreign bags): exit status 2, exactly one line on stderr naming the value (and the allowed
  range), no traceback, nothing started. The cheap argument checks of pitch-study and pitch-tables
  call their main() in this process (``Cli.in_process``); every tool keeps real-process cases.
- Malformed messages on every input topic of every node, published from this process into ONE
  shared realtime graph (road, brake, metrics, vehicle, recorder as separate processes): the node
  says what it rejected in one line, keeps its last good input, and the graph keeps running; every
  value this process receives on /sprung/pitch, /vehicle/state and /metrics/ride is finite.
- kill -9 and restart of each node in turn during that run: the others keep running, the
  restarted node rejoins, the crashed bag is repaired and every bag opens with rosbags AnyReader.
- A lockstep graph (pitch-graph, its own ROS domain) held at a known step by a consumer in this
  process (fault_helpers.FlowGate): garbage on /flow/progress (the vehicle stays held, counts it in
  ``rejected_progress``, the bag has every step), /clock and /sprung/pitch garbage (the metrics
  equal a clean run's), one stray RoadProfile segment and one bad BrakeCommand (one run for both:
  the result equals the clean run's, each rejection counted once by its reason).

With PITCH_SIM_FAULT_REPORT=path.json each case's id, description, expected message, observed
outcome and pass/fail are written there (scripts/reliability_report.py makes the doc's table).
"""

from __future__ import annotations

import importlib
import json
import math
import os
import re
import signal
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import pytest
from pitch_msgs_pkg.msg import ConsumerProgress, SprungPitch
from rosgraph_msgs.msg import Clock

import fault_helpers as fh
from pitch_sim_pkg import bags
from pitch_sim_pkg.contract.clock import stamp_from_step, stamp_to_s
from pitch_sim_pkg.contract.fields import STALE_BRAKE, STALE_ROAD
from pitch_sim_pkg.contract.topics import (BRAKE_TOPIC, PITCH_TOPIC, PROGRESS_TOPIC, ROAD_TOPIC,
                                           STATE_BATCH_TOPIC, STATE_TOPIC)
from pitch_sim_pkg.contract.validate import STATE_RESTART_BELOW_STEPS
from pitch_sim_pkg.domain_lock import claim_domain
from pitch_sim_pkg.nodes.qos import control_qos, latched_qos, stream_qos
from procs import graph_children

pytestmark = pytest.mark.ros

REPORT_ENV = "PITCH_SIM_FAULT_REPORT"
_REPORT: dict[str, dict[str, Any]] = {}


# ================================================================================================
# The report: one entry per case, outcome from pytest's report (conftest hook rep_call)
# ================================================================================================
def pretty(regex: str) -> str:
    """An expected-message regex as readable text for the report ('…' for any text)."""
    text = regex.replace(r"\d+", "N").replace(".*", " … ").replace("\\", "")
    text = re.sub(r"\(([^()]*)\)\?", r"[\1]", text)
    text = re.sub(r"\(([^()|]*(\|[^()|]*)+)\)", lambda m: " or ".join(m.group(1).split("|")), text)
    return re.sub(r"\s+", " ", text).strip()


def _note(case_id: str, group: str, description: str, expected: str, observed: str) -> None:
    _REPORT[case_id] = {"id": case_id, "group": group, "description": description,
                        "expected": expected, "observed": observed}


@pytest.fixture(autouse=True)
def _case_outcome(request):
    yield
    rep = getattr(request.node, "rep_call", None)
    cid = request.node.callspec.id if hasattr(request.node, "callspec") else request.node.name[len("test_"):]
    entry = _REPORT.setdefault(cid, {"id": cid, "group": "", "description": request.node.name,
                                     "expected": "", "observed": ""})
    if rep is None:
        entry["outcome"] = "error"
    else:
        entry["outcome"] = rep.outcome
        if rep.failed:
            text = str(rep.longrepr.reprcrash.message) if hasattr(rep.longrepr, "reprcrash") else str(rep.longrepr)
            entry["failure"] = text.splitlines()[0][:300] if text else "failed"
    entry["wall_s"] = round(getattr(rep, "duration", math.nan), 2) if rep else None


@pytest.fixture(scope="module", autouse=True)
def _write_report():
    t0 = time.time()
    yield
    path = os.environ.get(REPORT_ENV)
    if path:
        Path(path).write_text(json.dumps({"cases": list(_REPORT.values()),
                                          "wall_s": round(time.time() - t0, 1)}, indent=1))


# ================================================================================================
# 1. CLI faults
# ================================================================================================
@dataclass(frozen=True)
class Cli:
    id: str
    description: str
    argv: tuple[str, ...]
    expected: str  # regex the single stderr line must match
    nothing_started: bool = False  # pitch-graph: no banner, no bag, no run directory
    # through the tool's main() in this process (fault_helpers.run_main): argument checks that
    # return at once, of a tool that keeps at least one case as a real process
    in_process: bool = False


YAML_FILES = {
    "wrong_field.yaml": "vehicle_node:\n  ros__parameters: {tunning: S3}\n",
    "out_of_range.yaml": "vehicle_node:\n  ros__parameters: {initial_speed_kmh: 900.0}\n",
    "unknown_node.yaml": "vehicle_nod:\n  ros__parameters: {tuning: S3}\n",
    "not_mapping.yaml": "- vehicle_node\n- brake_node\n",
    "broken.yaml": "vehicle_node: [\n",
    "nan_value.yaml": "brake_node:\n  ros__parameters: {target_pressure_kpa: .nan}\n",
    "vehicle_bad.yaml": "ms: -1.0\n",
    "no_ros_parameters.yaml": "vehicle_node:\n  initial_speed_kmh: 50.0\n",
    "list_for_number.yaml": "brake_node:\n  ros__parameters: {rise_time_s: [0.1, 0.2]}\n",
    "launcher_text_bool.yaml": "pitch_graph:\n  ros__parameters: {record: 'no'}\n",
    "launcher_typo.yaml": "pitch_graph:\n  ros__parameters: {recrd: false}\n",
    "vehicle_bool.yaml": "ms: true\n",
}

CLI_CASES = [
    # pitch-study
    Cli("study_unknown_command", "pitch-study with an unknown command", ("pitch-study", "nosuch"),
        r"invalid choice: 'nosuch'"),
    Cli("study_bad_config", "pitch-study ride --config IV", ("pitch-study", "ride", "--config", "IV"),
        r"--config: invalid choice: 'IV'", in_process=True),
    Cli("study_speed_out_of_range", "pitch-study ride --speed-kmh -5",
        ("pitch-study", "ride", "--speed-kmh", "-5"), r"speed = -5 km/h is out of range: must be in \(0, 300\]",
        in_process=True),
    Cli("study_bad_format", "pitch-study tables --format xml", ("pitch-study", "tables", "--format", "xml"),
        r"--format: invalid choice: 'xml'", in_process=True),
    Cli("study_bad_vehicle_yaml", "pitch-study ride --vehicle FILE with ms = -1",
        ("pitch-study", "ride", "--vehicle", "{d}/vehicle_bad.yaml"), r"ms = -1 kg is out of range: must be > 0",
        in_process=True),
    Cli("study_vehicle_yaml_bool", "pitch-study ride --vehicle FILE with ms: true (once taken as 1 kg)",
        ("pitch-study", "ride", "--vehicle", "{d}/vehicle_bool.yaml"), r"ms = True is not a number \(kg\)",
        in_process=True),
    # pitch-graph: bad parameter sets (nothing may start)
    Cli("graph_unknown_scenario", "pitch-graph nosuch (unknown scenario)", ("pitch-graph", "nosuch"),
        r"scenario 'nosuch': no such scenario or YAML file \(scenarios: braking, ride\)", True),
    Cli("graph_yaml_wrong_field", "pitch-graph FILE: vehicle_node.tunning (a wrong field)",
        ("pitch-graph", "{d}/wrong_field.yaml"), r"vehicle_node has no parameter 'tunning'; allowed: ", True),
    Cli("graph_yaml_out_of_range", "pitch-graph FILE: initial_speed_kmh = 900",
        ("pitch-graph", "{d}/out_of_range.yaml"),
        r"initial_speed_kmh = 900 km/h is out of range: must be in \(0, 300\]", True),
    Cli("graph_yaml_nan_value", "pitch-graph FILE: brake_node.target_pressure_kpa = .nan",
        ("pitch-graph", "{d}/nan_value.yaml"), r"target_pressure_kpa = nan .*not a number", True),
    Cli("graph_yaml_unknown_node", "pitch-graph FILE with a section for an unknown node (vehicle_nod)",
        ("pitch-graph", "{d}/unknown_node.yaml"), r"unknown node 'vehicle_nod'", True),
    Cli("graph_yaml_not_mapping", "pitch-graph FILE that is a YAML list",
        ("pitch-graph", "{d}/not_mapping.yaml"), r"expected a mapping of node: \{ros__parameters", True),
    Cli("graph_yaml_broken", "pitch-graph FILE that is not YAML", ("pitch-graph", "{d}/broken.yaml"),
        r"cannot read .*broken.yaml", True),
    Cli("graph_yaml_no_ros_parameters", "pitch-graph FILE whose section has no ros__parameters "
        "(its values were silently dropped)", ("pitch-graph", "{d}/no_ros_parameters.yaml"),
        r"no_ros_parameters.yaml: section 'vehicle_node' has key 'initial_speed_kmh' outside ros__parameters", True),
    Cli("graph_write_params_dir", "pitch-graph --write-params DIRECTORY", ("pitch-graph", "--write-params", "{d}"),
        r"--write-params .*: is a directory; give a file name", True),
    Cli("graph_write_params_unwritable", "pitch-graph --write-params under /proc (unwritable)",
        ("pitch-graph", "--write-params", "/proc/pitch_sim_params.yaml"), r"--write-params .*: cannot write there", True),
    Cli("graph_run_dir_file", "pitch-graph --run-dir naming a file", ("pitch-graph", "--run-dir", "{d}/broken.yaml"),
        r"--run-dir .*broken.yaml: exists and is not a directory", True),
    Cli("graph_bag_dir_file", "pitch-graph --bag-dir naming a file", ("pitch-graph", "--bag-dir", "{d}/broken.yaml"),
        r"--bag-dir .*broken.yaml: exists and is not a directory", True),
    Cli("graph_summary_json_unwritable", "pitch-graph --summary-json under /proc (checked before the run)",
        ("pitch-graph", "--summary-json", "/proc/pitch_sim_summary.json"), r"--summary-json .*: cannot write there", True),
    Cli("graph_summary_json_dir", "pitch-graph --summary-json DIRECTORY (checked before the run)",
        ("pitch-graph", "--summary-json", "{d}"), r"--summary-json .*: is a directory; give a file name", True),
    Cli("graph_run_dir_unwritable", "pitch-graph --run-dir under /proc (unwritable)",
        ("pitch-graph", "--run-dir", "/proc/pitch_sim_run"), r"--run-dir /proc/pitch_sim_run: cannot write there", True),
    Cli("graph_bag_dir_unwritable", "pitch-graph --bag-dir under /proc (unwritable)",
        ("pitch-graph", "--bag-dir", "/proc/pitch_sim_bags"), r"--bag-dir /proc/pitch_sim_bags: cannot write there", True),
    Cli("graph_set_text_for_number", "pitch-graph --set brake_node.reaction_lag_s=abc (text for a number)",
        ("pitch-graph", "--set", "brake_node.reaction_lag_s=abc"), r"reaction_lag_s = 'abc' is not a number \(s\)", True),
    Cli("graph_yaml_list_for_number", "pitch-graph FILE: brake_node.rise_time_s = [0.1, 0.2] (a list for a number)",
        ("pitch-graph", "{d}/list_for_number.yaml"), r"rise_time_s = \[0.1, 0.2\] is not a number \(s\)", True),
    Cli("graph_yaml_launcher_text_bool", "pitch-graph FILE: pitch_graph.record = 'no' (text, once true: it records)",
        ("pitch-graph", "{d}/launcher_text_bool.yaml"),
        r"launcher_text_bool.yaml: record = 'no' is not a boolean \(true or false\)", True),
    Cli("graph_yaml_launcher_typo", "pitch-graph FILE: pitch_graph.recrd (a wrong launcher key, once ignored)",
        ("pitch-graph", "{d}/launcher_typo.yaml"), r"launcher_typo.yaml: pitch_graph has no parameter 'recrd'; allowed: ", True),
    Cli("graph_record_s_inf", "pitch-graph ride --study-road --record-s inf",
        ("pitch-graph", "ride", "--study-road", "--record-s", "inf"), r"record_s = inf s is out of range", True),
    Cli("graph_set_out_of_range", "pitch-graph --set vehicle_node.ksf=-1",
        ("pitch-graph", "--set", "vehicle_node.ksf=-1"), r"ksf = -1 N/m is out of range: must be > 0", True),
    Cli("graph_set_unknown_tuning", "pitch-graph --set vehicle_node.tuning=S9",
        ("pitch-graph", "--set", "vehicle_node.tuning=S9"), r"unknown tuning 'S9'; allowed: S1, S2, S3, S4, S5", True),
    Cli("graph_set_zero_spacing", "pitch-graph --set road_profile_node.spacing_m=0",
        ("pitch-graph", "--set", "road_profile_node.spacing_m=0"), r"spacing_m = 0 m is out of range: must be in \(0, 10\]", True),
    Cli("graph_set_syntax", "pitch-graph --set foo (no node.param=value)", ("pitch-graph", "--set", "foo"),
        r"--set 'foo': expected node.param=value", True),
    Cli("graph_bad_duration", "pitch-graph --duration-s -3", ("pitch-graph", "--duration-s", "-3"),
        r"--duration-s: duration_s = -3 s is out of range: must be in \(0, 1e\+06\]", True),
    Cli("graph_bad_mode", "pitch-graph --mode fast", ("pitch-graph", "--mode", "fast"),
        r"--mode: invalid choice: 'fast'", True),
    Cli("study_braking_huge_speed", "pitch-study braking --speed-kmh 1e9 (once a NaN stop time, exit 0)",
        ("pitch-study", "braking", "--speed-kmh", "1e9"), r"speed = 1e\+09 km/h is out of range: must be in \(0, 300\]"),
    Cli("study_record_inf", "pitch-study ride --method time --record-s inf (once a traceback)",
        ("pitch-study", "ride", "--method", "time", "--record-s", "inf"), r"--record-s inf s is out of range"),
    Cli("study_record_too_big", "pitch-study ride --method time --record-s 1e9 (TiB of memory)",
        ("pitch-study", "ride", "--method", "time", "--record-s", "1e9"),
        r"GiB; this machine has .* GiB available \(at most \d+ s per case\)"),
    Cli("study_warmup_huge", "pitch-study tables --method time --warmup-s 1e9 (once a numpy MemoryError)",
        ("pitch-study", "tables", "--method", "time", "--warmup-s", "1e9"), r"GiB available"),
    # pitch-record
    Cli("record_bad_chunk_size", "pitch-record --chunk-size -5", ("pitch-record", "--chunk-size", "-5"),
        r"--chunk-size: chunk_size = -5 bytes is out of range: must be in \[1, 1e\+08\]"),
    Cli("record_bad_flush", "pitch-record --flush-interval-s 0", ("pitch-record", "--flush-interval-s", "0"),
        r"--flush-interval-s: flush_interval_s = 0 s is out of range: must be in \(0, 3600\]"),
    Cli("record_duration_nan", "pitch-record --duration-s nan (once: recorded nothing, exit 0)",
        ("pitch-record", "--duration-s", "nan"), r"--duration-s: duration_s = nan is not a number \(s\); must be in \(0, 1e\+06\]"),
    Cli("record_duration_huge", "pitch-record --duration-s 1e300", ("pitch-record", "--duration-s", "1e300"),
        r"--duration-s: duration_s = 1e\+300 s is out of range: must be in \(0, 1e\+06\]"),
    Cli("record_output_unwritable", "pitch-record -o under /proc (unwritable; once a traceback)",
        ("pitch-record", "-o", "/proc/pitch_sim_bag"), r"/proc/pitch_sim_bag: cannot write there"),
    Cli("record_output_file", "pitch-record -o naming an existing file", ("pitch-record", "-o", "{d}/broken.yaml"),
        r"broken.yaml: already exists; choose another bag name"),
    Cli("record_bad_compression", "pitch-record --compression foo", ("pitch-record", "--compression", "foo"),
        r"--compression: invalid choice: 'foo'"),
    Cli("record_existing_output", "pitch-record -o an existing bag", ("pitch-record", "-o", "{good}"),
        r"already exists; choose another bag name"),
    Cli("record_repair_missing", "pitch-record --repair a missing path", ("pitch-record", "--repair", "{d}/nosuch"),
        r"nosuch: no such file or directory"),
    Cli("record_repair_garbage", "pitch-record --repair a file that is not MCAP",
        ("pitch-record", "--repair", "{d}/garbage.mcap"), r"not an MCAP file"),
    # pitch-tables
    Cli("tables_no_bag", "pitch-tables without a BAG argument", ("pitch-tables",),
        r"the following arguments are required: BAG_OR_DIR", in_process=True),
    Cli("tables_missing", "pitch-tables on a missing path", ("pitch-tables", "{d}/nosuch"),
        r"nosuch: no such file or directory", in_process=True),
    Cli("tables_garbage", "pitch-tables on a file that is not MCAP", ("pitch-tables", "{d}/garbage.mcap"),
        r"not an MCAP file \(bad magic bytes\)", in_process=True),
    Cli("tables_truncated", "pitch-tables on a bag cut in half (no metadata.yaml)", ("pitch-tables", "{trunc}"),
        r"truncated MCAP file .*pitch-record --repair"),
    Cli("tables_truncated_with_metadata", "pitch-tables on a bag cut in half (metadata.yaml kept)",
        ("pitch-tables", "{truncm}"), r"truncated MCAP file .*pitch-record --repair", in_process=True),
    Cli("tables_foreign", "pitch-tables on a valid MCAP bag of std_msgs/String only",
        ("pitch-tables", "{foreign}"), r"not a pitch_sim bag \(no pitch_msgs_pkg topics", in_process=True),
    Cli("tables_empty_dir", "pitch-tables on an empty directory", ("pitch-tables", "{d}/empty"),
        r"no bag in this directory", in_process=True),
    Cli("tables_bad_format", "pitch-tables --format xml", ("pitch-tables", "--format", "xml", "{good}"),
        r"--format: invalid choice: 'xml'", in_process=True),
    # pitch-replay
    Cli("replay_no_bag", "pitch-replay without its BAG argument", ("pitch-replay",),
        r"the following arguments are required: bag"),
    Cli("replay_missing", "pitch-replay on a missing path", ("pitch-replay", "{d}/nosuch"),
        r"nosuch: no such file or directory"),
    Cli("replay_garbage", "pitch-replay on a file that is not MCAP", ("pitch-replay", "{d}/garbage.mcap"),
        r"not an MCAP file \(bad magic bytes\)"),
    Cli("replay_truncated", "pitch-replay on a bag cut in half", ("pitch-replay", "{trunc}"),
        r"truncated MCAP file .*pitch-record --repair"),
    Cli("replay_foreign", "pitch-replay on a valid MCAP bag of std_msgs/String only",
        ("pitch-replay", "{foreign}"), r"not a pitch_sim bag \(no pitch_msgs_pkg topics"),
    Cli("replay_bad_rate", "pitch-replay --rate -1", ("pitch-replay", "--rate", "-1", "{good}"),
        r"--rate: rate = -1 is out of range: must be in \(0, 1e\+06\]"),
    Cli("replay_nan_rate", "pitch-replay --rate nan", ("pitch-replay", "--rate", "nan", "{good}"),
        r"--rate: rate = nan is not a number; must be in \(0, 1e\+06\]"),
    Cli("replay_bad_start", "pitch-replay --start -1", ("pitch-replay", "--start", "-1", "{good}"),
        r"--start: start = -1 s is out of range: must be in \[0, 1e\+09\]"),
    # the nodes: rclpy alone ignores a start-up parameter the node does not have (ran on defaults)
    Cli("node_p_misspelt", "metrics_node --ros-args -p windw_s:=2.0 (a misspelt parameter)",
        ("metrics_node", "--ros-args", "-p", "windw_s:=2.0"),
        r"^metrics_node has no parameter 'windw_s'; allowed: ack_every_steps, .*window_s$"),
    Cli("node_params_file_misspelt", "vehicle_node --ros-args --params-file FILE: tunning (misspelt)",
        ("vehicle_node", "--ros-args", "--params-file", "{d}/wrong_field.yaml"),
        r"^vehicle_node has no parameter 'tunning'; allowed: D, Is, "),
]


#: The tools whose cheap cases run in_process (their main()'s module); each keeps real-process
#: cases: the installed command's exit status, stderr and no traceback, and every case that, were
#: its check lost, could allocate much or run long (here that would have no bound). Not the
#: nodes' CLIs (pitch-record, pitch-replay): a lost check there starts a node in this process.
IN_PROCESS_MAINS = {"pitch-study": "pitch_sim_pkg.cli.study", "pitch-tables": "pitch_sim_pkg.cli.tables"}


@pytest.fixture(scope="module")
def cli_domain():
    """A ROS domain of its own for the CLI cases: a graph started by mistake (a bad parameter set
    accepted) or interrupted at start-up must not disturb the shared live graph."""
    domain, lock = claim_domain()
    yield domain
    lock.close()


@pytest.fixture(scope="module")
def cli_results(tmp_path_factory, cli_domain):
    d = tmp_path_factory.mktemp("faults_cli")
    for name, text in YAML_FILES.items():
        (d / name).write_text(text)
    (d / "garbage.mcap").write_bytes(b"this is not an mcap file\n" * 10)
    (d / "empty").mkdir()
    good = fh.make_bag(d / "good")
    subs = {"d": str(d), "good": str(good),
            "trunc": str(fh.truncate_bag(good, d / "trunc", keep_metadata=False)),
            "truncm": str(fh.truncate_bag(good, d / "truncm", keep_metadata=True)),
            "foreign": str(fh.foreign_bag(d / "foreign"))}
    env = fh.env_for_cli(dict(os.environ, ROS_DOMAIN_ID=str(cli_domain), PYTHONUNBUFFERED="1"))
    argvs, in_process = {}, {}
    for c in CLI_CASES:
        argv = [a.format(**subs) for a in c.argv]
        if argv[0] == "pitch-graph":
            # a private bag and run directory (unless the case names one): "nothing started"
            # is checked on them
            for opt, sub in (("--bag-dir", f"bags_{c.id}"), ("--run-dir", f"run_{c.id}")):
                if opt not in argv:
                    argv += [opt, str(d / sub)]
        (in_process if c.in_process else argvs)[c.id] = argv
    results = {cid: fh.run_main(importlib.import_module(IN_PROCESS_MAINS[argv[0]]).main, argv)
               for cid, argv in in_process.items()}
    return d, {**results, **fh.run_clis(argvs, env, started=r"^pitch-graph: scenario ")}


@pytest.mark.parametrize("case", CLI_CASES, ids=[c.id for c in CLI_CASES])
def test_cli_fault(case: Cli, cli_results):
    d, results = cli_results
    r = results[case.id]
    err = fh.nonempty_lines(r.stderr)
    observed = f"exit {r.returncode}; stderr ({len(err)} line{'s' if len(err) != 1 else ''}): " + \
        (err[-1] if err else "(none)")
    started = []
    if case.nothing_started:
        if "pitch-graph: scenario" in r.stdout:
            started.append("the graph banner was printed")
        for sub in (f"bags_{case.id}", f"run_{case.id}"):
            p = d / sub
            if p.exists() and any(p.iterdir()):
                started.append(f"{sub} is not empty")
        if started:
            observed += "; STARTED: " + ", ".join(started)
    _note(case.id, "cli", case.description, pretty(case.expected), observed)
    assert not started, "; ".join(started) + f" (exit {r.returncode}; stderr: {err[-1:] or 'none'})"
    assert r.returncode == 2, observed
    assert "Traceback" not in r.stderr, observed
    assert len(err) == 1 and re.search(case.expected, err[0]), observed
    assert not fh.traceback_in(r.stderr + r.stdout), r.stderr[-2000:]
    assert r.returncode == 2, f"exit {r.returncode}\n{r.stdout[-1500:]}\n{r.stderr[-1500:]}"
    assert len(err) == 1, f"expected one line on stderr, got {len(err)}:\n" + "\n".join(err[:12])
    assert re.search(case.expected, err[0]), err[0]


def test_interrupt_during_startup(tmp_path, cli_domain):
    """Ctrl-C to pitch-graph at once (its nodes still importing): it stops cleanly, exit 130,
    no traceback from any node."""
    env = fh.env_for_cli(dict(os.environ, ROS_DOMAIN_ID=str(cli_domain), PYTHONUNBUFFERED="1"))
    _note("interrupt_during_startup", "cli", "SIGINT to pitch-graph as soon as it prints its banner "
          "(the nodes are still starting)", "exit 130, 'interrupted; stopping the graph', no traceback", "")
    r = fh.run_cli(["pitch-graph", "braking", "--no-record", "--run-dir", str(tmp_path / "run")], env,
                   60, started=r"^pitch-graph: scenario ")
    out = r.stdout + r.stderr
    tb = [ln for ln in out.splitlines() if "Traceback" in ln or "KeyboardInterrupt" in ln]
    _REPORT["interrupt_during_startup"]["observed"] = (
        f"exit {r.returncode}; " + ("interrupted line printed; " if "interrupted; stopping" in out else "")
        + (f"TRACEBACK: {tb[0][:120]}" if tb else "no traceback"))
    assert "interrupted; stopping the graph" in out, out[-2000:]
    assert r.returncode == 130, out[-2000:]
    assert not tb, "\n".join(out.splitlines()[-30:])


# ================================================================================================
# 2 and 3. The live realtime graph: malformed inputs, then kill -9 / restart of every node
# ================================================================================================
@dataclass
class Ctx:
    graph: fh.LiveGraph
    mon: fh.Monitor
    env: dict[str, str]
    notes: list[str] = field(default_factory=list)


@pytest.fixture(scope="module")
def live(tmp_path_factory, ros_domain):
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain), PYTHONUNBUFFERED="1",
               RCUTILS_COLORIZED_OUTPUT="0")
    env.pop(REPORT_ENV, None)
    d = tmp_path_factory.mktemp("faults_graph")
    g = fh.LiveGraph(env, d)
    with fh.Monitor("fault_monitor") as mon:
        try:
            g.start("recorder", 30)
            for n in fh.NODES:
                g.start(n, 60)
            # up and following each other: the road node publishes ahead of the vehicle's
            # position (beyond its first window of segments 0..6)
            mon.wait_until(lambda: mon.pitch.count > 500 and mon.last_road is not None
                           and mon.last_road.segment_index > 10 and mon.last_brake is not None
                           and mon.last_metrics is not None, 60,
                           "the graph running (pitch, road ahead of the vehicle, brake command, metrics)")
            yield Ctx(g, mon, env)
        finally:
            g.stop_all()
            for p in list(g.procs.values()):
                p.kill()


@dataclass(frozen=True)
class Fault:
    id: str
    description: str
    expected: str  # what the node should say (regex), or "" when the input is harmless
    target: str  # the process whose output carries the message
    action: Callable[[Ctx], Any]
    check: Callable[[Ctx], str] | None = None  # extra check after the fault; returns a note


# --- injections -----------------------------------------------------------------------------
def _road_variant(**changes):
    """The latest real road segment with some fields changed, re-published under its own index
    (so a node that stored it unchecked would replace a good segment)."""
    def act(ctx: Ctx):
        from pitch_msgs_pkg.msg import RoadProfile

        # the frontmost segment, fresh: wait for the next one the road node publishes
        i0 = ctx.mon.last_road.segment_index
        ctx.mon.wait_until(lambda: ctx.mon.last_road.segment_index > i0, 10, "a new road segment")
        m = fh.copy_msg(ctx.mon.last_road)
        for k, v in changes.items():
            if k == "elevation_at":
                i, val = v
                elev = list(m.elevation)
                elev[i] = val
                m.elevation = elev
            elif k == "start_shift":
                m.start_distance = m.start_distance + v
            elif k == "stamp_back":
                m.header.stamp.sec = max(0, m.header.stamp.sec - v)
            else:
                setattr(m, k, v)
        return ctx.mon.publish(RoadProfile, ROAD_TOPIC, latched_qos(1), [m],
                               min_subscribers=1)
    return act


def _brake_variant(**changes):
    """The brake node's current command with some fields changed."""
    def act(ctx: Ctx):
        from pitch_msgs_pkg.msg import BrakeCommand

        m = fh.copy_msg(ctx.mon.last_brake)
        for k, v in changes.items():
            if k == "stamp_back":
                t = max(0.0, ctx.mon.sim_time() - v)
                m.header.stamp.sec, m.header.stamp.nanosec = int(t), int((t % 1) * 1e9)
                m.valid_until = t + 0.1
            else:
                setattr(m, k, v)
        return ctx.mon.publish(BrakeCommand, BRAKE_TOPIC, latched_qos(1), [m],
                               min_subscribers=1)
    return act


def _state_variant(**changes):
    """The vehicle's latest /vehicle/state with some fields changed (inputs of road and brake nodes)."""
    def act(ctx: Ctx):
        from pitch_msgs_pkg.msg import VehicleState

        m = fh.copy_msg(ctx.mon.last_state)
        m.header.frame_id = fh.INJECTED_FRAME
        for k, v in changes.items():
            setattr(m, k, v)
        return ctx.mon.publish(VehicleState, STATE_TOPIC, latched_qos(1), [m],
                               min_subscribers=2)
    return act


def _stray_state(step_shift: int, distance_shift: float = 0.0, min_step: int = 0):
    """One /vehicle/state made from the vehicle's latest once matched: ``step_shift`` steps
    away (stamped with its step's time, as the vehicle's) and ``distance_shift`` m further,
    after the run passed ``min_step``; notes the brake-stale count and the road node's front
    (highest segment index) and the distance before it."""
    def act(ctx: Ctx):
        from pitch_msgs_pkg.msg import VehicleState

        mon = ctx.mon
        mon.wait_until(lambda: mon.last_state.step >= min_step, 20, f"the run past step {min_step}")
        ctx.notes.append((mon.last_state.stale_brake_steps, mon.road_max_index,
                          mon.last_state.distance))

        def build():
            m = fh.copy_msg(mon.last_state)
            m.header.frame_id = fh.INJECTED_FRAME
            m.step = m.step + step_shift
            m.header.stamp.sec, m.header.stamp.nanosec = stamp_from_step(m.step)
            m.distance = m.distance + distance_shift
            return [m]
        return mon.publish(VehicleState, STATE_TOPIC, latched_qos(1), build, min_subscribers=2)
    return act


def _batch_variant(step_ahead: int, **changes):
    """A VehicleStateBatch of one sample (the latest state, ``step_ahead`` steps ahead, changed) for
    the metrics node (/vehicle/state comes every 20 steps: ahead by 100 is ahead of the batches)."""
    def act(ctx: Ctx):
        from pitch_msgs_pkg.msg import VehicleStateBatch

        s = fh.copy_msg(ctx.mon.last_state)
        s.header.frame_id = fh.INJECTED_FRAME
        s.step = s.step + step_ahead
        s.header.stamp.sec, s.header.stamp.nanosec = stamp_from_step(min(s.step, 2**40))
        for k, v in changes.items():
            setattr(s, k, v)
        b = VehicleStateBatch()
        b.header.stamp = s.header.stamp
        b.samples = [s]
        ctx.notes.append(ctx.mon.last_metrics.samples_missed)
        return ctx.mon.publish(VehicleStateBatch, STATE_BATCH_TOPIC,
                               latched_qos(10), [b], min_subscribers=1)
    return act


def _progress_garbage(ctx: Ctx):
    from pitch_msgs_pkg.msg import ConsumerProgress

    msgs = []
    for name, step in (("", 2**64 - 1), ("metrics_node", 0), ("\u00e9\u0000x" * 50, 12345)):
        m = ConsumerProgress()
        m.consumer, m.last_step = name, step
        msgs.append(m)
    return ctx.mon.publish(ConsumerProgress, PROGRESS_TOPIC, control_qos(10),
                           msgs, min_subscribers=1)


def _brake_demand_flood(ctx: Ctx):
    from std_msgs.msg import Empty

    return ctx.mon.publish(Empty, "/brake/demand", 10, [Empty() for _ in range(20)], min_subscribers=1)


# --- checks after a fault -------------------------------------------------------------------
def _stale_delta(ctx: Ctx, attr: str, settle_s: float = 0.5, window_s: float = 1.5) -> int:
    mon = ctx.mon
    assert mon.wait_sim(settle_s, 10), "simulation time stopped advancing"
    before = getattr(mon.last_state, attr)
    assert mon.wait_sim(window_s, 10), "simulation time stopped advancing"
    return getattr(mon.last_state, attr) - before


def road_stays_fresh(ctx: Ctx) -> str:
    d = _stale_delta(ctx, "stale_road_steps")
    assert d == 0, f"the vehicle ran {d} steps on a held (stale) road after the fault: the last good road was not kept"
    return "road stays fresh"


def brake_recovers(ctx: Ctx) -> str:
    d = _stale_delta(ctx, "stale_brake_steps", settle_s=1.0)
    assert d == 0, f"brake input still stale {d} steps after the fault"
    return "brake input fresh again"


def recovers(ctx: Ctx, bit: int, attr: str, what: str) -> str:
    """After a restart: the input becomes fresh again within 20 s (discovery of the new node
    takes up to a few seconds on this machine) and stays fresh for 1 s of simulation time."""
    mon = ctx.mon
    t0 = time.monotonic()
    mon.wait_until(lambda: mon.last_state is not None and not (mon.last_state.stale_inputs & bit),
                   20, f"the {what} input fresh again")
    took = time.monotonic() - t0
    d = _stale_delta(ctx, attr, settle_s=0.2, window_s=1.0)
    assert d == 0, f"{what} input stale again ({d} steps) after it recovered"
    return f"{what} input fresh again {took:.1f} s after the restart"


def brake_lease_kept(ctx: Ctx) -> str:
    """After a stray state 2 s back: the brake node kept its lease (it once took the state for a
    restart: valid_until = -inf, then a command whose lease had expired 1.5 s before, so the
    vehicle ran on a stale brake input until the next state)."""
    mon = ctx.mon
    stale_before = ctx.notes.pop()[0]
    assert mon.wait_sim(1.0, 10), "simulation time stopped advancing"
    d = mon.last_state.stale_brake_steps - stale_before
    assert d == 0, f"the brake input went stale for {d} steps after the stray state: the lease was reset"
    return "lease kept: brake input never stale"


def road_window_kept(ctx: Ctx) -> str:
    """After a stray state 1000 km ahead: the road node still publishes only the window ahead of the
    vehicle (it once published every remaining segment at once)."""
    mon = ctx.mon
    _, front_before, x_before = ctx.notes.pop()
    assert mon.wait_sim(1.0, 10), "simulation time stopped advancing"
    travelled_m = mon.last_state.distance - x_before
    # 2 m segments (fault_helpers.GRAPH_PARAMS); 50 of slack (the monitor's view may lag)
    most = front_before + int(travelled_m / 2.0) + 50
    assert mon.road_max_index <= most, (
        f"the road node published up to segment {mon.road_max_index} (was {front_before}, the vehicle "
        f"moved {travelled_m:.1f} m): it followed the stray position")
    return f"road window kept (front segment {front_before} -> {mon.road_max_index})"


def metrics_finite(ctx: Ctx, missed_before: int | None = None) -> str:
    mon = ctx.mon
    n0 = mon.metrics.count
    mon.wait_until(lambda: mon.metrics.count >= n0 + 10, 10, "RideMetrics after the fault")
    m = mon.last_metrics
    if missed_before is not None:
        jump = m.samples_missed - missed_before
        assert jump < 1000, f"samples_missed jumped by {jump} after one bogus sample"
    t0, n1 = stamp_to_s(m.header.stamp), mon.metrics.count
    try:
        mon.wait_until(lambda: stamp_to_s(mon.last_metrics.header.stamp) > t0 + 0.5, 10,
                       "RideMetrics stamps advancing (the node still takes the vehicle's samples)")
    except TimeoutError as exc:
        last = mon.last_metrics
        raise TimeoutError(
            f"{exc}: stamp {t0:.3f} s then {stamp_to_s(last.header.stamp):.3f} s after "
            f"{mon.metrics.count - n1} more messages; samples_missed {last.samples_missed}; "
            f"the vehicle at t = {mon.sim_time():.3f} s") from None
    return "metrics finite and advancing"


def metrics_not_reset(ctx: Ctx) -> str:
    """After one stray sample: the statistics go on (cumulative sample count never drops, the
    peak pitch never shrinks), no run of samples lost, the real samples still taken."""
    mon = ctx.mon
    before, missed_before = ctx.notes.pop(), ctx.notes.pop()
    n0 = mon.metrics.count
    mon.wait_until(lambda: mon.metrics.count >= n0 + 10, 10, "RideMetrics after the fault")
    m = mon.last_metrics
    assert m.cumulative.sample_count >= before.cumulative.sample_count, (
        f"the statistics were reset: {m.cumulative.sample_count} samples after vs "
        f"{before.cumulative.sample_count} before the stray sample")
    assert m.cumulative.peak_pitch >= before.cumulative.peak_pitch, (
        f"peak pitch fell from {before.cumulative.peak_pitch:.6g} to {m.cumulative.peak_pitch:.6g} rad")
    jump = m.samples_missed - missed_before
    assert jump < 50, f"samples_missed jumped by {jump} after one stray sample (real samples dropped)"
    return metrics_finite(ctx) + f"; not reset ({m.cumulative.sample_count} samples)"


def _stray_batch(step_ahead: int, **changes):
    """_batch_variant, noting the metrics before it (for metrics_not_reset)."""
    inject = _batch_variant(step_ahead, **changes)

    def act(ctx: Ctx):
        before = fh.copy_msg(ctx.mon.last_metrics)
        out = inject(ctx)
        ctx.notes.append(before)
        return out
    return act


def _stray_pitch(step_back: int):
    """One /sprung/pitch sample ``step_back`` steps behind the latest (pitch 0.5 rad: folded, it
    would show), noting the metrics node's output mark and the metrics before it."""
    def act(ctx: Ctx):
        m = SprungPitch(step=max(1, ctx.mon.last_pitch.step - step_back), pitch=0.5, pitch_accel=50.0)
        m.header.stamp.sec, m.header.stamp.nanosec = stamp_from_step(m.step)
        m.header.frame_id = fh.INJECTED_FRAME
        ctx.notes.append(fh.mark(ctx.graph.procs["metrics_node"]))
        ctx.notes.append(ctx.mon.last_metrics.samples_missed)
        ctx.notes.append(fh.copy_msg(ctx.mon.last_metrics))
        # the metrics node and the recorder (besides this process's own subscription)
        return ctx.mon.publish(SprungPitch, PITCH_TOPIC, stream_qos(10), [m], min_subscribers=2)
    return act


def pitch_queue_kept(ctx: Ctx) -> str:
    """After a stray /sprung/pitch sample: the statistics not reset (metrics_not_reset), and no
    batch sample lost its /sprung/pitch sample (a node that cleared its pitch queue on a step
    going back then says 'no /sprung/pitch sample for step ...: using the batch's copy')."""
    note = metrics_not_reset(ctx)
    start = ctx.notes.pop()
    lost = [ln for ln in fh.lines_after(ctx.graph.procs["metrics_node"], start)
            if "no /sprung/pitch sample for step" in ln]
    assert not lost, "the stray sample cleared the pitch queue: " + lost[0].split("]: ", 1)[-1][:160]
    return note + "; no batch sample lost its /sprung/pitch sample"


FAULTS = [
    # /road/profile -> vehicle_node
    Fault("road_nan_elevation", "RoadProfile (latest segment index) with elevation[3] = NaN",
          r"ignoring .*road segment \d+: .*(elevation\[3\] = nan|elevation holds NaN)", "vehicle_node", _road_variant(elevation_at=(3, math.nan)),
          road_stays_fresh),
    Fault("road_inf_elevation", "RoadProfile with elevation[0] = +inf",
          r"ignoring .*road segment \d+: .*(elevation\[0\] = inf|elevation holds NaN or inf)", "vehicle_node", _road_variant(elevation_at=(0, math.inf)),
          road_stays_fresh),
    Fault("road_zero_spacing", "RoadProfile with spacing = 0",
          r"ignoring .*road segment \d+: .*spacing = 0(\.0)? m (is out of range: )?must be (finite and )?> 0", "vehicle_node", _road_variant(spacing=0.0), road_stays_fresh),
    Fault("road_negative_spacing", "RoadProfile with spacing = -0.05 m",
          r"ignoring .*road segment \d+: .*spacing = -0.05 m (is out of range: )?must be (finite and )?> 0", "vehicle_node", _road_variant(spacing=-0.05),
          road_stays_fresh),
    Fault("road_mismatched_spacing", "RoadProfile with spacing 0.1 m among 0.05 m segments",
          r"ignoring .*road segment \d+: .*spacing (= )?0.1 m differs from the road's 0.05 m", "vehicle_node", _road_variant(spacing=0.1),
          road_stays_fresh),
    Fault("road_out_of_order_start", "RoadProfile (latest index) starting 10 m behind its place",
          r"ignoring .*road segment \d+: .*(does not join segment \d+|do not join: .* m vs .* m)", "vehicle_node",
          _road_variant(start_shift=-10.0), road_stays_fresh),
    Fault("road_nan_start", "RoadProfile with start_distance = NaN",
          r"ignoring .*road segment \d+: .*start_distance = nan m", "vehicle_node",
          _road_variant(start_distance=math.nan), road_stays_fresh),
    Fault("road_empty", "RoadProfile with no elevation samples",
          r"ignoring .*road segment \d+: .*0 (elevation )?samples.*(at least|need >=) 2", "vehicle_node", _road_variant(elevation=[]),
          road_stays_fresh),
    Fault("road_huge_elevation", "RoadProfile with elevation[2] = 1e300 m (finite, passes a finiteness check)",
          r"ignoring .*road segment \d+: elevation\[2\] = 1e\+300 m is out of range: \|z\| must be <= 10 m",
          "vehicle_node", _road_variant(elevation_at=(2, 1e300)), road_stays_fresh),
    Fault("road_huge_negative_elevation", "RoadProfile with elevation[1] = -1e300 m",
          r"ignoring .*road segment \d+: elevation\[1\] = -1e\+300 m is out of range", "vehicle_node",
          _road_variant(elevation_at=(1, -1e300)), road_stays_fresh),
    Fault("road_steep_step", "RoadProfile with one sample 5 m above its neighbours (a 100:1 slope)",
          r"ignoring .*road segment \d+: slope between elevation\[\d+\] and \[\d+\] = .* is out of range",
          "vehicle_node", _road_variant(elevation_at=(4, 5.0)), road_stays_fresh),
    Fault("road_stray_segment", "one stray RoadProfile: segment index 0 at 100 km (far outside the window)",
          r"ignoring .*road segment 0: start_distance = 100000 m, but segment \d+ at .* per segment put it at 0 m", "vehicle_node",
          _road_variant(segment_index=0, start_distance=100_000.0), road_stays_fresh),
    Fault("road_old_stamp", "a copy of the latest segment stamped 10 s in the past (out-of-order stamp, same content)",
          "", "vehicle_node", _road_variant(stamp_back=10), road_stays_fresh),
    # /brake/command -> vehicle_node
    Fault("brake_nan_pressure", "BrakeCommand with pressure = NaN",
          r"ignoring an invalid brake command: pressure = nan kPa is out of range: must be finite and >= 0", "vehicle_node", _brake_variant(pressure=math.nan),
          brake_recovers),
    Fault("brake_inf_pressure", "BrakeCommand with pressure = +inf",
          r"ignoring an invalid brake command: pressure = inf kPa is out of range", "vehicle_node", _brake_variant(pressure=math.inf),
          brake_recovers),
    Fault("brake_negative_pressure", "BrakeCommand with pressure = -5 kPa",
          r"ignoring an invalid brake command: pressure = -5 kPa is out of range", "vehicle_node", _brake_variant(pressure=-5.0),
          brake_recovers),
    Fault("brake_negative_target", "BrakeCommand with target_pressure = -172 kPa",
          r"ignoring an invalid brake command: target_pressure_kpa = -172 kPa is out of range", "vehicle_node",
          _brake_variant(target_pressure=-172.0), brake_recovers),
    Fault("brake_nan_target", "BrakeCommand with target_pressure = NaN",
          r"ignoring an invalid brake command: target_pressure_kpa = nan", "vehicle_node",
          _brake_variant(target_pressure=math.nan), brake_recovers),
    Fault("brake_negative_torque", "BrakeCommand with torque_front = -100 N m",
          r"ignoring an invalid brake command: torque_front = -100 N m is out of range: must be finite and >= 0", "vehicle_node",
          _brake_variant(torque_front=-100.0), brake_recovers),
    Fault("brake_inf_torque", "BrakeCommand with torque_rear = +inf",
          r"ignoring an invalid brake command: torque_rear = inf N m is out of range", "vehicle_node",
          _brake_variant(torque_rear=math.inf), brake_recovers),
    Fault("brake_nan_gain", "BrakeCommand with torque_gain = NaN",
          r"ignoring an invalid brake command: torque_gain_nm_per_kpa = nan", "vehicle_node",
          _brake_variant(torque_gain=math.nan), brake_recovers),
    Fault("brake_nan_valid_until", "BrakeCommand with valid_until = NaN",
          r"ignoring an invalid brake command: valid_until = nan s is not a number", "vehicle_node",
          _brake_variant(valid_until=math.nan), brake_recovers),
    Fault("brake_huge_product", "BrakeCommand with target_pressure and torque_gain 1e300 each "
          "(each passes its own check; the held torque overflows)",
          r"ignoring an invalid brake command: (target_pressure_kpa = 1e\+300 kPa|held brake torque = ).* "
          r"is out of range", "vehicle_node", _brake_variant(target_pressure=1e300, torque_gain=1e300),
          brake_recovers),
    Fault("brake_huge_gain", "BrakeCommand with torque_gain 1e300 N m/kPa at the real target pressure",
          r"ignoring an invalid brake command: held brake torque = torque_gain x target_pressure = 1e\+300 "
          r"N m/kPa x .* is out of range: must be <= 1e\+06 N m", "vehicle_node",
          _brake_variant(torque_gain=1e300), brake_recovers),
    Fault("brake_huge_pressure", "BrakeCommand with pressure = 1e300 kPa",
          r"ignoring an invalid brake command: pressure = 1e\+300 kPa is out of range: must be <= 20000 kPa",
          "vehicle_node", _brake_variant(pressure=1e300), brake_recovers),
    Fault("brake_old_stamp", "BrakeCommand stamped 5 s in the past with an expired lease (out-of-order stamp)",
          r"brake command stale since t = ", "vehicle_node", _brake_variant(stamp_back=5.0), brake_recovers),
    # /flow/progress -> vehicle_node (realtime: no declared consumers, so harmless here; the lockstep
    # cases below check it where flow control consumes it)
    Fault("progress_garbage", "ConsumerProgress with an empty, a huge and a non-ASCII consumer name",
          "", "vehicle_node", _progress_garbage),
    # /vehicle/state -> road_profile_node, brake_node
    Fault("state_nan_distance", "VehicleState with distance = NaN (input of the road node)",
          r"ignoring a vehicle state with distance = nan m", "road_profile_node", _state_variant(distance=math.nan),
          road_stays_fresh),
    Fault("state_nan_static_load", "VehicleState with tire_load_static_front = NaN (input of the brake node)",
          r"ignoring a vehicle state with tire_load_static_front = nan N", "brake_node",
          _state_variant(tire_load_static_front=math.nan), brake_recovers),
    Fault("state_stray_old_step", "one VehicleState 2000 steps (2 s) back in the middle of the run (input of "
          "the brake node, which once took it for a restart: lease reset, an expired command)",
          r"/vehicle/state: ignoring sample \d+: out of order, \d+ steps behind the stream .*rejected "
          r"state inputs so far: .*out of order \d+", "brake_node",
          _stray_state(-2000, min_step=STATE_RESTART_BELOW_STEPS + 2000), brake_lease_kept),
    # 30 s on (the monitor's view of the run may lag a few seconds): 1000 km is 3 km at most
    Fault("state_far_ahead_position", "one VehicleState 1000 km ahead of the vehicle (finite, passes the range "
          "check) 30 s on (input of the road node, which once published the rest of the road at once)",
          r"/vehicle/state: ignoring sample \d+: distance = .* m is \+[0-9.e+]+ m from the state \d+ steps "
          r"before .*rejected state inputs so far: .*far ahead \d+", "road_profile_node",
          _stray_state(30_000, 1e6), road_window_kept),
    # /brake/demand -> brake_node
    Fault("brake_demand_flood", "20 'brake now' demands on /brake/demand while already braking",
          "", "brake_node", _brake_demand_flood, brake_recovers),
    # /vehicle/state_batch -> metrics_node
    Fault("batch_nan_pitch", "VehicleStateBatch with one sample whose pitch is NaN (input of the metrics node)",
          r"ignoring (a vehicle )?sample (at step )?\d+: .*pitch = nan", "metrics_node", _batch_variant(100, pitch=math.nan),
          lambda ctx: metrics_finite(ctx, ctx.notes.pop())),
    Fault("batch_far_step", "VehicleStateBatch with one sample 10^9 steps ahead (out-of-order step)",
          r"ignoring (a vehicle )?sample (at step )?\d+: \d+ steps after the last one", "metrics_node", _batch_variant(10**9),
          lambda ctx: metrics_finite(ctx, ctx.notes.pop())),
    Fault("batch_step_zero", "VehicleStateBatch with one sample at step 0 in the middle of the run "
          "(once reset the statistics: peak pitch 0.0097 instead of 0.0154)",
          r"ignoring 1 sample\(s\) from step 0: the stream went on at step \d+", "metrics_node",
          _stray_batch(0, step=0), metrics_not_reset),
    Fault("batch_near_future", "VehicleStateBatch with one sample 500 steps ahead (would skip 500 real samples)",
          r"ignoring 1 sample\(s\) from step \d+: the stream went on at step \d+", "metrics_node",
          _stray_batch(500), metrics_not_reset),
    Fault("batch_duplicate", "VehicleStateBatch with a copy of a sample 200 steps old (a duplicate)",
          r"ignoring sample \d+: a duplicate or out of order \(expected step \d+\)", "metrics_node",
          _stray_batch(-200), metrics_not_reset),
    Fault("batch_huge_pitch", "VehicleStateBatch with one sample whose pitch is 1e300 rad (finite)",
          r"ignoring sample \d+: pitch = 1e\+300 rad is out of range", "metrics_node",
          _stray_batch(100, pitch=1e300), metrics_not_reset),
    # /sprung/pitch -> metrics_node (pitch_source = topic)
    Fault("pitch_step_back", "SprungPitch 500 steps behind the stream (pitch 0.5 rad) in the middle of "
          "the run (once cleared the metrics' pitch queue: the batch's copies used instead)",
          r"/sprung/pitch: ignoring sample \d+: a duplicate or out of order \(expected step \d+\) "
          r"\(\d+ pitch duplicate rejected so far", "metrics_node", _stray_pitch(500), pitch_queue_kept),
]


def _diagnosis(ctx: Ctx) -> str:
    """What the processes and the monitor were doing when a case failed."""
    g, mon = ctx.graph, ctx.mon
    v = g.procs.get("vehicle_node")
    last = fh.lines_after(v, max(0, fh.mark(v) - 1)) if v is not None else []
    m = g.procs.get("metrics_node")
    m_last = fh.lines_after(m, max(0, fh.mark(m) - 3)) if m is not None else []
    seen = mon.node  # the graph as this process sees it: is a restarted reader discovered at all?
    return (f"alive: {g.alive()}; the monitor sees /sprung/pitch with {seen.count_publishers(PITCH_TOPIC)} "
            f"publishers and {seen.count_subscribers(PITCH_TOPIC)} subscribers (its own included); "
            f"monitor received {mon.pitch.count} pitch, {mon.state.count} "
            f"state msgs, spinning: {mon.thread.is_alive()}, spin errors: "
            f"{getattr(mon, 'spin_errors', [])[:2]}; vehicle's last line: "
            + (last[-1][-160:] if last else "none")
            + "; metrics' last lines: " + (" | ".join(x[-200:] for x in m_last) or "none"))


def _common_checks(ctx: Ctx, case_id: str) -> list[str]:
    """The graph keeps running: every process alive, the vehicle still publishing, all finite."""
    mon, g = ctx.mon, ctx.graph
    got = mon.wait_pitch(300, 15)
    assert got >= 300, f"the vehicle published {got} /sprung/pitch messages in 15 s after the fault"
    alive = g.alive()
    dead = [n for n, a in alive.items() if not a]
    assert not dead, f"processes died: {dead}: " + "; ".join(
        fh.lines_after(g.procs[n], max(0, fh.mark(g.procs[n]) - 5))[-1] for n in dead)
    bad = mon.nonfinite()
    assert not bad, f"non-finite values published: {bad[:5]}"
    return [f"vehicle published {got}+ samples after", "all processes alive", "all values finite"]


@pytest.mark.parametrize("fault", FAULTS, ids=[f.id for f in FAULTS])
def test_malformed_input(fault: Fault, live: Ctx):
    g, mon = live.graph, live.mon
    target = g.procs[fault.target]
    start = fh.mark(target)
    observed: list[str] = []
    _note(fault.id, "input", fault.description, pretty(fault.expected) or
          "(harmless: accepted or ignored without effect)", "")
    try:
        fault.action(live)
        if fault.expected:
            line = fh.wait_after(target, start, fault.expected, 4.0)
            if line is None:
                # Rejections are logged once a second per kind at most: on a loaded machine a
                # previous case's line can fall in the same second. One re-send, then judge.
                mon.resend()
                line = fh.wait_after(target, start, fault.expected, 5.0)
                if line is not None:
                    observed.append("(line seen after one re-send)")
            if line is None:
                said = [ln for ln in fh.lines_after(target, start) if "WARN" in ln or "ERROR" in ln]
                observed.append(f"{fault.target} said nothing matching; its warnings: "
                                + (" | ".join(s[-160:] for s in said[:2]) or "none"))
            else:
                observed.append(f"{fault.target}: " + line.split("]: ", 1)[-1][:200])
        if fault.check is not None:
            observed.append(fault.check(live))
        observed += _common_checks(live, fault.id)
        assert not fault.expected or line is not None, observed[0]
    except Exception as exc:  # noqa: BLE001 - recorded, then re-raised
        observed.append(f"FAILED: {type(exc).__name__}: {str(exc).splitlines()[0][:240]}")
        observed.append(_diagnosis(live))
        raise
    finally:
        _REPORT[fault.id]["observed"] = "; ".join(observed)
        mon.drop_publishers()


# --- kill -9 and restart -----------------------------------------------------------------------
#: A process started after a kill -9 may reuse the dead one's Fast DDS shared-memory port and then
#: receive nothing although every topic is matched (eProsima/Fast-DDS#5053, #5469; seen once in
#: CI, 20 s without one message; not reproduced in 6 local restarts). The fallback that docs/
#: RELIABILITY.md gives users: start it again on UDP only. (In CI on 2026-12-23 the UDP restart
#: got nothing either, on a host saturated by a lagging metrics node: the cause is not settled.)
SHM_FALLBACK_ENV = {"FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"}


def _restarted_recorder_writes(ctx: Ctx) -> str:
    """The restarted recorder's first /sprung/pitch; if none comes within 20 s, it is stopped
    (its empty bag must still open) and started once more on UDP only, and the report says so."""
    g = ctx.graph
    try:
        g.procs["recorder"].wait_for(r"first message on /sprung/pitch", 20)
        return "new recorder writing"
    except TimeoutError:
        pass
    g.silent_bags.append(g.bags[-1])
    silent = _diagnosis(ctx)
    code = g.stop("recorder")
    g.start("recorder", 60, extra_env=SHM_FALLBACK_ENV)
    try:
        g.procs["recorder"].wait_for(r"first message on /sprung/pitch", 20)
    except TimeoutError as exc:
        raise TimeoutError(f"{exc}\nwhile the first restart was silent: {silent}\nnow: "
                           f"{_diagnosis(ctx)}") from None
    return (f"the restarted recorder received nothing in 20 s (stopped: exit {code}); started again "
            "with FASTDDS_BUILTIN_TRANSPORTS=UDPv4: writing (Fast-DDS shared-memory port after kill -9)")


def _restart_check(name: str, old_step: int):
    """The check after `name` was killed and started again (old_step: the vehicle's last step
    seen before the kill)."""
    def check(ctx: Ctx) -> str:
        mon = ctx.mon
        if name == "road_profile_node":
            return recovers(ctx, STALE_ROAD, "stale_road_steps", "road")
        if name == "brake_node":
            return recovers(ctx, STALE_BRAKE, "stale_brake_steps", "brake")
        if name == "metrics_node":
            return metrics_finite(ctx)
        if name == "recorder":
            return _restarted_recorder_writes(ctx)
        if name == "vehicle_node":
            # a new run from t = 0: its consumers must follow it (the road from its start). Any
            # step below the old run's is the new run's (the monitor may match it some time late)
            try:
                mon.wait_until(lambda: mon.last_state is not None and mon.last_state.step < old_step,
                               20, "the new vehicle's states")
            except TimeoutError as exc:
                seen = mon.last_state.step if mon.last_state is not None else None
                raise TimeoutError(f"{exc} (old run's last step {old_step}, last seen {seen})") from None
            mon.wait_until(lambda: mon.last_state.road_front != 0.0, 10,
                           "the restarted vehicle on the class B road (road_front != 0), not a flat one")
            # the brake node follows the new run: its commands at the new run's time (a node
            # that took the new states for strays would stay at the old run's)
            mon.wait_until(lambda: abs(stamp_to_s(mon.last_brake.header.stamp) - mon.sim_time()) < 1.0,
                           10, "brake commands at the new run's time")
            # the metrics too (the old run's last samples may come first, stamped in the old
            # run: they waited for /sprung/pitch samples the killed writer never repaired)
            try:
                mon.wait_until(lambda: abs(stamp_to_s(mon.last_metrics.header.stamp) - mon.sim_time()) < 1.0,
                               10, "RideMetrics at the new run's time")
            except TimeoutError as exc:
                raise TimeoutError(f"{exc} (metrics stamped {stamp_to_s(mon.last_metrics.header.stamp):.3f} s, "
                                   f"the vehicle at {mon.sim_time():.3f} s, old run's last step {old_step}; "
                                   f"{_diagnosis(ctx)})") from None
            metrics_finite(ctx)
            return (road_stays_fresh(ctx) + "; road under the new run; brake commands follow it; "
                    "metrics follow")
        raise AssertionError(name)
    return check


#: The vehicle last: its case checks that every other node follows its new run. (A restarted
#: metrics node that lagged the vehicle for good on a slow host made this order matter: fixed
#: 2026-12-23, docs/RELIABILITY.md.)
KILLS = ("road_profile_node", "brake_node", "metrics_node", "recorder", "vehicle_node")
#: The vehicle is killed once its run is past this step: the new run is told by its steps below the
#: old run's last, and the monitor matches the new vehicle's writers some time after it starts
#: (run alone, this test killed a vehicle 1.0-1.3 s into its run, and the monitor's first state of
#: the new run was already past that step: 4 of 4 failed).
OLD_RUN_MIN_STEPS = 8000


@pytest.mark.parametrize("name", KILLS, ids=[f"kill_restart_{n}" for n in KILLS])
def test_kill_and_restart(name: str, live: Ctx):
    g, mon = live.graph, live.mon
    cid = f"kill_restart_{name}"
    expected = {"road_profile_node": "vehicle: 'road stale ... holding its end' while it is down; fresh road again after",
                "brake_node": "vehicle: 'brake command stale since t = ...' while it is down; fresh after",
                "metrics_node": "metrics resume (late join counted in samples_missed), finite",
                "recorder": "crashed bag repairable by pitch-record --repair; the new recorder writes a new bag",
                "vehicle_node": "a new run from t = 0; road, brake and metrics follow it"}[name]
    _note(cid, "kill", f"kill -9 {name} during the realtime run, then start it again", expected, "")
    observed: list[str] = []
    try:
        vmark = fh.mark(g.procs["vehicle_node"]) if name != "vehicle_node" else 0
        if name == "vehicle_node":  # (bounded) an old run long enough to tell the new one by its steps
            mon.wait_until(lambda: mon.last_state is not None and mon.last_state.step >= OLD_RUN_MIN_STEPS,
                           OLD_RUN_MIN_STEPS / 1000 + 20, f"the old run past step {OLD_RUN_MIN_STEPS}")
        old_step = mon.last_state.step if mon.last_state is not None else 1 << 62
        g.kill(name)
        if name != "vehicle_node":
            got = mon.wait_pitch(500, 15)
            assert got >= 500, f"the vehicle stalled while {name} was down ({got} samples in 15 s)"
            observed.append(f"vehicle kept publishing while {name} was down")
            if name in ("road_profile_node", "brake_node"):
                what = {"road_profile_node": r"road stale: front axle", "brake_node": r"brake command stale since"}[name]
                line = fh.wait_after(g.procs["vehicle_node"], vmark, what, 10)
                assert line is not None, f"the vehicle did not flag the missing {name}"
                observed.append("vehicle: " + line.split("]: ", 1)[-1][:120])
        g.start(name, 60)
        observed.append(_restart_check(name, old_step)(live))
        observed += _common_checks(live, cid)
    except Exception as exc:  # noqa: BLE001 - recorded, then re-raised
        observed.append(f"FAILED: {type(exc).__name__}: {str(exc).splitlines()[0][:240]}")
        observed.append(_diagnosis(live))
        raise
    finally:
        _REPORT[cid]["observed"] = "; ".join(observed)


def test_bad_runtime_parameter(live: Ctx):
    """set_parameters on the live vehicle with an out-of-range value: rejected with the core's
    sentence, old value kept, the run goes on."""
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import GetParameters, SetParameters

    cid = "bad_runtime_parameter"
    _note(cid, "params", "set_parameters vehicle_node duration_s = -1 during the run",
          "rejected, naming the value and the range (duration_s ... out of range); old value kept", "")
    req = SetParameters.Request()
    req.parameters = [Parameter(name="duration_s", value=ParameterValue(
        type=ParameterType.PARAMETER_DOUBLE, double_value=-1.0))]
    res = live.mon.call(SetParameters, "/vehicle_node/set_parameters", req, 15).results[0]
    get = GetParameters.Request(names=["duration_s"])
    kept = live.mon.call(GetParameters, "/vehicle_node/get_parameters", get, 15).values[0].double_value
    _REPORT[cid]["observed"] = f"successful={res.successful}; reason: {res.reason}; duration_s now {kept:g}"
    assert not res.successful
    # the core's sentence, or rclpy's own range check of the declared descriptor (it runs first)
    assert re.search(r"duration_s.*out of range.*(must be|value: -1)", res.reason), res.reason
    assert kept == 60.0
    _common_checks(live, cid)


def test_undeclared_runtime_parameter(live: Ctx):
    """set_parameters on the live vehicle with a name it does not have: one line naming it and the
    allowed ones (rclpy alone said "undeclared parameter(s): []"). The vehicle, not metrics_node:
    after metrics_node's kill -9 and restart its service took 11 s to answer (discovery)."""
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    cid = "undeclared_runtime_parameter"
    _note(cid, "params", "set_parameters vehicle_node duration = 5.0 (a misspelt name) during the run",
          "rejected: vehicle_node has no parameter 'duration'; allowed: … (one line)", "")
    req = SetParameters.Request()
    req.parameters = [Parameter(name="duration", value=ParameterValue(
        type=ParameterType.PARAMETER_DOUBLE, double_value=5.0))]
    res = live.mon.call(SetParameters, "/vehicle_node/set_parameters", req, 15).results[0]
    _REPORT[cid]["observed"] = f"successful={res.successful}; reason: {res.reason[:160]}"
    assert not res.successful and "\n" not in res.reason and "[]" not in res.reason, res.reason
    assert res.reason.startswith("vehicle_node has no parameter 'duration'; allowed: "), res.reason
    assert "duration_s" in res.reason.split("allowed: ", 1)[1].split(", "), res.reason


def test_clean_stop_and_no_bag_lost(live: Ctx):
    """SIGINT to every node (vehicle first, recorder last): exit 0, no traceback; the crashed
    bag is repaired by pitch-record --repair; every bag of the run opens with AnyReader."""
    g = live.graph
    cid = "clean_stop_and_no_bag_lost"
    _note(cid, "bags", "SIGINT the graph at the end; repair the bag of the killed recorder; open every bag",
          "exit 0 and no traceback for every node; every bag opens with rosbags AnyReader", "")
    codes = g.stop_all()
    observed = [f"exit codes {codes}"]
    tracebacks = [" ".join(p.cmd[:1]) for p in g.dead if fh.traceback_in(p.output)]
    repaired = []
    for bag in g.crashed_bags:
        r = fh.run_cli(["pitch-record", "--repair", str(bag)], live.env, 60)
        repaired.append((bag.name, r.returncode, (r.stdout + r.stderr).strip().splitlines()[-1:]))
    counts = {}
    errors = {}
    for bag in g.bags:
        try:
            counts[bag.name] = fh.open_bag_count(bag)
        except Exception as exc:  # noqa: BLE001 - reported below
            errors[bag.name] = f"{type(exc).__name__}: {exc}"
    observed.append(f"repaired {repaired}")
    observed.append("bags: " + ", ".join(f"{b} {c.get('/sprung/pitch', 0)} pitch msgs" for b, c in counts.items()))
    if errors:
        observed.append(f"unreadable: {errors}")
    if tracebacks:
        observed.append(f"tracebacks in: {tracebacks}")
    _REPORT[cid]["observed"] = "; ".join(observed)
    assert all(c == 0 for c in codes.values()), codes
    assert not tracebacks, tracebacks
    assert all(rc == 0 for _, rc, _ in repaired), repaired
    assert not errors, errors
    assert len(counts) == len(g.bags) >= 2
    # every bag holds pitch but that of a recorder stopped for receiving nothing (reported above)
    silent = {b.name for b in g.silent_bags}
    assert all(c.get("/sprung/pitch", 0) > 0 for b, c in counts.items() if b not in silent), counts


# ================================================================================================
# 4. A lockstep graph (pitch-graph braking --mode lockstep, recording; the test's gate declared
#    as a consumer holds the vehicle at a known step while the faults go in)
# ================================================================================================
LOCKSTEP_SETS = ("metrics_node.pitch_source=topic",)  # every lockstep run: /sprung/pitch into metrics


@pytest.fixture(scope="module")
def lockstep_env():
    """A ROS domain of its own: the realtime graph above publishes the same topics."""
    domain, lock = claim_domain()
    yield dict(os.environ, ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED="1", RCUTILS_COLORIZED_OUTPUT="0",
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    lock.close()


@pytest.fixture(scope="module")
def lockstep_clean(tmp_path_factory, lockstep_env):
    """The same lockstep run with nothing injected: what the hostile runs must reproduce."""
    summary, _ = fh.run_lockstep(tmp_path_factory.mktemp("lockstep_clean"), lockstep_env, None, *LOCKSTEP_SETS)
    return summary


def _record_losses(summary: dict) -> dict[str, dict]:
    """The recorder's per-topic summary (bag metadata) of the topics that lost messages."""
    rec = json.loads(bags.read_metadata_yaml(Path(summary["bag"]))["custom_data"]["pitch_sim.record_summary"])
    return {t: s for t, s in rec.items() if s["lost"] != 0}


def _same_measures(got: dict, want: dict, path: str = "") -> list[str]:
    """The keys whose values differ (floats exactly, NaN equal to NaN): a lockstep run is
    deterministic, so an input that was dropped changes nothing."""
    out = []
    for k, w in want.items():
        g = got.get(k)
        if isinstance(w, dict):
            out += _same_measures(g or {}, w, f"{path}{k}.")
        elif isinstance(w, float) and isinstance(g, float) and math.isnan(w) and math.isnan(g):
            continue
        elif g != w:
            out.append(f"{path}{k}: {g!r} vs clean {w!r}")
    return out


def test_lockstep_clean_run_is_lossless(lockstep_clean):
    """The reference run itself: complete bag, every step in the metrics, nothing rejected."""
    cid = "lockstep_clean_run_is_lossless"
    _note(cid, "lockstep", "the lockstep braking run (pitch_source = topic) through the test's gate, nothing injected",
          "exit 0; bag with every step; no sample missed", "")
    states = bags.vehicle_states(Path(lockstep_clean["bag"]))  # raises on a gap
    m = lockstep_clean["metrics"]
    _REPORT[cid]["observed"] = (f"{states.rows} steps recorded; samples {m['samples']}, missed {m['samples_missed']}, "
                                f"pitch missed {m.get('pitch_samples_missed')}")
    assert not _record_losses(lockstep_clean)
    assert m["samples_missed"] == 0 and m["pitch_samples_missed"] == 0
    assert states.rows == m["samples"] > 5000
    assert not m["rejected"], m["rejected"]
    assert not any(lockstep_clean["vehicle_timing"]["rejected"].values()), lockstep_clean["vehicle_timing"]


def test_lockstep_progress_garbage(tmp_path, lockstep_env):
    """ConsumerProgress claiming to be declared consumers (the gate, recorder, metrics_node) with
    last_step = 2**64-1 (-1 as int64), 2**63 and a jump back to 0, while the gate holds the
    vehicle: the vehicle must reject them (``rejected_progress`` > 0 in its timing summary) and
    stay held; then the recorder is stopped for 1 s: the bag still has every step."""
    cid = "lockstep_progress_garbage"
    _note(cid, "lockstep", "ConsumerProgress from 'fault_gate', 'recorder', 'metrics_node' with last_step "
          "2**64-1, 2**63 and 0 while the vehicle is held; then the recorder SIGSTOPped for 1 s",
          "vehicle stays held; rejected_progress > 0; bag with every step", "")
    observed: dict[str, Any] = {}

    def inject(gate: fh.FlowGate, graph, held: int) -> None:
        msgs = [ConsumerProgress(consumer=c, last_step=s) for c, s in
                ((fh.GATE_CONSUMER, 2**64 - 1), ("recorder", 2**64 - 1), ("metrics_node", 2**63), ("recorder", 0))]
        start = fh.mark(graph)
        gate.inject(ConsumerProgress, PROGRESS_TOPIC, control_qos(10), msgs, min_subscribers=1)
        # still held: the vehicle says so again (once a second) at the same step
        line = fh.wait_after(graph, start, fh.HELD_LINE, 5.0)
        observed["held_after"] = re.search(fh.HELD_LINE, line).group(1) if line else None
        observed["step_seen"] = gate.last_step
        gate.hold = None
        graph.wait_for(r"first message on", 5)  # the recorder is up (it was before the hold)
        recorder = graph_children(graph.proc.pid)["pitch-record"]
        os.kill(recorder, signal.SIGSTOP)
        try:
            time.sleep(1.0)  # the fault itself: a recorder that stops reading for 1 s
        finally:
            os.kill(recorder, signal.SIGCONT)
        observed["held"] = held

    summary, graph = fh.run_lockstep(tmp_path, lockstep_env, inject, *LOCKSTEP_SETS)
    losses = _record_losses(summary)
    try:
        rows = bags.vehicle_states(Path(summary["bag"])).rows
    except bags.BagError as exc:
        rows = str(exc).split(": ", 1)[-1]
    rejected = summary["vehicle_timing"].get("rejected_progress")
    _REPORT[cid]["observed"] = (f"held at step {observed['held']}, after the garbage "
                                f"{'still held at ' + observed['held_after'] if observed['held_after'] else 'NOT held'}"
                                f"; recorded steps: {rows}; losses {losses or 'none'}; rejected_progress {rejected}")
    assert observed["held_after"] == str(observed["held"]), "the garbage progress released the vehicle"
    assert not losses, losses
    assert isinstance(rows, int) and rows == summary["metrics"]["samples"], rows
    assert "did not report step" not in graph.output
    assert rejected is not None and rejected > 0, "vehicle_timing has no rejected_progress > 0 (helper B adds it)"


def _measures_vs_clean(summary: dict, clean: dict) -> tuple[dict, dict, list[str]]:
    """(metrics of the run, of the clean run, differences of their ride and braking measures)."""
    got, want = summary["metrics"], clean["metrics"]
    return got, want, _same_measures({"ride": got["ride"], "braking": got["braking"]},
                                     {"ride": want["ride"], "braking": want["braking"]})


def _clock_and_pitch_garbage(gate: fh.FlowGate, graph, held: int) -> None:
    clocks = []
    for sec in (2**31 - 1, 0, 3600):  # far future, back to the start, an hour ahead
        c = Clock()
        c.clock.sec = sec
        clocks.append(c)
    # metrics, brake and road nodes run on /clock (use_sim_time); the recorder records it
    gate.inject(Clock, "/clock", stream_qos(10), clocks, min_subscribers=3)
    k = gate.last_step  # the last batch sample: the steps after it wait for their batch
    # out of order first (a node that clears its queue on it must not then drop the NaN by luck)
    pitches = [SprungPitch(step=3, pitch=0.5, pitch_accel=50.0),  # far out of order, behind
               SprungPitch(step=k + 1, pitch=math.nan, pitch_accel=math.nan),
               SprungPitch(step=k + 2, pitch=math.inf, pitch_accel=0.0),
               SprungPitch(step=held + 5, pitch=-math.inf, pitch_accel=math.nan)]  # ahead of the vehicle
    for p in pitches:
        p.header.stamp.sec, p.header.stamp.nanosec = stamp_from_step(p.step)
    gate.inject(SprungPitch, PITCH_TOPIC, latched_qos(10), pitches, min_subscribers=1)


def test_lockstep_hostile_clock_and_pitch(tmp_path, lockstep_env, lockstep_clean):
    """/clock jumping (2**31-1 s, 0, 3600 s) to the use_sim_time nodes, and /sprung/pitch garbage
    into metrics with pitch_source = topic (NaN and inf at steps still waiting for their batch,
    a far out-of-order step, a step ahead of the vehicle): the metrics (RideMetrics publishes on
    the samples' stamps, NODES.md) are those of the clean run, the garbage is dropped and counted."""
    cid = "lockstep_hostile_clock_and_pitch"
    _note(cid, "lockstep", "/clock garbage (2**31-1 s, 0, 3600 s) and /sprung/pitch NaN, inf, out-of-order and "
          "ahead-of-vehicle samples into metrics (pitch_source = topic) while the vehicle is held",
          "every ride and braking measure equal to the clean run's; the garbage counted", "")
    summary, graph = fh.run_lockstep(tmp_path, lockstep_env, _clock_and_pitch_garbage, *LOCKSTEP_SETS)
    got, want, diff = _measures_vs_clean(summary, lockstep_clean)
    dropped = [ln for ln in graph.output.splitlines()
               if "[metrics_node]" in ln and re.search(r"ignoring /sprung/pitch sample \d+: pitch = (nan|inf)", ln)]
    _REPORT[cid]["observed"] = (f"measures {'equal to the clean run' if not diff else 'DIFFER: ' + '; '.join(diff[:3])}; "
                                f"pitch_samples_missed {got.get('pitch_samples_missed')} (clean "
                                f"{want.get('pitch_samples_missed')}); rejected {got.get('rejected')}; metrics said: "
                                + (dropped[0].split(']: ', 1)[-1][:160] if dropped else "nothing"))
    assert not diff, diff
    assert got["samples"] == want["samples"] and got["samples_missed"] == 0
    assert dropped, "metrics_node did not say it dropped the non-finite /sprung/pitch samples"
    # the step going back (3) is rejected and counted, not applied: it once cleared the pitch
    # queue, and a sample waiting for its pitch then took the batch's copy (1 missed, clean 0)
    missed = [ln.split("]: ", 1)[-1] for ln in graph.output.splitlines()
              if "[metrics_node]" in ln and "no /sprung/pitch sample for step" in ln]
    assert got["pitch_samples_missed"] == want["pitch_samples_missed"], (
        got["pitch_samples_missed"], "held: " + str(re.findall(fh.HELD_LINE, graph.output)[:1]), missed[:5])
    assert got["rejected"].get("pitch duplicate", 0) >= 1, got["rejected"]


def _stray_batches(gate: fh.FlowGate, graph, held: int) -> None:
    from pitch_msgs_pkg.msg import VehicleState, VehicleStateBatch

    k = gate.last_step  # the last batch sample the gate saw: k + 1 is the next real one
    batches = []
    # a step 0 (once reset the run), a duplicate, one 500 steps ahead (would skip 500 real
    # samples), one 10**9 ahead; each a possible sample with a pitch that would show if folded
    for step in (0, max(1, k - 50), held + 500, 10**9):
        s = VehicleState(step=step, pitch=0.5, speed=10.0, cg_to_front=2.0, cg_to_rear=3.5,
                         tire_load_static_front=5e4, tire_load_static_rear=9e4,
                         tire_load_front=5e4, tire_load_rear=9e4)
        s.header.stamp.sec, s.header.stamp.nanosec = stamp_from_step(min(step, 2**40))
        s.header.frame_id = fh.INJECTED_FRAME
        batches.append(VehicleStateBatch(header=s.header, samples=[s]))
    gate.inject(VehicleStateBatch, STATE_BATCH_TOPIC, latched_qos(10), batches, min_subscribers=1)


def test_lockstep_stray_state_batches(tmp_path, lockstep_env, lockstep_clean):
    """One stray VehicleStateBatch sample each at step 0, a duplicate step, 500 and 10**9 steps
    ahead, into metrics while the vehicle is held: every measure equals the clean run's (the
    step 0 once reset the statistics: peak pitch 0.0097 instead of 0.0154), each counted."""
    cid = "lockstep_stray_state_batches"
    _note(cid, "lockstep", "VehicleStateBatch samples at step 0, a duplicate step, 500 and 10**9 steps ahead "
          "(pitch 0.5 rad each) into metrics while the vehicle is held",
          "every ride and braking measure equal to the clean run's; each stray sample counted", "")
    summary, graph = fh.run_lockstep(tmp_path, lockstep_env, _stray_batches, *LOCKSTEP_SETS)
    got, want, diff = _measures_vs_clean(summary, lockstep_clean)
    rejected = got.get("rejected", {})
    _REPORT[cid]["observed"] = (f"measures {'equal to the clean run' if not diff else 'DIFFER: ' + '; '.join(diff[:3])}; "
                                f"samples {got['samples']} (clean {want['samples']}); rejected {rejected}")
    assert not diff, diff
    assert got["samples"] == want["samples"] and got["samples_missed"] == 0
    # (which kind each stray is counted as depends on how far metrics had got: at least 3)
    assert sum(rejected.values()) >= 3 and rejected.get("far ahead", 0) >= 1, rejected


#: The stray inputs of the lockstep run below: a RoadProfile segment 0 at 100 km (on the study's
#: flat road, spacing 0.05 m; once lost the road for the rest of a run) and a BrakeCommand whose
#: gain x pressure overflows (each factor finite; once made the vehicle exit 1).
STRAY_ROAD_LINE = r"\[vehicle_node\].*ignoring a road segment: road segment 0: .*(does not join|put it at)"
BAD_BRAKE_LINE = (r"\[vehicle_node\].*ignoring an invalid brake command: held brake torque = torque_gain x "
                  r"target_pressure = 1e\+300 N m/kPa x 172 kPa .* is out of range")


def _stray_road_and_brake(gate: fh.FlowGate, graph, held: int) -> None:
    from pitch_msgs_pkg.msg import BrakeCommand, RoadProfile

    seg = RoadProfile(segment_index=0, start_distance=100_000.0, spacing=0.05,
                      elevation=[0.0] * 501, road_class="flat")
    cmd = BrakeCommand(pressure=0.0, torque_front=math.nan, torque_rear=math.nan, demand_time=0.0,
                       valid_until=math.inf, reaction_lag=0.75, rise_time=0.25,
                       target_pressure=172.0, torque_gain=1e300, front_share=math.nan)
    # transient local: the vehicle gets them even if it matches after the recorder
    gate.inject(RoadProfile, ROAD_TOPIC, latched_qos(1), [seg], min_subscribers=1)
    gate.inject(BrakeCommand, BRAKE_TOPIC, latched_qos(1), [cmd], min_subscribers=1)
    graph.wait_for(STRAY_ROAD_LINE, 10)
    graph.wait_for(BAD_BRAKE_LINE, 10)


@pytest.fixture(scope="module")
def lockstep_stray_inputs(tmp_path_factory, lockstep_env):
    """ONE lockstep run with both strays (one graph for the two cases below)."""
    summary, graph = fh.run_lockstep(tmp_path_factory.mktemp("lockstep_stray_inputs"), lockstep_env,
                                     _stray_road_and_brake, *LOCKSTEP_SETS)
    return summary, graph.output


def _stray_input_case(cid: str, source: str, reason: str, line: str, run, clean) -> None:
    """The run with the stray ``source`` message equals the clean run (metrics' measures, sample
    count, the vehicle's steps) and the vehicle counted it once, under ``reason``, and said so."""
    summary, output = run
    got, want, diff = _measures_vs_clean(summary, clean)
    rejected = summary["vehicle_timing"].get("rejected", {})
    said = [ln for ln in output.splitlines() if re.search(line, ln)]
    steps, clean_steps = summary["vehicle_timing"]["steps"], clean["vehicle_timing"]["steps"]
    _REPORT[cid]["observed"] = (f"measures {'equal to the clean run' if not diff else 'DIFFER: ' + '; '.join(diff[:3])}; "
                                f"vehicle steps {steps} (clean {clean_steps}); vehicle rejected {rejected}; "
                                "vehicle said: " + (said[0].split("]: ", 1)[-1][:160] if said else "nothing"))
    assert not diff, diff
    assert got["samples"] == want["samples"] and got["samples_missed"] == 0 and steps == clean_steps
    assert rejected.get(source) == {reason: 1}, rejected
    assert said, f"the vehicle did not say it rejected the {source} message"


def test_lockstep_stray_road_segment(lockstep_stray_inputs, lockstep_clean):
    """One stray RoadProfile segment (index 0 at 100 km) while the vehicle is held: the result
    equals the clean run's (once the road was lost for the rest of the run), counted once."""
    cid = "lockstep_stray_road_segment"
    _note(cid, "lockstep", "one stray RoadProfile: segment 0 at 100 km, into the lockstep braking run while "
          "the vehicle is held (the same run as lockstep_bad_brake_command)",
          "every measure, the sample count and the vehicle's steps equal to the clean run's; "
          "rejected road: out of order 1", "")
    _stray_input_case(cid, "road", "out of order", STRAY_ROAD_LINE, lockstep_stray_inputs, lockstep_clean)


def test_lockstep_bad_brake_command(lockstep_stray_inputs, lockstep_clean):
    """One BrakeCommand with torque_gain 1e300 at 172 kPa (each factor passes its own check, the
    held torque overflows) while the vehicle is held: the result equals the clean run's."""
    cid = "lockstep_bad_brake_command"
    _note(cid, "lockstep", "one BrakeCommand with torque_gain 1e300 N m/kPa x 172 kPa into the lockstep "
          "braking run while the vehicle is held (the same run as lockstep_stray_road_segment)",
          "every measure, the sample count and the vehicle's steps equal to the clean run's; "
          "rejected brake: product out of range 1", "")
    _stray_input_case(cid, "brake", "product out of range", BAD_BRAKE_LINE, lockstep_stray_inputs,
                      lockstep_clean)
