"""domain_lock: each claim holds a different id until it is released, and its lock file goes with
it (close, interpreter exit), never a file another claim holds."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from pitch_sim_pkg import domain_lock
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


def _lock_files(d) -> list[str]:
    return sorted(p.name for p in d.iterdir())


def test_release_removes_the_lock_file(tmp_path):
    domain, lock = claim_domain(str(tmp_path), range(5, 6))
    assert _lock_files(tmp_path) == ["pitch_sim_domain_5.lock"] and not lock.closed
    lock.close()
    lock.close()  # twice: harmless
    assert _lock_files(tmp_path) == [] and lock.closed
    with claim_domain(str(tmp_path), range(5, 6))[1]:
        assert _lock_files(tmp_path) == ["pitch_sim_domain_5.lock"]
    assert _lock_files(tmp_path) == []


def test_release_removes_only_a_file_this_process_holds(tmp_path, monkeypatch):
    _, lock = claim_domain(str(tmp_path), range(5, 6))
    path = tmp_path / "pitch_sim_domain_5.lock"
    path.unlink()
    path.write_text("")  # the path is another file now (not ours): left alone
    lock.close()
    assert path.exists()
    path.unlink()
    _, lock = claim_domain(str(tmp_path), range(5, 6))
    monkeypatch.setattr(domain_lock.os, "getpid", lambda: -1)  # as in a forked child
    lock.close()
    assert path.exists()  # the claimer (another pid) still has it: not removed


def test_a_claim_racing_a_release_takes_the_new_file(tmp_path, monkeypatch):
    """The claimer opened the file, then its holder removed it and let go before the claimer's
    flock: the claimer must not keep the lock of the removed file (a third process would create
    the path anew and claim the same id): it tries the path again."""
    _, holder = claim_domain(str(tmp_path), range(5, 6))
    real_flock = domain_lock.fcntl.flock
    calls = []

    def flock(fd, op):
        calls.append(fd)
        if len(calls) == 1:
            holder.close()  # removed and unlocked between the claimer's open and flock
        return real_flock(fd, op)

    monkeypatch.setattr(domain_lock.fcntl, "flock", flock)
    _, lock = claim_domain(str(tmp_path), range(5, 6))
    path = tmp_path / "pitch_sim_domain_5.lock"
    assert len(calls) == 2 and path.exists()
    assert os.stat(path).st_ino == os.fstat(lock.fileno()).st_ino
    lock.close()
    assert _lock_files(tmp_path) == []


@pytest.mark.parametrize("end", ["pass", "raise SystemExit(3)", "raise KeyboardInterrupt"])
def test_an_unclosed_lock_goes_with_the_process(tmp_path, end):
    code = ("from pitch_sim_pkg.domain_lock import claim_domain\n"
            f"d, lock = claim_domain({str(tmp_path)!r}, range(7, 8))\n{end}\n")
    subprocess.run([sys.executable, "-c", code], capture_output=True, timeout=60)
    assert _lock_files(tmp_path) == []
