"""foxglove_node without DDS (its ros2msg schema, bags.ros2msg_schema, is tested in
test_bags_schema.py): the parameters reject bad values; the shipped Foxglove layout plots real fields."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from pitch_sim_pkg import bags
from pitch_sim_pkg.core.params import ParameterError
from pitch_sim_pkg.contract.parameters import foxglove_node_specs
from pitch_sim_pkg.contract.schema import check_param
from pitch_sim_pkg.contract.topics import GRAPH_TOPICS

ROOT = Path(__file__).resolve().parents[3]
LAYOUT = ROOT / "docs" / "foxglove" / "pitch_sim_layout.json"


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
