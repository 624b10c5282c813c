"""bags/schema.py: the type store knows every pitch_msgs_pkg type; CDR round trips; the QoS form
of metadata.yaml follows the contract's intents."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from rosbags.typesys import get_types_from_msg

from pitch_sim_pkg import bags
from pitch_sim_pkg.contract import qos as intents
from pitch_sim_pkg.contract.topics import GRAPH_TOPICS

MSG_DIR = Path(__file__).resolve().parents[3] / "src" / "pitch_msgs_pkg" / "msg"
SEP = "\n" + "=" * 80 + "\n"


def test_every_graph_type_has_a_definition_and_a_hash():
    for msgtype in GRAPH_TOPICS.values():
        text, rihs = bags.msgdef(msgtype)
        assert text == bags.ros2msg_schema(msgtype) and rihs.startswith("RIHS01_"), msgtype
    with pytest.raises(bags.BagError, match="unknown message type 'nope/msg/X'"):
        bags.msgdef("nope/msg/X")


def test_cdr_round_trip():
    ts = bags.typestore()
    cls = ts.types["pitch_msgs_pkg/msg/ConsumerProgress"]
    head = ts.types["std_msgs/msg/Header"](stamp=ts.types["builtin_interfaces/msg/Time"](
        sec=3, nanosec=4), frame_id="")
    msg = cls(header=head, consumer="metrics_node", last_step=2**64 - 1)
    back = bags.deserialize(bags.serialize(msg, "pitch_msgs_pkg/msg/ConsumerProgress"),
                            "pitch_msgs_pkg/msg/ConsumerProgress")
    assert (back.consumer, back.last_step, back.header.stamp.sec) == ("metrics_node", 2**64 - 1, 3)


def test_normalize_type():
    assert bags.normalize_type("pitch_msgs_pkg/SprungPitch") == "pitch_msgs_pkg/msg/SprungPitch"
    assert bags.normalize_type("std_srvs/srv/Trigger") == "std_srvs/srv/Trigger"


def test_offered_qos_is_the_intent_in_rosbag2_form():
    q = bags.offered_qos(intents.latched(7))
    assert (q["history"], q["depth"], q["reliability"], q["durability"]) == (
        "keep_last", 7, "reliable", "transient_local")
    assert bags.reliable_qos()["durability"] == "volatile" and bags.reliable_qos()["depth"] == 1000
    # fresh dicts: YAML must not write anchors for shared durations
    assert q["deadline"] == q["lifespan"] and q["deadline"] is not q["lifespan"]


def test_schema_is_the_msg_files_then_each_dependency_once():
    text = bags.ros2msg_schema("pitch_msgs_pkg/msg/SprungPitch")
    main, *deps = text.split(SEP)
    assert main == (MSG_DIR / "SprungPitch.msg").read_text()  # comments and units kept
    assert [d.splitlines()[0] for d in deps] == ["MSG: std_msgs/Header", "MSG: builtin_interfaces/Time"]
    assert deps[0].partition("\n")[2] == bags.msg_file_text("std_msgs", "Header")
    # RideMetrics: a same-package dependency named without its package, used twice, listed once
    text = bags.ros2msg_schema("pitch_msgs_pkg/msg/RideMetrics")
    heads = re.findall(r"^MSG: (\S+)$", text, flags=re.M)
    assert heads == ["pitch_msgs_pkg/RideStatistics", "std_msgs/Header", "builtin_interfaces/Time"]


@pytest.mark.parametrize("msgtype", sorted(set(GRAPH_TOPICS.values())))
def test_schema_parses_to_the_fields_of_the_type(msgtype):
    """Parsed as a Foxglove/rosbag2 reader parses it, the schema gives every type's fields."""
    parsed = get_types_from_msg(bags.ros2msg_schema(msgtype), msgtype)
    store = bags.typestore()
    for name, (_, fields) in parsed.items():
        assert [f[0] for f in fields] == [f[0] for f in store.fielddefs[name][1]], name
    assert msgtype in parsed


def test_unknown_package_or_message():
    with pytest.raises(bags.BagError, match="no message package 'nope_msgs'"):
        bags.msg_file_text("nope_msgs", "X")
    with pytest.raises(bags.BagError, match="std_msgs has no message Nope"):
        bags.msg_file_text("std_msgs", "Nope")
