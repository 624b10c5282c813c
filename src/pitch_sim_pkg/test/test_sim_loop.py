"""SimLoop without ROS: gates, stale inputs, lockstep flow control, end conditions, equality
with the library (simulate_stop, RideStepper)."""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest

from pitch_sim_pkg.core.brake_actuation import BrakeActuation, pressure_kpa, torques_nm
from pitch_sim_pkg.core.braking_model import BrakingOptions
from pitch_sim_pkg.core.braking_sim import HISTORY_FIELDS, BrakingStepper, simulate_stop
from pitch_sim_pkg.core.params import ParameterError, vehicle
from pitch_sim_pkg.core.ride_sim import RideStepper
from pitch_sim_pkg.core.road import FlatRoad, SampledRoad, road_for_run
from pitch_sim_pkg.core.sim_loop import (ROAD_COVERAGE_MARGIN_M, STALE_BRAKE, STALE_ROAD, HeldRoad,
                                         LoopConfig, SimLoop, StartTimeout, road_covers)
from pitch_sim_pkg.core.stepper import Stepper

P = vehicle("I", "S1")
DT = 1e-3
WAIT_S = 30.0  # bound of every wait on a loop thread


class Sink:
    """Records every sample (the stepper's fields and the loop's health) and the call order."""

    def __init__(self) -> None:
        self.publish_failures = 0
        self.rows: list[dict] = []
        self.events: list[tuple] = []
        self.warnings: list[str] = []
        self.missing: list[tuple[bool, bool]] = []
        self.stepper = None
        self.loop: SimLoop | None = None
        self.finished: int | None = None

    def bind(self, stepper, loop) -> None:
        self.stepper, self.loop = stepper, loop

    def sample(self, step: int) -> None:
        s, lp = self.stepper, self.loop
        row = {"step": step, "time_s": s.time_s, "pitch": s.pitch, "distance": s.distance,
               "road_front": s.road_front, "mask": lp.stale_mask,
               "stale_road": lp.stale_road_steps, "stale_brake": lp.stale_brake_steps,
               "pressure": lp.pressure_kpa, "demand": lp.demand_time_s}
        if isinstance(s, BrakingStepper):
            row.update(s.sample())
        self.rows.append(row)
        self.events.append(("sample", step))

    def publish_pitch(self) -> None:
        self.events.append(("pitch", self.rows[-1]["step"]))

    def publish_rest(self, step: int) -> None:
        self.events.append(("rest", step))

    def finish(self, step: int) -> None:
        self.finished = step

    def warning(self, text: str) -> None:
        self.warnings.append(text)

    def inputs_missing(self, road: bool, brake: bool) -> None:
        self.missing.append((road, brake))


class FakePacing:
    """A fake clock: records when each sample was waited for and published."""

    def __init__(self, events: list) -> None:
        self.events = events
        self.t0_wall_ns = 0

    def start(self) -> None:
        self.events.append(("start",))

    def wait(self, step: int) -> None:
        self.events.append(("wait", step))

    def published(self, step: int) -> None:
        self.events.append(("published", step))

    def summary(self) -> dict:
        return {"fake": True}


def braking(road=None, speed=100 / 3.6):
    return BrakingStepper(P, BrakingOptions(), speed, DT, road)


def make_loop(config: LoopConfig, make_stepper=braking, pacing=None, **kw) -> tuple[SimLoop, Sink]:
    sink = Sink()
    loop = SimLoop(make_stepper, P, config, sink, pacing, clock=lambda: 0.0, **kw)
    return loop, sink


def run_in_thread(loop: SimLoop) -> tuple[threading.Thread, dict]:
    out: dict = {}
    th = threading.Thread(target=lambda: out.update(loop.run()), daemon=True)
    th.start()
    return th, out


def wait_until(cond, what: str) -> None:
    deadline = time.monotonic() + WAIT_S
    while not cond():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.001)


def test_both_steppers_satisfy_the_protocol():
    assert isinstance(braking(), Stepper)
    assert isinstance(RideStepper(P, DT, speed_mps=10.0), Stepper)
    ride = RideStepper(P, DT, speed_mps=10.0)
    ride.step(0.0, 0.0)
    assert (ride.steps, ride.time_s, ride.stopped) == (1, DT, False)
    with pytest.raises(ParameterError, match="no brakes"):
        ride.step(1.0, 0.0)


def test_road_covers_needs_the_margin_ahead_and_the_rear_axle_on_the_road():
    L = P.wheelbase
    assert road_covers(0.0, 10.0, L, L)
    assert not road_covers(0.0, 10.0, L - 1e-9, L)  # rear axle behind the start
    assert road_covers(0.0, 10.0, 10.0 - ROAD_COVERAGE_MARGIN_M, L)
    assert not road_covers(0.0, 10.0, 10.0 - ROAD_COVERAGE_MARGIN_M + 1e-9, L)


@pytest.mark.parametrize("realtime", [False, True])
def test_brake_program_on_a_flat_road_gives_simulate_stop_exactly(realtime):
    act = BrakeActuation(demand_time_s=0.2)
    hist = simulate_stop(P, act)
    loop, sink = make_loop(LoopConfig(realtime=realtime, brake_input=True, end="stop"))
    loop.push_brake(act, math.inf)
    summary = loop.run()
    assert len(sink.rows) == len(hist) and summary["steps"] == len(hist) - 1
    for name in HISTORY_FIELDS:
        got = np.array([r[name] for r in sink.rows])
        if name == "pressure":  # the history evaluates it at (k+1)·dt − dt, the loop at k·dt
            np.testing.assert_allclose(got, hist.columns[name], rtol=1e-12, atol=0)
        else:
            np.testing.assert_array_equal(got, hist.columns[name], err_msg=name)
    assert summary["ended"].startswith("stopped") and sink.finished == summary["steps"]
    assert summary["stale_brake_steps"] == summary["stale_road_steps"] == 0
    assert all(r["demand"] == 0.2 for r in sink.rows[1:])


def test_ride_loop_on_a_pushed_road_gives_the_library_stepper_exactly():
    road = road_for_run("rough", 40.0, P.wheelbase, seed=3)
    speed, n = 20.0, 1500

    def ride(r=None):
        return RideStepper(P, DT, road=r, speed_mps=speed)

    loop, sink = make_loop(LoopConfig(realtime=False, road_input=True, end="duration",
                                      duration_steps=n), make_stepper=ride)
    loop.push_road(road)
    summary = loop.run()
    ref = ride(road)
    pitch = [ref.pitch]
    for _ in range(n):
        ref.step()
        pitch.append(ref.pitch)
    assert summary["steps"] == n and summary["ended"].startswith("duration")
    np.testing.assert_array_equal([r["pitch"] for r in sink.rows], pitch)
    assert np.std(pitch) > 0  # the road did reach the model


def test_per_step_order_sample_then_deadline_then_pitch_then_rest():
    loop, sink = make_loop(LoopConfig(realtime=True, end="duration", duration_steps=3),
                           pacing=None)
    loop.pacing = FakePacing(sink.events)
    loop.run()
    assert sink.events == [("start",), ("sample", 0), ("pitch", 0), ("published", 0), ("rest", 0)] + [
        e for k in (1, 2, 3) for e in (("sample", k), ("wait", k), ("pitch", k), ("published", k),
                                        ("rest", k))]
    assert loop.summary()["fake"] is True


def test_realtime_brake_lease_expiry_holds_the_torque_at_valid_until_and_counts():
    act = BrakeActuation(demand_time_s=0.0, reaction_lag_s=0.0, rise_time_s=0.2)
    valid_until, n = 0.05, 100
    loop, sink = make_loop(LoopConfig(realtime=True, brake_input=True, end="duration",
                                      duration_steps=n))
    loop.push_brake(act, valid_until)
    summary = loop.run()
    held = torques_nm(valid_until, act, P)
    stale = [r for r in sink.rows[1:] if (r["step"] - 1) * DT > valid_until]
    assert summary["stale_brake_steps"] == len(stale) == n - 51
    for r in sink.rows[1:]:
        t = (r["step"] - 1) * DT  # the step ending at this sample started at t
        if t > valid_until:
            assert (r["brake_torque_front"], r["brake_torque_rear"]) == held
            assert r["pressure"] == pressure_kpa(valid_until, act) and r["mask"] == STALE_BRAKE
        else:
            assert (r["brake_torque_front"], r["brake_torque_rear"]) == torques_nm(t, act, P)
            assert r["mask"] == 0
    assert held[0] < torques_nm(n * DT, act, P)[0]  # the program would have risen further
    assert len([w for w in sink.warnings if "brake command stale" in w]) == 1  # fake clock: once


def test_realtime_road_running_out_holds_its_end_and_counts():
    L, speed = P.wheelbase, 20.0
    x = np.arange(0.0, 12.0 + 1e-9, 0.05)
    road = SampledRoad(0.0, 0.05, 0.01 * np.sin(x))
    loop, sink = make_loop(LoopConfig(realtime=True, road_input=True, end="duration",
                                      duration_steps=400), make_stepper=lambda r=None: RideStepper(
                                          P, DT, road=r, speed_mps=speed))
    loop.push_road(road)
    summary = loop.run()
    # step k -> k+1 is fresh while the front axle at L + k·V·dt has the margin ahead of it
    fresh = [k for k in range(400) if road_covers(0.0, 12.0, L + k * speed * DT, L)]
    assert summary["stale_road_steps"] == 400 - len(fresh) > 0
    last = sink.rows[-1]
    assert last["mask"] == STALE_ROAD and last["road_front"] == pytest.approx(road.height_slope(12.0)[0])
    assert isinstance(loop.stepper.road, HeldRoad)
    assert len([w for w in sink.warnings if "road stale" in w]) == 1


def test_realtime_stays_on_the_initial_road_while_segments_still_arrive():
    ahead = SampledRoad(50.0, 0.05, np.full(1001, 0.3))  # does not reach the axles yet
    loop, sink = make_loop(LoopConfig(realtime=True, road_input=True, end="duration",
                                      duration_steps=50))
    loop.push_road(ahead)
    summary = loop.run()
    assert summary["stale_road_steps"] == 0 and isinstance(loop.stepper.road, FlatRoad)
    assert all(r["road_front"] == 0.0 and r["mask"] == 0 for r in sink.rows)


def test_realtime_says_once_which_input_never_came():
    loop, sink = make_loop(LoopConfig(realtime=True, road_input=True, brake_input=True,
                                      end="duration", duration_steps=20, check_inputs_at_step=10))
    loop.run()
    assert sink.missing == [(True, True)]


def test_lockstep_waits_for_late_inputs_then_runs_as_the_library():
    act = BrakeActuation(demand_time_s=0.0)
    loop, sink = make_loop(LoopConfig(realtime=False, brake_input=True, end="duration",
                                      duration_steps=30))
    th, out = run_in_thread(loop)
    assert not loop.inputs_ready(0) and "a brake command" in loop.missing(0)
    assert sink.rows == []  # nothing before the inputs of sample 0
    loop.push_brake(act, 0.010)  # valid for steps 0..10 only
    wait_until(lambda: loop.steps == 11, "step 11")
    assert not loop.inputs_ready(11) and th.is_alive()
    loop.push_brake(act, math.inf)  # the renewed lease
    th.join(WAIT_S)
    assert out["steps"] == 30 and out["stale_brake_steps"] == 0
    hist = simulate_stop(P, act, max_time_s=0.030)
    np.testing.assert_array_equal([r["pitch"] for r in sink.rows], hist.pitch)


def test_wall_time_starts_at_sample_0_not_before_the_wait_for_the_first_inputs():
    now, reads = {"s": 0.0}, []

    def clock() -> float:
        reads.append(now["s"])
        return now["s"]

    loop = SimLoop(braking, P, LoopConfig(realtime=False, brake_input=True, end="duration",
                                          duration_steps=10), Sink(), clock=clock)
    th, out = run_in_thread(loop)
    wait_until(lambda: len(reads) >= 2, "the run to start waiting")  # run() and the wait
    assert loop.missing(0) == "a brake command"
    now["s"] = 7.0  # seven seconds of waiting
    loop.push_brake(BrakeActuation(), math.inf)
    th.join(WAIT_S)
    assert out["steps"] == 10 and out["wall_time_s"] == 0.0  # the fake clock stood still since


def test_lockstep_gate_holds_at_min_ack_plus_lead_and_rejects_garbage_acks():
    lead = 10
    loop, sink = make_loop(LoopConfig(realtime=False, consumers=("a", "b"), max_lead_steps=lead,
                                      end="duration", duration_steps=60))
    th, out = run_in_thread(loop)
    wait_until(lambda: loop.steps == lead - 1, "the first lead")  # no acks: min ack -1
    assert not loop.inputs_ready(loop.steps) and "consumer progress from a, b" in loop.missing(loop.steps)
    assert loop.push_progress("a", 5) is None and not loop.inputs_ready(loop.steps)  # b missing
    assert loop.push_progress("b", 5) is None
    wait_until(lambda: loop.steps == 5 + lead, "the lead over the acks")
    reasons = [loop.push_progress(who, step)[0] for who, step in
               (("a", 2**64 - 1), ("b", loop.steps + 1), ("a", -1), ("zz", 3))]
    assert reasons == ["far ahead", "far ahead", "out of range", "undeclared consumer"]
    assert loop.rejected_progress == 4
    assert loop.steps == 15 and not loop.inputs_ready(15)  # garbage moved nothing
    assert th.is_alive()
    while th.is_alive():  # honest consumers from now on
        loop.push_progress("a", loop.steps)
        loop.push_progress("b", loop.steps)
        assert loop.steps <= min(loop._acks.values()) + lead
        th.join(0.001)
    assert out["steps"] == 60 and out["rejected_progress"] == 4
    assert loop.push_progress("a", 60) is None and loop.push_progress("b", 60) is None
    assert loop.drain(timeout_s=0.0) == []


def test_drain_names_the_consumers_behind_the_last_step():
    loop, _ = make_loop(LoopConfig(realtime=False, consumers=("a", "b"), max_lead_steps=100,
                                   end="duration", duration_steps=20))
    loop.run()
    assert loop.push_progress("a", 20) is None
    assert loop.drain(timeout_s=0.0) == ["b"]


def test_end_none_runs_until_stop_and_says_interrupted():
    loop, sink = make_loop(LoopConfig(realtime=True))
    th, out = run_in_thread(loop)
    wait_until(lambda: loop.steps >= 100, "100 steps")
    loop.stop()
    th.join(WAIT_S)
    assert out["ended"] == "interrupted" and sink.finished == out["steps"] >= 100


def test_end_stop_is_the_first_sample_below_the_stop_speed():
    loop, sink = make_loop(LoopConfig(realtime=False, brake_input=True, end="stop"))
    loop.push_brake(BrakeActuation(), math.inf)
    out = loop.run()
    speeds = [r["speed"] for r in sink.rows]
    assert speeds[-1] < BrakingOptions().stop_speed_mps <= speeds[-2]
    assert out["ended"].startswith("stopped")


def test_end_duration_and_a_change_while_running():
    loop, sink = make_loop(LoopConfig(realtime=False, end="duration", duration_steps=25))
    assert loop.run()["steps"] == 25
    loop, sink = make_loop(LoopConfig(realtime=False))
    th, out = run_in_thread(loop)
    wait_until(lambda: loop.steps >= 10, "10 steps")
    loop.set_end("duration", 5)  # already past: ends after the next step
    th.join(WAIT_S)
    assert out["ended"].startswith("duration") and out["steps"] >= 11
    with pytest.raises(ParameterError, match="end = 'never'"):
        loop.set_end("never", 5)


def test_stop_before_the_inputs_arrive_ends_without_a_sample():
    loop, sink = make_loop(LoopConfig(realtime=False, road_input=True))
    th, out = run_in_thread(loop)
    loop.stop()
    th.join(WAIT_S)
    assert out["steps"] == 0 and sink.rows == [] and sink.finished is None


def test_alive_false_ends_the_run_quietly():
    state = {"alive": True}
    loop, sink = make_loop(LoopConfig(realtime=False), alive=lambda: state["alive"])
    th, out = run_in_thread(loop)
    wait_until(lambda: loop.steps >= 64, "64 steps")
    state["alive"] = False
    th.join(WAIT_S)
    assert out["ended"] == "interrupted" and out["steps"] % 64 == 0


def test_bad_config_is_one_clear_error():
    with pytest.raises(ParameterError, match="end = 'soon' is not allowed"):
        LoopConfig(realtime=True, end="soon")
    with pytest.raises(ParameterError, match="max_lead_steps = 0"):
        LoopConfig(realtime=False, max_lead_steps=0)


def test_start_waits_for_every_consumer_and_ready_then_times_out_naming_them():
    """start_timeout_s: no sample before every declared consumer reported (step 0 is its
    "ready") and ready() says nothing is missing; else a one-line StartTimeout naming them."""
    missing = {"text": "subscribers of /sprung/pitch"}
    cfg = LoopConfig(realtime=False, consumers=("a", "b"), end="duration", duration_steps=20,
                     start_timeout_s=30.0)
    loop, sink = make_loop(cfg)
    loop.ready = lambda: missing["text"]
    th, out = run_in_thread(loop)
    assert loop.push_progress("a", 0) is None
    th.join(0.05)
    assert th.is_alive() and loop.steps == 0 and sink.finished is None  # b not yet
    assert loop.push_progress("b", 0) is None
    th.join(0.05)
    assert th.is_alive() and loop.steps == 0  # the adapter's own condition still missing
    missing["text"] = ""
    loop._wake.set()
    th.join(WAIT_S)
    assert out["steps"] == 20
    ticks = iter(range(10**6))  # a clock that moves 1 s per reading
    late, sink = make_loop(cfg)
    late.clock = lambda: float(next(ticks))
    late.push_progress("a", 0)
    with pytest.raises(StartTimeout, match=r"^not started: consumers b not matched after 30 s"):
        late.run()
    assert late.steps == 0 and sink.finished is None
