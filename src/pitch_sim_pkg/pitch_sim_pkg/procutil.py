"""Process helpers shared by the tools that start other processes (pitch-graph, pitch-study run)."""

from __future__ import annotations

import ctypes
import signal

PR_SET_PDEATHSIG = 1  # prctl(2) option: the signal a child gets when its parent dies


def die_with_parent() -> None:
    """Child pre-exec (``subprocess.Popen(preexec_fn=...)``): the child gets SIGTERM when its
    parent dies, so a killed tool leaves no orphaned nodes (Linux; elsewhere a no-op)."""
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    except OSError:
        pass
