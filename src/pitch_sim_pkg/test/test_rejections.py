"""nodes/rejections.py: rejected inputs counted per input and reason, warned rate-limited, the
exit line (a stand-in logger, no ROS)."""

from __future__ import annotations

import math
import types

from pitch_sim_pkg.contract import validate
from pitch_sim_pkg.nodes.rejections import InputRejections


class _Log:
    def __init__(self) -> None:
        self.lines: list[str] = []

    def warning(self, text: str) -> None:
        self.lines.append(text)


def test_counted_per_input_and_reason_warned_once_per_reason():
    log = _Log()
    rej = InputRejections(log, ("road", "brake"))
    bad = types.SimpleNamespace(segment_index=4, start_distance=0.0, spacing=0.1,
                                elevation=[0.0, math.nan])
    for _ in range(3):  # a flood of one bad message: one line (rate-limited per reason)
        try:
            validate.check_road_segment(bad)
        except validate.InputRejected as exc:
            rej.reject("road", exc, f"ignoring a road segment: {exc}")
    rej.reject("road", validate.OUT_OF_ORDER, "ignoring a stray segment")
    rej.reject("brake", ValueError("a core check"), "ignoring a brake command")
    assert rej.counts() == {"road": {"nonfinite": 3, "out of order": 1}, "brake": {"invalid": 1}}
    assert len(log.lines) == 3
    assert log.lines[0] == ("ignoring a road segment: road segment 4: elevation[1] = nan m is not "
                            "finite (1 such sample) (rejected road inputs so far: nonfinite 1; "
                            "keeping the last good input)")
    assert rej.exit_line("vehicle_node") == ("vehicle_node: rejected inputs: road: nonfinite 3, "
                                             "out of order 1; brake: invalid 1")


def test_the_exit_line_says_none_when_nothing_was_rejected():
    assert InputRejections(_Log(), ("state",)).exit_line("brake_node") == (
        "brake_node: rejected inputs: state: none")
