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


def claim_domain(lock_dir: str = LOCK_DIR) -> tuple[int, IO[str]]:
    """A free ROS domain id and the open lock file that holds it (close it to release the id).
    RuntimeError when every id is held."""
    ids = list(DOMAIN_IDS)
    random.shuffle(ids)  # concurrent claimers rarely race for the same file
    for domain in ids:
        fh = open(os.path.join(lock_dir, f"pitch_sim_domain_{domain}.lock"), "w")
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.close()
            continue
        return domain, fh
    raise RuntimeError(f"no free ROS_DOMAIN_ID in {DOMAIN_IDS.start}..{DOMAIN_IDS.stop - 1} "
                       f"({len(DOMAIN_IDS)} concurrent runs?)")
