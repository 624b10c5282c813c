"""contract/validate.py: duck-typed message checks, each a one-line error naming the value."""

from __future__ import annotations

import math
import types

import pytest

from pitch_sim_pkg.contract import validate
from pitch_sim_pkg.core.params import ParameterError


def _cmd(**kw):
    base = dict(pressure=300.0, torque_front=10.0, torque_rear=math.nan, valid_until=math.inf)
    base.update(kw)
    return types.SimpleNamespace(**base)


def _seg(index, start, n=5, spacing=0.1, elevation=None):
    return types.SimpleNamespace(segment_index=index, start_distance=start, spacing=spacing,
                                 elevation=elevation if elevation is not None else [0.0] * n)


def test_first_nonfinite():
    m = types.SimpleNamespace(a=1.0, b=math.inf, c=math.nan)
    assert validate.first_nonfinite(m, ("a",)) is None
    assert validate.first_nonfinite(m, ("a", "c", "b")) == ("c", m.c)


def test_brake_command_accepts_a_possible_command():
    validate.check_brake_command(_cmd())
    validate.check_brake_command(_cmd(pressure=0.0, torque_front=math.nan, valid_until=1.5))


@pytest.mark.parametrize("kw, words", [
    ({"pressure": -1.0}, "pressure = -1 kPa is out of range"),
    ({"pressure": math.inf}, "pressure = inf kPa"),
    ({"torque_front": -2.0}, "torque_front = -2 N m is out of range"),
    ({"torque_rear": math.inf}, "torque_rear = inf N m"),
    ({"valid_until": math.nan}, "valid_until = nan s is not a number"),
])
def test_brake_command_rejects_impossible_values(kw, words):
    with pytest.raises(ParameterError, match=words) as err:
        validate.check_brake_command(_cmd(**kw))
    assert "\n" not in str(err.value)


def test_road_segment_checks():
    validate.check_road_segment(_seg(0, 0.0))
    validate.check_road_segment(_seg(0, 0.0), spacing=0.1)
    for seg, words in [(_seg(3, 0.0, n=1), "road segment 3: 1 samples, need >= 2"),
                       (_seg(0, 0.0, spacing=0.0), "spacing = 0.0 m must be > 0"),
                       (_seg(0, math.nan), "start_distance = nan"),
                       (_seg(0, 0.0, elevation=[0.0, math.nan, math.inf]),
                        r"elevation\[1\] = nan m is not finite \(2 such samples\)")]:
        with pytest.raises(ValueError, match=words):
            validate.check_road_segment(seg)
    with pytest.raises(ValueError, match="spacing 0.2 m differs from the road's 0.1 m"):
        validate.check_road_segment(_seg(0, 0.0, spacing=0.2), spacing=0.1)


def test_road_join_needs_shared_end_samples():
    segs = {0: _seg(0, 0.0), 2: _seg(2, 0.8)}  # 5 samples of 0.1 m: each spans 0.4 m
    assert validate.segment_end(segs[0]) == pytest.approx(0.4)
    validate.check_road_join(_seg(1, 0.4), segs)
    with pytest.raises(ValueError, match="does not join segment 0, which ends at 0.4 m"):
        validate.check_road_join(_seg(1, 0.5), segs)
    with pytest.raises(ValueError, match="does not join segment 2, which starts at 0.8 m"):
        validate.check_road_join(_seg(1, 0.4, n=6), segs)
