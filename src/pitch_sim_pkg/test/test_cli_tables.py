"""pitch-tables without ROS: bags written here from the core library, and bad inputs."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pitch_sim_pkg import bags
from pitch_sim_pkg.cli import tables
from pitch_sim_pkg.core import braking_study
from pitch_sim_pkg.core.measures import pitch_margin
from pitch_sim_pkg.core.params import vehicle

VS = "pitch_msgs_pkg/msg/VehicleStateBatch"


def _state_fields():
    cls = bags.typestore().types["pitch_msgs_pkg/msg/VehicleState"]
    return [f.name for f in dataclasses.fields(cls) if not f.name.startswith("__")]


def write_history_bag(path: Path, columns: dict, params_json: dict, batch: int = 50) -> Path:
    """A bag whose /vehicle/state_batch holds the given time histories (one sample per row)."""
    ts = bags.typestore()
    H, T = ts.types["std_msgs/msg/Header"], ts.types["builtin_interfaces/msg/Time"]
    State, Batch = ts.types["pitch_msgs_pkg/msg/VehicleState"], ts.types[VS]
    names = [f for f in _state_fields() if f != "header"]
    n = len(columns["speed"])
    with bags.BagWriter(path, params=params_json) as w:
        w.add_topic("/vehicle/state_batch", VS)
        samples = []
        for k in range(n):
            ns = k * 1_000_000
            kw = {f: 0.0 for f in names}
            kw.update(step=k, stale_inputs=0, stale_road_steps=0, stale_brake_steps=0)
            for f in names:
                if f in columns:
                    kw[f] = float(columns[f][k])
            samples.append(State(header=H(stamp=T(sec=ns // 10**9, nanosec=ns % 10**9),
                                          frame_id="sprung_cg"), **kw))
            if len(samples) == batch or k == n - 1:
                w.write("/vehicle/state_batch",
                        bags.serialize(Batch(header=samples[-1].header, samples=samples), VS), ns)
                samples = []
    return path


@pytest.fixture(scope="module")
def braking_bag(tmp_path_factory):
    p = vehicle("II", "S3")
    row, hist = braking_study.braking_row(p)
    bag = write_history_bag(tmp_path_factory.mktemp("tb") / "braking_II_S3",
                            hist.columns, {"scenario": "braking", "vehicle": p.to_dict(),
                                           "demand_time_s": 0.0})
    return bag, row


def test_braking_bag_gives_the_library_row(braking_bag, capsys):
    bag, expected = braking_bag
    assert tables.main([str(bag), "--section", "braking", "--format", "json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert len(rows) == 1
    got = rows[0]
    assert list(got) == list(expected)  # same keys, same order as pitch-study braking
    for k, v in expected.items():
        if isinstance(v, float):
            assert got[k] == pytest.approx(v, rel=1e-12, abs=0), k
        else:
            assert got[k] == v


def test_directory_of_bags_and_missing_tables_are_reported(tmp_path, capsys):
    # A ride bag: the metrics are the core's of the recorded samples after the warm-up.
    rng = np.random.default_rng(3)
    n = 3000
    cols = {k: rng.normal(size=n) for k in ("bounce_accel", "pitch_accel", "deflection_front",
                                             "deflection_rear")}
    p = vehicle("I", "S2")
    cols["tire_load_front"] = p.static_tire_front * (1 + 0.1 * rng.normal(size=n))
    cols["tire_load_rear"] = p.static_tire_rear * (1 + 0.1 * rng.normal(size=n))
    cols["speed"] = np.full(n, 70 / 3.6)
    write_history_bag(tmp_path / "runs" / "ride_I_S2", cols,
                      {"scenario": "ride", "vehicle": p.to_dict(), "road": "medium",
                       "speed_kmh": 70.0, "warmup_s": 1.0})
    assert tables.main([str(tmp_path / "runs"), "--format", "json"]) == 0
    out = capsys.readouterr()
    data = json.loads(out.out)
    assert set(data) == {"ride"}  # no tables: 74 of 75 cases missing, said on stderr
    (row,) = data["ride"]
    from pitch_sim_pkg.core.ride_measures import ride_metrics_from_samples

    sel = slice(1000, None)  # t >= 1.0 s
    m = ride_metrics_from_samples(cols["bounce_accel"][sel], cols["pitch_accel"][sel],
                                  cols["tire_load_front"][sel], cols["tire_load_rear"][sel],
                                  cols["deflection_front"][sel], cols["deflection_rear"][sel], p)
    assert row["rms_vertical"] == pytest.approx(m["rms_vertical"], rel=1e-12)
    assert row["dlc_rear"] == pytest.approx(m["dlc_rear"], rel=1e-12)
    assert (row["config"], row["tuning"], row["road"], row["speed_kmh"]) == ("I", "S2", "medium", 70.0)
    assert "configuration I tuning S2: missing 14 of 15 cases" in out.err
    assert "configuration I tuning S1: missing all 15 cases" in out.err


def test_graph_ride_window_is_the_metrics_warmup_to_the_vehicle_duration():
    # pitch-graph --study-road stores metrics_node.warmup_s and the vehicle's whole duration.
    stored = {"scenario": "ride", "mode": "lockstep",
              "params": {"vehicle_node": {"config": "I", "tuning": "S1", "initial_speed_kmh": 70.0,
                                          "duration_s": 7.0},
                         "road_profile_node": {"road": "B"}, "metrics_node": {"warmup_s": 5.0}}}
    info = bags.BagInfo(path=Path("x"), mcap_path=Path("x"), topics={}, counts={}, params=stored,
                        received=None, start_ns=0, end_ns=0, has_metadata_yaml=False)
    spec = tables.run_spec(info)
    assert (spec.warmup_s, spec.duration_s, spec.road, spec.speed_kmh) == (5.0, 2.0, "medium", 70.0)
    del stored["params"]["metrics_node"]  # no warm-up: the whole run is measured
    spec = tables.run_spec(info)
    assert (spec.warmup_s, spec.duration_s) == (0.0, 7.0)


def test_graph_run_spec_takes_the_nodes_defaults_for_what_the_scenario_does_not_set():
    """The braking scenario writes only what it chooses (end, duration, ...): the speed, the road,
    the demand and the vehicle are the nodes' defaults; a pitch margin that was set is applied."""
    stored = {"scenario": "braking", "mode": "lockstep",
              "params": {"vehicle_node": {"end": "stop", "pitch_margin": 0.1}, "road_profile_node": {}}}
    info = bags.BagInfo(path=Path("x"), mcap_path=Path("x"), topics={}, counts={}, params=stored,
                        received=None, start_ns=0, end_ns=0, has_metadata_yaml=False)
    spec = tables.run_spec(info)
    assert (spec.scenario, spec.speed_kmh, spec.road, spec.demand_time_s) == ("braking", 100.0, "flat", 0.0)
    p = spec.params
    assert (p.config, p.D) == ("I", vehicle("I", "S1").D)
    assert float(pitch_margin(p.ksf, p.ksr, p.D)) == pytest.approx(0.1, abs=1e-12)


def test_tables_need_complete_cases():
    from pitch_sim_pkg.core.study import SPEEDS_KMH, tables_rows
    from pitch_sim_pkg.core.road import PAPER_ROADS

    rows = [{"config": "III", "tuning": t, "road": r, "speed_kmh": v, "rms_vertical": 1.0 + i,
             "rms_pitch_accel": 2.0, "dlc_front": 0.1, "dlc_rear": 0.2, "travel_front": 0.01,
             "travel_rear": 0.02}
            for i, t in enumerate(("S1", "S2", "S3", "S4", "S5"))
            for r in PAPER_ROADS for v in SPEEDS_KMH]
    full, missing = tables.tables_from_rows(rows)
    assert missing == [] and len(full) == 5
    assert full == tables_rows(rows)
    assert [r["nca_vertical"] for r in full] == pytest.approx([1, 2, 3, 4, 5])
    partial, missing = tables.tables_from_rows(rows[1:])  # one S1 case gone
    assert [r["tuning"] for r in partial] == []
    assert any("tuning S1: missing 1 of 15" in m for m in missing)


# ------------------------------ bad input: one line, exit 2 ------------------------------

def _run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pitch_sim_pkg.cli.tables", *args],
                          capture_output=True, text=True, timeout=60)


def _assert_one_line_exit_2(done: subprocess.CompletedProcess, pattern: str) -> None:
    assert done.returncode == 2, (done.stdout, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert "Traceback" not in done.stderr
    assert pattern in lines[0], lines[0]


def test_non_bag_path(tmp_path):
    (tmp_path / "notes.txt").write_text("not a bag\n")
    _assert_one_line_exit_2(_run_cli(str(tmp_path / "notes.txt")), "not an MCAP file")
    _assert_one_line_exit_2(_run_cli(str(tmp_path / "missing")), "no such file or directory")
    (tmp_path / "emptydir").mkdir()
    _assert_one_line_exit_2(_run_cli(str(tmp_path / "emptydir")), "no bag in this directory")


def test_empty_file(tmp_path):
    (tmp_path / "empty.mcap").write_bytes(b"")
    _assert_one_line_exit_2(_run_cli(str(tmp_path / "empty.mcap")), "empty file")


def test_truncated_file(braking_bag, tmp_path):
    bag, _ = braking_bag
    data = bags.mcap_file_of(bag).read_bytes()
    cut = tmp_path / "cut"
    cut.mkdir()
    (cut / "cut_0.mcap").write_bytes(data[: len(data) // 2])
    _assert_one_line_exit_2(_run_cli(str(cut)), "truncated")


def test_foreign_bag(tmp_path):
    ts = bags.typestore()
    with bags.BagWriter(tmp_path / "other") as w:
        w.add_topic("/chatter", "std_msgs/msg/String")
        w.write("/chatter", bags.serialize(ts.types["std_msgs/msg/String"](data="x"),
                                           "std_msgs/msg/String"), 1)
    _assert_one_line_exit_2(_run_cli(str(tmp_path / "other")), "not a pitch_sim bag")


def test_bag_without_run_parameters(braking_bag, tmp_path):
    bag, _ = braking_bag
    table = bags.vehicle_states(bag)
    write_history_bag(tmp_path / "noparams", {k: table[k] for k in ("speed", "pitch")}, {})
    _assert_one_line_exit_2(_run_cli(str(tmp_path / "noparams")), "no run parameters")


def test_bad_format_is_a_usage_error(braking_bag):
    bag, _ = braking_bag
    done = _run_cli(str(bag), "--format", "xml")
    assert done.returncode == 2 and "invalid choice" in done.stderr


# ------------------------------ the fixtures in bags/fixtures ------------------------------
FIXTURES = Path(__file__).resolve().parents[3] / "bags" / "fixtures"


@pytest.mark.skipif(not FIXTURES.is_dir(), reason="bags/fixtures not in this tree")
def test_fixture_bags():
    info = bags.validate(FIXTURES / "braking_short")  # 0.1 s of a lockstep graph run
    assert info.params["note"] == "fixture" and info.params["mode"] == "lockstep"
    # 101 samples (steps 0 .. 100): every one on /sprung/pitch, in batches of 50 (50, 50, 1)
    assert info.counts["/sprung/pitch"] == 101 and info.counts["/vehicle/state_batch"] == 3
    assert bags.vehicle_states(FIXTURES / "braking_short").rows == 101
    _assert_one_line_exit_2(_run_cli(str(FIXTURES / "foreign")), "not a pitch_sim bag")
    _assert_one_line_exit_2(_run_cli(str(FIXTURES / "truncated")), "truncated")


@pytest.mark.skipif(not FIXTURES.is_dir(), reason="bags/fixtures not in this tree")
def test_the_readmes_command_on_the_shipped_fixtures(capsys):
    """`pitch-tables bags/` on a fresh clone: the braking fixture tabled (a 0.1 s graph run that
    ended at its duration: complete, no stop yet), the foreign and truncated ones named on stderr
    with their reason, exit 0."""
    assert tables.main([str(FIXTURES), "--format", "json"]) == 0
    out = capsys.readouterr()
    (row,) = json.loads(out.out)["braking"]
    assert row["config"] == "I" and "partial" not in row and row["stop_time"] is None
    err = out.err.splitlines()
    assert any(ln.startswith("pitch-tables: skipped ") and "foreign" in ln and "not a pitch_sim bag" in ln
               for ln in err), err
    assert any("skipped " in ln and "truncated" in ln and "pitch-record --repair" in ln for ln in err), err
    assert not any("braking_short: partial run" in ln for ln in err), err


def _ride_bag(path: Path, n: int, duration_s: float, config="I", tuning="S1") -> Path:
    rng = np.random.default_rng(5)
    p = vehicle(config, tuning)
    cols = {k: rng.normal(size=n) for k in ("bounce_accel", "pitch_accel", "deflection_front",
                                             "deflection_rear")}
    cols["tire_load_front"] = np.full(n, p.static_tire_front)
    cols["tire_load_rear"] = np.full(n, p.static_tire_rear)
    cols["speed"] = np.full(n, 70 / 3.6)
    return write_history_bag(path, cols, {"scenario": "ride", "vehicle": p.to_dict(), "road": "medium",
                                          "speed_kmh": 70.0, "warmup_s": 0.5, "duration_s": duration_s})


def test_a_partial_run_is_flagged_and_never_tabled_as_complete(tmp_path, capsys):
    # 1.5 s of samples of a run meant to measure 0.5 + 2.0 s: it stopped part-way
    _ride_bag(tmp_path / "runs" / "partial", 1500, 2.0)
    (tmp_path / "runs" / "junk").mkdir()
    (tmp_path / "runs" / "junk" / "x.mcap").write_bytes(b"not mcap" * 10)
    assert tables.main([str(tmp_path / "runs"), "--format", "json"]) == 0
    out = capsys.readouterr()
    (row,) = json.loads(out.out)["ride"]
    assert row["partial"] == "the run ends at 1.499 s of its 2.5 s"
    assert "partial run (the run ends at 1.499 s of its 2.5 s)" in out.err
    assert "skipped " in out.err and "x.mcap" in out.err
    # the same case complete: it wins over the partial one, and only it is unflagged
    _ride_bag(tmp_path / "runs" / "complete", 2501, 2.0)
    assert tables.main([str(tmp_path / "runs"), "--format", "json"]) == 0
    (row,) = json.loads(capsys.readouterr().out)["ride"]
    assert "partial" not in row


def test_a_partial_row_is_no_case_of_tables_4_to_6():
    full = [{"config": "I", "tuning": "S1", "road": r, "speed_kmh": float(v)}
            for r in tables.PAPER_ROADS for v in tables.SPEEDS_KMH]
    full[0]["partial"] = "the run ends at 1 s of its 120 s"
    _, missing = tables.tables_from_rows(full)
    assert any("missing 1 of 15 cases" in m for m in missing), missing


def test_no_readable_bag_is_exit_2_naming_each(tmp_path):
    for name in ("a", "b"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "x.mcap").write_bytes(b"not mcap" * 10)
    done = _run_cli(str(tmp_path))
    assert done.returncode == 2 and "Traceback" not in done.stderr
    line, = [ln for ln in done.stderr.splitlines() if ln.strip()]
    assert "no bag could be tabled (2 skipped)" in line and "/a/x.mcap" in line and "/b/x.mcap" in line
