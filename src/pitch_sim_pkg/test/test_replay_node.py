"""pitch-replay's argument and bag checks (before any publisher is created)."""

from __future__ import annotations

from pathlib import Path

import pytest
from rclpy.qos import DurabilityPolicy

from pitch_sim_pkg.nodes import replay_node as rp

FIXTURES = Path(__file__).resolve().parents[3] / "bags" / "fixtures"


def test_durability_follows_the_recorded_qos():
    assert rp.qos_for([{"durability": "transient_local"}]).durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert rp.qos_for([{"durability": "volatile"}]).durability == DurabilityPolicy.VOLATILE
    assert rp.qos_for(None).durability == DurabilityPolicy.VOLATILE


@pytest.mark.parametrize("argv, words", [
    (["x", "--rate", "0"], "--rate: rate = 0 is out of range: must be in (0, 1e+06]"),
    (["x", "--rate", "nan"], "--rate: rate = nan is not a number; must be in (0, 1e+06]"),
    (["x", "--start", "-1"], "--start: start = -1 s is out of range: must be in [0, 1e+09]"),
    (["x", "--start", "nan"], "--start: start = nan is not a number (s); must be in [0, 1e+09]"),
    (["x", "--wait-timeout-s", "0"], "wait_timeout_s = 0 s is out of range: must be in (0, 3600]"),
    (["/nonexistent/bag"], "no such file"),
])
def test_bad_arguments(argv, words, capsys):
    try:
        code = rp.main(argv)
    except SystemExit as stop:  # an option argparse rejects (one line, OneLineArgumentParser)
        code = stop.code
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0], err


@pytest.mark.skipif(not FIXTURES.is_dir(), reason="bags/fixtures not in this tree")
@pytest.mark.parametrize("name, words", [("foreign", "not a pitch_sim bag"),
                                         ("truncated", "truncated MCAP file")])
def test_bad_bags(name, words, capsys):
    assert rp.main([str(FIXTURES / name)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0], err


@pytest.mark.skipif(not FIXTURES.is_dir(), reason="bags/fixtures not in this tree")
def test_unknown_topic_and_start_past_the_end(capsys):
    assert rp.main([str(FIXTURES / "braking_short"), "--topics", "/nope"]) == 2
    assert "no topic /nope" in capsys.readouterr().err
    assert rp.main([str(FIXTURES / "braking_short"), "--start", "100"]) == 2
    assert "past the end" in capsys.readouterr().err
