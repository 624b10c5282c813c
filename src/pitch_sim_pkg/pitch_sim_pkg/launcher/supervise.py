"""pitch-graph's process supervision: node processes, dying with the launcher, CPU affinity,
the stop order."""

from __future__ import annotations

import math
import os
import shutil
import re
import signal
import subprocess
import sys
import threading
import time
from typing import Any, Callable

from pitch_sim_pkg.nodes.pacing import CPU_NONE, resolve_cpu
from pitch_sim_pkg.output import UsageError
from pitch_sim_pkg.procutil import die_with_parent

# Stop order, stage by stage: the vehicle first (so the consumers see its last sample), then the
# other nodes together (none waits for another), the recorder last (it records their last words).
STOP_STAGES = (("vehicle_node",), ("brake_node", "road_profile_node", "metrics_node", "pitch-foxglove"),
               ("recorder",))
STOP_ORDER = tuple(name for stage in STOP_STAGES for name in stage)


def executable(name: str) -> list[str]:
    exe = shutil.which(name)
    if exe:
        return [exe]
    module = {"pitch-record": "pitch_sim_pkg.nodes.recorder_node",
              "pitch-foxglove": "pitch_sim_pkg.nodes.foxglove_node"}.get(name, f"pitch_sim_pkg.nodes.{name}")
    return [sys.executable, "-m", module]



def wait_for_line(child: Child, pattern: str, timeout_s: float) -> re.Match:
    """Block until ``child`` prints a line matching ``pattern`` (a server child says it is up),
    bounded; raises UsageError with the child's last line if it exits first or time runs out."""
    regex = re.compile(pattern)
    deadline = time.monotonic() + timeout_s
    seen = 0
    while time.monotonic() < deadline:
        lines = child.lines
        for line in lines[seen:]:
            m = regex.search(line)
            if m:
                return m
        seen = len(lines)
        if child.poll() is not None:
            child.reader.join(timeout=1.0)  # its last lines
            last = child.lines[-1] if child.lines else f"exit status {child.returncode}"
            raise UsageError(f"{child.name} did not start: {last}")
        time.sleep(0.05)
    raise UsageError(f"{child.name} did not say it was up within {timeout_s:g} s")


def vehicle_cpu(params: dict[str, dict[str, Any]], mode: str) -> int | None:
    """The CPU the realtime vehicle's stepping thread will have alone (vehicle_node ``cpu``),
    or None; the other nodes are then started off it."""
    if mode != "realtime":
        return None
    try:
        return resolve_cpu(int(params.get("vehicle_node", {}).get("cpu", CPU_NONE)))
    except ValueError:
        return None  # the vehicle node says why and runs unpinned


class Child:
    """One node process: output prefixed with its name, rusage collected at exit."""

    def __init__(self, name: str, cmd: list[str], env: dict[str, str], quiet: bool,
                 cpus: set[int] | None = None) -> None:
        self.name = name
        self.cmd = cmd
        self.quiet = quiet
        self.lines: list[str] = []

        def pre_exec() -> None:
            die_with_parent()
            if cpus:
                os.sched_setaffinity(0, cpus)  # inherited by every thread the node starts

        self.proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, text=True, bufsize=1,
                                     start_new_session=True, preexec_fn=pre_exec)
        self.returncode: int | None = None
        self.cpu_s = math.nan
        self.t_start = time.monotonic()
        self.wall_s = math.nan
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            line = line.rstrip("\n")
            self.lines.append(line)
            if not self.quiet or "ERROR" in line or "WARN" in line:
                print(f"[{self.name}] {line}", flush=True)

    def poll(self) -> int | None:
        """Exit status if the process has ended (reaping it with its rusage), else None."""
        if self.returncode is not None:
            return self.returncode
        try:
            pid, status, usage = os.wait4(self.proc.pid, os.WNOHANG)
        except ChildProcessError:
            self.returncode = self.proc.poll() if self.proc.poll() is not None else -1
            return self.returncode
        if pid == 0:
            return None
        self.returncode = os.waitstatus_to_exitcode(status)
        self.proc.returncode = self.returncode
        self.cpu_s = usage.ru_utime + usage.ru_stime
        self.wall_s = time.monotonic() - self.t_start
        return self.returncode

    def signal(self, sig: int) -> None:
        if self.poll() is None:
            try:
                os.killpg(self.proc.pid, sig)
            except ProcessLookupError:
                pass

    def stop(self, timeout_s: float) -> int:
        """SIGINT, then SIGKILL after ``timeout_s``; returns the exit status."""
        self.request_stop()
        return self.wait_stopped(time.monotonic() + timeout_s)

    def request_stop(self) -> None:
        """SIGINT, or SIGTERM to a child that has printed nothing yet: it may still be importing,
        where SIGINT raises a KeyboardInterrupt with a traceback, and SIGTERM ends it quietly
        before rclpy is up and cleanly (rclpy's handler) after."""
        self.signal(signal.SIGINT if self.lines else signal.SIGTERM)

    def wait_stopped(self, deadline: float) -> int:
        """Wait for the exit until ``deadline`` (time.monotonic()), then SIGKILL; the exit status."""
        while self.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
        if self.poll() is None:
            self.signal(signal.SIGKILL)
            while self.poll() is None:
                time.sleep(0.02)
        self.reader.join(timeout=2.0)
        return self.returncode  # type: ignore[return-value]


def stop_all(children: list[Child], timeout_s: float) -> None:
    """Stop the children stage by stage (STOP_STAGES), then any other: in a stage, each gets
    SIGINT at once and SIGKILL if it is still running ``timeout_s`` later."""
    named = {n for stage in STOP_STAGES for n in stage}
    stages = [[c for c in children if c.name in stage] for stage in STOP_STAGES]
    for stage in stages + [[c for c in children if c.name not in named]]:
        for c in stage:
            c.request_stop()
        deadline = time.monotonic() + timeout_s
        for c in stage:
            c.wait_stopped(deadline)


def watch(children: list[Child], interrupted: Callable[[], bool]) -> int:
    """Wait for the end of a run: 0 when the vehicle node exits 0 (the scenario ended), 130 on
    a signal (``interrupted()``), 1 when a node dies (named on stderr, with its last lines)."""
    vehicle = next((c for c in children if c.name == "vehicle_node"), None)
    while True:
        if interrupted():
            print("pitch-graph: interrupted; stopping the graph", flush=True)
            return 130
        if vehicle is not None and vehicle.poll() is not None:
            if vehicle.returncode == 0:
                return 0  # the scenario ended
            print(f"pitch-graph: node vehicle_node died (exit status {vehicle.returncode}); "
                  "stopping the graph", file=sys.stderr, flush=True)
            return 1
        dead = [c for c in children if c is not vehicle and c.poll() is not None]
        if dead:
            c = dead[0]
            print(f"pitch-graph: node {c.name} died (exit status {c.returncode}); "
                  "stopping the graph", file=sys.stderr, flush=True)
            tail = "\n".join(c.lines[-5:])
            if tail:
                print(tail, file=sys.stderr, flush=True)
            return 1
        time.sleep(0.05)
