"""domain_lock: each claim holds a different id until its lock file is closed."""

from __future__ import annotations

import pytest

from pitch_sim_pkg.domain_lock import DOMAIN_IDS, claim_domain


def test_claims_are_distinct_until_released(tmp_path):
    ids = range(1, 4)
    held = [claim_domain(str(tmp_path), ids) for _ in range(3)]
    assert sorted(d for d, _ in held) == [1, 2, 3]
    with pytest.raises(RuntimeError, match="no free ROS_DOMAIN_ID in 1..3"):
        claim_domain(str(tmp_path), ids)
    released, lock = held.pop(1)
    lock.close()
    again, lock2 = claim_domain(str(tmp_path), ids)
    assert again == released
    for _, f in held + [(again, lock2)]:
        f.close()


def test_ids_are_valid_ros_domains():
    assert min(DOMAIN_IDS) >= 1 and max(DOMAIN_IDS) <= 101  # ROS 2 on Linux: 0..101 safe


def test_first_is_tried_first_and_skipped_when_held(tmp_path):
    ids = range(101, 111)
    a, lock_a = claim_domain(str(tmp_path), ids, first=105)
    b, lock_b = claim_domain(str(tmp_path), ids, first=105)  # held: another one
    c, lock_c = claim_domain(str(tmp_path), ids, first=7)  # outside the ids: ignored
    assert a == 105 and b != 105 and b in ids and c in ids and c not in (a, b)
    for f in (lock_a, lock_b, lock_c):
        f.close()
