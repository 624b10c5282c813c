#!/usr/bin/env python3
"""Benchmark of the random-road study: the whole frequency-domain study (225 cases, all 11
outputs), the whole time-domain study (225 cases × 120 s recorded after 5 s of settling, 1 ms
steps, road synthesis included), and the per-step cost of RideStepper (the vehicle node's hot
path). Prints one Markdown section."""

from __future__ import annotations

import os
import sys
import time

import numpy as np

from pitch_sim_pkg.core import study
from pitch_sim_pkg.core.params import vehicle
from pitch_sim_pkg.core.ride_sim import RideStepper
from pitch_sim_pkg.core.road import road_spec, synthesize

FREQ_REPEATS = int(os.environ.get("BENCH_FREQ_REPEATS", "9"))
TIME_REPEATS = int(os.environ.get("BENCH_TIME_REPEATS", "3"))
STEP_REPEATS = int(os.environ.get("BENCH_STEP_REPEATS", "5"))


def dist(xs):
    a = np.asarray(xs, dtype=float)
    return np.percentile(a, 50), np.percentile(a, 99), a.max()


def main() -> int:
    study.run_tables("freq")  # warm imports and caches
    freq = []
    for _ in range(FREQ_REPEATS):
        t0 = time.perf_counter()
        rows, _ = study.run_tables("freq")
        freq.append(time.perf_counter() - t0)
    assert len(rows) == 225
    tdom = []
    for _ in range(TIME_REPEATS):
        t0 = time.perf_counter()
        rows, _ = study.run_tables("time")
        tdom.append(time.perf_counter() - t0)
    simulated = 225 * (study.RECORD_S + study.WARMUP_S)  # case-seconds of simulated time
    p = vehicle("I", "S1")
    road = synthesize(road_spec("medium"), 2000.0, 0.05, seed=1)
    per_step = []
    n_steps = 20000
    for _ in range(STEP_REPEATS):
        st = RideStepper(p, 1e-3, road, 25.0)
        t0 = time.perf_counter()
        for _ in range(n_steps):
            st.step()
        per_step.append((time.perf_counter() - t0) / n_steps * 1e6)

    f50, f99, fmax = dist(freq)
    t50, t99, tmax = dist(tdom)
    s50, s99, smax = dist(per_step)
    print("## Random-road study (bench/bench_study.py)")
    print()
    print("Whole study of Tables 4–6: 3 configurations × 5 tunings × 3 roads × 5 speeds = 225 cases, "
          "all 11 outputs. Time domain: 120 s recorded after 5 s of settling per case at 1 ms "
          "(exact FOH, modal recursion vectorized over the cases; road synthesis included).")
    print()
    print("| what | runs | p50 | p99 | max | target | multiple of real time (p50 / at max) |")
    print("|---|---|---|---|---|---|---|")
    print(f"| frequency-domain study (225 cases) | {FREQ_REPEATS} | {f50 * 1e3:.1f} ms | {f99 * 1e3:.1f} ms | "
          f"{fmax * 1e3:.1f} ms | < 1 s | — |")
    print(f"| time-domain study (225 × 125 s at 1 ms) | {TIME_REPEATS} | {t50:.2f} s | {t99:.2f} s | {tmax:.2f} s | "
          f"< 30 s | {simulated / t50:.0f}× / {simulated / tmax:.0f}× |")
    print(f"| RideStepper.step() (one case, node hot path) | {STEP_REPEATS} × {n_steps} | {s50:.1f} µs | "
          f"{s99:.1f} µs | {smax:.1f} µs | < 1000 µs | {1e3 / s50:.0f}× / {1e3 / smax:.0f}× |")
    print()
    print(f"Ratio time-domain / frequency-domain study (p50): {t50 / f50:.0f}×. "
          f"Simulated time per study: {simulated:.0f} case-seconds ({225 * 125000} case-steps).")
    return 0


if __name__ == "__main__":
    sys.exit(main())
