"""contract/qos.py: QoS intents are plain data with checked values; the vehicle's writers."""

from __future__ import annotations

import pytest

from pitch_sim_pkg.contract import qos
from pitch_sim_pkg.contract.topics import CLOCK_TOPIC, PITCH_TOPIC, STATE_BATCH_TOPIC, STATE_TOPIC


def test_roles():
    assert qos.latched(5) == qos.QosIntent(5, qos.TRANSIENT_LOCAL, qos.RELIABLE)
    assert qos.stream() == qos.QosIntent(qos.STREAM_DEPTH, qos.VOLATILE)
    assert qos.control().depth == qos.CONTROL_DEPTH and qos.control().durability == qos.VOLATILE
    assert qos.offered(True, 3).durability == qos.TRANSIENT_LOCAL
    assert qos.offered(False, 3).durability == qos.VOLATILE


@pytest.mark.parametrize("kwargs, words", [
    ({"depth": 0}, "QoS depth = 0 is out of range"),
    ({"depth": 1.5}, "QoS depth = 1.5"),
    ({"depth": 1, "durability": "persistent"}, "QoS durability = 'persistent' is not one of"),
    ({"depth": 1, "reliability": "best_effort"}, "reliable only"),
])
def test_bad_intents_are_one_line_errors(kwargs, words):
    with pytest.raises(ValueError, match=words):
        qos.QosIntent(**kwargs)


def test_vehicle_writers_keep_one_span_of_steps():
    lock = qos.vehicle_writers(True, 2000, 10, 20, 10)
    span = 2000 + 2 * 10 + 10  # the lead, a batch either side, a margin
    assert lock == {PITCH_TOPIC: qos.stream(span), STATE_BATCH_TOPIC: qos.latched(span // 10 + 2),
                    STATE_TOPIC: qos.latched(span // 20 + 2), CLOCK_TOPIC: qos.stream(span // 10 + 2)}
    rt = qos.vehicle_writers(False, 2000, 10, 0, 100)  # /vehicle/state off
    assert rt[PITCH_TOPIC] == qos.stream(qos.STREAM_DEPTH)
    assert rt[STATE_BATCH_TOPIC].depth == 5000 // 10 + 2 == int(qos.BATCH_HISTORY_S * 1000) // 10 + 2
    assert rt[STATE_TOPIC] == qos.latched(10) and rt[CLOCK_TOPIC] == qos.stream(52)
