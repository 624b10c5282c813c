"""Ctrl-C on a node started alone (as `ros2 run` users stop it) ends it cleanly, every time.

Each node (and the recorder and replay CLIs) gets SIGINT TRIES times once it is up (its first
log or output line, or for a node that logs nothing at start-up, its DDS threads started), at a
varied moment after that sign. Every try must exit with status 0 and put nothing on stderr but
the node's own INFO lines (the start-up line and, for the vehicle, its timing summary exactly
once): no "publishing ... failed ... context is invalid", no "Failed to publish log message to
rosout", no "terminate called ...", no traceback. Tries run a few at a time (each process is
its own, on this run's ROS domain).
"""

from __future__ import annotations

import concurrent.futures
import os
import re
import signal
import subprocess
import tempfile
import time

import pytest

pytestmark = pytest.mark.ros

TRIES = 20
PARALLEL = 4
UP_TIMEOUT_S = 60.0
EXIT_TIMEOUT_S = 20.0

#: command -> (a stderr/stdout line that says it is up, or None: wait for its DDS threads; a
#: stderr line that must appear exactly once after SIGINT, or None; its rclpy node's name)
NODES = {
    "vehicle_node": (r"\[vehicle_node\]: vehicle ", r"\[vehicle_node\]: timing: ", "vehicle_node"),
    "brake_node": (r"\[brake_node\]: brake program: ", None, "brake_node"),
    "road_profile_node": (r"\[road_profile_node\]: road ", None, "road_profile_node"),
    "metrics_node": (None, None, "metrics_node"),
    "pitch-record": (r"^pitch-record: bag ", None, "recorder"),
    "pitch-replay": (r"^pitch-replay: .* messages on ", None, "replay"),
}
_FIXTURE_BAG = os.path.join(os.path.dirname(__file__), "..", "bags", "fixtures", "braking_short")


def _cmd(name: str, i: int) -> list[str]:
    if name == "pitch-record":
        return [name, "--output", os.path.join(tempfile.mkdtemp(prefix="pitch_sim_stop_"), f"bag{i}")]
    if name == "pitch-replay":
        return [name, _FIXTURE_BAG, "--loop"]
    return [name]
_INFO = re.compile(r"^\[INFO\] \[[0-9.]+\] \[(\w+)\]: ")
#: threads of a Python process whose rclpy node is up (Fast DDS starts several per participant)
_UP_THREADS = 6


def _threads(pid: int) -> int:
    try:
        return len(os.listdir(f"/proc/{pid}/task"))
    except OSError:
        return 0


def _wait_up(proc: subprocess.Popen, streams: tuple[list[str], ...], pattern: str | None) -> None:
    rx = re.compile(pattern) if pattern else None
    deadline = time.monotonic() + UP_TIMEOUT_S
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise AssertionError(f"exited with {proc.returncode} before it was up")
        if rx is not None and any(rx.search(line) for lines in streams for line in list(lines)):
            return
        if rx is None and _threads(proc.pid) >= _UP_THREADS:
            return
        time.sleep(0.02)  # polling a bounded wait, not a wait for the node itself
    raise TimeoutError(f"not up within {UP_TIMEOUT_S} s")


def _one_try(name: str, env: dict[str, str], i: int) -> tuple[int, list[str]]:
    """Start ``name``, SIGINT it once it is up; returns (exit status, stderr lines)."""
    up = NODES[name][0]
    proc = subprocess.Popen(_cmd(name, i), env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            stdin=subprocess.DEVNULL, text=True, start_new_session=True)
    err_lines: list[str] = []
    out_lines: list[str] = []
    reader = concurrent.futures.ThreadPoolExecutor(2)
    done = [reader.submit(lambda s=s, o=o: [o.append(line.rstrip("\n")) for line in s])
            for s, o in ((proc.stderr, err_lines), (proc.stdout, out_lines))]
    try:
        _wait_up(proc, (err_lines, out_lines), up)
        time.sleep(0.05 * (i % 7))  # a different moment of the run on each try (0..0.3 s)
        os.killpg(proc.pid, signal.SIGINT)
        rc = proc.wait(timeout=EXIT_TIMEOUT_S)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)
        for d in done:
            d.result(timeout=10)
        reader.shutdown()
    return rc, err_lines


def _bad_lines(node: str, lines: list[str]) -> list[str]:
    """Every stderr line that is not one of the node's own INFO lines."""
    bad = []
    for line in lines:
        m = _INFO.match(line)
        if not (m and m.group(1) == node):
            bad.append(line)
    return bad


@pytest.mark.parametrize("name", sorted(NODES))
def test_sigint_ends_cleanly_every_time(ros_env, name):
    _, once, node = NODES[name]
    with concurrent.futures.ThreadPoolExecutor(PARALLEL) as pool:
        results = list(pool.map(lambda i: _one_try(name, ros_env, i), range(TRIES)))
    failures = []
    for i, (rc, lines) in enumerate(results):
        why = []
        if rc != 0:
            why.append(f"exit status {rc}")
        bad = _bad_lines(node, lines)
        if bad:
            # a stop that hung past runner.STOP_GRACE_S left every thread's stack: show it all
            hung = any(line.startswith("Timeout (") for line in bad)
            why.append("stderr: " + " | ".join(bad if hung else bad[:4]))
        if once is not None and sum(bool(re.search(once, line)) for line in lines) != 1:
            why.append(f"{once!r} not exactly once")
        if why:
            failures.append(f"try {i}: " + "; ".join(why))
    print(f"{name}: {TRIES - len(failures)} of {TRIES} clean")
    assert not failures, f"{len(failures)} of {TRIES} tries not clean:\n" + "\n".join(failures)
