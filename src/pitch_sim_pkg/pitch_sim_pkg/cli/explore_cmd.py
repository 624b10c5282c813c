"""``pitch-study explore``: tune a truck's springs and damping over a design space (issue 14).

    pitch-study explore [--vehicle FILE.yaml | --config I] [--space SPACE.yaml] [--points FILE.csv]
                        [--samples N] [--seed S] [--refine N] [--refine-popsize P]
                        [--objectives a,b] [--constraint 'ncd < 1' ...]
                        [--baseline own|S1..S5|KSF,KSR] [--rank mean|p5|p95] [--weights a=1,b=2]
                        [--method freq|time] [--scheduler none|local|ADDRESS] [--workers N]
                        [--batch-size N] [--scheduler-timeout S] [--quiet]
                        [--format table|json|csv|markdown] [--out FILE.parquet] [--plot DIR]

The design space, load cases, scenarios, objectives, constraints and uncertainty come from the
YAML (core/explore.py; src/pitch_sim_pkg/config/explore_example.yaml); options override it.
Cases run on the engine of ``pitch_sim_pkg.engine`` (default: an embedded LocalCluster, one
worker per core). ``--refine N`` adds N generations of differential evolution started from the
best evaluated designs (core/explore.py ``refine``), each generation one engine map; its designs
join the points (``"source": "refine"``). JSON: ``{"vehicle", "points", "front", "recommended",
"engine"}`` and, with --refine, ``"refine"``. Bad input: one line on stderr, exit status 2.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import sys
from typing import Any, Callable, Sequence

from pitch_sim_pkg import engine as eng
from pitch_sim_pkg.cli import plotting_explore
from pitch_sim_pkg.contract.parameters import EXPLORE_REFINE, EXPLORE_REFINE_POPSIZE
from pitch_sim_pkg.contract.schema import option_type
from pitch_sim_pkg.core import explore as ex
from pitch_sim_pkg.core.measures import pitch_margin
from pitch_sim_pkg.core.params import CONFIG_NAMES, CONFIGURATIONS, TUNINGS, TUNING_NAMES, load_yaml, vehicle
from pitch_sim_pkg.output import FORMATS, UsageError, emit, json_safe

DEFAULT_SAMPLES = 64


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``explore`` on ``subparsers`` (study.py's EXTERNAL_COMMANDS)."""
    p = subparsers.add_parser(
        "explore", help="design-space exploration: Pareto front of spring/damping designs",
        description="Evaluate spring/damping designs of a truck over load cases, roads and "
                    "parameter uncertainty on Dask; print every point, the Pareto front and a "
                    "recommendation.")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--vehicle", metavar="FILE.yaml", help="the truck (params.load_yaml)")
    src.add_argument("--config", choices=CONFIG_NAMES, help="one of the paper's configurations (default I)")
    p.add_argument("--space", metavar="SPACE.yaml", help="design space, loads, scenarios, objectives (YAML)")
    p.add_argument("--points", metavar="FILE.csv", help="evaluate exactly these designs (ksf,ksr[,csf,csr])")
    p.add_argument("--samples", type=int, help=f"Sobol samples of the space (default {DEFAULT_SAMPLES})")
    p.add_argument("--seed", type=int, help="Sobol scrambling and refinement seed (default 1)")
    p.add_argument("--refine", type=option_type(EXPLORE_REFINE), default=0, metavar="N",
                   help=f"{EXPLORE_REFINE.describe()}: minimizes the recommendation's weighted sum "
                        "over the space; costs N × popsize designs")
    p.add_argument("--refine-popsize", type=option_type(EXPLORE_REFINE_POPSIZE), metavar="P",
                   help=EXPLORE_REFINE_POPSIZE.describe())
    p.add_argument("--objectives", help=f"comma-separated, of: {', '.join(ex.OBJECTIVES)}")
    p.add_argument("--constraint", action="append", default=[], metavar="EXPR",
                   help="e.g. 'ncd < 1' or 'peak_travel < 0.08' (repeatable)")
    p.add_argument("--baseline", default="own",
                   help="normalization tuning: own (the vehicle's springs), S1..S5, or KSF,KSR in N/m")
    p.add_argument("--rank", choices=ex.STATISTICS, default="mean",
                   help="statistic over loads × seeds × draws that ranks a point (default mean)")
    p.add_argument("--weights", help="recommend the best weighted sum, e.g. nca_pitch=1,ncd=2 "
                                     "(default: the front's knee)")
    p.add_argument("--method", choices=("freq", "time"), help="ride method (default: the YAML's, else freq)")
    p.add_argument("--scheduler", help="none (in-process), local (embedded cluster) or a scheduler "
                                       f"address (default ${eng.SCHEDULER_ENV}, else local)")
    p.add_argument("--workers", type=int, help="embedded cluster size (default: one per core)")
    p.add_argument("--batch-size", type=int, help="cases per task (default: sized from the case cost)")
    p.add_argument("--scheduler-timeout", type=float, default=10.0,
                   help="seconds to reach a scheduler address (default 10)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--format", choices=FORMATS, default="table", help="output format (default: table)")
    p.add_argument("--out", metavar="FILE.parquet", help="also write every point to Parquet")
    p.add_argument("--plot", metavar="DIR", help="write explore_front.png and explore_vs_pm.png to DIR")
    p.set_defaults(func=run)
    return p


def _vehicle(args):
    if args.vehicle:
        return load_yaml(args.vehicle)
    return vehicle(args.config or "I", "S1")


def _baseline(text: str, v) -> ex.Point:
    t = (text or "own").strip()
    if t == "own":
        return ex.Point(v.ksf, v.ksr, v.csf, v.csr)
    if t in TUNING_NAMES:
        if v.config not in TUNINGS:
            raise UsageError(f"--baseline {t}: the vehicle is not one of the paper's configurations "
                             "(give own or KSF,KSR)")
        return ex.Point(*TUNINGS[v.config][t])
    try:
        ksf, ksr = (float(s) for s in t.split(","))
    except ValueError:
        raise UsageError(f"--baseline {t!r} is not own, S1..S5 or KSF,KSR (N/m)") from None
    if not (ksf > 0 and ksr > 0 and ksf < float("inf") and ksr < float("inf")):
        raise UsageError(f"--baseline {t!r}: spring rates must be > 0 and finite (N/m)")
    return ex.Point(ksf, ksr)


def build(args) -> tuple[ex.Study, list[ex.Point], ex.DesignSpace | None, int]:
    """The study, its points, the design space (None with --points and no --refine) and the
    seed from the parsed arguments (errors: ParameterError/UsageError)."""
    v = _vehicle(args)
    spec: dict[str, Any] = ex.read_space_yaml(args.space) if args.space else {}
    base_dir = os.path.dirname(os.path.abspath(args.space)) if args.space else "."
    seed = args.seed if args.seed is not None else spec.get("seed", 1)
    space = None
    if not args.points or args.refine:
        if not spec.get("space"):
            raise UsageError("the design space is empty: give --space SPACE.yaml with a 'space' "
                             "mapping" + (" (--refine searches it)" if args.points else
                                          ", or --points FILE.csv"))
        space = ex.design_space(spec["space"], v)
    if args.points:
        points = ex.read_points_csv(args.points)
    else:
        n = args.samples if args.samples is not None else spec.get("samples", DEFAULT_SAMPLES)
        points = space.points(ex.check_samples(n), seed, v)
    objectives = ex.check_objectives(args.objectives.split(",") if args.objectives
                                     else spec.get("objectives", ex.DEFAULT_OBJECTIVES))
    constraints = tuple(ex.parse_constraint(c) for c in list(spec.get("constraints") or []) + args.constraint)
    st = ex.Study(vehicle=v, loads=ex.load_cases(spec.get("loads"), v, base_dir),
                  baseline=_baseline(args.baseline, v), objectives=objectives,
                  constraints=constraints, ride=ex.ride_scenario(spec.get("ride"), args.method),
                  braking=ex.braking_scenario(spec.get("braking")),
                  uncertainty=ex.uncertainty(spec.get("uncertainty")), rank=args.rank)
    return st, points, space, int(seed)


def _refine_popsize(args, space: ex.DesignSpace | None) -> int:
    """Designs a refinement generation (0 without --refine), checked before any case runs."""
    if not args.refine:
        return 0
    if not space.free:
        raise UsageError("--refine needs a design variable with a range (low < high) in the space")
    popsize = args.refine_popsize or ex.default_popsize(space)
    ex.check_refine(args.refine, popsize)
    return popsize


def _progress(args):
    """(callback(done, total), closer): a tqdm bar of cases on stderr when it is a terminal and
    not --quiet."""
    if args.quiet or not sys.stderr.isatty():
        return None, lambda: None
    from tqdm import tqdm  # lazy: only an interactive run draws a bar

    bar = tqdm(total=0, desc="explore", unit="case", file=sys.stderr, leave=False)

    def update(done: int, total: int) -> None:
        bar.total = total
        bar.update(done - bar.n)
    return update, bar.close


class _Evaluator:
    """Rows of designs from the engine, ONE ``map_batches`` a call (the sample, then each
    refinement generation). The baseline's cases run with the first call; later calls reuse
    them. ``expected``: the cases a run is expected to take, for the progress bar."""

    def __init__(self, e: eng.Engine, st: ex.Study, batch_size: int | None,
                 progress: Callable[[int, int], None] | None, expected: int) -> None:
        self.e, self.st, self.batch_size, self.progress = e, st, batch_size, progress
        self.expected, self.done = expected, 0
        self.base: list | None = None  # the baseline's results

    def __call__(self, points: Sequence[ex.Point]) -> list[dict[str, Any]]:
        st, nb = self.st, self.st.samples_per_point
        cs = ex.cases(st, points)
        todo = cs if self.base is None else cs[nb:]
        size = self.batch_size or eng.batch_size(len(todo), ex.case_cost_s(st), min_cases=ex.min_batch(st))
        results = self.e.map_batches(functools.partial(ex.evaluate_batch, st), todo, size,
                                     self._update if self.progress else None)
        self.done += len(todo)
        if self.base is None:
            self.base = results[:nb]
        else:
            results = self.base + results
        return ex.point_rows(st, points, cs, results)

    def _update(self, done: int, _total: int) -> None:
        n = self.done + done
        self.progress(n, max(self.expected, n))


def run(args: argparse.Namespace) -> int:
    """Run the exploration for the parsed ``args``; print the result; 0 on success."""
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers {args.workers} is out of range: must be >= 1")
    if args.batch_size is not None and args.batch_size < 1:
        raise UsageError(f"--batch-size {args.batch_size} is out of range: must be >= 1")
    weights = None
    st, points, space, seed = build(args)
    if args.weights:
        weights = ex.parse_weights(args.weights, st.objectives)
    popsize = _refine_popsize(args, space)
    expected = (len(points) + 1 + args.refine * popsize) * st.samples_per_point
    update, close = _progress(args)
    refined = None
    try:
        with eng.engine(args.scheduler, args.workers, args.scheduler_timeout) as e:
            evaluate = _Evaluator(e, st, args.batch_size, update, expected)
            rows = _mark(evaluate(points), "points" if args.points else "sample")
            if args.refine:
                sc = ex.score(st, rows, weights)
                refined = ex.refine(space, st.vehicle, sc, evaluate, points, rows, args.refine,
                                    popsize, seed)
            info = e.info()
    except eng.EngineError as exc:
        raise UsageError(str(exc)) from None
    finally:
        close()
    refine_doc = None
    if refined is not None:
        n_sample = len(rows)
        rows += _mark(refined.rows, "refine")
        refine_doc = _refine_doc(sc, rows, n_sample, refined)
    out = ex.select(st, rows, weights)
    front = set(out.front)
    for i, r in enumerate(rows):
        r["on_front"] = i in front
    if args.out:
        _write_parquet(rows, args.out)
    if out.recommended < 0:
        emit([rows[i] for i in out.least_violating], args.format if args.format != "json" else "table",
             title="least-violating points")
        raise UsageError(f"no point satisfies the constraints {', '.join(map(str, st.constraints))} "
                         f"({len(rows)} evaluated); the {len(out.least_violating)} least-violating are printed")
    _print(args, st, rows, out, info, refine_doc)
    if args.plot:
        marks = []
        if st.vehicle.config in CONFIGURATIONS:
            marks = [{"pm": float(pitch_margin(*TUNINGS[st.vehicle.config][t], st.vehicle.D)), "label": t}
                     for t in TUNING_NAMES]
        for path in plotting_explore.plot_explore(rows, out.front, out.recommended, st.objectives,
                                                  args.plot, marks):
            print(f"pitch-study: wrote {path}", file=sys.stderr)
    return 0


def _mark(rows: list[dict[str, Any]], source: str) -> list[dict[str, Any]]:
    """``rows`` with ``"source"``: sample (Sobol), points (--points) or refine."""
    for r in rows:
        r["source"] = source
    return rows


def _refine_doc(sc: ex.Score, rows: list[dict[str, Any]], n_sample: int,
                refined: ex.Refinement) -> dict[str, Any]:
    """The JSON ``refine`` object: generations run, designs a generation, designs evaluated,
    the weights, the score of the initial sample's best and the best row of all (the lowest
    energy: feasible first); every row gets its ``score`` (the scalar minimized)."""
    for r in rows:
        r["score"] = sc.value(r)
    def best(n: int) -> int:
        return min(range(n), key=lambda i: sc.energy(rows[i]))
    return {"generations": refined.generations, "popsize": refined.popsize,
            "evaluations": len(refined.rows), "weights": dict(zip(sc.objectives, sc.weights)),
            "sample_best_score": rows[best(n_sample)]["score"], "best": rows[best(len(rows))]}


def _print(args, st: ex.Study, rows, out: ex.Outcome, info: dict, refine_doc: dict | None) -> None:
    if args.format == "json":
        doc = {"vehicle": st.vehicle.to_dict(), "points": rows, "front": [rows[i] for i in out.front],
               "recommended": rows[out.recommended], "engine": info}
        if refine_doc is not None:
            doc["refine"] = refine_doc
        print(json.dumps(json_safe(doc), indent=1))
        return
    if args.format == "csv":
        emit(rows, "csv")
        return
    refined = "" if refine_doc is None else (f"; refined {refine_doc['generations']} generation(s), "
                                             f"{refine_doc['evaluations']} design(s)")
    emit([_brief(st, rows[i]) for i in out.front], args.format,
         title=f"Pareto front: {len(out.front)} of {len(rows)} designs ({', '.join(st.objectives)}; "
               f"{st.rank} over {st.samples_per_point} evaluation(s) each{refined}; engine "
               f"{info['scheduler']}, {info['workers']} worker(s), {info['wall_s']:g} s)")
    print()
    emit([_brief(st, rows[out.recommended])], args.format, title="recommended")
    if refine_doc is not None:
        print()
        emit([_brief(st, refine_doc["best"])], args.format,
             title="refinement's best (lowest score: the weighted sum it minimized)")


def _brief(st: ex.Study, row: dict) -> dict:
    """The columns a table shows: the design, its measures, the objectives and constraints
    (JSON, CSV and Parquet keep the statistics too); with --refine the source and score."""
    keys = ["ksf", "ksr", "csf", "csr", "pm", "psr", "cpsr"] + [k for k in ex.OBJECTIVES if k in st.needed]
    extra = {k: row[k] for k in ("source", "score") if "score" in row}
    return {k: row[k] for k in keys} | {"feasible": row["feasible"]} | extra


def _write_parquet(rows, path: str) -> None:
    import pyarrow as pa  # lazy: only --out needs pyarrow
    import pyarrow.parquet as pq

    pq.write_table(pa.Table.from_pylist(list(rows)), path)
