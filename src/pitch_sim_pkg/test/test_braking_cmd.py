"""``pitch-study braking``: the subcommand registered on a plain argparse parser."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

import pytest

from pitch_sim_pkg.cli import braking_cmd
from pitch_sim_pkg.output import UsageError
from pitch_sim_pkg.core.brake_actuation import BrakeActuation
from pitch_sim_pkg.core.params import ParameterError, save_yaml, vehicle

KEYS = ("config", "tuning", "psr", "pm", "peak_pitch", "peak_travel", "travel_front", "travel_rear",
        "max_decel", "stop_time", "stop_distance")


def parse(argv):
    parser = argparse.ArgumentParser(prog="pitch-study")
    braking_cmd.add_parser(parser.add_subparsers(dest="command", required=True))
    return parser.parse_args(["braking", *argv])


def run(argv, capsys):
    args = parse(argv)
    assert args.func(args) == 0
    return capsys.readouterr().out


def test_json_one_pair(capsys):
    out = run(["--config", "II", "--tuning", "S3", "--format", "json"], capsys)
    rows = json.loads(out)
    assert len(rows) == 1 and rows[0]["config"] == "II" and rows[0]["tuning"] == "S3"
    assert all(k in rows[0] for k in KEYS)
    assert 0.01 < rows[0]["peak_pitch"] < 0.05


def test_selection_and_formats(capsys):
    out = run(["--config", "III", "--format", "csv", "--speed-kmh", "60"], capsys)
    lines = out.strip().splitlines()
    assert lines[0].split(",")[:4] == ["config", "tuning", "psr", "pm"] and len(lines) == 6
    out = run(["--tuning", "S1", "--format", "markdown", "--pressure-kpa", "100"], capsys)
    assert out.count("| I |") == 1 and "100 kPa" in out


def test_options_change_the_result(capsys):
    base = json.loads(run(["--config", "I", "--tuning", "S1", "--format", "json"], capsys))[0]
    grav = json.loads(run(["--config", "I", "--tuning", "S1", "--format", "json", "--gravity-term"], capsys))[0]
    late = json.loads(run(["--config", "I", "--tuning", "S1", "--format", "json", "--demand-time-s", "2"], capsys))[0]
    assert grav["stop_time"] > base["stop_time"]
    assert late["stop_time"] == pytest.approx(base["stop_time"], rel=1e-12)  # from the demand: measured equal


def test_vehicle_file(tmp_path, capsys):
    path = tmp_path / "truck.yaml"
    save_yaml(vehicle("I", "S2", h=1.2), str(path))
    rows = json.loads(run(["--vehicle", str(path), "--format", "json"], capsys))
    assert len(rows) == 1 and rows[0]["tuning"] == "S2"


def test_plot(tmp_path, capsys):
    run(["--config", "I", "--tuning", "S1", "--plot", str(tmp_path / "plots")], capsys)
    for name in ("braking_histories.png", "braking_fig12.png"):
        f = tmp_path / "plots" / name
        assert f.stat().st_size > 10000 and f.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("argv, exc, word", [
    (["--speed-kmh", "0"], UsageError, "--speed-kmh"),
    (["--speed-kmh", "-5"], UsageError, "--speed-kmh"),
    # once a NaN stop time with exit 0
    (["--speed-kmh", "1e9"], UsageError, r"--speed-kmh: speed = 1e\+09 km/h is out of range: must be in \(0, 300\]"),
    (["--speed-kmh", "nan"], UsageError, r"speed = nan km/h is out of range"),
    (["--pressure-kpa", "-1"], ParameterError, "pressure"),
    (["--pressure-kpa", "nan"], ParameterError, "pressure"),
    (["--demand-time-s", "-1"], ParameterError, "demand_time_s"),
    (["--vehicle", "/nonexistent.yaml"], ParameterError, "cannot read"),
    (["--vehicle", "x.yaml", "--config", "I"], UsageError, "--vehicle"),
])
def test_bad_input(argv, exc, word):
    args = parse(argv)
    with pytest.raises(exc, match=word):
        args.func(args)


def test_bad_choice_exits_2():
    with pytest.raises(SystemExit) as err:
        parse(["--config", "IV"])
    assert err.value.code == 2


def test_standalone_error_is_one_line_exit_2():
    r = subprocess.run([sys.executable, "-m", "pitch_sim_pkg.cli.braking_cmd", "braking", "--speed-kmh", "-1"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and r.stdout == ""
    assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr


def test_brake_program_defaults_are_the_cores():
    assert braking_cmd.brake_program(parse([])) == BrakeActuation()


def test_brake_program_options_change_the_stop_as_the_program_says(capsys):
    """A longer reaction + lag coasts at the initial speed that much longer (no brake torque,
    level road): the stop distance grows by V·Δt. Gain × pressure is what sets the torque: twice
    the gain at half the pressure is the same stop."""
    one = ["--config", "I", "--tuning", "S1", "--format", "json"]
    base = json.loads(run(one, capsys))[0]
    late = json.loads(run(one + ["--reaction-lag-s", "1.25"], capsys))[0]
    assert late["stop_distance"] - base["stop_distance"] == pytest.approx(100 / 3.6 * 0.5, rel=2e-3)
    same = json.loads(run(one + ["--torque-gain", str(2 * 98.2), "--pressure-kpa", "86"], capsys))[0]
    assert same["stop_distance"] == pytest.approx(base["stop_distance"], rel=1e-9)
    slow = json.loads(run(one + ["--rise-time-s", "1.0"], capsys))[0]
    assert slow["stop_distance"] > base["stop_distance"]


@pytest.mark.parametrize("argv, word", [
    (["--reaction-lag-s", "-0.1"], "--reaction-lag-s: reaction_lag_s = -0.1 s is out of range"),
    (["--rise-time-s", "0"], "--rise-time-s: rise_time_s = 0 s is out of range: must be > 0"),
    (["--torque-gain", "nan"], "--torque-gain: torque_gain_nm_per_kpa = nan"),
    (["--pressure-kpa", "inf"], "--pressure-kpa: target_pressure_kpa = inf kPa is out of range")])
def test_bad_brake_program_exits_2_with_one_line(argv, word):
    r = subprocess.run([sys.executable, "-m", "pitch_sim_pkg.cli.braking_cmd", "braking",
                        "--config", "I", "--tuning", "S1", *argv],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and r.stdout == ""
    assert len(r.stderr.strip().splitlines()) == 1 and word in r.stderr, r.stderr
