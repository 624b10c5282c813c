"""End to end: record scenarios through the real node graph (lockstep), then pitch-tables on the
bags gives the library's numbers (pitch-study's) to 1e-9 relative."""

from __future__ import annotations

import fcntl
import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

from pitch_sim_pkg import bags
from pitch_sim_pkg.cli import run_cmd
from pitch_sim_pkg.cli import study as study_cli
from pitch_sim_pkg.domain_lock import lock_path
from pitch_sim_pkg.core import study
from pitch_sim_pkg.core.params import vehicle
from procs import RosProcess
from pitch_sim_pkg.contract.topics import ROAD_TOPIC, STATE_BATCH_TOPIC
from pitch_sim_pkg.contract.road_segments import road_from_segments

pytestmark = pytest.mark.ros

REL = 1e-9


def _tables(bag: Path, section: str) -> list[dict]:
    done = subprocess.run(["pitch-tables", str(bag), "--section", section, "--format", "json"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def _study_rows(capsys, *argv: str) -> list[dict]:
    """pitch-study's JSON rows, the expected values: its main() in this process (no Python start
    and scipy/Dask imports per call; the installed command is run by test_cli_study and the
    fault suite)."""
    capsys.readouterr()
    rc = study_cli.main([*argv, "--format", "json"])
    out = capsys.readouterr()
    assert rc == 0, out.err
    return json.loads(out.out)


def _study_braking(capsys, config: str, tuning: str) -> dict:
    """pitch-study braking's row for one pair."""
    (row,) = _study_rows(capsys, "braking", "--config", config, "--tuning", tuning)
    return row


def _assert_rows_equal(got: dict, expected: dict, keys) -> None:
    for k in keys:
        e, g = expected[k], got[k]
        if isinstance(e, float):
            assert g == pytest.approx(e, rel=REL, abs=1e-300), f"{k}: {g!r} vs {e!r}"
        else:
            assert g == e, k


def test_braking_bag_gives_pitch_study_braking(braking_lockstep_run, capsys):
    bag, _ = braking_lockstep_run  # pitch-graph braking --mode lockstep (shared with test_replay)
    assert [p for p in bag.parent.iterdir() if p.is_dir()] == [bag]
    assert bag.name.startswith("braking_I_S1_flat_100kmh_")
    info = bags.validate(bag)
    assert info.params["scenario"] == "braking"  # the bag says what produced it
    (got,) = _tables(bag, "braking")
    expected = _study_braking(capsys, "I", "S1")
    _assert_rows_equal(got, expected, expected.keys())
    # nothing lost on the way: counts received = published on every topic
    summary = json.loads(bags.read_metadata_yaml(bag)["custom_data"]["pitch_sim.record_summary"])
    assert summary[STATE_BATCH_TOPIC]["lost"] == 0, summary
    assert "/sprung/pitch" in summary  # every bag holds it (issue 12)
    for topic, s in summary.items():
        assert s["lost"] == 0, (topic, s)


def test_short_ride_bag_gives_the_pitch_study_ride_row(ros_env, tmp_path, capsys):
    # One ride case through the graph, as a user regenerates Tables 4-6 from bags: the study's
    # road (seed, period V * record_s) and warm-up for (medium, 70 km/h): neither the first road
    # nor the first speed, so the case's own seed (2008 + 100 * 1 + 2) is what is tested. A 2 s
    # record after the study's 5 s warm-up keeps it short.
    case = ["--config", "I", "--tuning", "S1", "--road", "medium", "--speed-kmh", "70",
            "--record-s", "2"]
    with RosProcess(["pitch-study", "run", "--through-graph", "ride", *case, "--bag-dir",
                     str(tmp_path), "--format", "json"], env=ros_env) as run:
        assert run.wait(timeout_s=180) == 0, run.output[-3000:]
    (bag,) = [p for p in tmp_path.iterdir() if p.is_dir()]
    assert bag.name.startswith("ride_I_S1_medium_70kmh_lockstep_")
    (got,) = _tables(bag, "ride")
    (expected,) = _study_rows(capsys, "ride", "--method", "time", *case)
    assert expected["config"] == "I" and expected["road"] == "medium"
    _assert_rows_equal(got, expected, expected.keys())
    # the road node published the library's samples of that case (bit for bit)
    segs = [bags.deserialize(d, ty) for _, ty, _, d in bags.iter_raw(bag, [ROAD_TOPIC])]
    road = road_from_segments(segs)
    p = vehicle("I", "S1")
    lib = study.study_roads(["medium"], [70.0], p.wheelbase, 2.0, study.WARMUP_S)[("medium", 70.0)]
    assert road.seed == lib.seed == study.DEFAULT_SEED + 102
    assert road.spacing == lib.spacing
    assert np.array_equal(road.elevation[:lib.elevation.size], lib.elevation)


def _unheld_locks(skip: set[str]) -> list[str]:
    """Lock files of pitch-study run's domains not in ``skip`` that nobody holds: left behind."""
    out = []
    for domain in run_cmd.DOMAIN_RANGE:
        path = lock_path(domain)
        if path in skip:
            continue
        try:
            fd = os.open(path, os.O_RDWR)  # never created here
        except FileNotFoundError:
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            out.append(path)  # we got it: no process holds it
        except OSError:
            pass  # another run's, held
        finally:
            os.close(fd)
    return out


def test_through_graph_rows_do_not_depend_on_the_engine(ros_env, tmp_path):
    """pitch-study run on the Dask engine: serially in-process and on an embedded cluster of two
    workers (two graphs at once, each on its own domain), the same rows in case order; neither
    leaves a domain lock file behind."""
    existing = {lock_path(d) for d in run_cmd.DOMAIN_RANGE if os.path.exists(lock_path(d))}
    def rows(scheduler_args: list[str], sub: str) -> list[dict]:
        cmd = ["pitch-study", "run", "--through-graph", "braking", "--config", "I", "--tuning",
               "S1", "S3", "--speed-kmh", "30", "--bag-dir", str(tmp_path / sub), "--format", "json",
               *scheduler_args]  # 30 km/h: stops shorter than the default 100
        done = subprocess.run(cmd, env=ros_env, capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr[-3000:]
        return json.loads(done.stdout)

    serial = rows(["--scheduler", "none"], "serial")
    cluster = rows(["--jobs", "2"], "cluster")
    assert [r["tuning"] for r in serial] == ["S1", "S3"]
    assert serial == cluster
    assert _unheld_locks(existing) == []
