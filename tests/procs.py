"""Start, watch and stop real processes in integration tests, with bounded waits only."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import tempfile
import threading
import time
from typing import Sequence


class RosProcess:
    """A child process whose combined output is collected in the background.

    Use as a context manager: on exit it gets SIGINT, then SIGKILL after `stop_timeout_s`.
    """

    def __init__(self, cmd: Sequence[str], env: dict[str, str] | None = None,
                 cwd: str | None = None, stop_timeout_s: float = 10.0) -> None:
        self.cmd = list(cmd)
        self.stop_timeout_s = stop_timeout_s
        self._lines: list[str] = []
        self._cond = threading.Condition()
        self.proc = subprocess.Popen(
            self.cmd, env=env, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL, text=True, bufsize=1, start_new_session=True)
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            with self._cond:
                self._lines.append(line.rstrip("\n"))
                self._cond.notify_all()
        with self._cond:
            self._cond.notify_all()

    @property
    def output(self) -> str:
        with self._cond:
            return "\n".join(self._lines)

    def wait_for(self, pattern: str, timeout_s: float) -> re.Match:
        """Block until a line matches `pattern` (regex); fail with the output on timeout or exit."""
        rx = re.compile(pattern)
        deadline = time.monotonic() + timeout_s
        seen = 0
        with self._cond:
            while True:
                for line in self._lines[seen:]:
                    m = rx.search(line)
                    if m:
                        return m
                seen = len(self._lines)
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError(
                        f"no line matching {pattern!r} within {timeout_s} s from {self.cmd}:\n"
                        + "\n".join(self._lines[-40:]))
                if self.proc.poll() is not None and not self._reader.is_alive():
                    raise AssertionError(
                        f"{self.cmd} exited with {self.proc.returncode} before printing "
                        f"{pattern!r}:\n" + "\n".join(self._lines[-40:]))
                self._cond.wait(min(left, 0.2))

    def wait(self, timeout_s: float) -> int:
        """Wait for the process to end by itself; kill it and fail on timeout."""
        try:
            rc = self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.kill()
            raise TimeoutError(f"{self.cmd} still running after {timeout_s} s:\n{self.output[-4000:]}")
        self._reader.join(timeout=5)
        return rc

    def interrupt(self) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGINT)

    def kill(self) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(timeout=10)

    def stop(self) -> int:
        """SIGINT, then SIGKILL if it has not ended within stop_timeout_s; returns the exit code."""
        self.interrupt()
        try:
            self.proc.wait(timeout=self.stop_timeout_s)
        except subprocess.TimeoutExpired:
            self.kill()
        self._reader.join(timeout=5)
        return self.proc.returncode

    def __enter__(self) -> "RosProcess":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def graph_children(pid: int) -> dict[str, int]:
    """The pids of a pitch-graph launcher's children by name: each ``*_node``, and the
    recorder as ``pitch-record``."""
    out = {}
    try:
        kids = open(f"/proc/{pid}/task/{pid}/children").read().split()
    except OSError:
        return out
    for k in kids:
        try:
            cmd = open(f"/proc/{k}/cmdline").read().split("\0")
        except OSError:
            continue
        for part in cmd:
            base = os.path.basename(part)
            if base.endswith("_node") or base == "pitch-record":
                out[base] = int(k)
    return out


def temp_dir(prefix: str = "pitch_sim_") -> str:
    return tempfile.mkdtemp(prefix=prefix)
