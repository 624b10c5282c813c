"""Fixtures for integration tests that start real ROS 2 processes over DDS.

Every test run takes its own ROS_DOMAIN_ID (held by a lock file, so concurrent runs on one
machine never share a domain) and keeps discovery on the loopback interface.
"""

from __future__ import annotations

import fcntl
import os
import random

import pytest

from procs import RosProcess  # noqa: F401  (re-exported for tests)

_LOCK_DIR = "/tmp"


def _claim_domain() -> tuple[int, object]:
    """Return a free ROS domain id in 1..100 and the open lock file that holds it."""
    ids = list(range(1, 101))
    random.shuffle(ids)
    for domain in ids:
        fh = open(os.path.join(_LOCK_DIR, f"pitch_sim_domain_{domain}.lock"), "w")
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.close()
            continue
        return domain, fh
    raise RuntimeError("no free ROS_DOMAIN_ID in 1..100 (100 concurrent test runs?)")


@pytest.fixture(scope="session")
def ros_domain() -> int:
    domain, lock = _claim_domain()
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    # Discovery stays on this machine (no multicast onto the network).
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    yield domain
    lock.close()


@pytest.fixture
def ros_env(ros_domain: int) -> dict[str, str]:
    """Environment for a child ROS process: this run's domain, unbuffered Python output."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(ros_domain)
    env["PYTHONUNBUFFERED"] = "1"
    env["RCUTILS_COLORIZED_OUTPUT"] = "0"
    return env


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """Keep each phase's report on the test item (``item.rep_setup/rep_call/rep_teardown``), so
    a fixture can see whether its test passed (the fault suite's JSON report)."""
    outcome = yield
    rep = outcome.get_result()
    setattr(item, f"rep_{rep.when}", rep)
