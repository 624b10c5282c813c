"""Fixtures for integration tests that start real ROS 2 processes over DDS.

Every test run takes its own ROS_DOMAIN_ID (held by a lock file, so concurrent runs on one
machine never share a domain) and keeps discovery on the loopback interface.
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest

from pitch_sim_pkg.domain_lock import claim_domain
from procs import RosProcess

__all__ = ["RosProcess"]  # re-exported for tests


@pytest.fixture(scope="session")
def ros_domain() -> int:
    domain, lock = claim_domain()
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    # Discovery stays on this machine (no multicast onto the network).
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    yield domain
    lock.close()


def child_env(ros_domain: int) -> dict[str, str]:
    """Environment for a child ROS process: this run's domain, unbuffered Python output."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(ros_domain)
    env["PYTHONUNBUFFERED"] = "1"
    env["RCUTILS_COLORIZED_OUTPUT"] = "0"
    return env


@pytest.fixture
def ros_env(ros_domain: int) -> dict[str, str]:
    return child_env(ros_domain)


@pytest.fixture(scope="session")
def braking_lockstep_run(tmp_path_factory, ros_domain: int) -> tuple[Path, dict]:
    """One ``pitch-graph braking --mode lockstep`` run (the default recording, --summary-json)
    for the tests that only read its bag and summary (test_bag_arrays, test_bag_contents,
    test_metrics_node, test_replay, test_tables_from_bags): (bag, summary). The bag directory
    holds that one bag."""
    d = tmp_path_factory.mktemp("braking_lockstep")
    summary = d / "live.json"
    done = subprocess.run(["pitch-graph", "braking", "--mode", "lockstep", "--bag-dir", str(d / "bags"),
                           "--summary-json", str(summary), "--run-dir", str(d / "run"), "--quiet"],
                          env=child_env(ros_domain), capture_output=True, text=True, timeout=240)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    live = json.loads(summary.read_text())
    return Path(live["bag"]), live


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """Keep each phase's report on the test item (``item.rep_setup/rep_call/rep_teardown``), so
    a fixture can see whether its test passed (the fault suite's JSON report)."""
    outcome = yield
    rep = outcome.get_result()
    setattr(item, f"rep_{rep.when}", rep)


@pytest.fixture(scope="session")
def braking_lockstep_listened(tmp_path_factory, ros_domain: int) -> tuple[dict, dict]:
    """One ``pitch-graph braking --mode lockstep --no-record`` run with metrics_node's pitch from
    /sprung/pitch (pitch_source = topic) and a declared lockstep consumer (test_listener, its own
    process) listening to /sprung/pitch: (summary, the listener's samples), for test_graph (every
    sample and the metrics equal the library's) and test_metrics_node (the topic source gives the
    batch source's summary)."""
    from graph_helpers import listener_cmd, load

    d = tmp_path_factory.mktemp("braking_listened")
    out, summary = d / "pitch.json", d / "summary.json"
    env = child_env(ros_domain)
    cmd = ["pitch-graph", "braking", "--mode", "lockstep", "--no-record", "--quiet",
           "--set", "vehicle_node.consumers=metrics_node,test_listener",
           "--set", "metrics_node.pitch_source=topic",
           "--summary-json", str(summary), "--run-dir", str(d / "run")]
    with RosProcess(listener_cmd(str(out), "--qos", "consumer", "--consumer", "test_listener"),
                    env=env) as listener:
        with RosProcess(cmd, env=env) as graph:
            assert graph.wait(timeout_s=120) == 0, graph.output[-3000:]
        listener.stop()
    return json.loads(summary.read_text()), load(str(out))
