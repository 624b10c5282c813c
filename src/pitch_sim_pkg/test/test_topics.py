"""contract/topics.py: every graph topic has a message type that exists; the vehicle's topics."""

from __future__ import annotations

import importlib

from pitch_sim_pkg.contract import topics


def _cls(msgtype: str):
    pkg, kind, name = topics.normalize_type(msgtype).split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def test_every_graph_topic_is_absolute_and_its_type_exists():
    for name, msgtype in topics.GRAPH_TOPICS.items():
        assert name.startswith("/") and _cls(msgtype) is not None, name
    assert topics.PROGRESS_TYPE == "pitch_msgs_pkg/msg/ConsumerProgress"


def test_vehicle_types_are_stamped_first():
    # A lockstep recorder reads each vehicle message's step from its leading stamp
    # (clock.step_of_stamped_cdr): each type must start with a Header or be the Clock.
    for msgtype in topics.VEHICLE_TYPES:
        first = next(iter(_cls(msgtype).get_fields_and_field_types().items()))
        assert first in (("header", "std_msgs/Header"), ("clock", "builtin_interfaces/Time")), msgtype
    assert set(topics.STATE_TYPES) <= set(topics.VEHICLE_TYPES)
    assert set(topics.VEHICLE_TYPES) <= set(topics.GRAPH_TOPICS.values())


def test_normalize_type():
    assert topics.normalize_type("pitch_msgs_pkg/SprungPitch") == "pitch_msgs_pkg/msg/SprungPitch"
    assert topics.normalize_type("pitch_msgs_pkg/msg/SprungPitch") == "pitch_msgs_pkg/msg/SprungPitch"


def test_a_bag_holds_every_topic_but_the_flow_control_chatter():
    rec = set(topics.RECORD_TOPICS)
    assert topics.PITCH_TOPIC in rec and topics.STATE_BATCH_TOPIC in rec and topics.CLOCK_TOPIC in rec
    assert rec == set(topics.GRAPH_TOPICS) - {topics.PROGRESS_TOPIC}
