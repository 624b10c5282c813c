"""Benchmark of the braking stepper: cost of one 1 ms step and of a full stop from 100 km/h.

Prints one Markdown section. Per-step times are measured one by one with perf_counter_ns over
whole stops (every phase: cruise, rise, hold, low speed), so p99/max include the machine's
noise. Side by side in the same run: the step alone, the step plus what a node adds per step
(torques_nm and the derived outputs), the step on a sampled random road, and a numpy-array RK4
over the same right-hand side (the "no numpy per step" choice, measured).
"""

from __future__ import annotations

import gc
import time

import numpy as np

from pitch_sim_pkg.core import braking_model as bm
from pitch_sim_pkg.core.brake_actuation import BrakeActuation, torques_nm
from pitch_sim_pkg.core.braking_sim import BrakingStepper, simulate_stop
from pitch_sim_pkg.core.params import vehicle
from pitch_sim_pkg.core.road import road_for_run

P = vehicle("I", "S1")
ACT = BrakeActuation()
TARGET_US = 25.0


def per_step_ns(road=None, with_outputs=False, repeats=3) -> np.ndarray:
    out = []
    clock = time.perf_counter_ns
    for _ in range(repeats):
        s = BrakingStepper(P, road=road)
        k = 0
        gc.disable()
        try:
            while not s.stopped and k < 20000:
                tf, tr = torques_nm(k * 1e-3, ACT, P)  # outside the timed region for the bare step
                if with_outputs:
                    t0 = clock()
                    tf, tr = torques_nm(k * 1e-3, ACT, P)
                    s.step(tf, tr)
                    s.sample()
                    t1 = clock()
                else:
                    t0 = clock()
                    s.step(tf, tr)
                    t1 = clock()
                out.append(t1 - t0)
                k += 1
        finally:
            gc.enable()
    return np.array(out, dtype=float)


def numpy_rk4_ns(n=3000) -> np.ndarray:
    """RK4 on numpy arrays with the same scalar RHS wrapped as eq20_rhs (the alternative)."""
    y = bm.initial_state(P, 100 / 3.6)
    u = np.zeros(bm.N_INPUT)
    dt = 1e-3
    out = []
    clock = time.perf_counter_ns
    for k in range(n):
        u[0], u[1] = torques_nm(k * dt, ACT, P)
        t0 = clock()
        k1 = bm.eq20_rhs(y, u, P)
        k2 = bm.eq20_rhs(y + 0.5 * dt * k1, u, P)
        k3 = bm.eq20_rhs(y + 0.5 * dt * k2, u, P)
        k4 = bm.eq20_rhs(y + dt * k3, u, P)
        y = y + dt / 6 * (k1 + 2 * (k2 + k3) + k4)
        out.append(clock() - t0)
    return np.array(out, dtype=float)


def stat(ns: np.ndarray) -> tuple[float, float, float]:
    us = ns / 1e3
    return float(np.percentile(us, 50)), float(np.percentile(us, 99)), float(us.max())


def main() -> None:
    road = road_for_run("rough", 300.0, P.wheelbase, seed=1)
    cases = [
        ("step() alone, flat road", per_step_ns()),
        ("step() + torques_nm + sample() (what a node does), flat", per_step_ns(with_outputs=True)),
        ("step() alone, sampled ISO C road", per_step_ns(road=road)),
        ("numpy-array RK4 over eq20_rhs (alternative, not used)", numpy_rk4_ns()),
    ]
    base = stat(cases[0][1])[0]
    stops = []
    for _ in range(3):
        t0 = time.perf_counter()
        h = simulate_stop(P, ACT)
        stops.append((time.perf_counter() - t0, h.t[-1], len(h)))
    wall = np.array([s[0] for s in stops])
    sim_t = stops[0][1]
    print("## Braking stepper (Eq. 20, RK4, 1 ms)")
    print()
    print(f"Configuration I S1 from 100 km/h, 172 kPa; per-step times over whole stops "
          f"({len(cases[0][1])} steps per row, perf_counter_ns around each call). Target ≤ {TARGET_US:g} µs per step.")
    print()
    print("| what | p50 (µs) | p99 (µs) | max (µs) | p50 / step alone |")
    print("|---|---|---|---|---|")
    for name, ns in cases:
        p50, p99, mx = stat(ns)
        print(f"| {name} | {p50:.2f} | {p99:.2f} | {mx:.1f} | {p50 / base:.2f} |")
    print()
    print(f"Full stop with `simulate_stop` (records all 27 columns every step): {sim_t:.3f} s simulated, "
          f"{stops[0][2]} samples; wall time min/median/max {wall.min():.3f} / {np.median(wall):.3f} / "
          f"{wall.max():.3f} s over 3 runs; faster than real time by "
          f"{sim_t / np.median(wall):.0f}× (real-time ratio {np.median(wall) / sim_t:.4f}).")
    p50 = stat(cases[0][1])[0]
    print()
    print(f"Verdict: step p50 {p50:.2f} µs {'≤' if p50 <= TARGET_US else '>'} target {TARGET_US:g} µs.")


if __name__ == "__main__":
    main()
