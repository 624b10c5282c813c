"""The lockstep flow-control protocol between the vehicle and its declared consumers.

A declared consumer (vehicle_node ``consumers``) publishes ``ConsumerProgress(consumer=<its
name>, last_step=<last step fully processed>)`` on ``/flow/progress`` (topics.PROGRESS_TOPIC):

- when it has news of at least ``PROGRESS_EVERY_STEPS`` steps (every report costs the vehicle
  ~100 us of CPU, so not every step), and
- again every ``PROGRESS_RESEND_S`` of wall time even without news: a report sent before the
  vehicle's subscription matched is lost, and a vehicle waiting for it would wait forever.

The vehicle stays at most ``max_lead_steps`` (default 2000) ahead of the slowest consumer. The
functions here are the pure decisions of both sides; nodes/flow_client.py is the consumer's
adapter.
"""

from __future__ import annotations

from typing import Mapping

from pitch_sim_pkg.core.params import ParameterError

#: A consumer reports at most about every this many steps of news.
PROGRESS_EVERY_STEPS = 100
#: ... and again every this much wall time (s), news or not.
PROGRESS_RESEND_S = 0.1
#: A consumer says "ready" once its inputs have been matched on this many resend ticks in a row.
#: Why wait: the vehicle starts when its writers have matched every reader it knows of, but it
#: learns of a consumer's readers on a discovery channel of their own (DDS sends readers and
#: writers apart), which may lag the consumer's ready report; a reader it did not know of at
#: the start would miss the first samples of a volatile topic (/sprung/pitch).
READY_HOLD_TICKS = 3


def report_due(step: int, reported_step: int, every_steps: int = PROGRESS_EVERY_STEPS) -> bool:
    """Whether a consumer that has processed up to ``step`` and last reported ``reported_step``
    (-1: never) has news enough to report now (``every_steps`` steps or more)."""
    return step - reported_step >= every_steps


#: The most wall time (s) a vehicle with declared consumers waits before its first step for
#: every one of them to be ready (then it exits with an error naming the missing ones).
START_TIMEOUT_S = 60.0


def resend_step(step: int, ready: bool = False) -> int | None:
    """The step a consumer re-sends on its wall-time timer: what it has processed (``step``);
    before its first sample (-1) step 0 once it is ``ready`` (its subscriptions to the vehicle's
    topics are matched: the vehicle waits for that before sample 0, so the start is recorded as
    it happened), else None (nothing worth saying)."""
    if step >= 0:
        return step
    return 0 if ready else None


def check_lockstep_periods(max_lead_steps: int, periods_steps: Mapping[str, int]) -> None:
    """Lockstep: a consumer may count every topic the vehicle publishes in its progress (the
    recorder does), so each topic's next message must fit in the lead, or the vehicle would
    wait for a progress report that needs it. Raises ParameterError naming the first that
    does not (``periods_steps``: the parameter's text, e.g. 'batch_size = 10' -> steps)."""
    for what, steps in periods_steps.items():
        if steps > max_lead_steps:
            raise ParameterError(f"{what} is a message every {steps} steps, more than "
                                 f"max_lead_steps = {max_lead_steps}: in lockstep with consumers "
                                 f"it must be at most max_lead_steps")


def span_depth(span_steps: int, every_steps: int) -> int:
    """Keep-last depth of a topic published every ``every_steps`` steps that holds the last
    ``span_steps`` steps of it (+2 for a partial sample at each end; at least 10)."""
    return max(10, span_steps // every_steps + 2)
