"""domain_lock: each claim holds a different id until its lock file is closed."""

from __future__ import annotations

import pytest

from pitch_sim_pkg import domain_lock
from pitch_sim_pkg.domain_lock import DOMAIN_IDS, claim_domain


def test_claims_are_distinct_until_released(tmp_path, monkeypatch):
    monkeypatch.setattr(domain_lock, "DOMAIN_IDS", range(1, 4))
    held = [claim_domain(str(tmp_path)) for _ in range(3)]
    assert sorted(d for d, _ in held) == [1, 2, 3]
    with pytest.raises(RuntimeError, match="no free ROS_DOMAIN_ID in 1..3"):
        claim_domain(str(tmp_path))
    released, lock = held.pop(1)
    lock.close()
    again, lock2 = claim_domain(str(tmp_path))
    assert again == released
    for _, f in held + [(again, lock2)]:
        f.close()


def test_ids_are_valid_ros_domains():
    assert min(DOMAIN_IDS) >= 1 and max(DOMAIN_IDS) <= 101  # ROS 2 on Linux: 0..101 safe
