"""provenance: the commit and the dirty flag of a real (temporary) git repository."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from pitch_sim_pkg.provenance import Provenance, main, provenance

pytestmark = pytest.mark.skipif(shutil.which("git") is None, reason="needs the git command")


def git(repo, *args):
    subprocess.run(["git", "-C", str(repo), *args], check=True, capture_output=True,
                   env={"GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@x", "GIT_COMMITTER_NAME": "t",
                        "GIT_COMMITTER_EMAIL": "t@x", "HOME": str(repo), "PATH": "/usr/bin:/bin"})


@pytest.fixture
def repo(tmp_path):
    git(tmp_path, "init", "-q")
    (tmp_path / "a.txt").write_text("one\n")
    git(tmp_path, "add", "a.txt")
    git(tmp_path, "commit", "-q", "-m", "first")
    return tmp_path


def head(repo) -> str:
    return subprocess.run(["git", "-C", str(repo), "rev-parse", "--short", "HEAD"], capture_output=True,
                          text=True, check=True).stdout.strip()


def test_clean_tree_is_the_commit_alone(repo):
    p = provenance(repo)
    assert p == Provenance(head(repo), False)
    assert p.stamp() == f"git {head(repo)}"


@pytest.mark.parametrize("change", ["modified", "untracked", "staged"])
def test_any_uncommitted_change_is_dirty(repo, change):
    if change == "modified":
        (repo / "a.txt").write_text("two\n")
    else:
        (repo / "b.txt").write_text("new\n")
        if change == "staged":
            git(repo, "add", "b.txt")
    p = provenance(repo)
    assert p.dirty and p.commit == head(repo)
    assert p.stamp() == f"git {head(repo)}, dirty (uncommitted changes)"


def test_outside_a_checkout_is_unknown(tmp_path):
    p = provenance(tmp_path)
    assert p == Provenance(None, False) and p.stamp().startswith("git unknown")


def test_command_line_prints_the_stamp(repo, capsys):
    assert main([str(repo)]) == 0
    assert capsys.readouterr().out.strip() == f"git {head(repo)}"
