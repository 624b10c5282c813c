"""pyflakes (pinned) finds no undefined name, unused import or unused variable in the project's
Python: the package, its unit tests, the integration tests, the scripts and the benchmarks. An
undefined name is a crash waiting on a rarely taken path; an unused import hides the real
dependency graph that tests/test_layers.py checks."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TREES = ("src/pitch_sim_pkg", "tests", "scripts", "bench")
# A module that re-exports on purpose names it in __all__; nothing else is excused.


def _pyflakes(*paths: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pyflakes", *paths], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)


def test_no_pyflakes_findings():
    done = _pyflakes(*TREES)
    assert done.returncode == 0 and not done.stdout.strip(), done.stdout[-4000:] + done.stderr[-2000:]


def test_pyflakes_reports_an_undefined_name(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("def f():\n    return undefined_name\n")
    done = _pyflakes(str(bad))
    assert done.returncode != 0 and "undefined name 'undefined_name'" in done.stdout
