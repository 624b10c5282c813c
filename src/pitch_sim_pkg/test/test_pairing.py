"""contract/pairing.py: batch samples with their /sprung/pitch samples, in either arrival order,
across vehicle restarts (plain objects stand in for the messages)."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from pitch_sim_pkg.contract.pairing import (
    RESTART_BEHIND_STEPS, RESTART_CONFIRM_STEPS, PitchPairing, sample_stream)
from pitch_sim_pkg.contract.validate import DUPLICATE


def _sample(step: int, run: int = 0) -> SimpleNamespace:
    return SimpleNamespace(step=step, run=run)


def _value(step: int, run: int = 0) -> tuple[int, int]:
    """A pitch value that names its run and step, so a pairing across runs shows."""
    return (run, step)


class _Graph:
    """The metrics node's side: the batches' order check and run count, a PitchPairing, and
    what was folded as (sample's run, step, pitch value)."""

    def __init__(self) -> None:
        self.stream = sample_stream()
        self.pairing = PitchPairing()
        self.run = 0
        self.folded: list[tuple[int, int, object]] = []
        self.pitch_rejected: list[str] = []

    def batch(self, steps, run: int) -> None:
        accepted = []
        for k in steps:
            restart, taken, _ = self.stream.push(k, _sample(k, run))
            if restart:
                self._fold(*self.pairing.push_samples(self.run, accepted))
                accepted = []
                self.run += 1
                self.pairing.new_run(self.run)
            accepted += taken
        self._fold(*self.pairing.push_samples(self.run, accepted))

    def pitch(self, steps, run: int) -> None:
        for k in steps:
            samples, values, rejected = self.pairing.push_pitch(k, _value(k, run))
            self.pitch_rejected += [kind for kind, _ in rejected]
            self._fold(samples, values)

    def _fold(self, samples, values) -> None:
        self.folded += [(s.run, s.step, v) for s, v in zip(samples, values)]

    def folded_of(self, run: int) -> list[tuple[int, int, object]]:
        return [f for f in self.folded if f[0] == run]


@pytest.mark.parametrize("pitch_first", [True, False])
def test_each_sample_pairs_with_its_own_pitch_in_either_order(pitch_first):
    g = _Graph()
    for k0 in range(0, 300, 20):
        steps = range(k0, k0 + 20)
        if pitch_first:
            g.pitch(steps, 0)
            g.batch(steps, 0)
        else:
            g.batch(steps, 0)
            g.pitch(steps, 0)
    assert g.folded == [(0, k, (0, k)) for k in range(300)]
    assert not g.pairing.pending and not g.pairing.pitches


def test_a_lost_pitch_sample_uses_the_batch_copy_once_a_later_one_came():
    g = _Graph()
    g.batch(range(10), 0)
    g.pitch([0, 1, 2, 4, 5], 0)  # 3 lost in transport (a gap: held until confirmed)
    assert g.folded == [(0, k, (0, k)) for k in range(3)]
    g.pitch(range(6, 10 + RESTART_CONFIRM_STEPS), 0)
    g.batch(range(10, 10 + RESTART_CONFIRM_STEPS), 0)
    assert g.folded[3] == (0, 3, None)
    assert [f[2] for f in g.folded[4:]] == [(0, k) for k in range(4, 10 + RESTART_CONFIRM_STEPS)]


def test_a_sample_whose_pitch_never_comes_waits_at_most_the_wait_steps():
    p = PitchPairing(wait_steps=5)
    samples, values = p.push_samples(0, [_sample(k) for k in range(5)])
    assert samples == []
    samples, values = p.push_samples(0, [_sample(5)])
    assert [s.step for s in samples] == [0] and values == [None]


def test_a_stray_pitch_behind_the_stream_is_rejected_and_keeps_the_queue():
    g = _Graph()
    g.pitch(range(600), 0)
    g.pitch([100], 0)  # a stray 500 steps back, as a hostile publisher sends it
    assert g.pitch_rejected == [DUPLICATE]
    g.batch(range(600), 0)
    assert g.folded == [(0, k, (0, k)) for k in range(600)]


def _restart(g: _Graph, old_steps: int, run: int, pitch_from: int, pitch_first: bool) -> None:
    """A vehicle restarted after ``old_steps`` steps: run ``run``'s batches from step 0 (their
    history), its /sprung/pitch from ``pitch_from`` (matched late), 3 s of it."""
    new_end = pitch_from + 3000
    if pitch_first:
        g.pitch(range(pitch_from, pitch_from + 200), run)
        g.batch(range(0, pitch_from + 200), run)
        start = pitch_from + 200
    else:
        g.batch(range(0, pitch_from), run)
        start = pitch_from
    for k0 in range(start, new_end, 20):
        g.pitch(range(k0, k0 + 20), run)
        g.batch(range(k0, k0 + 20), run)


@pytest.mark.parametrize("pitch_first", [True, False])
@pytest.mark.parametrize("old_steps", [30_000, RESTART_BEHIND_STEPS // 2, 3_000])
def test_a_restarted_vehicle_is_followed_whatever_the_old_runs_length(old_steps, pitch_first):
    # The old run shorter than RESTART_BEHIND_STEPS: the new run's pitch samples look like
    # duplicates of the old run's (they once stayed so: every sample waited PITCH_WAIT_STEPS)
    g = _Graph()
    for k0 in range(0, old_steps, 20):
        g.pitch(range(k0, k0 + 20), 0)
        g.batch(range(k0, k0 + 20), 0)
    g.folded.clear()
    pitch_from = 1500
    _restart(g, old_steps, 1, pitch_from, pitch_first)
    new = g.folded_of(1)
    assert [f[1] for f in new] == list(range(pitch_from + 3000)), "every new-run sample folded, in order"
    assert all(v is None or v == (1, k) for _, k, v in new), "a pitch value of another run"
    paired = [k for _, k, v in new if v is not None]
    # a few hundred lost around the start at most (the pitch stream's restart confirmation)
    assert paired and paired[0] <= pitch_from + 2 * RESTART_CONFIRM_STEPS
    assert paired == list(range(paired[0], pitch_from + 3000))
    assert len(g.pairing.pending) < 2 * RESTART_CONFIRM_STEPS


def test_restarts_in_a_row_stay_in_step():
    # short and long runs alternating, each restart matched late: the metrics never fall behind
    g = _Graph()
    for k0 in range(0, 5000, 20):
        g.pitch(range(k0, k0 + 20), 0)
        g.batch(range(k0, k0 + 20), 0)
    for run, pitch_first in zip(range(1, 7), (True, False, False, True, True, False)):
        _restart(g, 0, run, 800 + 300 * run, pitch_first)
        new = g.folded_of(run)
        assert [f[1] for f in new] == list(range(800 + 300 * run + 3000)), run
        assert sum(v is not None for *_, v in new) > 2500, f"run {run}: pitch samples lost"
        assert all(v is None or v == (run, k) for _, k, v in new)
    assert len(g.pairing.pending) < 2 * RESTART_CONFIRM_STEPS

