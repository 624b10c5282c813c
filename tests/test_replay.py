"""pitch-replay of a recorded run into a fresh metrics_node reproduces the live run's metrics."""

from __future__ import annotations

import json
import math
import subprocess

import pytest

from pitch_sim_pkg import bags
from procs import RosProcess
from pitch_sim_pkg.contract.qos import REPLAY_DEPTH
from pitch_sim_pkg.contract.topics import CLOCK_TOPIC, METRICS_TOPIC, STATE_BATCH_TOPIC

pytestmark = pytest.mark.ros


def _flat(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        elif isinstance(v, list):
            out.update({f"{prefix}{k}[{i}]": x for i, x in enumerate(v)})
        else:
            out[f"{prefix}{k}"] = v
    return out


def test_replay_into_metrics_node_reproduces_live_metrics(ros_env, tmp_path, braking_lockstep_run):
    bag, live = braking_lockstep_run  # pitch-graph braking --mode lockstep, recorded
    info = bags.validate(bag)
    mparams = info.params["params"]["metrics_node"]

    replayed_json = tmp_path / "replayed.json"
    cmd = ["metrics_node", "--ros-args", "-r", f"{METRICS_TOPIC}:=/metrics/replayed",
           "-p", f"summary_json:={replayed_json}", "-p", "use_sim_time:=true"]
    for name in ("window_s", "publish_rate_hz", "stop_speed_mps", "pitch_source"):
        if name in mparams:
            cmd += ["-p", f"{name}:={mparams[name]}"]
    with RosProcess(cmd, env=ros_env, stop_timeout_s=20) as metrics:
        # metrics_node's inputs only: the batches (the brake demand time is on every sample)
        # and /clock; --wait-subscribers then waits for metrics_node, not its 10 s for a
        # /brake/command reader that never comes. 4x as recorded: the metrics follow the sample
        # stamps, not /clock or the wall clock, and no batch can be dropped however late
        # metrics_node reads: fewer than the reliable writer's history (REPLAY_DEPTH) and its
        # reader's (2000).
        assert bags.validate(bag).counts[STATE_BATCH_TOPIC] < REPLAY_DEPTH
        play = subprocess.run(["pitch-replay", str(bag), "--topics", STATE_BATCH_TOPIC,
                               CLOCK_TOPIC, "--wait-subscribers", "--rate", "4"],
                              env=ros_env, capture_output=True, text=True, timeout=180)
        assert play.returncode == 0, play.stderr
        assert metrics.stop() == 0, metrics.output
    replayed = json.loads(replayed_json.read_text())
    a, b = _flat(live["metrics"]), _flat(replayed)
    assert a.keys() == b.keys()
    checked = 0
    for k, v in a.items():
        if isinstance(v, float) and math.isfinite(v):
            assert b[k] == pytest.approx(v, rel=1e-12, abs=1e-15), k
            checked += 1
        else:
            assert b[k] == v, k
    assert checked > 10
    assert replayed["samples_missed"] == 0
    assert replayed["braking"]["peak_pitch"] > 0.01  # a real stop was measured


def test_replay_rejects_bad_bags(ros_env, tmp_path):
    (tmp_path / "empty.mcap").write_bytes(b"")
    (tmp_path / "text.mcap").write_text("hello\n")
    for target, words in [(tmp_path / "missing", "no such file"),
                          (tmp_path / "empty.mcap", "empty file"),
                          (tmp_path / "text.mcap", "not an MCAP file")]:
        done = subprocess.run(["pitch-replay", str(target)], env=ros_env, capture_output=True,
                              text=True, timeout=60)
        assert done.returncode == 2, done.stderr
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and words in lines[0], done.stderr
