"""Every test module in tests/ that starts ROS processes or imports rclpy carries the ``ros`` mark,
so ``pytest -m "not ros"`` really leaves DDS out."""

from __future__ import annotations

import ast
import pathlib

import pytest

HERE = pathlib.Path(__file__).resolve().parent
#: Importing one of these means the module talks DDS (rclpy itself, or our process/graph helpers).
ROS_MODULES = {"rclpy", "procs", "graph_helpers", "fault_helpers", "recorder_pub"}
#: Fixtures (conftest.py and test_faults.py) that hand a test a ROS domain to start nodes in.
ROS_FIXTURES = {"ros_env", "ros_domain", "cli_domain"}


def _imports(tree: ast.Module) -> set[str]:
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


def _uses_ros_fixture(tree: ast.Module) -> bool:
    return any(a.arg in ROS_FIXTURES for node in ast.walk(tree) if isinstance(node, ast.FunctionDef)
               for a in node.args.args)


def _is_ros_mark(node: ast.AST) -> bool:
    return ast.unparse(node) in ("pytest.mark.ros", "mark.ros")


def _module_marked(tree: ast.Module) -> bool:
    """``pytestmark = pytest.mark.ros`` (or a list holding it) at module level."""
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "pytestmark" for t in node.targets):
            values = node.value.elts if isinstance(node.value, (ast.List, ast.Tuple)) else [node.value]
            if any(_is_ros_mark(v) for v in values):
                return True
    return False


def needs_mark_but_lacks_it(source: str) -> bool:
    """True for a module that starts ROS (imports or fixtures above) without the module-level mark."""
    tree = ast.parse(source)
    starts_ros = bool(_imports(tree) & ROS_MODULES) or _uses_ros_fixture(tree)
    return starts_ros and not _module_marked(tree)


def test_the_check_can_fail():
    assert needs_mark_but_lacks_it("import rclpy\n\ndef test_x():\n    pass\n")
    assert needs_mark_but_lacks_it("def test_x(ros_env):\n    pass\n")
    assert needs_mark_but_lacks_it("from procs import RosProcess\npytestmark = pytest.mark.slow\n")
    assert not needs_mark_but_lacks_it("import pytest\nfrom procs import RosProcess\npytestmark = pytest.mark.ros\n")
    assert not needs_mark_but_lacks_it("import pytest\nimport rclpy\npytestmark = [pytest.mark.slow, pytest.mark.ros]\n")
    assert not needs_mark_but_lacks_it("import json\n\ndef test_x(tmp_path):\n    pass\n")


@pytest.mark.parametrize("path", sorted(HERE.glob("test_*.py")), ids=lambda p: p.name)
def test_ros_modules_carry_the_ros_mark(path: pathlib.Path):
    assert not needs_mark_but_lacks_it(path.read_text()), \
        f"{path.name} starts ROS processes or imports rclpy: add `pytestmark = pytest.mark.ros`"
