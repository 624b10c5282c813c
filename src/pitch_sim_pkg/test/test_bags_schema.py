"""bags/schema.py: the type store knows every pitch_msgs_pkg type; CDR round trips; the QoS form
of metadata.yaml follows the contract's intents."""

from __future__ import annotations

import pytest

from pitch_sim_pkg import bags
from pitch_sim_pkg.contract import qos as intents
from pitch_sim_pkg.contract.topics import GRAPH_TOPICS


def test_every_graph_type_has_a_definition_and_a_hash():
    for msgtype in GRAPH_TOPICS.values():
        text, rihs = bags.msgdef(msgtype)
        assert text and rihs.startswith("RIHS01_"), msgtype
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
