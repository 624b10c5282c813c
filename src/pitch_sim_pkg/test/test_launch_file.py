"""launch/pitch_sim.launch.py (not runnable here: no launch/launch_ros) compiles and starts the
same nodes as pitch-graph, each an executable declared in setup.py, with the scenario YAMLs."""

import ast
import os
import re

import yaml

PKG = os.path.join(os.path.dirname(__file__), "..")
LAUNCH = os.path.join(PKG, "launch", "pitch_sim.launch.py")


def _tree():
    with open(LAUNCH, encoding="utf-8") as fh:
        src = fh.read()
    compile(src, LAUNCH, "exec")
    return ast.parse(src)


def _launch_nodes():
    for node in ast.walk(_tree()):
        if isinstance(node, ast.Assign) and any(getattr(t, "id", "") == "NODES" for t in node.targets):
            return [tuple(ast.literal_eval(e)) for e in node.value.elts]
    raise AssertionError("NODES not found in the launch file")


def _console_scripts():
    with open(os.path.join(PKG, "setup.py"), encoding="utf-8") as fh:
        text = fh.read()
    return dict(re.findall(r'"([\w-]+) = ([\w.]+:\w+)"', text))


def test_launch_file_compiles_and_names_declared_executables():
    scripts = _console_scripts()
    nodes = _launch_nodes()
    assert nodes, "no nodes"
    for executable, name in nodes:
        assert executable in scripts, f"{executable} is not a console script of setup.py"
        assert name == executable


def test_launch_file_starts_the_same_nodes_as_pitch_graph():
    from pitch_sim_pkg.launcher import NODE_ORDER

    assert tuple(name for _, name in _launch_nodes()) == NODE_ORDER


def test_scenario_yamls_are_params_files_for_those_nodes():
    names = {name for _, name in _launch_nodes()}
    for scenario in ("braking", "ride"):
        with open(os.path.join(PKG, "config", f"{scenario}.yaml"), encoding="utf-8") as fh:
            data = yaml.safe_load(fh)
        for section, body in data.items():
            assert "ros__parameters" in body, section
            assert section in names | {"pitch_graph"}, section


def test_optional_foxglove_node_is_a_console_script_off_by_default():
    tree = _tree()
    fox = next(tuple(ast.literal_eval(n.value)) for n in ast.walk(tree) if isinstance(n, ast.Assign)
               and any(getattr(t, "id", "") == "FOXGLOVE" for t in n.targets))
    assert fox[0] in _console_scripts()
    args = {ast.literal_eval(c.args[0]): k.value.value
            for c in ast.walk(tree) if isinstance(c, ast.Call)
            and getattr(c.func, "id", "") == "DeclareLaunchArgument"
            for k in c.keywords if k.arg == "default_value" and isinstance(k.value, ast.Constant)}
    assert args["foxglove"] == "false" and args["foxglove_port"] == "8765"


def test_every_node_gets_the_environment_of_the_params_files_mode():
    """The graph is built once the params file is known, each node with launch_env's additions
    (the readers' DDS threads at SCHED_FIFO in realtime, as pitch-graph does)."""
    tree = _tree()
    graph = next(f for f in ast.walk(tree) if isinstance(f, ast.FunctionDef) and f.name == "_graph")
    calls = [c for c in ast.walk(graph) if isinstance(c, ast.Call)]
    assert any(getattr(c.func, "id", "") == "launch_env" for c in calls)
    nodes = [c for c in calls if getattr(c.func, "id", "") == "Node"]
    assert nodes and all(any(k.arg == "additional_env" for k in c.keywords) for c in nodes)
    assert any(getattr(c.func, "id", "") == "OpaqueFunction" for c in ast.walk(tree) if isinstance(c, ast.Call))
