"""bags/names.py: the bag directory name says what produced it; the .mcap file of a bag."""

from __future__ import annotations

import calendar
import re

import pytest

from pitch_sim_pkg import bags


def test_bag_name_says_what_produced_it():
    name = bags.bag_name("braking", "I", "S1", "flat", 100.0, "lockstep", stamp="20260101T000000Z")
    assert name == "braking_I_S1_flat_100kmh_lockstep_20260101T000000Z"
    # a part with a separator or a path character cannot split or escape the name
    odd = bags.bag_name("ride", "I", "S1", "my road/x_y", 72.5, "realtime", stamp="S")
    assert odd == "ride_I_S1_my-road-x-y_72.5kmh_realtime_S"


def test_utc_stamp_is_the_utc_second():
    t = calendar.timegm((2026, 12, 14, 1, 30, 5)) + 0.999
    assert bags.utc_stamp(t) == "20261214T013005Z"
    assert re.fullmatch(r"\d{8}T\d{6}Z", bags.utc_stamp())
    assert bags.bag_name("b", "I", "S1", "flat", 1.0, "m").endswith("Z")


def test_mcap_file_of(tmp_path):
    (tmp_path / "one").mkdir()
    (tmp_path / "one" / "one_0.mcap").write_bytes(b"")
    assert bags.mcap_file_of(tmp_path / "one") == tmp_path / "one" / "one_0.mcap"
    assert bags.mcap_file_of(tmp_path / "one" / "one_0.mcap") == tmp_path / "one" / "one_0.mcap"
    (tmp_path / "one" / "two_0.mcap").write_bytes(b"")
    with pytest.raises(bags.BagError, match="2 .mcap files"):
        bags.mcap_file_of(tmp_path / "one")
    (tmp_path / "none").mkdir()
    with pytest.raises(bags.BagError, match="no .mcap file"):
        bags.mcap_file_of(tmp_path / "none")
