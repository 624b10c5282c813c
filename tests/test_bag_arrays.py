"""cdr_arrays on bags the real graph records (lockstep with every topic, and realtime): every
topic it lays out equals rosbags' reading exactly, and the vehicle states are the same through
both paths. (The unit tests cover the fixtures and synthetic layouts.)"""

import subprocess
from pathlib import Path

import numpy as np
import pytest

from pitch_sim_pkg import bags
from pitch_sim_pkg.bags import cdr_arrays
from procs import temp_dir

pytestmark = pytest.mark.ros


def assert_same_columns(got: dict, ref: dict) -> None:
    """Same keys in order, dtypes and bits (NaN included)."""
    assert list(got) == list(ref)
    for k in ref:
        assert got[k].dtype == ref[k].dtype and got[k].tobytes() == ref[k].tobytes(), k


def _record(ros_env, *args: str) -> Path:
    bag_dir = Path(temp_dir("bag_arrays_"))
    done = subprocess.run(["pitch-graph", *args, "--bag-dir", str(bag_dir), "--quiet"],
                          env=ros_env, capture_output=True, text=True, timeout=240)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    (bag,) = [p for p in bag_dir.iterdir() if p.is_dir()]
    return bag


@pytest.mark.parametrize("args", [
    None,  # pitch-graph braking --mode lockstep, the default: every topic, /sprung/pitch included
    ("ride", "--mode", "realtime", "--duration-s", "2"),
], ids=["lockstep-braking-every-topic", "realtime-ride"])
def test_recorded_bag_reads_the_same_as_rosbags(ros_env, args, monkeypatch, request):
    if args is None:  # that run is shared with other tests (conftest.braking_lockstep_run)
        bag, _ = request.getfixturevalue("braking_lockstep_run")
    else:
        bag = _record(ros_env, *args)
    info = bags.inspect(bag)
    decoded = []
    for topic in sorted(info.topics):
        got = cdr_arrays.read_columns(bags.mcap_file_of(bag), topic)
        if got is None:
            continue  # arrays/sequences (road profile, metrics): rosbags reads them
        assert_same_columns(got, bags.read_topics(bag, [topic])[topic])
        decoded.append(topic)
    assert {"/sprung/pitch", "/vehicle/state_batch", "/vehicle/state", "/clock"} <= set(decoded), decoded
    fast = bags.vehicle_states(bag)
    monkeypatch.setattr(cdr_arrays, "read_columns", lambda *a: None)
    assert_same_columns(dict(fast), dict(bags.vehicle_states(bag)))
    assert fast.rows > 1000 and np.all(np.diff(fast["step"]) == 1)
