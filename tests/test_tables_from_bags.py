"""End to end: record scenarios through the real node graph (lockstep), then pitch-tables on the
bags gives the library's numbers (pitch-study's) to 1e-9 relative."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

from pitch_sim_pkg import bags
from pitch_sim_pkg.core import braking_study
from pitch_sim_pkg.core.params import vehicle
from pitch_sim_pkg.core.ride_measures import ride_metrics_from_rms
from pitch_sim_pkg.core.ride_sim import simulate_batch
from pitch_sim_pkg.nodes import conversions as cv

REL = 1e-9


def _graph(ros_env, bag_dir: Path, *args: str) -> Path:
    done = subprocess.run(["pitch-graph", *args, "--mode", "lockstep", "--bag-dir", str(bag_dir),
                           "--quiet"], env=ros_env, capture_output=True, text=True, timeout=240)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    found = [p for p in bag_dir.iterdir() if p.is_dir()]
    assert len(found) == 1, found
    return found[0]


def _tables(bag: Path, section: str) -> list[dict]:
    done = subprocess.run(["pitch-tables", str(bag), "--section", section, "--format", "json"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def _study_braking(config: str, tuning: str) -> dict:
    """pitch-study braking's row for one pair (the command when it exists, else its function)."""
    if importlib.util.find_spec("pitch_sim_pkg.cli.study") is not None:
        done = subprocess.run(["pitch-study", "braking", "--config", config, "--tuning", tuning,
                               "--format", "json"], capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr
        (row,) = json.loads(done.stdout)
        return row
    row, _ = braking_study.braking_row(vehicle(config, tuning))
    return row


def _assert_rows_equal(got: dict, expected: dict, keys) -> None:
    for k in keys:
        e, g = expected[k], got[k]
        if isinstance(e, float):
            assert g == pytest.approx(e, rel=REL, abs=1e-300), f"{k}: {g!r} vs {e!r}"
        else:
            assert g == e, k


def test_braking_bag_gives_pitch_study_braking(ros_env, tmp_path):
    bag = _graph(ros_env, tmp_path, "braking")
    assert bag.name.startswith("braking_I_S1_flat_100kmh_")
    info = bags.validate(bag)
    assert info.params["scenario"] == "braking"  # the bag says what produced it
    (got,) = _tables(bag, "braking")
    expected = _study_braking("I", "S1")
    _assert_rows_equal(got, expected, expected.keys())
    # nothing lost on the way: counts received = published on the flow-controlled topics
    summary = json.loads(bags.read_metadata_yaml(bag)["custom_data"]["pitch_sim.record_summary"])
    assert summary[cv.STATE_BATCH_TOPIC]["lost"] == 0, summary
    for topic, s in summary.items():  # /sprung/pitch only with pitch-graph --record-pitch
        assert s["lost"] == 0, (topic, s)


def test_short_ride_bag_gives_the_library_ride_row(ros_env, tmp_path):
    bag = _graph(ros_env, tmp_path, "ride", "--duration-s", "2")
    (got,) = _tables(bag, "ride")
    # The reference: the library's time-domain simulation (pitch-study ride --method time's
    # simulate_batch) of the same vehicle, speed and road; the road is the one the road node
    # published, read back from the bag.
    segs = [bags.deserialize(d, ty) for _, ty, _, d in bags.iter_raw(bag, [cv.ROAD_TOPIC])]
    road = cv.road_from_segments(segs)
    p = vehicle("I", "S1")
    rms = simulate_batch([p], [70.0 / 3.6], [road], 2.0).rms[0]
    expected = ride_metrics_from_rms(rms, p)
    assert (got["config"], got["tuning"], got["road"], got["speed_kmh"]) == ("I", "S1", "medium", 70.0)
    _assert_rows_equal(got, expected, ("rms_vertical", "rms_pitch_accel", "dlc_front",
                                       "dlc_rear", "travel_front", "travel_rear"))
    for i, v in enumerate(expected["rms_vertical_points"]):
        assert got[f"rms_point_{i}"] == pytest.approx(v, rel=REL)
