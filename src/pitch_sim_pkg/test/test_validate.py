"""contract/validate.py: duck-typed message checks, each a one-line error naming the value."""

from __future__ import annotations

import math
import types

import pytest

from pitch_sim_pkg.contract import validate
from pitch_sim_pkg.core.params import ParameterError


def _cmd(**kw):
    base = dict(pressure=300.0, torque_front=10.0, torque_rear=math.nan, valid_until=math.inf,
                target_pressure=172.0, torque_gain=98.2, reaction_lag=0.75, rise_time=0.25,
                demand_time=0.0, front_share=math.nan)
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


NONFINITE, RANGE, PRODUCT = validate.NONFINITE, validate.OUT_OF_RANGE, validate.PRODUCT_OUT_OF_RANGE


@pytest.mark.parametrize("kw, words, reason", [
    ({"pressure": -1.0}, "pressure = -1 kPa is out of range", RANGE),
    ({"pressure": math.inf}, "pressure = inf kPa", NONFINITE),
    ({"torque_front": -2.0}, "torque_front = -2 N m is out of range", RANGE),
    ({"torque_rear": math.inf}, "torque_rear = inf N m", NONFINITE),
    ({"valid_until": math.nan}, "valid_until = nan s is not a number", NONFINITE),
    ({"pressure": 1e300}, r"pressure = 1e\+300 kPa is out of range: must be <= 20000 kPa", RANGE),
    ({"torque_front": 1e300}, r"torque_front = 1e\+300 N m is out of range: must be <= 1e\+06 N m", RANGE),
    ({"target_pressure": 1e300}, r"target_pressure_kpa = 1e\+300 kPa is out of range", RANGE),
    # each factor alone is possible; their product is not (the vehicle once died of it)
    ({"target_pressure": 15000.0, "torque_gain": 1e300},
     r"held brake torque = torque_gain x target_pressure = 1e\+300 N m/kPa x 15000 kPa = "
     r"1\.5e\+304 N m is out of range: must be <= 1e\+06 N m", PRODUCT),
    ({"target_pressure": 10000.0, "torque_gain": 101.0}, r"= 1\.01e\+06 N m is out of range", PRODUCT),
    ({"reaction_lag": 1e9}, r"reaction_lag_s = 1e\+09 s is out of range: must be <= 60 s", RANGE),
    ({"rise_time": 61.0}, r"rise_time_s = 61 s is out of range", RANGE),
    # the program fields: the core's sentence (BrakeActuation's names and ranges)
    ({"target_pressure": math.nan}, r"target_pressure_kpa = nan kPa is not a number", NONFINITE),
    ({"target_pressure": -172.0}, r"target_pressure_kpa = -172 kPa is out of range", RANGE),
    ({"torque_gain": math.nan}, r"torque_gain_nm_per_kpa = nan", NONFINITE),
    ({"rise_time": math.inf}, r"rise_time_s = inf s is out of range", NONFINITE),
    ({"reaction_lag": -0.1}, r"reaction_lag_s = -0.1 s is out of range", RANGE),
    ({"front_share": 1.5}, r"front_share = 1.5 - is out of range", RANGE),
    ({"demand_time": -math.inf}, r"demand_time_s = -inf s is out of range", NONFINITE),
])
def test_brake_command_rejects_impossible_values(kw, words, reason):
    with pytest.raises(ParameterError, match=words) as err:
        validate.check_brake_command(_cmd(**kw))
    assert "\n" not in str(err.value)
    assert validate.rejection_reason(err.value) == reason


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


def test_brake_program_fields_pass_where_the_core_takes_them():
    validate.check_brake_command(_cmd(target_pressure=10000.0, torque_gain=100.0))  # 1e6: the bound
    # NaN demand time: no demand yet; +inf: never; NaN front share: the static split
    validate.check_brake_command(_cmd(demand_time=math.nan, front_share=0.3))
    validate.check_brake_command(_cmd(demand_time=math.inf))


def test_a_reason_for_every_rejection():
    assert validate.rejection_reason(ValueError("a core check")) == validate.INVALID
    err = validate.InputRejected(validate.FAR_AHEAD, "one line")
    assert isinstance(err, ParameterError) and str(err) == "one line"
    assert validate.rejection_reason(err) == validate.FAR_AHEAD


def _reason(check, *args):
    with pytest.raises(validate.InputRejected) as err:
        check(*args)
    return validate.rejection_reason(err.value)


def test_road_rejections_have_their_reason():
    seg = validate.check_road_segment
    assert _reason(seg, _seg(3, 0.0, n=1)) == validate.MALFORMED
    assert _reason(seg, _seg(0, 0.0, spacing=0.2), 0.1) == validate.MALFORMED
    assert _reason(seg, _seg(0, 0.0, spacing=-0.1)) == validate.OUT_OF_RANGE
    assert _reason(seg, _seg(0, 0.0, spacing=math.nan)) == validate.NONFINITE
    assert _reason(seg, _seg(0, math.inf)) == validate.NONFINITE
    assert _reason(seg, _seg(0, 0.0, elevation=[0.0, math.nan])) == validate.NONFINITE
    assert _reason(seg, _seg(0, 0.0, elevation=[0.0, 1e300])) == validate.OUT_OF_RANGE
    segs = {5: _seg(5, 2.0), 6: _seg(6, 2.4), 7: _seg(7, 2.8)}
    join = validate.check_road_join
    assert _reason(join, _seg(6, 2.5), segs) == validate.OUT_OF_ORDER  # does not join 5
    assert _reason(join, _seg(0, 100_000.0), segs) == validate.OUT_OF_ORDER  # the stray
    assert _reason(join, _seg(400_005, 2.0 + 400_000 * 0.4), segs) == validate.FAR_AHEAD


@pytest.mark.parametrize("kw, words, reason", [
    ({"distance": math.nan}, "distance = nan m is not finite", NONFINITE),
    ({"distance": -1e300}, r"distance = -1e\+300 m is out of range: \|x\| must be <= 1e\+07 m", RANGE),
    ({"tire_load_static_front": math.nan}, "tire_load_static_front = nan N is not finite", NONFINITE),
    ({"tire_load_static_rear": 0.0}, r"tire_load_static_rear = 0 N is out of range: must be in "
                                     r"\(0, 1e\+07\] N", RANGE),
    ({"tire_load_static_front": -5e4}, "tire_load_static_front = -50000 N is out of range", RANGE),
    ({"tire_load_static_rear": 1e300}, r"tire_load_static_rear = 1e\+300 N is out of range", RANGE),
])
def test_vehicle_state_inputs_of_the_road_and_brake_nodes(kw, words, reason):
    good = dict(distance=12.5, tire_load_static_front=5e4, tire_load_static_rear=9e4)
    validate.check_state_distance(types.SimpleNamespace(**good))
    validate.check_state_static_loads(types.SimpleNamespace(**good))
    msg = types.SimpleNamespace(**dict(good, **kw))
    check = validate.check_state_distance if "distance" in kw else validate.check_state_static_loads
    with pytest.raises(validate.InputRejected, match=words) as err:
        check(msg)
    assert validate.rejection_reason(err.value) == reason


def test_rejection_counts_as_text():
    assert validate.counts_text({}) == "none"
    assert validate.counts_text({"nonfinite": 2, "far ahead": 1}) == "nonfinite 2, far ahead 1"
    assert validate.inputs_text({"road": {"out of order": 1}, "brake": {}}) == (
        "road: out of order 1; brake: none")


@pytest.mark.parametrize("elevation, words", [
    ([0.0, 1e300], r"road segment 0: elevation\[1\] = 1e\+300 m is out of range: \|z\| must be <= 10 m"),
    ([-1e300, 0.0], r"elevation\[0\] = -1e\+300 m is out of range"),
    ([0.0, 0.0, 9.9, 9.9], r"slope between elevation\[1\] and \[2\] = 99 is out of range: "
                           r"\|dz/dx\| must be <= 5"),
])
def test_road_segment_rejects_implausible_roads(elevation, words):
    with pytest.raises(ValueError, match=words) as err:
        validate.check_road_segment(_seg(0, 0.0, elevation=elevation))
    assert "\n" not in str(err.value)


def test_road_segment_accepts_the_roughest_iso_road():
    from pitch_sim_pkg.core import road

    r = road.synthesize(road.road_spec("H"), 2000.0, 0.05, seed=3)
    validate.check_road_segment(_seg(0, 0.0, spacing=0.05, elevation=r.elevation.tolist()))


def test_road_window_rejects_stray_segments():
    segs = {5: _seg(5, 2.0), 6: _seg(6, 2.4), 7: _seg(7, 2.8, n=3)}  # 0.4 m each, the last 0.2 m
    validate.check_road_join(_seg(8, 3.2), {5: segs[5], 6: segs[6], 7: _seg(7, 2.8)})
    validate.check_road_join(_seg(10, 4.0), segs)  # ahead, at the place its index gives
    validate.check_road_join(_seg(6, 2.4), segs)  # a re-sent segment, same place
    with pytest.raises(ValueError, match=r"road segment 0: start_distance = 100000 m, but segment 5 "
                                         r"at 2 m and 0.4 m per segment put it at 0 m"):
        validate.check_road_join(_seg(0, 100_000.0), segs)  # the stray once lost the road
    validate.check_road_join(_seg(0, 0.0), segs)  # behind, where its index puts it (a restart)
    with pytest.raises(ValueError, match=r"road segment 12: start_distance = 100000 m, but segment 5 "
                                         r"at 2 m and 0.4 m per segment put it at 4.8 m"):
        validate.check_road_join(_seg(12, 100_000.0), segs)
    far = 5 + 400_000  # consistent with its index, but 160 km ahead
    with pytest.raises(ValueError, match=r"road segment 400005 starts 159999 m beyond the road kept: at most 100000 m ahead"):
        validate.check_road_join(_seg(far, 2.0 + 400_000 * 0.4), segs)
    validate.check_road_join(_seg(0, 0.0), {})  # the first segment of a road: anything goes


def test_rejections_count_per_reason_and_rate_limit():
    now = [0.0]
    r = validate.Rejections(period_s=1.0, clock=lambda: now[0])
    assert [r.add("a"), r.add("a"), r.add("b")] == [True, False, True]
    now[0] = 0.99
    assert not r.add("a")
    now[0] = 1.0
    assert r.add("a")
    assert r.counts == {"a": 4, "b": 1} and r.total == 5


def test_log_gate_once_per_key_and_period():
    now = [0.0]
    g = validate.LogGate(period_s=1.0, clock=lambda: now[0])
    assert [g.due(), g.due(), g.due("other")] == [True, False, True]
    now[0] = 0.99
    assert not g.due()
    now[0] = 1.0
    assert g.due() and not g.due()  # each key its own period


def test_road_join_needs_shared_end_samples():
    segs = {0: _seg(0, 0.0), 2: _seg(2, 0.8)}  # 5 samples of 0.1 m: each spans 0.4 m
    assert validate.segment_end(segs[0]) == pytest.approx(0.4)
    validate.check_road_join(_seg(1, 0.4), segs)
    with pytest.raises(ValueError, match="does not join segment 0, which ends at 0.4 m"):
        validate.check_road_join(_seg(1, 0.5), segs)
    with pytest.raises(ValueError, match="does not join segment 2, which starts at 0.8 m"):
        validate.check_road_join(_seg(1, 0.4, n=6), segs)


def _feed(stream, steps):
    """(restarts seen, steps taken, rejection kinds) after pushing ``steps`` in order."""
    restarts, taken, kinds = 0, [], []
    for k in steps:
        restart, items, rejected = stream.push(k, k)
        restarts += restart
        taken += items
        kinds += [kind for kind, _ in rejected]
    return restarts, taken, kinds


def test_step_stream_takes_a_clean_stream_and_drops_duplicates():
    st = validate.StepStream(confirm_samples=5)
    assert _feed(st, [7, 8, 9, 8, 9, 10]) == (0, [7, 8, 9, 10], ["duplicate", "duplicate"])


def test_step_stream_a_stray_step_zero_never_resets_the_run():
    st = validate.StepStream(confirm_samples=5)
    _feed(st, range(1000))
    assert _feed(st, [0, 1000, 1001]) == (0, [1000, 1001], ["not continued"])
    # a far-future and a near-future stray: rejected, the stream goes on where it was
    assert _feed(st, [10**9, 1002]) == (0, [1002], ["far ahead"])
    assert _feed(st, [1500, 1003, 1004]) == (0, [1003, 1004], ["not continued"])


def test_step_stream_a_real_restart_and_a_real_gap_are_taken_once_confirmed():
    st = validate.StepStream(confirm_samples=5)
    _feed(st, range(1000))
    restarts, taken, kinds = _feed(st, range(0, 4))
    assert (restarts, taken, kinds) == (0, [], [])  # held: not confirmed yet
    restarts, taken, kinds = _feed(st, range(4, 7))
    assert (restarts, taken, kinds) == (1, [0, 1, 2, 3, 4, 5, 6], [])
    # a gap (a lost batch): its samples count once 5 follow each other, nothing lost after it
    assert _feed(st, [7, 8, 20, 21, 22, 23, 24, 25]) == (0, [7, 8, 20, 21, 22, 23, 24, 25], [])


def _state(step, distance=0.0):
    sec, nsec = divmod(step * 1_000_000, 1_000_000_000)
    stamp = types.SimpleNamespace(sec=sec, nanosec=nsec)
    return types.SimpleNamespace(step=step, distance=distance,
                                 header=types.SimpleNamespace(stamp=stamp))


def _feed_states(stream, states):
    """(restarts seen, steps taken, rejection kinds) after pushing the (step, distance) states."""
    restarts, taken, kinds = 0, [], []
    for step, x in states:
        restart, items, rejected = stream.push(step, _state(step, x))
        restarts += restart
        taken += [s.step for s in items]
        kinds += [kind for kind, _ in rejected]
    return restarts, taken, kinds


def _run(first, last, every=20, speed_mps=10.0):
    """The states of a vehicle at ``speed_mps`` every ``every`` steps from ``first`` to ``last``."""
    return [(k, speed_mps * k * 1e-3) for k in range(first, last + 1, every)]


def test_state_stream_every_20_steps_a_stray_step_back_or_ahead_never_moves_it():
    st = validate.state_stream()
    assert _feed_states(st, _run(0, 60_000)) == (0, [k for k, _ in _run(0, 60_000)], [])
    # 2 s back (once "the simulation restarted" for the brake node), a duplicate, 10^9 ahead
    assert _feed_states(st, [(58_000, 580.0), (60_000, 600.0), (10**9, 0.0), (60_020, 600.2)]) == (
        0, [60_020], ["out of order", "duplicate", "far ahead"])
    # back to a low step or 30 s back (each could be a restart) or 5 s ahead: held, dropped as
    # the stream goes on
    assert _feed_states(st, [(40, 0.4), (60_040, 600.4), (30_040, 300.4), (60_060, 600.6),
                             (65_060, 650.6), (60_080, 600.8)]) == (
        0, [60_040, 60_060, 60_080], ["not continued"] * 3)
    # a lost state: the stream goes on once 5 states follow the gap
    assert _feed_states(st, _run(60_120, 60_180)) == (0, [], [])
    assert _feed_states(st, _run(60_200, 60_220)) == (0, [60_120, 60_140, 60_160, 60_180, 60_200,
                                                          60_220], [])


def test_state_stream_a_restart_from_a_low_step_is_taken_once_5_states_follow():
    st = validate.state_stream()
    _feed_states(st, _run(0, 60_000))
    # the new run seen from step 200 (its first states went by before the match)
    assert _feed_states(st, _run(200, 260)) == (0, [], [])
    # an old-run duplicate in between does not break the confirmation
    assert _feed_states(st, [(59_980, 599.8)]) == (0, [], ["out of order"])
    assert _feed_states(st, _run(280, 320)) == (1, [200, 220, 240, 260, 280, 300, 320], [])
    # a stray low step, then the real restart from below it: the newer candidate wins
    _feed_states(st, _run(340, 30_000))
    assert _feed_states(st, [(5000, 50.0)] + _run(100, 180)) == (1, [100, 120, 140, 160, 180],
                                                                ["not continued"])
    _feed_states(st, _run(200, 30_000))
    assert _feed_states(st, [(0, 0.0)] + _run(2000, 2080)) == (1, [2000, 2020, 2040, 2060, 2080],
                                                              ["not continued"])
    # a restart first seen late (its first 15 s went by unseen): more than 10 s behind the stream
    _feed_states(st, _run(2100, 60_000))
    assert _feed_states(st, _run(15_000, 15_080)) == (
        1, [15_000, 15_020, 15_040, 15_060, 15_080], [])


def test_state_stream_follows_a_stream_slower_than_its_window():
    st = validate.state_stream()  # window 20 steps: a 2 Hz stream is confirmed once, then taken
    assert _feed_states(st, _run(0, 2000, every=500)) == (0, [0], [])
    assert _feed_states(st, _run(2500, 3000, every=500)) == (
        0, [500, 1000, 1500, 2000, 2500, 3000], [])
    assert st.window_steps == 500
    # and a restart of it (the restart's states within 5 of its windows of each other)
    assert _feed_states(st, _run(0, 2000, every=500)) == (1, [0, 500, 1000, 1500, 2000], [])


def test_state_stream_with_the_motion_check_rejects_a_position_jump_without_moving():
    st = validate.state_stream(validate.check_state_motion)
    _feed_states(st, _run(0, 10_000))  # at 100 m, step 10 000
    # a finite position 5 km ahead at the next step; one 50 m back; neither moves the stream
    assert _feed_states(st, [(10_020, 5100.0), (10_020, 50.0), (10_020, 100.2)]) == (
        0, [10_020], ["far ahead", "out of order"])
    # a gap of 1 s: 100 m at most (+ 1 m), also while held; a restart has no "before"
    assert _feed_states(st, [(11_020, 250.0)]) == (0, [], ["far ahead"])
    assert _feed_states(st, [(0, 0.0)] + _run(20, 80)) == (1, [0, 20, 40, 60, 80], [])


def test_check_state_motion_and_stamp():
    validate.check_state_motion(_state(1000, 10.0), _state(1020, 12.0))  # 100 m/s x 20 ms
    validate.check_state_motion(_state(1000, 10.0), _state(1020, 12.99))  # + 1 m margin
    with pytest.raises(validate.InputRejected, match=r"distance = 5010 m is \+5000 m from the "
                       r"state 20 steps before \(10 m\): at most 3 m "
                       r"\(100 m/s for 0.02 s \+ 1 m\)"):
        validate.check_state_motion(_state(1000, 10.0), _state(1020, 5010.0))
    validate.check_state_stamp(_state(123_456))
    bad = _state(2000)
    bad.header.stamp.sec = 5
    with pytest.raises(validate.InputRejected, match=r"stamp = 5 s is not the time of step 2000 "
                       r"\(2 s\)") as exc:
        validate.check_state_stamp(bad)
    assert exc.value.reason == validate.MALFORMED


def _ride_sample(**kw):
    base = {f: 0.0 for f in validate.RIDE_SAMPLE_FIELDS}
    base.update(cg_to_front=1.4, cg_to_rear=2.3, tire_load_static_front=5e4,
                tire_load_static_rear=9e4, pitch=0.01, speed=20.0)
    base.update(kw)
    return types.SimpleNamespace(**base)


@pytest.mark.parametrize("kw, words", [
    (dict(pitch_accel=math.nan), "pitch_accel = nan (must be finite)"),
    (dict(distance=math.inf), "distance = inf (must be finite)"),
    (dict(cg_to_rear=0.0), "cg_to_rear = 0 (must be finite and > 0)"),
    (dict(tire_load_static_front=-1.0), "tire_load_static_front = -1 (must be finite and > 0)"),
    (dict(pitch=1.5), "|pitch| must be <= 1 rad"),
    (dict(speed=-101.0), "|speed| must be <= 100 m/s"),
])
def test_ride_sample_problem_names_the_value_and_its_range(kw, words):
    assert validate.ride_sample_problem(_ride_sample()) is None
    why = validate.ride_sample_problem(_ride_sample(**kw))
    assert why is not None and words in why, why
