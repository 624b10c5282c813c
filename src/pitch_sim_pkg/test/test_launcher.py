"""pitch-graph without starting processes: scenario merge, validation, bag names, bad input."""

import argparse
import subprocess
import sys

import pytest

from pitch_sim_pkg import launcher
from pitch_sim_pkg.cli.output import UsageError
from pitch_sim_pkg.core.params import ParameterError


def _args(*argv):
    return launcher.make_parser().parse_args(list(argv))


def test_braking_scenario_merged_with_mode_and_sets():
    scenario, params, settings = launcher.build_run(_args("braking", "--mode", "lockstep", "--set",
                                                          "vehicle_node.tuning=S3", "--no-record"))
    v = params["vehicle_node"]
    assert scenario == "braking" and settings["mode"] == "lockstep" and not settings["record"]
    assert v["tuning"] == "S3" and v["end"] == "stop" and v["initial_speed_kmh"] == 100.0
    assert v["consumers"] == "metrics_node" and v["batch_size"] == 50
    assert params["brake_node"]["demand_time_s"] == 0.0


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


def test_bag_name_and_lockstep_topics():
    _, params, _ = launcher.build_run(_args("braking", "--no-record"))
    name = launcher.bag_name("braking", params, "realtime")
    assert name.startswith("braking_I_S1_flat_100kmh_realtime_") and name.endswith("Z")
    topics = launcher.lockstep_record_topics()
    assert "/sprung/pitch" not in topics and "/vehicle/state_batch" in topics
