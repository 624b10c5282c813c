"""contract/qos.py: QoS intents are plain data with checked values."""

from __future__ import annotations

import pytest

from pitch_sim_pkg.contract import qos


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
