"""The package's layering (docs/ARCHITECTURE.md, .importlinter) holds: `lint-imports` keeps every
contract, and reports a broken one when a module imports a layer above it."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "pitch_sim_pkg" / "pitch_sim_pkg"
CONFIG = ROOT / ".importlinter"


def _lint_imports(cwd: Path, pythonpath: Path | None = None) -> subprocess.CompletedProcess:
    exe = Path(sys.executable).with_name("lint-imports")
    cmd = [str(exe) if exe.exists() else shutil.which("lint-imports") or "lint-imports",
           "--config", str(CONFIG), "--no-cache"]
    env = dict(os.environ)
    if pythonpath is not None:  # analyse this copy of the package, not the installed one
        env["PYTHONPATH"] = os.pathsep.join([str(pythonpath), env.get("PYTHONPATH", "")])
    return subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=120)


def test_every_layer_contract_is_kept():
    done = _lint_imports(ROOT)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
    assert "0 broken" in done.stdout


def _lint_a_copy_with(tmp_path: Path, module: str, line: str) -> subprocess.CompletedProcess:
    """lint-imports on a copy of the package whose ``module`` (a path below it) ends with ``line``."""
    copy = tmp_path / "pitch_sim_pkg"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    path = copy / module
    path.write_text(path.read_text() + f"\n{line}  # noqa: E402,F401\n")
    return _lint_imports(tmp_path, pythonpath=tmp_path)


def test_a_cli_module_importing_nodes_breaks_the_contracts(tmp_path):
    done = _lint_a_copy_with(tmp_path, "cli/tables.py", "import pitch_sim_pkg.nodes")
    assert done.returncode != 0
    assert "pitch_sim_pkg.cli.tables -> pitch_sim_pkg.nodes" in done.stdout, done.stdout[-3000:]
    assert "2 broken" in done.stdout  # the layers and the nodes|cli independence


def test_core_importing_rclpy_breaks_the_ros_free_contract(tmp_path):
    done = _lint_a_copy_with(tmp_path, "core/road.py", "import rclpy")
    assert done.returncode != 0
    assert "pitch_sim_pkg.core.road -> rclpy" in done.stdout, done.stdout[-3000:]
