"""What produced a generated document: the git commit of the tree it was made from, and whether
that tree had uncommitted changes (``git status --porcelain`` non-empty, untracked files included).

ROS-free; used by scripts/make_results*.py, scripts/reliability_report.py and bench/run_all
(``python -m pitch_sim_pkg.provenance [DIR]`` prints the stamp).
"""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import dataclass


@dataclass(frozen=True)
class Provenance:
    """``commit``: short hash, or None outside a git checkout; ``dirty``: uncommitted changes."""

    commit: str | None
    dirty: bool

    def stamp(self) -> str:
        """One phrase for a document's header: "git 1a2b3c4", "git 1a2b3c4, dirty (uncommitted
        changes)" or "git unknown (not a git checkout)"."""
        if self.commit is None:
            return "git unknown (not a git checkout)"
        return f"git {self.commit}" + (", dirty (uncommitted changes)" if self.dirty else "")


def _git(root: str | os.PathLike, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["git", "-C", os.fspath(root), *args], capture_output=True, text=True,
                          timeout=60)


def provenance(root: str | os.PathLike) -> Provenance:
    """The commit and the dirty flag of the git work tree at ``root``."""
    try:
        head = _git(root, "rev-parse", "--short", "HEAD")
    except (OSError, subprocess.TimeoutExpired):  # no git on this machine
        return Provenance(None, False)
    if head.returncode != 0:
        return Provenance(None, False)
    status = _git(root, "status", "--porcelain", "--untracked-files=normal")
    # a status that cannot be read is not evidence of a clean tree
    dirty = status.returncode != 0 or bool(status.stdout.strip())
    return Provenance(head.stdout.strip(), dirty)


def main(argv: list[str] | None = None) -> int:
    """Print the stamp of the tree at argv[0] (default: the current directory)."""
    args = sys.argv[1:] if argv is None else argv
    print(provenance(args[0] if args else ".").stamp())
    return 0


if __name__ == "__main__":
    sys.exit(main())
