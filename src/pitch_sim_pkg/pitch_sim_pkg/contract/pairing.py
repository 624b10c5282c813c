"""The metrics node's two step-indexed inputs, in order and paired, across vehicle restarts.

A consumer with ``pitch_source = topic`` folds each VehicleState sample of /vehicle/state_batch
with the pitch channel of its /sprung/pitch sample. The topics arrive in either order, each has
an order check of its own (:class:`contract.validate.StepStream`: a stray, duplicate or
far-future step is rejected, never moves the stream), and a restarted vehicle starts both
again from step 0. Which run a sample belongs to is the *batches'* to say: they are transient
local with seconds of history, so a consumer sees a new run's step 0 there, while
/sprung/pitch is volatile and may show a new run from a later step, or show it before the
batches do. So when the batches start a run that the pitch stream has not started, the pitch
stream starts over and its next sample is the new run's: it never stays behind (it once did,
after a run shorter than the restart bounds: every later sample waited PITCH_WAIT_STEPS for a
pitch sample of the wrong run, 10 s behind the vehicle).

Pure Python (no rclpy): ``nodes/metrics_node.py`` calls it, ``test_pairing.py`` checks it.
"""

from __future__ import annotations

from collections import deque
from typing import Any

from pitch_sim_pkg.contract.validate import StepStream

#: A sample more steps than this after the last one is taken as corrupt, not as a gap (60 s).
MAX_STEP_GAP = 60_000

#: A step 0 after the run, or a jump ahead, is a restart (or a gap) only once this many samples
#: follow it in order (0.1 s); a single stray sample is rejected, never resets the statistics.
RESTART_CONFIRM_STEPS = 100

#: A step this many steps behind the stream (10 s) may start a new run (once
#: RESTART_CONFIRM_STEPS follow it): a restarted vehicle first seen late; closer behind, it is a
#: duplicate or a stray.
RESTART_BEHIND_STEPS = 10_000

#: A batch sample waits for its /sprung/pitch sample while fewer than this many samples wait
#: (10 s of simulation; a lockstep lead is max_lead_steps, 2000 by default).
PITCH_WAIT_STEPS = 10_000


def sample_stream() -> StepStream:
    """The order check of one step-indexed stream (every step sampled) of a vehicle that may
    restart: step 0, or a step RESTART_BEHIND_STEPS behind, may start a new run."""
    return StepStream(RESTART_CONFIRM_STEPS, MAX_STEP_GAP,
                      restart_behind_steps=RESTART_BEHIND_STEPS)


class PitchPairing:
    """Batch samples waiting for their /sprung/pitch sample, and pitch samples waiting for their
    batch sample, each tagged with its run; see the module docstring.

    ``push_pitch`` offers one /sprung/pitch sample, ``push_samples`` the accepted batch samples
    of the batches' run ``run`` (in order), ``new_run`` says the batches started run ``run``.
    Each push returns the samples ready to fold, in order, with their pitch values (None: the
    pitch sample is lost, the batch's copy is to be used) and the pitch rejections as
    (kind, text).
    """

    def __init__(self, wait_steps: int = PITCH_WAIT_STEPS) -> None:
        self.wait_steps = wait_steps
        self.stream = sample_stream()
        self.run = 0  # the run the pitch stream is in
        self.last_step = -1  # the last pitch step taken (-1: none in this run yet)
        self.pitches: deque[tuple[int, int, Any]] = deque()  # (run, step, value), in order
        self.pending: deque[tuple[int, Any]] = deque()  # (run, sample), in order

    def push_pitch(self, step: int, value: Any) -> tuple[list[Any], list[Any], list[tuple[str, str]]]:
        """One /sprung/pitch sample: (samples ready, their pitch values, rejections)."""
        restart, taken, rejected = self.stream.push(step, (step, value))
        if restart:
            self.run += 1
        if taken:
            self.pitches.extend((self.run, s, v) for s, v in taken)
            self.last_step = taken[-1][0]
        samples, values = self._ready() if taken and self.pending else ([], [])
        return samples, values, rejected

    def push_samples(self, run: int, samples: list[Any]) -> tuple[list[Any], list[Any]]:
        """Accepted batch samples of the batches' run ``run``: (samples ready, pitch values)."""
        self.pending.extend((run, s) for s in samples)
        return self._ready()

    def new_run(self, run: int) -> None:
        """The batches started run ``run``: the old run's waiting samples go; a pitch stream
        still in an older run starts over (its next sample is this run's)."""
        self.pending.clear()
        if self.run < run:
            self.stream = sample_stream()
            self.run = run
            self.last_step = -1
            self.pitches.clear()

    def _ready(self) -> tuple[list[Any], list[Any]]:
        """The waiting batch samples, in order, while their pitch sample is in (or lost: a
        later step of the run came first, or wait_steps samples wait), each with its value."""
        p, q = self.pending, self.pitches
        samples: list[Any] = []
        values: list[Any] = []
        while p:
            key = (p[0][0], p[0][1].step)  # (run, step): a later run's pitch is never this one's
            while q and q[0][:2] < key:
                q.popleft()  # its batch sample was lost, or an older run's
            if q:
                values.append(q.popleft()[2] if q[0][:2] == key else None)
            elif len(p) > self.wait_steps:
                values.append(None)
            else:
                break
            samples.append(p.popleft()[1])
        return samples, values
