"""contract/cdr.py: layouts against rclpy's own serializer (padding after odd-sized fields and
strings, nested messages), and the cases it refuses."""

from __future__ import annotations

import pytest
from rclpy.serialization import serialize_message
from std_msgs.msg import Header

from pitch_sim_pkg.contract.cdr import (
    ENCAPSULATION, ORIGIN, count_at, layout_at, sequence_starts)
from pitch_sim_pkg.nodes.vehicle_wire import rclpy_fields

# A made-up type table, so that padding cases rclpy's messages here do not have are covered.
TYPES = {
    "t/Odd": [("flag", "boolean"), ("x", "double"), ("name", "string"), ("n", "uint16"),
              ("y", "float")],
    "t/Nested": [("a", "uint8"), ("odd", "t/Odd"), ("z", "int64")],
    "t/Seq": [("items", "sequence<t/Odd>")],
}


def test_padding_is_relative_to_the_encapsulation_header():
    lay = layout_at("t/Odd", TYPES.__getitem__, {"name": "ab"}, ORIGIN)
    # flag at 0, x aligned to 8, "ab": length 3 + 3 bytes at 16, n at 23 -> 24, y at 26 -> 28
    assert lay.fmt == "<?xxxxxxxdI2sxxHxxf"
    assert lay.end - ORIGIN == 32 and lay.constants == {"name#len": 3, "name": b"ab"}
    assert lay.variables() == ("flag", "x", "n", "y")
    assert lay.struct.size == lay.end - ORIGIN


def test_nested_fields_are_dotted_and_start_matters():
    a = layout_at("t/Nested", TYPES.__getitem__, {"odd.name": ""}, ORIGIN)
    b = layout_at("t/Nested", TYPES.__getitem__, {"odd.name": ""}, ORIGIN + 1)
    assert a.slots[:2] == ("a", "odd.flag") and a.slots[-1] == "z"
    assert a.fmt != b.fmt  # the same message one byte later pads differently


@pytest.mark.parametrize("frame", ["", "sprung_cg", "x" * 13])
def test_header_bytes_equal_rclpy(frame):
    lay = layout_at("std_msgs/Header", rclpy_fields, {"frame_id": frame}, ORIGIN)
    values = {"stamp.sec": 12, "stamp.nanosec": 345, **lay.constants}
    data = ENCAPSULATION + lay.struct.pack(*(values[s] for s in lay.slots))
    h = Header(frame_id=frame)
    h.stamp.sec, h.stamp.nanosec = 12, 345
    assert data == serialize_message(h)


def test_string_fields_need_a_value_and_sequences_are_refused():
    with pytest.raises(ValueError, match="string field name of t/Odd needs a fixed value"):
        layout_at("t/Odd", TYPES.__getitem__, {}, ORIGIN)
    with pytest.raises(ValueError, match="items of t/Seq is a sequence"):
        layout_at("t/Seq", TYPES.__getitem__, {}, ORIGIN)


def test_sequence_elements_follow_each_other():
    def end(start: int) -> int:
        return layout_at("t/Odd", TYPES.__getitem__, {"name": "ab"}, start).end
    first = count_at(ORIGIN + 1) + 4
    assert count_at(ORIGIN + 1) == ORIGIN + 4
    starts = sequence_starts(first, end, 3)
    assert starts[0] == first and all(end(a) == b for a, b in zip(starts, starts[1:]))
