"""A ROS domain of one's own on this machine: ids 1..100 held by lock files, so that concurrent
test runs, benchmarks and soak runs never share a domain (their graphs would see each other).

ROS-free (the caller sets ``ROS_DOMAIN_ID`` in the environment of what it starts).

A lock file exists only while its id is held: :meth:`DomainLock.close` removes it (and so does
the interpreter's exit, for a lock never closed). Removing a flock file is safe with one rule:
a claimer that got the lock checks that the path still names the file it locked; if the holder
removed it meanwhile, it locked a file nobody else can find, so it lets go and tries again.
A holder that was killed (SIGKILL) leaves its file, unlocked: the next claim of that id takes it
over and removes it in turn.
"""

from __future__ import annotations

import fcntl
import os
import random
import weakref

LOCK_DIR = "/tmp"
DOMAIN_IDS = range(1, 101)


def lock_path(domain: int, lock_dir: str | None = None) -> str:
    """The lock file of ``domain`` in ``lock_dir`` (default :data:`LOCK_DIR`)."""
    return os.path.join(LOCK_DIR if lock_dir is None else lock_dir, f"pitch_sim_domain_{domain}.lock")


def _release(fd: int, path: str, pid: int) -> None:
    """Remove ``path`` if it still is the file of ``fd`` and this is the process that claimed it
    (a forked child has the object, not the claim), then close ``fd`` (which unlocks it)."""
    try:
        if os.getpid() == pid and os.stat(path).st_ino == os.fstat(fd).st_ino:
            os.unlink(path)  # while locked: nobody can have taken this file over
    except OSError:
        pass
    os.close(fd)


class DomainLock:
    """The lock of one claimed domain; :meth:`close` (or leaving a ``with``) releases the id and
    removes its lock file. Closing twice is harmless."""

    def __init__(self, domain: int, fd: int, path: str) -> None:
        self.domain, self.path, self._fd = domain, path, fd
        # also at interpreter exit (normal end, an exception, Ctrl-C) if never closed
        self._finalizer = weakref.finalize(self, _release, fd, path, os.getpid())

    @property
    def closed(self) -> bool:
        return not self._finalizer.alive

    def fileno(self) -> int:
        """The open lock file's descriptor (valid until :meth:`close`)."""
        return self._fd

    def close(self) -> None:
        self._finalizer()

    def __enter__(self) -> "DomainLock":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _try_lock(path: str) -> int | None:
    """The fd of ``path`` locked by us, or None if another process holds it."""
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            return None
        try:
            same = os.stat(path).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            return fd
        os.close(fd)  # its holder removed it after we opened it: try the path again


def claim_domain(lock_dir: str | None = None, ids: range = DOMAIN_IDS,
                 first: int | None = None) -> tuple[int, DomainLock]:
    """A free ROS domain id of ``ids`` and the :class:`DomainLock` that holds it (close it to
    release the id and remove its file); ``first`` (e.g. the user's ROS_DOMAIN_ID) is tried
    before the others. RuntimeError when every id is held."""
    order = list(ids)
    random.shuffle(order)  # concurrent claimers rarely race for the same file
    if first is not None and first in ids:
        order.remove(first)
        order.insert(0, first)
    for domain in order:
        path = lock_path(domain, lock_dir)
        fd = _try_lock(path)
        if fd is not None:
            return domain, DomainLock(domain, fd, path)
    raise RuntimeError(f"no free ROS_DOMAIN_ID in {ids.start}..{ids.stop - 1} "
                       f"({len(ids)} concurrent runs?)")
