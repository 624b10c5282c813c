"""foxglove_node without DDS: the ros2msg schema is built as foxglove_bridge builds it (the .msg
texts as installed, dependencies after 80 '=' and 'MSG: pkg/Name') and describes the same fields
as the type; the parameters reject bad values; the shipped Foxglove layout plots real fields."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from rosbags.typesys import get_types_from_msg

from pitch_sim_pkg import bags
from pitch_sim_pkg.core.params import ParameterError
from pitch_sim_pkg.nodes import foxglove_node as fx
from pitch_sim_pkg.contract.parameters import foxglove_node_specs
from pitch_sim_pkg.contract.schema import check_param
from pitch_sim_pkg.contract.topics import GRAPH_TOPICS

ROOT = Path(__file__).resolve().parents[3]
LAYOUT = ROOT / "docs" / "foxglove" / "pitch_sim_layout.json"
MSG_DIR = ROOT / "src" / "pitch_msgs_pkg" / "msg"
SEP = "\n" + "=" * 80 + "\n"


def test_schema_is_the_msg_files_then_each_dependency_once():
    text = fx.ros2msg_schema("pitch_msgs_pkg/msg/SprungPitch")
    main, *deps = text.split(SEP)
    assert main == (MSG_DIR / "SprungPitch.msg").read_text()  # comments and units kept
    assert [d.splitlines()[0] for d in deps] == ["MSG: std_msgs/Header", "MSG: builtin_interfaces/Time"]
    assert deps[0].partition("\n")[2] == fx.msg_file_text("std_msgs", "Header")
    # RideMetrics: a same-package dependency named without its package, used twice, listed once
    text = fx.ros2msg_schema("pitch_msgs_pkg/msg/RideMetrics")
    heads = re.findall(r"^MSG: (\S+)$", text, flags=re.M)
    assert heads == ["pitch_msgs_pkg/RideStatistics", "std_msgs/Header", "builtin_interfaces/Time"]


@pytest.mark.parametrize("msgtype", sorted(set(GRAPH_TOPICS.values())))
def test_schema_parses_to_the_fields_of_the_type(msgtype):
    """Parsed as a Foxglove/rosbag2 reader parses it, the schema gives every type's fields."""
    parsed = get_types_from_msg(fx.ros2msg_schema(msgtype), msgtype)
    store = bags.typestore()
    for name, (_, fields) in parsed.items():
        assert [f[0] for f in fields] == [f[0] for f in store.fielddefs[name][1]], name
    assert msgtype in parsed


def test_unknown_package_or_message():
    with pytest.raises(ParameterError, match="no message package 'nope_msgs'"):
        fx.msg_file_text("nope_msgs", "X")
    with pytest.raises(ParameterError, match="std_msgs has no message Nope"):
        fx.msg_file_text("std_msgs", "Nope")


def test_parameters_reject_bad_values():
    specs = {p.name: p for p in foxglove_node_specs()}
    assert specs["topics"].default == list(GRAPH_TOPICS) and specs["port"].default == 8765
    with pytest.raises(ParameterError, match="'/x' is not a topic of the graph"):
        check_param(specs["topics"], ["/sprung/pitch", "/x"])
    with pytest.raises(ParameterError, match="names a topic twice"):
        check_param(specs["topics"], ["/clock", "/clock"])
    with pytest.raises(ParameterError, match="port = 65536 is out of range"):
        check_param(specs["port"], 65536)
    with pytest.raises(ParameterError, match="max_rate_hz = -1 Hz is out of range"):
        check_param(specs["max_rate_hz"], -1.0)
    assert check_param(specs["max_rate_hz"], 0) == 0.0


def _field_type(store, msgtype: str, path: list[str]) -> str:
    """The type of the field at ``path`` (names) in ``msgtype``; KeyError if there is none."""
    for name in path:
        fields = dict(store.fielddefs[msgtype][1])
        node, arg = fields[name]  # KeyError: not a field
        msgtype = arg if node.name == "NAME" else arg[0]
    return msgtype


def test_layout_plots_real_topics_and_numeric_fields():
    layout = json.loads(LAYOUT.read_text())
    store = bags.typestore()
    plots = {k: v for k, v in layout["configById"].items() if k.startswith("Plot!")}
    wanted = {"pitch", "pitch_accel", "deflection_front", "deflection_rear", "tire_load_front",
              "tire_load_rear", "brake_pressure"}
    seen = set()
    for panel_id, cfg in plots.items():
        assert cfg["paths"], panel_id
        for p in cfg["paths"]:
            topic = max((t for t in GRAPH_TOPICS if p["value"].startswith(t + ".")), key=len,
                        default=None)
            assert topic is not None, f"{panel_id}: {p['value']} names no topic of the graph"
            path = p["value"][len(topic) + 1:].split(".")
            try:
                leaf = _field_type(store, GRAPH_TOPICS[topic], path)
            except KeyError:
                raise AssertionError(f"{panel_id}: {p['value']}: no such field") from None
            assert leaf in ("float64", "float32", "uint64", "int32", "uint8"), (p["value"], leaf)
            seen.add(path[-1])
    assert wanted <= seen
    # every panel the mosaic shows is configured, and every configured panel is shown
    shown = set(re.findall(r'"(\w+![\w]+)"', json.dumps(layout["layout"])))
    assert shown == set(layout["configById"])
