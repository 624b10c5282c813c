"""The bootstrap stops with one clear sentence on a bad machine, and is a no-op when up to date."""

from __future__ import annotations

import os
import pathlib
import shutil
import subprocess
import sys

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
