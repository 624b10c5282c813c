"""contract/clock.py: exact integer stamps of 1 ms steps, steps read back from CDR bytes."""

from __future__ import annotations

import types

import pytest

from pitch_sim_pkg.contract import clock


@pytest.mark.parametrize("step", [0, 1, 999, 1000, 1234, 123_456_789])
def test_stamp_from_step_is_exact_and_round_trips(step):
    sec, nanosec = clock.stamp_from_step(step)
    assert 0 <= nanosec < clock.NS_PER_S and sec * clock.NS_PER_S + nanosec == step * clock.STEP_NS
    assert clock.stamp_to_s(types.SimpleNamespace(sec=sec, nanosec=nanosec)) == pytest.approx(
        step * clock.STEP_S, abs=1e-9)


def test_step_of_stamped_cdr_both_byte_orders():
    little = bytes([0, 1, 0, 0]) + (5).to_bytes(4, "little") + (3_000_000).to_bytes(4, "little")
    big = bytes([0, 0, 0, 0]) + (5).to_bytes(4, "big") + (3_000_000).to_bytes(4, "big")
    assert clock.step_of_stamped_cdr(little) == clock.step_of_stamped_cdr(big) == 5003
    with pytest.raises(ValueError, match="at least 12 bytes, got 8"):
        clock.step_of_stamped_cdr(little[:8])


def test_every_steps():
    assert clock.every_steps(50.0) == 20 and clock.every_steps(0.5) == 2000
    assert clock.every_steps(1000.0) == 1 and clock.every_steps(3.0) == 333
    assert clock.every_steps(0.0) == 0  # 0 Hz: off
