"""The side-by-side measure of issue 15 (bench/bench_realtime_floor.py): the C pacer run beside
the vehicle, cut to the vehicle's window, and their misses matched; and the C pacer's own
contract (its misses on the vehicle's clock, a clean stop on SIGINT). No timing is asserted."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))

from bench_realtime_floor import median_text, ratio, ratio_text, same_minutes  # noqa: E402 - bench/ is not a package
from pacing_floor import c_binary  # noqa: E402

MS = 1_000_000


def _vehicle(t0: int, steps: int, misses: list[tuple[int, int]]) -> dict:
    """A vehicle summary with misses given as (deadline ms after t0, published ms after t0)."""
    return {"t0_monotonic_ns": t0, "published": steps, "missed": len(misses),
            "misses_ns": [[t0 + d * MS, -1, t0 + p * MS] for d, p in misses]}


def _c_loop(t0: int, steps: int, misses: list[tuple[int, int]], missed: int | None = None) -> dict:
    return {"t0_monotonic_ns": t0, "published": steps, "missed": len(misses) if missed is None else missed,
            "misses_ns": [[t0 + d * MS, -1, t0 + s * MS] for d, s in misses]}


def test_the_c_loop_is_cut_to_the_vehicles_window():
    # The C loop starts 5 s before the vehicle and ends 5 s after: steps 5001..15001 are due in
    # the vehicle's window [t0, t0 + 10 s]; its misses outside it do not count.
    t0 = 1_000 * 1000 * MS
    c = _c_loop(t0 - 5000 * MS, 20_000, [(100, 102), (5_200, 5_202), (16_000, 16_002)])
    m = same_minutes(_vehicle(t0, 10_001, []), c)
    assert m["floor"] == {"missed": 1, "published": 10_001}
    assert m["floor_own"] == 1 and m["shared"] == 0 and m["own"] == 0


def test_a_miss_in_the_same_burst_is_shared_and_the_others_are_own():
    t0 = 7 * MS
    # Vehicle: misses due at 100 and 300 ms; the C loop (started 3 ms before): at 104 ms, 4 ms
    # after the vehicle's first (the same burst, not the same instants), and at 500 ms (alone).
    v = _vehicle(t0, 1000, [(100, 101.5), (300, 301.3)])
    c = _c_loop(t0 - 3 * MS, 1010, [(104 + 3, 105.2 + 3), (500 + 3, 501.2 + 3)])
    m = same_minutes(v, c)
    assert (m["shared"], m["own"], m["floor_own"]) == (1, 1, 1)
    assert m["own_woke_late"] == 0  # its own miss has no wake-up time (-1): not put on the wake
    assert m["floor"]["missed"] == 2 and not m["truncated"]
    assert ratio(v, m["floor"]) == 1.0  # 2 late in both, about as many steps


def test_the_vehicles_own_misses_woken_late_are_told_from_those_held_after_waking():
    v = _vehicle(0, 1000, [(100, 101.5), (300, 301.3)])
    v["misses_ns"][0][1] = 101.2 * MS  # woke 1.2 ms after its deadline: the kernel or the host
    v["misses_ns"][1][1] = 300.1 * MS  # woke on time, held 1.2 ms after: its own work or a lock
    m = same_minutes(v, _c_loop(0, 1000, []))
    assert (m["own"], m["own_woke_late"]) == (2, 1)


def test_both_loops_late_sleeps_are_counted_alike():
    # The C loop's "woken up" is its sleep's return: late (> 1 ms) for its miss at 100 ms, on
    # time (held in the spin) for the one at 300 ms; a catch-up step (-1) and a late sleep
    # outside the vehicle's window do not count. The vehicle's count is its summary's own.
    t0 = 10_000 * MS
    c = _c_loop(t0 - 1000 * MS, 3000, [(1100, 1101.5), (1101, 1101.6), (1300, 1301.2), (2500, 2501.5)])
    for m, woke in zip(c["misses_ns"], (1101.3, -1, 1300.1, 2501.3)):
        m[1] = -1 if woke < 0 else t0 - 1000 * MS + woke * MS
    v = _vehicle(t0, 1001, [(100, 101.5)])
    assert same_minutes(v, c)["slept_late"] is None  # a summary from before the count
    v["slept_late"] = 3
    m = same_minutes(v, c)
    assert (m["slept_late"], m["floor_slept_late"]) == (3, 1)


def test_misses_further_apart_than_a_burst_are_not_shared():
    v = _vehicle(0, 1000, [(200, 201.5)])
    assert same_minutes(v, _c_loop(0, 1000, [(211, 212.5)]))["shared"] == 0  # 11 ms apart
    assert same_minutes(v, _c_loop(0, 1000, [(190, 191.5)]))["shared"] == 1  # 10 ms: the edge


def test_the_chance_level_matches_the_c_loops_misses_moved_by_seconds():
    # 60 s; the C loop missing 10 s after each of the vehicle's misses: none shared as they are,
    # all of them once moved by the control's shift (10.007 s) round the window.
    v = _vehicle(0, 60_001, [(1_000, 1_002), (20_000, 20_002)])
    c = _c_loop(0, 60_001, [(50_993, 50_995), (9_993, 9_995)])
    m = same_minutes(v, c)
    assert m["shared"] == 0 and m["by_chance"] == 2


def test_a_side_that_kept_fewer_misses_than_it_counted_says_so():
    v = _vehicle(0, 1000, [(200, 201.5)])
    assert not same_minutes(v, _c_loop(0, 1000, []))["truncated"]
    assert same_minutes(v, _c_loop(0, 1000, [], missed=1001))["truncated"]
    v["missed"] = 1001
    assert same_minutes(v, _c_loop(0, 1000, []))["truncated"]


def test_the_c_pacer_stops_on_sigint_and_prints_its_misses_on_the_monotonic_clock():
    start = time.monotonic_ns()
    p = subprocess.Popen([c_binary(), "600", "200", "0", "-1", "0"], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(0.5)  # some steps run; how many does not matter
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 0, err
    s = json.loads(out)
    assert 0 < s["published"] < 600_000  # stopped early, and says how many steps it ran
    assert start <= s["t0_monotonic_ns"] <= time.monotonic_ns()  # time.monotonic_ns's clock
    assert len(s["misses_ns"]) == min(s["missed"], 1000)
    for deadline, woke, seen in s["misses_ns"]:
        assert seen - deadline > MS and (woke == -1 or woke >= deadline - 200_000)


def _late(missed: int, steps: int = 60_000) -> dict:
    return {"missed": missed, "published": steps}


def test_no_miss_on_either_side_is_no_ratio_and_a_floor_without_one_a_lower_bound():
    assert ratio_text(_late(0), _late(0)) == "0 : 0"  # not 0.00x: it says nothing of the ratio
    assert ratio_text(_late(0), _late(3)) == "0.00×"
    assert ratio_text(_late(2), _late(0)) == "≥ 2.00×"  # the floor counted as one miss
    assert ratio_text(_late(6), _late(4)) == "1.50×"


def test_the_median_leaves_out_the_rounds_with_no_miss_and_says_how_many():
    rounds = [(_late(0), _late(0)), (_late(6), _late(4)), (_late(1), _late(1)), (_late(3), _late(1))]
    assert median_text(rounds) == "1.50× (1 of 4 rounds with no miss on either side left out)"
    assert median_text(rounds, "goal ≤ 2×") == ("1.50× (goal ≤ 2×; 1 of 4 rounds with no miss on "
                                                "either side left out)")
    assert median_text(rounds[1:]) == "1.50×"
    assert median_text(rounds[1:], "goal ≤ 2×") == "1.50× (goal ≤ 2×)"
    assert median_text([(_late(0), _late(0))] * 3) == "— (no miss on either side in 3 of 3 rounds)"
    # set-up B on one CPU has no loaded floor: that round is neither a ratio nor "no miss"
    assert median_text([(_late(2), None), (_late(2), _late(1))]) == "2.00×"
