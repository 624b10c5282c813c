"""pitch-graph without starting processes: scenario merge, validation, bag names, bad input."""

import os
import subprocess
import sys

import numpy as np
import pytest
import yaml

from pitch_sim_pkg import launcher
from pitch_sim_pkg.launcher import recorder_command
from pitch_sim_pkg.output import UsageError
from pitch_sim_pkg.contract import parameters as cp
from pitch_sim_pkg.core.brake_actuation import BrakeActuation
from pitch_sim_pkg.core import study
from pitch_sim_pkg.core.params import ParameterError, vehicle
from pitch_sim_pkg.launcher.config import load_params_file
from pitch_sim_pkg.launcher.supervise import watch
from pitch_sim_pkg.contract.topics import ROAD_COVERAGE_MARGIN_M


def _args(*argv):
    return launcher.make_parser().parse_args(list(argv))


def test_braking_scenario_merged_with_mode_and_sets():
    scenario, params, settings = launcher.build_run(_args("braking", "--mode", "lockstep", "--set",
                                                          "vehicle_node.tuning=S3", "--no-record"))
    v = params["vehicle_node"]
    assert scenario == "braking" and settings["mode"] == "lockstep" and not settings["record"]
    assert v["tuning"] == "S3" and v["end"] == "stop"
    assert cp.defaults("vehicle_node", v)["initial_speed_kmh"] == 100.0  # the node's default
    assert v["consumers"] == "metrics_node" and v["batch_size"] == 50
    # the paper's brake program: the core's defaults, not restated in the YAML
    assert cp.actuation_from_values(cp.defaults("brake_node", params["brake_node"])) == BrakeActuation()


def test_ride_scenario_road_long_enough_for_the_run():
    _, params, _ = launcher.build_run(_args("ride", "--duration-s", "10", "--no-record"))
    r = params["road_profile_node"]
    assert r["length_m"] >= 5.5 + 70 / 3.6 * 10
    assert params["vehicle_node"]["model"] == "eq1"


@pytest.mark.parametrize("argv, err", [
    (["braking", "--set", "vehicle_node.ms=-1"], ParameterError),
    (["braking", "--set", "brake_node.rise_time_s=0"], ParameterError),
    (["braking", "--set", "vehicle_node.bogus=1"], ParameterError),
    (["braking", "--set", "nonode.x=1"], UsageError),
    (["no_such_scenario"], UsageError),
    (["braking", "--set", "novalue"], UsageError)])
def test_bad_input_is_rejected_before_anything_starts(argv, err):
    with pytest.raises(err):
        launcher.build_run(_args(*argv))


def test_cli_bad_value_exits_2_with_one_line():
    p = subprocess.run([sys.executable, "-m", "pitch_sim_pkg.launcher", "braking", "--set",
                        "vehicle_node.config=IV"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2
    assert p.stderr.strip().count("\n") == 0 and "unknown configuration" in p.stderr


def test_bag_name_and_recorded_topics(tmp_path):
    _, params, _ = launcher.build_run(_args("braking", "--no-record"))
    name = launcher.bag_name("braking", params, "realtime")
    assert name.startswith("braking_I_S1_flat_100kmh_realtime_") and name.endswith("Z")
    for mode in ("realtime", "lockstep"):  # every topic by default (no --topics), a consumer
        args = _args("braking", "--bag-dir", str(tmp_path), "--record-pitch")
        _, cmd = recorder_command(args, "braking", params, mode, tmp_path)
        assert "--topics" not in cmd and cmd[cmd.index("--consumer") + 1] == "recorder"
    args = _args("braking", "--bag-dir", str(tmp_path), "--record-topics", "/clock")
    _, cmd = recorder_command(args, "braking", params, "lockstep", tmp_path)
    assert cmd[cmd.index("--topics") + 1:] == ["/clock"]


def test_the_recorder_waits_for_the_writers_the_run_starts(tmp_path):
    """A short lockstep run could end before the recorder discovered /road/profile: it is ready
    only once the topics of the nodes the run starts are matched too (those it records)."""
    _, params, _ = launcher.build_run(_args("braking", "--no-record"))
    nodes = list(launcher.NODE_ORDER)
    _, cmd = recorder_command(_args("braking", "--bag-dir", str(tmp_path)), "braking", params,
                              "lockstep", tmp_path, nodes)
    assert cmd[cmd.index("--wait-for") + 1:] == ["/road/profile", "/brake/command", "/metrics/ride"]
    args = _args("braking", "--bag-dir", str(tmp_path), "--record-topics", "/clock", "/road/profile")
    _, cmd = recorder_command(args, "braking", params, "lockstep", tmp_path, ["brake_node", *nodes])
    assert cmd[cmd.index("--wait-for") + 1:] == ["/road/profile"]
    args = _args("braking", "--bag-dir", str(tmp_path))
    assert "--wait-for" not in recorder_command(args, "braking", params, "lockstep", tmp_path,
                                                ["vehicle_node"])[1]


def test_study_road_is_the_study_case_and_the_road_node_publishes_its_samples(tmp_path):
    _, params, settings = launcher.build_run(_args(
        "ride", "--study-road", "--record-s", "2", "--warmup-s", "1.5", "--mode", "lockstep",
        "--set", "vehicle_node.initial_speed_kmh=90", "--set", "road_profile_node.road=rough",
        "--set", "vehicle_node.config=II", "--no-record"))
    wb = vehicle("II", "S1").wheelbase
    case = study.study_road_params("rough", 90.0, wb, 2.0, 1.5)
    # through the params file the nodes read (floats written exactly)
    launcher.write_params_file(params, tmp_path / "p.yaml")
    back = {n: b["ros__parameters"] for n, b in yaml.safe_load((tmp_path / "p.yaml").read_text()).items()}
    r, v = back["road_profile_node"], back["vehicle_node"]
    assert (r["seed"], r["spacing_m"], r["period_m"]) == (case.seed, case.spacing_m, case.period_m)
    assert (v["end"], v["duration_s"], back["metrics_node"]["warmup_s"]) == ("duration", 3.5, 1.5)
    assert settings["study_road"] and (settings["record_s"], settings["warmup_s"]) == (2.0, 1.5)
    node_road, *_ = cp.road_from_values(cp.defaults("road_profile_node", r))  # as the node does
    lib = study.study_roads(["rough"], [90.0], wb, 2.0, 1.5)[("rough", 90.0)]
    n = lib.elevation.size
    assert node_road.spacing == lib.spacing and node_road.start_distance == lib.start_distance
    assert np.array_equal(node_road.elevation[:n], lib.elevation)  # the same samples, bit for bit
    # beyond the study's road: the lockstep vehicle needs 0.5 m ahead of its last step
    assert node_road.end_distance >= wb + 90 / 3.6 * 3.5 + 0.5


def test_study_road_defaults_are_the_studys():
    _, params, _ = launcher.build_run(_args("ride", "--study-road", "--no-record"))
    case = study.study_road_params("B", 70.0, vehicle("I", "S1").wheelbase)
    assert params["vehicle_node"]["duration_s"] == study.RECORD_S + study.WARMUP_S
    assert params["road_profile_node"]["seed"] == case.seed == study.DEFAULT_SEED + 102
    assert params["metrics_node"]["warmup_s"] == study.WARMUP_S
    _, plain, _ = launcher.build_run(_args("ride", "--no-record"))  # without it: road_for_run
    assert "period_m" not in plain["road_profile_node"] and plain["road_profile_node"]["seed"] == 0


@pytest.mark.parametrize("argv, err, match", [
    (["--study-road", "--duration-s", "5"], UsageError, "--record-s"),
    (["--record-s", "2"], UsageError, "needs --study-road"),
    (["--study-road", "--set", "vehicle_node.duration_s=9"], UsageError, "vehicle_node.duration_s"),
    (["--study-road", "--set", "road_profile_node.seed=4"], UsageError, "road_profile_node.seed"),
    (["--study-road", "--set", "road_profile_node.road=flat"], UsageError, "road classes"),
    (["--study-road", "--record-s", "0"], ParameterError, "record_s"),
    (["--study-road", "--warmup-s", "-1"], ParameterError, "warmup_s"),
    (["--study-road", "--seed", "-3"], ParameterError, "seed")])
def test_study_road_bad_input(argv, err, match):
    with pytest.raises(err, match=match):
        launcher.build_run(_args("ride", "--no-record", *argv))


def test_vehicle_cpu_only_in_realtime_with_a_cpu_to_spare():
    vehicle_cpu = launcher.vehicle_cpu
    cpus = os.sched_getaffinity(0)
    assert vehicle_cpu({"vehicle_node": {"cpu": -2}}, "lockstep") is None
    assert vehicle_cpu({"vehicle_node": {"cpu": -1}}, "realtime") is None
    assert vehicle_cpu({"vehicle_node": {}}, "realtime") is None  # the node's default: -1
    assert vehicle_cpu({"vehicle_node": {"cpu": -2}}, "realtime") == (max(cpus) if len(cpus) > 1 else None)
    assert vehicle_cpu({"vehicle_node": {"cpu": 4000}}, "realtime") is None  # the node warns, unpinned


def test_summary_rows_show_pitch_samples_missed_only_with_pitch_source_topic():
    base = {"samples_missed": 0, "stale_road_steps": 0, "stale_brake_steps": 0, "ride": {}, "braking": {}}
    names = [r["measure"] for r in launcher.summary_rows(base, {}, [])]
    assert "samples missed by metrics" in names
    assert not any("/sprung/pitch" in n for n in names)  # pitch_source = batch: no such count
    rows = launcher.summary_rows(dict(base, pitch_samples_missed=3), {}, [])
    assert {"measure": "/sprung/pitch samples missed by metrics", "value": 3, "unit": ""} in rows


def test_summary_rows_show_the_rejected_inputs_per_reason():
    base = {"samples_missed": 0, "ride": {}, "braking": {}}
    rows = launcher.summary_rows(dict(base, rejected={"far ahead": 2}), {"rejected": {
        "road": {"out of order": 1}, "brake": {}, "progress": {"undeclared consumer": 3}}}, [])
    values = {r["measure"]: r["value"] for r in rows}
    assert values["inputs rejected by metrics"] == "far ahead 2"
    assert values["inputs rejected by the vehicle"] == ("road: out of order 1; brake: none; "
                                                       "progress: undeclared consumer 3")
    names = [r["measure"] for r in launcher.summary_rows(base, {}, [])]
    assert not any("rejected" in n for n in names)  # older summaries: no such rows


def test_road_end_margin_covers_the_vehicles_look_ahead():
    """A road that ends ROAD_END_MARGIN_M past the last step still covers the lockstep vehicle's
    wait for ROAD_COVERAGE_MARGIN_M ahead of its front axle on that step."""
    assert launcher.ROAD_END_MARGIN_M > ROAD_COVERAGE_MARGIN_M > 0


def test_write_params_is_the_merged_file_the_nodes_get(tmp_path, capsys):
    """pitch-graph --write-params: the study road, the consumers and use_sim_time, in the
    params-file format ros2 launch takes; nothing is started."""
    out = tmp_path / "ride.yaml"
    with pytest.raises(SystemExit) as exc:
        launcher.main(["ride", "--study-road", "--write-params", str(out)])
    assert exc.value.code == 0
    assert str(out) in capsys.readouterr().out
    data = yaml.safe_load(out.read_text())
    assert "pitch_graph" not in data
    assert all(set(body) == {"ros__parameters"} for body in data.values())
    p = {node: body["ros__parameters"] for node, body in data.items()}
    args = launcher.make_parser().parse_args(["ride", "--study-road", "--write-params", str(out)])
    _, expected, _ = launcher.graph_params(args)
    assert p == expected
    assert p["road_profile_node"]["period_m"] > 0  # the study's periodic road, not the YAML's
    assert p["metrics_node"]["use_sim_time"] is True and p["/**"]["use_sim_time"] is False
    assert p["vehicle_node"]["consumers"] == "metrics_node"
    assert "timing_json" not in p["vehicle_node"]  # a run's own paths are not part of it


def test_write_params_bad_value_writes_nothing(tmp_path, capsys):
    out = tmp_path / "p.yaml"
    with pytest.raises(SystemExit) as exc:
        launcher.main(["ride", "--set", "vehicle_node.ms=-1", "--write-params", str(out)])
    assert exc.value.code == 2 and not out.exists()
    assert capsys.readouterr().err.count("\n") == 1


def test_a_vehicle_is_validated_as_its_own_configuration():
    """The PM bounds are those of the configuration given (III: D = -0.2, PM < 0.6), not of the
    default configuration I (PM < 0.347): one check, with the defaults of that case."""
    _, params, _ = launcher.build_run(_args("braking", "--no-record", "--set", "vehicle_node.config=III",
                                            "--set", "vehicle_node.pitch_margin=0.5"))
    assert params["vehicle_node"]["pitch_margin"] == 0.5
    with pytest.raises(ParameterError, match="PM = 0.65 is out of range"):
        launcher.build_run(_args("braking", "--no-record", "--set", "vehicle_node.config=III",
                                 "--set", "vehicle_node.pitch_margin=0.65"))


def test_the_brake_program_sentinel_passes_and_a_bad_one_does_not():
    _, params, _ = launcher.build_run(_args("braking", "--no-record", "--set", "brake_node.front_share=.nan"))
    assert cp.actuation_from_values(params["brake_node"]).front_share is None  # the static split
    with pytest.raises(ParameterError, match="front_share = -1"):
        launcher.build_run(_args("braking", "--no-record", "--set", "brake_node.front_share=-1"))


class _Stub:
    """A finished or running node process as launcher.supervise.watch sees it."""

    def __init__(self, name, returncode=None, lines=()):
        self.name, self.returncode, self.lines = name, returncode, list(lines)

    def poll(self):
        return self.returncode


def test_watch_ends_with_the_scenario_a_signal_or_a_dead_node_named(capsys):
    assert watch([_Stub("metrics_node"), _Stub("vehicle_node", 0)], lambda: False) == 0
    assert watch([_Stub("vehicle_node")], lambda: True) == 130
    assert watch([_Stub("vehicle_node"), _Stub("brake_node", -9, ["last words"])], lambda: False) == 1
    err = capsys.readouterr().err
    assert "node brake_node died (exit status -9)" in err and "last words" in err
    assert watch([_Stub("vehicle_node", 3)], lambda: False) == 1
    assert "node vehicle_node died (exit status 3)" in capsys.readouterr().err


@pytest.mark.parametrize("text, words", [
    ("vehicle_node:\n  initial_speed_kmh: 50.0\n",
     r"p.yaml: section 'vehicle_node' has key 'initial_speed_kmh' outside ros__parameters"),
    ("vehicle_node:\n  ros__parameters: {tuning: S3}\n  ros_parameters: {ms: 1.0}\n",
     r"section 'vehicle_node' has key 'ros_parameters' outside ros__parameters"),
])
def test_a_params_section_without_ros__parameters_is_an_error(tmp_path, text, words):
    (tmp_path / "p.yaml").write_text(text)
    with pytest.raises(UsageError, match=words):
        load_params_file(tmp_path / "p.yaml")
    (tmp_path / "ok.yaml").write_text("vehicle_node:\n  ros__parameters: {tuning: S3}\n")
    assert load_params_file(tmp_path / "ok.yaml") == {"vehicle_node": {"tuning": "S3"}}


def test_paths_are_checked_before_anything_starts(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    for argv, words in [(["--write-params", str(tmp_path)], "--write-params .*: is a directory"),
                        (["--write-params", str(tmp_path / "no" / "p.yaml")], "no such directory"),
                        (["--summary-json", "/proc/x.json"], "--summary-json /proc/x.json: cannot write there"),
                        (["--run-dir", str(f)], "--run-dir .*file: exists and is not a directory"),
                        (["--bag-dir", str(f)], "--bag-dir .*file: exists and is not a directory")]:
        with pytest.raises(UsageError, match=words):
            launcher.check_paths(_args(*argv))
    launcher.check_paths(_args("--summary-json", str(tmp_path / "s.json"), "--run-dir", str(tmp_path / "r")))
    assert not (tmp_path / "s.json").exists()  # tried, then removed
    assert (tmp_path / "r").is_dir()


@pytest.mark.parametrize("settings, words", [
    ("{record: 'no'}", r"p.yaml: record = 'no' is not a boolean \(true or false\)"),
    ("{study_road: 1}", r"p.yaml: study_road = 1 is not a boolean"),
    ("{record_s: true, study_road: true}", r"p.yaml: record_s = True is not a number \(s\)"),
    ("{seed: 2.7, study_road: true}", r"p.yaml: seed = 2.7 is not an integer"),
    ("{recrd: false}", r"p.yaml: pitch_graph has no parameter 'recrd'; allowed: .*record"),
])
def test_the_launcher_section_is_checked_like_a_node(tmp_path, settings, words):
    (tmp_path / "p.yaml").write_text(f"pitch_graph:\n  ros__parameters: {settings}\n"
                                     "road_profile_node:\n  ros__parameters: {road: medium}\n")
    with pytest.raises(UsageError, match=words):
        launcher.build_run(_args(str(tmp_path / "p.yaml")))


@pytest.mark.parametrize("item, words", [
    ("brake_node.reaction_lag_s=abc", "reaction_lag_s = 'abc' is not a number (s)"),
    ("brake_node.reaction_lag_s=true", "reaction_lag_s = True is not a number (s)"),
    ("brake_node.reaction_lag_s=[1, 2]", "reaction_lag_s = [1, 2] is not a number (s)"),
    ("vehicle_node.cpu=1.5", "cpu = 1.5 is not an integer; must be in [-2, 4095]"),
    ("vehicle_node.tuning=3", "tuning = 3 is not a string"),
])
def test_set_of_the_wrong_type_is_one_clear_line(item, words):
    with pytest.raises(ParameterError) as err:
        launcher.build_run(_args("braking", "--set", item))
    assert str(err.value) == words


def test_set_reads_numbers_with_an_exponent():
    _, params, _ = launcher.build_run(_args("braking", "--set", "vehicle_node.ksf=3e5",
                                            "--set", "vehicle_node.ksr=6.0e5"))
    assert (params["vehicle_node"]["ksf"], params["vehicle_node"]["ksr"]) == (3e5, 6e5)


def test_realtime_runs_the_readers_dds_threads_at_fifo_lockstep_does_not():
    var = launcher.READER_DDS_FIFO_ENV
    assert launcher.graph_env("realtime", {})[var] == str(launcher.READER_DDS_FIFO)
    assert var not in launcher.graph_env("lockstep", {})
    assert launcher.graph_env("realtime", {var: "0"})[var] == "0"  # the user's own value stays
    env = launcher.graph_env("lockstep", {"PYTHONUNBUFFERED": "0"})
    assert env["PYTHONUNBUFFERED"] == "0" and env["RCUTILS_COLORIZED_OUTPUT"] == "0"


def test_launch_env_follows_the_params_files_vehicle_mode(tmp_path):
    """What the launch file adds to its nodes' environment (ros2 launch, no pitch-graph)."""
    var = launcher.READER_DDS_FIFO_ENV
    realtime = tmp_path / "rt.yaml"
    realtime.write_text("vehicle_node:\n  ros__parameters: {mode: realtime}\n")
    lockstep = tmp_path / "ls.yaml"
    lockstep.write_text("vehicle_node:\n  ros__parameters: {mode: lockstep}\n")
    unset = tmp_path / "none.yaml"
    unset.write_text("metrics_node:\n  ros__parameters: {window_s: 2.0}\n")
    assert launcher.launch_env(str(realtime), {})[var] == str(launcher.READER_DDS_FIFO)
    assert var not in launcher.launch_env(str(lockstep), {})
    assert launcher.launch_env(str(unset), {})[var] == str(launcher.READER_DDS_FIFO)  # the default
    assert var not in launcher.launch_env(str(realtime), {var: "0"})  # the user's value stays
    for name in ("braking", "ride"):  # the package's scenarios are realtime
        assert launcher.launch_env(str(launcher.config_dir() / f"{name}.yaml"), {})[var] == str(launcher.READER_DDS_FIFO)
    with pytest.raises(UsageError, match="cannot read"):
        launcher.launch_env(str(tmp_path / "missing.yaml"), {})
