"""Benchmark of ``pitch-study explore`` on Dask (issue 14): cases per second of the three
scenarios serially and on an embedded LocalCluster of 1 and 2 workers, the per-task overhead,
task and result sizes, the batch braking against the scalar stepper, a 100 000-case
frequency-domain exploration and a 10 000-stop braking Monte Carlo.

Prints one Markdown section. A *ride case* is one vehicle on one road at one speed (the unit of
``pitch-study tables``' 225 cases); a design on the paper's 3 roads × 5 speeds is 15 ride cases.
A *stop* is one braking run from 100 km/h with the paper's program. Cluster start-up is timed
apart (it is paid once per command). Shared, noisy machine: ratios come from one run.
"""

from __future__ import annotations

import functools
import os
import pickle
import statistics
import subprocess
import sys
import time


from pitch_sim_pkg import engine as eng
from pitch_sim_pkg.core import explore as ex
from pitch_sim_pkg.core.braking_batch import simulate_stops
from pitch_sim_pkg.core.braking_sim import simulate_stop
from pitch_sim_pkg.core.params import vehicle

V = vehicle("I", "S1")
SPACE = ex.design_space({"ksf": [1.5e5, 5e5], "ksr": [4e5, 8e5]}, V)
RIDE_PER_DESIGN = 15


def _study(**kw) -> ex.Study:
    return ex.Study(vehicle=V, loads=ex.load_cases(None, V), baseline=ex.Point(V.ksf, V.ksr), **kw)


FREQ = _study(objectives=("nca_pitch", "ncd"))
TIME = _study(objectives=("nca_pitch", "ncd"),
              ride=ex.ride_scenario({"method": "time", "record_s": 10.0, "warmup_s": 1.0}))
BRAKE = _study(objectives=("peak_pitch", "stop_distance"))


#: A fixed single-threaded CPU load (numpy elementwise work, as the frequency-domain ride is):
#: the platform's own 2-process scaling, measured beside the engine's.
_BURN = ("import numpy as np\n"
         "a = np.random.default_rng(0).random((200, 200))\n"
         "for _ in range(1500):\n"
         "    b = np.sin(a) * np.cos(a) + a\n")


def platform_scaling(rounds: int = 3) -> list[float]:
    """Per round, two copies of _BURN at once against one alone: 2 x t_alone / t_both (2.0: two
    real cores; a VM's vCPUs that share a core, or a busy host, give less)."""
    cmd = [sys.executable, "-c", _BURN]
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    out = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        subprocess.run(cmd, env=env, check=True)
        alone = time.perf_counter() - t0
        t0 = time.perf_counter()
        procs = [subprocess.Popen(cmd, env=env) for _ in range(2)]
        for p in procs:
            p.wait()
        out.append(2 * alone / (time.perf_counter() - t0))
    return out


def _noop(batch):
    return [None] * len(batch)


def _timed_run(e: eng.Engine, st: ex.Study, n_designs: int, size: int | None = None) -> tuple[float, int, int]:
    """(wall s, explore cases, batch size) of evaluating n_designs (+ the baseline) on ``e``."""
    cs = ex.cases(st, SPACE.points(n_designs, 1, V))
    size = size or eng.batch_size(len(cs), ex.case_cost_s(st), min_cases=ex.min_batch(st))
    t0 = time.perf_counter()
    e.map_batches(functools.partial(ex.evaluate_batch, st), cs, size)
    return time.perf_counter() - t0, len(cs), size


def _row(label, unit, per_case, results):
    rates = [n * per_case / w for w, n, _ in results]  # serial, 1 worker, 2 workers
    cells = [f"{r:.1f}" for r in rates]
    return (f"| {label} | {unit} | " + " | ".join(cells)
            + f" | {rates[2] / rates[1]:.2f}× | {rates[2] / rates[0]:.2f}× | {results[2][2]} |")


def main() -> None:
    lines = ["## Design-space exploration on Dask (bench/bench_explore.py)", "",
             f"Load average at the start: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores.", ""]
    runs = {"freq": (FREQ, 200, RIDE_PER_DESIGN, "ride cases/s (freq)"),
            "time": (TIME, 39, RIDE_PER_DESIGN, "ride cases/s (time, 11 s at 1 ms)"),  # ~4 s a run
            "braking": (BRAKE, 999, 1, "stops/s (batch RK4)")}
    res: dict[str, list] = {k: [] for k in runs}
    platform = platform_scaling()
    with eng.engine("none") as e:
        for k, (st, n, _, _) in runs.items():
            res[k].append(_timed_run(e, st, n))
    starts = {}
    overhead = {}
    sizes = {}
    for workers in (1, 2):
        t0 = time.perf_counter()
        with eng.engine("local", n_workers=workers) as e:
            starts[workers] = time.perf_counter() - t0
            e.map_batches(_noop, list(range(4)), 1)  # warm the workers' imports
            e.map_batches(functools.partial(ex.evaluate_batch, FREQ), ex.cases(FREQ, SPACE.points(2, 1, V)), 3)
            for k, (st, n, _, _) in runs.items():
                res[k].append(_timed_run(e, st, n))
            if workers == 2:
                n_tasks = 400
                t0 = time.perf_counter()
                e.map_batches(_noop, list(range(n_tasks)), 1)
                overhead["noop"] = (time.perf_counter() - t0) / n_tasks
                # the two headline runs
                t0 = time.perf_counter()
                cs = ex.cases(FREQ, SPACE.points(100_000 // RIDE_PER_DESIGN, 2, V))
                size = eng.batch_size(len(cs), ex.case_cost_s(FREQ))
                e.map_batches(functools.partial(ex.evaluate_batch, FREQ), cs, size)
                overhead["freq100k"] = (time.perf_counter() - t0, len(cs) * RIDE_PER_DESIGN, size, len(cs))
                mc = _study(objectives=("peak_pitch", "stop_distance"),
                            uncertainty=ex.uncertainty({"draws": 2000, "seed": 11, "spread": {
                                "ms": 0.05, "Is": 0.1, "h": 0.05, "ktf": 0.05, "ktr": 0.05, "tire_mu": 0.1}}))
                cs = ex.cases(mc, SPACE.points(4, 3, V))
                size = eng.batch_size(len(cs), ex.case_cost_s(mc), min_cases=ex.min_batch(mc))
                t0 = time.perf_counter()
                out = e.map_batches(functools.partial(ex.evaluate_batch, mc), cs, size)
                overhead["mc10k"] = (time.perf_counter() - t0, len(cs), size)
                rows = ex.point_rows(mc, SPACE.points(4, 3, V), cs, out)
                overhead["mc_spread"] = (rows[0]["peak_pitch_p5"], rows[0]["peak_pitch_p95"])
                for k, (st, n, _, _) in runs.items():
                    cs = ex.cases(st, SPACE.points(n, 1, V))
                    size = eng.batch_size(len(cs), ex.case_cost_s(st), min_cases=ex.min_batch(st))
                    batch = cs[:size]
                    sizes[k] = (len(pickle.dumps((functools.partial(ex.evaluate_batch, st), batch))),
                                len(pickle.dumps(ex.evaluate_batch(st, batch[:min(len(batch), 4)]))) / min(len(batch), 4),
                                size)
    # batch vs scalar braking, in CPU time of this process (other jobs on the machine change
    # the wall time of one more than of the other)
    vs = [p.apply(V) for p in SPACE.points(1000, 4, V)]
    t0 = time.process_time()
    simulate_stops(vs)
    t_batch = (time.process_time() - t0) / len(vs)
    t0 = time.process_time()
    for p in vs[:4]:
        simulate_stop(p).metrics()
    t_scalar = (time.process_time() - t0) / 4

    lines += ["Scaling is 2 workers over 1 worker (the goal: ≥ 1.7×); serial runs in this process, "
              "where numpy's BLAS may use both cores, while a Dask worker's is limited to one thread.", "",
              "| scenario | unit | serial | 1 worker | 2 workers | 2 workers / 1 worker | 2 workers / serial "
              "| explore cases a task |",
              "|---|---|---|---|---|---|---|---|"]
    for k, (_, _, per, unit) in runs.items():
        lines.append(_row(k, unit, per, res[k]))
    platform += platform_scaling()  # after the engine runs too: the machine may have changed
    lines += ["", "- The platform's own scaling, measured before and after the engine runs: two "
                  "single-threaded numpy processes at once against one alone, "
                  + ", ".join(f"{x:.2f}×" for x in platform)
                  + f" (median {statistics.median(platform):.2f}×; 2.0×: two free cores), the "
                  "bound the engine's 2-worker scaling is measured against (runs vary this much).",
              f"- Cluster start-up (LocalCluster, spawn, imports): 1 worker {starts[1]:.1f} s, "
                  f"2 workers {starts[2]:.1f} s (once per command).",
              f"- Per-task overhead on 2 workers: {overhead['noop'] * 1e3:.1f} ms a task "
              f"(400 no-op tasks); a frequency-domain task of the default size runs "
              f"{eng.MIN_TASK_S:g}-{eng.MAX_TASK_S:g} s, so scheduling is "
              f"{overhead['noop'] / eng.MIN_TASK_S * 100:.1f} % or less of it.",
              f"- Batch braking vs the scalar stepper (CPU time): {t_batch * 1e3:.1f} ms a stop in a "
              f"batch of 1000 vs {t_scalar * 1e3:.0f} ms a stop alone: {t_scalar / t_batch:.0f}×.",
              ]
    w, n_ride, size, n_cases = overhead["freq100k"]
    lines.append(f"- 100 000-case frequency-domain exploration ({n_cases - 1} designs + baseline × 15 ride "
                 f"cases = {n_ride} ride cases, {size} designs a task) on 2 workers: {w:.0f} s "
                 f"({n_ride / w:.0f} ride cases/s).")
    w, n, size = overhead["mc10k"]
    p5, p95 = overhead["mc_spread"]
    lines.append(f"- 10 000-stop braking Monte Carlo (5 designs × 2000 draws of ms, Is, h, ktf, ktr, "
                 f"tire_mu; {size} stops a task) on 2 workers: {w:.0f} s ({n / w:.1f} stops/s); "
                 f"peak pitch of design 0: p5 {p5 * 1e3:.2f} mrad, p95 {p95 * 1e3:.2f} mrad.")
    lines.append("- Task and result sizes (pickled): "
                 + "; ".join(f"{k}: task {b / 1024:.1f} KiB for {s} cases, {r:.0f} B a result"
                             for k, (b, r, s) in sizes.items()) + ".")
    lines.append(f"- Load average at the end: {os.getloadavg()[0]:.1f} (other processes share the cores).")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
