"""The bootstrap stops with one clear sentence on a bad machine, and is a no-op when up to date."""

from __future__ import annotations

import os
import pathlib
import shutil
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "bootstrap_venv.sh"
BASH = shutil.which("bash")


def run(args: list[str], path: str | None = None) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    if path is not None:
        env["PATH"] = path
    return subprocess.run([BASH, str(SCRIPT), *args], capture_output=True, text=True, env=env,
                          timeout=120)


def one_sentence(result: subprocess.CompletedProcess) -> str:
    assert result.returncode != 0
    lines = [l for l in result.stderr.splitlines() if l.strip()]
    assert len(lines) == 1, result.stderr
    assert "Traceback" not in result.stderr
    return lines[0]


def test_missing_python_is_one_sentence():
    line = one_sentence(run(["python3.11-does-not-exist"]))
    assert "was not found" in line and "3.11" in line


def test_wrong_python_version_is_one_sentence(tmp_path):
    fake = tmp_path / "python3.9"
    fake.write_text("#!/bin/sh\necho 3.9\n")
    fake.chmod(0o755)
    line = one_sentence(run([str(fake)]))
    assert "Python 3.9" in line and "3.11" in line


def test_missing_compiler_is_one_sentence(tmp_path):
    # A PATH with the interpreter and the shell's basic tools, but no gcc.
    bindir = tmp_path / "bin"
    bindir.mkdir()
    for tool in ("dirname", "sha256sum", "cut", "cat"):
        (bindir / tool).symlink_to(shutil.which(tool))
    (bindir / "python3.11").symlink_to(sys.executable)
    line = one_sentence(run(["python3.11"], path=str(bindir)))
    assert "'gcc' was not found" in line


def test_up_to_date_venv_is_left_alone():
    # The suite runs inside the bootstrapped venv, so the stamp matches: nothing to do, silently.
    result = run(["python3.11"])
    assert result.returncode == 0, result.stderr
    assert result.stdout == "" and result.stderr == ""


STAMP_NAME = ".pitch_sim_requirements.sha256"


def fake_repo(tmp_path: pathlib.Path, pip_fails_on: str | None) -> pathlib.Path:
    """A copy of the bootstrap's inputs with a fake ``.venv/bin/python``: its ``-m pip`` prints
    pip's warning (and an error, exit 1, when the command line holds ``pip_fails_on``); anything
    else runs this interpreter with ``pytest_timeout`` shadowed by a module that fails to import,
    so the script stops at its import check, never reaching the shared venv's files."""
    repo = tmp_path / "repo"
    (repo / "scripts").mkdir(parents=True)
    for name in ("scripts/bootstrap_venv.sh", "scripts/fix_ros_wheels.py", "requirements.txt"):
        shutil.copy(ROOT / name, repo / name)
    shadow = tmp_path / "shadow"
    shadow.mkdir()
    (shadow / "pytest_timeout.py").write_text("raise ImportError('not installed (fake)')\n")
    fail = f'case "$*" in *"{pip_fails_on}"*) echo "ERROR: No matching distribution found" >&2; exit 1;; esac' \
        if pip_fails_on else ""
    python = repo / ".venv" / "bin" / "python"
    python.parent.mkdir(parents=True)
    python.write_text("#!/bin/sh\n"
                      'if [ "$1" = -m ] && [ "$2" = pip ]; then\n'
                      '  echo "WARNING: Location /x is ignored" >&2\n'
                      f"  {fail}\n"
                      "  exit 0\n"
                      "fi\n"
                      f'PYTHONPATH={shadow} exec {sys.executable} "$@"\n')
    python.chmod(0o755)
    return repo


def run_copy(repo: pathlib.Path) -> subprocess.CompletedProcess:
    return subprocess.run([BASH, str(repo / "scripts" / "bootstrap_venv.sh"), sys.executable],
                          capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize("step", ["--upgrade pip", "-r requirements.txt"])
def test_failed_pip_step_stops_without_stamp(tmp_path, step):
    repo = fake_repo(tmp_path, pip_fails_on=step)
    result = run_copy(repo)
    assert result.returncode != 0, result.stdout + result.stderr
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith("bootstrap: ") and "failed" in last and "Traceback" not in result.stderr
    assert not (repo / ".venv" / STAMP_NAME).exists()


def test_missing_test_dependency_is_named_before_the_stamp(tmp_path):
    # pip "succeeds" printing only the filtered warning (the filter's grep then matches nothing):
    # the script goes on to the import check, which names the one package that does not import.
    repo = fake_repo(tmp_path, pip_fails_on=None)
    result = run_copy(repo)
    assert result.returncode != 0, result.stdout + result.stderr
    assert "is ignored" not in result.stdout
    line = one_sentence(result)
    assert line.startswith("bootstrap: 'pytest_timeout' does not import") and "make build" in line
    assert not (repo / ".venv" / STAMP_NAME).exists()
