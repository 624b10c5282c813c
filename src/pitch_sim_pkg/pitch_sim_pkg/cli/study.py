"""``pitch-study``: the paper's suspension measures and random-road ride study from the shell.

    pitch-study measures                      Tables 1–3 recomputed beside the printed values
    pitch-study ride [--method freq|time] [--config I] [--tuning S1] [--road medium] [--speed-kmh 70]
                     [--record-s 120] [--warmup-s 5] [--seed 2008]   (time method: study.py)
    pitch-study tables [--method freq|time]   Tables 4–6 (NCA, NCD, NCST) beside the paper's
    pitch-study sweep --config I              NCA/NCD/NCST as functions of PM (the tuning picture)
    pitch-study braking ... / run ... / explore ...   (registered from their own modules when present)

Every subcommand takes ``--format table|json|csv|markdown`` and ``--plot DIR``. Bad arguments
and bad files print one line on stderr and exit with status 2.
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import Sequence

import numpy as np
from tqdm import tqdm

from pitch_sim_pkg.cli import braking_cmd, explore_cmd, plotting, run_cmd
from pitch_sim_pkg.core import paper
from pitch_sim_pkg.core.measures import (cpsr_from_pm, pitch_margin, pm_bounds, psr_from_pm,
                                         suspension_measures)
from pitch_sim_pkg.core.params import (CONFIG_NAMES, CONFIGURATIONS, TUNING_NAMES, TUNINGS,
                                       ParameterError, VehicleParams, load_yaml, vehicle)
from pitch_sim_pkg.core.road import PAPER_ROADS, road_spec
from pitch_sim_pkg.core import study
from pitch_sim_pkg.output import FORMATS, OneLineArgumentParser, UsageError, emit

PROG = "pitch-study"
#: Subcommands written in other modules: each has add_parser(subparsers) setting ``func``.
EXTERNAL_COMMANDS = (braking_cmd, run_cmd, explore_cmd)


def _common(p: argparse.ArgumentParser, vehicle_file: bool = True) -> None:
    p.add_argument("--format", choices=FORMATS, default="table", help="output format (default: table)")
    p.add_argument("--plot", metavar="DIR", help="write PNG figures into DIR")
    if vehicle_file:
        p.add_argument("--vehicle", metavar="FILE.yaml",
                       help="vehicle YAML (params.load_yaml): its fields override the defaults")


def _speed(text: str) -> float:
    try:
        return study.check_speed_kmh(float(text))
    except (ValueError, ParameterError) as exc:
        raise argparse.ArgumentTypeError(str(exc) if isinstance(exc, ParameterError)
                                         else f"{text!r} is not a speed in km/h") from None


def progress_bar(total: int, desc: str):
    """A tqdm bar on stderr when it is a terminal, else a no-op (returns an object with
    update(n) and close())."""
    if sys.stderr.isatty():
        return tqdm(total=total, desc=desc, unit="step", file=sys.stderr, leave=False)

    class _Null:
        def update(self, n: int = 1) -> None:
            pass

        def close(self) -> None:
            pass
    return _Null()


def _progress_for(method: str, n_steps: int):
    if method != "time":
        return None, None
    bar = progress_bar(n_steps, "time-domain study")
    return bar.update, bar


def _base(args) -> VehicleParams | None:
    return load_yaml(args.vehicle) if getattr(args, "vehicle", None) else None


# --- measures -----------------------------------------------------------------------------
def cmd_measures(args) -> int:
    rows = []
    for c in CONFIG_NAMES:
        for t in TUNING_NAMES:
            s = suspension_measures(vehicle(c, t))
            row = {"config": c, "tuning": t, "ksf": s["ksf"], "ksr": s["ksr"], "beta": s["beta"],
                   "pm": s["pm"], "psr": s["psr"], "cpsr": s["cpsr"]}
            bad = []
            for col in ("beta", "pm", "psr", "cpsr"):
                printed = paper.table_1_3_value(c, t, col)
                row[f"paper_{col}"] = float(printed)
                if not paper.matches_printed(s[col], printed):
                    bad.append(col + (" (known misprint)" if (c, t, col) in paper.MISPRINTS else ""))
            row["mismatch"] = ", ".join(bad)
            rows.append(row)
    n_bad = sum(1 for r in rows if r["mismatch"])
    emit(rows, args.format, title="Tables 1–3: measures recomputed from the spring rates (SI) "
                                  "beside the printed values" if args.format in ("table", "markdown") else None)
    if args.format in ("table", "markdown"):
        print(f"\n{n_bad} row(s) differ from the printed rounding; known misprints: "
              + "; ".join(f"{c} {t} {col}: {why}" for (c, t, col), why in paper.MISPRINTS.items()))
    if args.plot:
        curves = {}
        for c, cfg in CONFIGURATIONS.items():
            lo, hi = (float(b) for b in pm_bounds(cfg.D))
            pm = np.linspace(lo, hi, 201)
            cos2b = 2 * pm + cfg.D
            curves[c] = {"pm": pm, "beta": 0.5 * np.arccos(np.clip(cos2b, -1, 1)),
                         "psr": psr_from_pm(pm, cfg.D), "cpsr": cpsr_from_pm(pm, cfg.D)}
        _report_plots(plotting.plot_measures(rows, curves, args.plot))
    return 0


# --- ride ---------------------------------------------------------------------------------
def _with_progress(args, run):
    """``run(update)`` with a progress bar over the time-domain steps (none when piped)."""
    steps = int(round((args.record_s + args.warmup_s) / 1e-3))
    update, bar = _progress_for(args.method, steps)
    try:
        return run(update)
    finally:
        if bar is not None:
            bar.close()


def cmd_ride(args) -> int:
    for r in args.road or []:
        road_spec(r)
    roads = args.road or list(PAPER_ROADS)
    speeds = args.speed_kmh or list(study.SPEEDS_KMH)
    base = _base(args)
    if base is not None and not (args.config or args.tuning):
        cases = [(base, r, v) for r in roads for v in speeds]
    else:
        cases = study.paper_cases(configs=args.config or CONFIG_NAMES, tunings=args.tuning or TUNING_NAMES,
                                  roads=roads, speeds_kmh=speeds, base=base)
    rows = _with_progress(args, lambda update: study.ride_rows(
        cases, args.method, record_s=args.record_s, warmup_s=args.warmup_s, seed=args.seed,
        progress=update))
    emit(rows, args.format, title=f"Ride rms per case ({args.method} method; SI units)"
         if args.format in ("table", "markdown") else None)
    if args.plot:
        _report_plots(plotting.plot_ride(rows, args.plot, args.method))
    return 0


# --- tables -------------------------------------------------------------------------------
def cmd_tables(args) -> int:
    rows, tables = _with_progress(args, lambda update: study.run_tables(
        args.method, progress=update, base=_base(args), record_s=args.record_s,
        warmup_s=args.warmup_s, seed=args.seed))
    emit(tables, args.format, title=f"Tables 4–6 recomputed ({args.method} method) beside the paper's (paper_*)"
         if args.format in ("table", "markdown") else None)
    if args.plot:
        _report_plots(plotting.plot_ride(rows, args.plot, args.method)
                      + plotting.plot_tables(tables, args.plot, args.method))
    return 0


# --- sweep --------------------------------------------------------------------------------
def cmd_sweep(args) -> int:
    base = _base(args)
    if base is None:
        base = vehicle(args.config, "S1")
    elif args.config_given:
        base = vehicle(args.config, "S1", **{k: v for k, v in base.to_dict().items()
                                             if k not in ("config", "tuning", "ms", "Is", "D", "ksf", "ksr")})
    rows = study.pm_sweep(base, args.points)
    emit(rows, args.format, title=f"PM sweep of configuration {base.config} (frequency domain, normalized by PM = 0)"
         if args.format in ("table", "markdown") else None)
    if args.plot:
        marks = []
        if base.config in CONFIGURATIONS:
            marks = [{"pm": float(pitch_margin(*_rates(base.config, t), base.D)), "label": t} for t in TUNING_NAMES]
        _report_plots(plotting.plot_sweep(rows, args.plot, marks))
    return 0


def _rates(config: str, tuning: str) -> tuple[float, float]:
    return TUNINGS[config][tuning]


def _report_plots(paths: Sequence[str]) -> None:
    for p in paths:
        print(f"{PROG}: wrote {p}", file=sys.stderr)


#: Memory of a time-domain case per 1 ms step (bytes; measured ~0.6 KiB at 110 km/h, with margin).
TIME_BYTES_PER_STEP = 1024


def available_memory_bytes() -> int:
    """MemAvailable of /proc/meminfo (bytes); the physical memory where that is missing."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")


def record_problem(record_s: float | None, warmup_s: float | None, time_method: bool) -> str | None:
    """Why --record-s/--warmup-s cannot run (one line naming the value and the limit), else None:
    finite, record > 0, warm-up >= 0, and with the time method a case that fits in the memory
    available now (TIME_BYTES_PER_STEP per 1 ms step)."""
    if record_s is not None and not (np.isfinite(record_s) and record_s > 0):
        return f"--record-s {record_s:g} s is out of range: must be > 0 and finite"
    if warmup_s is not None and not (np.isfinite(warmup_s) and warmup_s >= 0):
        return f"--warmup-s {warmup_s:g} s is out of range: must be >= 0 and finite"
    if time_method and record_s is not None:
        steps = (record_s + (warmup_s or 0.0)) / 1e-3
        need, have = steps * TIME_BYTES_PER_STEP, available_memory_bytes()
        if need > have:
            return (f"--record-s {record_s:g} + --warmup-s {warmup_s or 0.0:g} s is {steps:.3g} steps "
                    f"of 1 ms, about {need / 2**30:.3g} GiB; this machine has {have / 2**30:.3g} GiB "
                    f"available (at most {have / TIME_BYTES_PER_STEP * 1e-3:.0f} s per case)")
    return None


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineArgumentParser(prog=PROG, description="Suspension measures, random-road ride study and PM sweep of "
                                            "Cao, Rakheja & Su (2008), Part I.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineArgumentParser)
    sub.required = True

    p = sub.add_parser("measures", help="Tables 1–3 recomputed beside the printed values")
    _common(p, vehicle_file=False)
    p.set_defaults(func=cmd_measures)

    for name, func, helptext in (("ride", cmd_ride, "rms ride measures, one row per case"),
                                 ("tables", cmd_tables, "Tables 4–6 (NCA, NCD, NCST) beside the paper's")):
        p = sub.add_parser(name, help=helptext)
        _common(p)
        p.add_argument("--method", choices=study.METHODS, default="freq",
                       help="freq: exact frequency-domain rms; time: 1 ms simulation (default: freq)")
        p.add_argument("--record-s", type=float, default=study.RECORD_S,
                       help=f"time method: recorded seconds per case (default {study.RECORD_S:g})")
        p.add_argument("--warmup-s", type=float, default=study.WARMUP_S,
                       help=f"time method: settling seconds before the record (default {study.WARMUP_S:g})")
        p.add_argument("--seed", type=int, default=study.DEFAULT_SEED, help="time method: road seed base")
        if name == "ride":
            p.add_argument("--config", action="append", choices=CONFIG_NAMES, help="configuration (repeatable; default all)")
            p.add_argument("--tuning", action="append", choices=TUNING_NAMES, help="tuning (repeatable; default all)")
            p.add_argument("--road", action="append", help="smooth|medium|rough or ISO class A..H (repeatable; default the 3 roads)")
            p.add_argument("--speed-kmh", action="append", type=_speed, help="speed in km/h (repeatable; default 30..110)")
        p.set_defaults(func=func)

    p = sub.add_parser("sweep", help="NCA, NCD, NCST as functions of PM between its bounds")
    _common(p)
    p.add_argument("--config", choices=CONFIG_NAMES, default=None, help="configuration (default I)")
    p.add_argument("--points", type=int, default=41, help="number of PM values (default 41)")
    p.set_defaults(func=cmd_sweep)

    for mod in EXTERNAL_COMMANDS:
        mod.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command == "sweep":
        args.config_given = args.config is not None
        if args.config is None:
            args.config = "I"
    why = record_problem(getattr(args, "record_s", None), getattr(args, "warmup_s", None),
                         getattr(args, "method", None) == "time")
    if why is not None:
        print(f"{PROG}: error: {why}", file=sys.stderr)
        return 2
    try:
        return int(args.func(args) or 0)
    except (ParameterError, UsageError, OSError, ValueError) as exc:
        text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if isinstance(exc, OSError) and exc.filename:
            text = f"{exc.strerror}: {exc.filename}"
        print(f"{PROG}: error: {text}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
