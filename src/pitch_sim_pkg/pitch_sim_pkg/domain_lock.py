"""A ROS domain of one's own on this machine: ids 1..100 held by lock files, so that concurrent
test runs, benchmarks and soak runs never share a domain (their graphs would see each other).

ROS-free (the caller sets ``ROS_DOMAIN_ID`` in the environment of what it starts).
"""

from __future__ import annotations

import fcntl
import os
import random
from typing import IO

LOCK_DIR = "/tmp"
DOMAIN_IDS = range(1, 101)


def claim_domain(lock_dir: str = LOCK_DIR, ids: range = DOMAIN_IDS,
                 first: int | None = None) -> tuple[int, IO[str]]:
    """A free ROS domain id of ``ids`` and the open lock file that holds it (close it to release
    the id); ``first`` (e.g. the user's ROS_DOMAIN_ID) is tried before the others. RuntimeError
    when every id is held."""
    order = list(ids)
    random.shuffle(order)  # concurrent claimers rarely race for the same file
    if first is not None and first in ids:
        order.remove(first)
        order.insert(0, first)
    for domain in order:
        fh = open(os.path.join(lock_dir, f"pitch_sim_domain_{domain}.lock"), "w")
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.close()
            continue
        return domain, fh
    raise RuntimeError(f"no free ROS_DOMAIN_ID in {ids.start}..{ids.stop - 1} "
                       f"({len(ids)} concurrent runs?)")
