"""contract/flow.py: when a consumer reports, and what a lockstep graph's periods must fit."""

from __future__ import annotations

import pytest

from pitch_sim_pkg.contract import flow
from pitch_sim_pkg.core.params import ParameterError


def _reports(steps, every=flow.PROGRESS_EVERY_STEPS):
    """The steps a consumer following report_due reports while processing ``steps``."""
    out, reported = [], -1
    for k in steps:
        if flow.report_due(k, reported, every):
            out.append(k)
            reported = k
    return out


def test_a_consumer_reports_every_n_steps_of_news():
    assert _reports(range(1000), 100) == list(range(99, 1000, 100))
    assert _reports(range(5), 1) == [0, 1, 2, 3, 4]
    # news arriving in bursts (a batch of 37 steps each): a report once 100 steps are new
    got = _reports(range(36, 1000, 37), 100)
    assert all(b - a >= 100 for a, b in zip(got, got[1:])) and got[0] == 110  # 36, 73, 110: the first >= 99
    assert all(b - a < 100 + 37 for a, b in zip(got, got[1:]))


def test_resend_has_nothing_to_say_before_the_first_step():
    assert flow.resend_step(-1) is None
    assert flow.resend_step(-1, ready=True) == 0  # matched before its first sample: "ready"
    assert flow.resend_step(7, ready=True) == 7
    assert flow.resend_step(0) == 0 and flow.resend_step(12345) == 12345


def test_lockstep_periods_must_fit_the_lead():
    flow.check_lockstep_periods(2000, {"batch_size = 50": 50, "state_rate_hz = 0.5": 2000})
    with pytest.raises(ParameterError, match=r"^clock_every_steps = 50 is a message every 50 "
                       r"steps, more than max_lead_steps = 20"):
        flow.check_lockstep_periods(20, {"batch_size = 10": 10, "clock_every_steps = 50": 50})


@pytest.mark.parametrize("span, every", [(5000, 1), (5000, 10), (5000, 2000), (10, 100)])
def test_span_depth_holds_the_span(span, every):
    depth = flow.span_depth(span, every)
    assert depth >= 10
    # every whole message of the span fits, besides a partial one at each end
    assert (depth - 2) * every > span - every
