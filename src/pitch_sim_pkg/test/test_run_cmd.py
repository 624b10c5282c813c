"""pitch-study run --through-graph: argument handling and the case list (no graph started)."""

from __future__ import annotations

import argparse
import subprocess
import time

import pytest

from pitch_sim_pkg import domain_lock
from pitch_sim_pkg.cli import run_cmd
from pitch_sim_pkg.output import UsageError
from pitch_sim_pkg.core.params import ParameterError


def parse(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    run_cmd.add_parser(parser.add_subparsers(dest="command"))
    return parser.parse_args(["run", *argv])


def test_registers_run_with_func():
    args = parse("--through-graph", "braking")
    assert args.func is run_cmd.run and args.jobs == 1


def test_default_cases_are_the_studies():
    ride = run_cmd.cases(parse("--through-graph", "ride"))
    assert len(ride) == 225
    assert {c["road"] for c in ride} == {"smooth", "medium", "rough"}
    braking = run_cmd.cases(parse("--through-graph", "braking"))
    assert len(braking) == 15
    assert {(c["road"], c["speed_kmh"]) for c in braking} == {("flat", 100.0)}


def test_selection_and_command_line(tmp_path):
    (case,) = run_cmd.cases(parse("--through-graph", "ride", "--config", "II", "--tuning", "S3",
                                  "--road", "rough", "--speed-kmh", "90"))
    cmd = run_cmd.graph_command("ride", case, tmp_path, ["--x"])
    assert cmd[:4] == ["pitch-graph", "ride", "--mode", "lockstep"]
    for item in ("vehicle_node.config=II", "vehicle_node.tuning=S3",
                 "vehicle_node.initial_speed_kmh=90.0", "road_profile_node.road=rough"):
        assert item in cmd
    assert cmd[-1] == "--x"


def test_ride_runs_on_the_study_road_by_default():
    from pitch_sim_pkg.core import study

    opts = run_cmd.graph_options(parse("--through-graph", "ride"))
    assert opts == ["--study-road", "--record-s", repr(study.RECORD_S), "--warmup-s",
                    repr(study.WARMUP_S), "--seed", str(study.DEFAULT_SEED)]
    # --duration-s is the measured record after the warm-up, like --record-s
    a = run_cmd.graph_options(parse("--through-graph", "ride", "--duration-s", "2", "--warmup-s", "1"))
    b = run_cmd.graph_options(parse("--through-graph", "ride", "--record-s", "2", "--warmup-s", "1"))
    assert a == b == ["--study-road", "--record-s", "2.0", "--warmup-s", "1.0", "--seed", "2008"]
    assert run_cmd.graph_options(parse("--through-graph", "braking", "--duration-s", "20")) == \
        ["--duration-s", "20.0"]
    assert run_cmd.graph_options(parse("--through-graph", "braking")) == []


@pytest.mark.parametrize("argv, error", [
    (("ride", "--duration-s", "2", "--record-s", "3"), UsageError),
    (("ride", "--record-s", "0"), ParameterError),
    (("ride", "--warmup-s", "-1"), ParameterError),
    (("ride", "--seed", "-1"), ParameterError),
    (("braking", "--record-s", "2"), UsageError),
])
def test_bad_study_options_are_rejected(argv, error):
    with pytest.raises(error):
        run_cmd.graph_options(parse("--through-graph", *argv))


@pytest.mark.parametrize("argv, error", [
    (("--config", "IV"), UsageError),
    (("--tuning", "S9"), UsageError),
    (("--road", "flat"), UsageError),
    (("--road", "bumpy"), ParameterError),
    (("--speed-kmh", "-5"), ParameterError),
])
def test_bad_selection_is_rejected(argv, error):
    with pytest.raises(error):
        run_cmd.cases(parse("--through-graph", "ride", *argv))


@pytest.mark.parametrize("value, words", [
    ("0", "duration_s = 0 s is out of range: must be in (0, 100000]"),
    ("nan", "duration_s = nan is not a number (s); must be in (0, 100000]"),
    ("1e9", "duration_s = 1e+09 s is out of range: must be in (0, 100000]"),
])
def test_bad_duration_is_one_line_exit_2(value, words, capsys):
    with pytest.raises(SystemExit) as stop:
        run_cmd.main(["run", "--through-graph", "ride", "--duration-s", value])
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0], err


def test_bad_jobs_exit_2(capsys):
    assert run_cmd.main(["run", "--through-graph", "braking", "--jobs", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--jobs 0" in err[0]


def test_unreachable_scheduler_exit_2_in_bounded_time(capsys, tmp_path, monkeypatch):
    # 2 s, not the product's 10: the same path (Dask's connect timeout), 8 s less test time
    monkeypatch.setattr(run_cmd, "SCHEDULER_TIMEOUT_S", 2.0)
    t0 = time.monotonic()
    assert run_cmd.main(["run", "--through-graph", "braking", "--config", "I", "--tuning", "S1",
                         "--bag-dir", str(tmp_path), "--scheduler", "tcp://127.0.0.1:9"]) == 2
    assert time.monotonic() - t0 < 30
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unreachable within 2 s" in err[0], err


@pytest.mark.parametrize("graph_end", ["exit 0", "exit 1", "Ctrl-C"])
def test_a_case_leaves_no_lock_file(graph_end, tmp_path, monkeypatch):
    """Each case's ROS domain is held by a lock file while its graph runs (ROS_DOMAIN_ID tried
    first) and the file is gone when the case ends: normal end, a failed graph, Ctrl-C."""
    locks = tmp_path / "locks"
    locks.mkdir()
    monkeypatch.setattr(domain_lock, "LOCK_DIR", str(locks))
    monkeypatch.setenv("ROS_DOMAIN_ID", "150")
    seen = {}

    def graph(cmd, env, **_kw):
        seen["domain"], seen["locks"] = env["ROS_DOMAIN_ID"], sorted(p.name for p in locks.iterdir())
        if graph_end == "Ctrl-C":
            raise KeyboardInterrupt
        return subprocess.CompletedProcess(cmd, int(graph_end[-1]), "", "graph said so")

    monkeypatch.setattr(run_cmd.subprocess, "run", graph)
    (case,) = run_cmd.cases(parse("--through-graph", "braking", "--config", "I", "--tuning", "S1"))
    if graph_end == "Ctrl-C":
        with pytest.raises(KeyboardInterrupt):
            run_cmd.run_graph_cases("braking", str(tmp_path), [], [case])
    else:
        (result,) = run_cmd.run_graph_cases("braking", str(tmp_path), [], [case])
        assert result["rc"] == int(graph_end[-1]) and result["row"] is None
    assert seen == {"domain": "150", "locks": ["pitch_sim_domain_150.lock"]}
    assert list(locks.iterdir()) == []
