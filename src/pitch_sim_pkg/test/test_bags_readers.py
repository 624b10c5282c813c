"""bags/readers.py: vehicle-state samples in step order, gaps, and the topics a reader needs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bag_samples import SP, VS, pitch_msg, state_msg, write_bag
from pitch_sim_pkg import bags


@pytest.fixture(scope="module")
def bag(tmp_path_factory) -> Path:
    return write_bag(tmp_path_factory.mktemp("bags") / "unit_bag")


def test_vehicle_states_flattens_batches_in_step_order(bag):
    table = bags.vehicle_states(bag)
    assert table.rows == 3000
    np.testing.assert_array_equal(table["step"], np.arange(3000))
    np.testing.assert_allclose(table["pitch"], 0.01 * np.arange(3000), rtol=0, atol=0)
    np.testing.assert_allclose(table["stamp"], np.arange(3000) * 1e-3, rtol=0, atol=1e-12)


def test_vehicle_states_rejects_gaps(tmp_path):
    with bags.BagWriter(tmp_path / "gappy") as w:
        w.add_topic("/vehicle/state", VS)
        for k in [0, 1, 2, 4, 5]:
            w.write("/vehicle/state", bags.serialize(state_msg(k), VS), k)
    with pytest.raises(bags.BagError, match="gap"):
        bags.vehicle_states(tmp_path / "gappy")


def test_missing_state_topic(tmp_path):
    with bags.BagWriter(tmp_path / "pitch_only") as w:
        w.add_topic("/sprung/pitch", SP)
        w.write("/sprung/pitch", bags.serialize(pitch_msg(0), SP), 1)
    with pytest.raises(bags.BagError, match="missing topic of type .*VehicleState"):
        bags.vehicle_states(tmp_path / "pitch_only")


def test_step_gaps_counts_missing_steps():
    assert bags.step_gaps({"step": np.array([3, 4, 4, 7, 5])}) == 1  # 6 is missing
    assert bags.step_gaps({"step": np.array([], dtype=np.int64)}) == 0


def test_find_bags_searches_directories(bag, tmp_path):
    assert bags.find_bags([bag]) == [bag]
    assert bags.find_bags([bag.parent]) == [bag]
    with pytest.raises(bags.BagError, match="no such file"):
        bags.find_bags([tmp_path / "nope"])
    (tmp_path / "empty").mkdir()
    with pytest.raises(bags.BagError, match="no bag in this directory"):
        bags.find_bags([tmp_path / "empty"])
