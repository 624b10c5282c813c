"""``pitch-study braking``: the braking study of Fig. 12 (issue 4).

    pitch-study braking [--config I] [--tuning S1] [--format table|json|csv|markdown] [--plot DIR]
                        [--speed-kmh 100] [--demand-time-s S] [--reaction-lag-s S]
                        [--rise-time-s S] [--pressure-kpa KPA] [--torque-gain NM_PER_KPA]
                        [--vehicle FILE.yaml] [--gravity-term]

The brake program options are the fields of ``core.brake_actuation.BrakeActuation`` (the brake
node's parameters of the same names): defaults, units and ranges from the core, checked by the
same schema (``contract.schema.check_param``) as the node's parameters.

Without --config/--tuning every configuration/tuning pair is braked (15 rows). One row per stop
with the keys of :data:`braking_study.ROW_KEYS` (SI: rad, m, m/s², s). ``--plot DIR`` writes
``braking_histories.png`` (speed, pressure, pitch, deflections, wheel slip) and
``braking_fig12.png`` (peak pitch and peak travel vs PSR per configuration).

``study.py`` imports this module and calls :func:`add_parser`; bad values raise ``UsageError`` or
``ParameterError``, which the main prints as one line with exit status 2.
"""

from __future__ import annotations

import argparse
import os
import sys

from pitch_sim_pkg.cli import plotting_braking
from pitch_sim_pkg.contract.parameters import actuation_from_values
from pitch_sim_pkg.contract.schema import check_param, field_default, params_from_dataclass
from pitch_sim_pkg.core.brake_actuation import BrakeActuation
from pitch_sim_pkg.core.braking_model import BrakingOptions
from pitch_sim_pkg.core.params import CONFIG_NAMES, TUNING_NAMES, ParameterError, load_yaml
from pitch_sim_pkg.core import braking_study
from pitch_sim_pkg.core.study import check_speed_kmh
from pitch_sim_pkg.output import FORMATS, UsageError, emit

#: Option -> BrakeActuation field (the option names are the fields', pressure and gain shortened).
BRAKE_OPTIONS = {"--demand-time-s": "demand_time_s", "--reaction-lag-s": "reaction_lag_s",
                 "--rise-time-s": "rise_time_s", "--pressure-kpa": "target_pressure_kpa",
                 "--torque-gain": "torque_gain_nm_per_kpa"}
# demand_time_s: inf (never) is a value, NaN no sentinel here, as for the brake node
_BRAKE_SPECS = {p.name: p for p in params_from_dataclass(
    BrakeActuation, tuple(BRAKE_OPTIONS.values()), demand_time_s={"absent": ""})}


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register the ``braking`` subcommand on ``subparsers`` (from ``add_subparsers()``)."""
    p = subparsers.add_parser(
        "braking", help="peak pitch, suspension travel and stopping of the Fig. 12 braking study",
        description="Brake each configuration/tuning pair from the initial speed with the paper's "
                    "treadle program (Sec. 6) and report peak pitch, peak suspension travel, "
                    "deceleration and stopping (SI units).")
    p.add_argument("--config", choices=CONFIG_NAMES, help="one configuration (default: all)")
    p.add_argument("--tuning", choices=TUNING_NAMES, help="one tuning (default: all)")
    p.add_argument("--format", choices=FORMATS, default="table", help="output format (default: table)")
    p.add_argument("--plot", metavar="DIR", help="write time-history and Fig. 12 plots (PNG) to DIR")
    p.add_argument("--speed-kmh", type=float, default=100.0, help="initial speed (km/h, > 0; default 100)")
    for opt, name in BRAKE_OPTIONS.items():
        spec = _BRAKE_SPECS[name]
        p.add_argument(opt, type=float, dest=name, default=spec.default,
                       metavar=spec.unit.replace(" ", ""), help=f"{spec.describe()}; default {spec.default:g}")
    p.add_argument("--vehicle", metavar="FILE.yaml", help="brake this vehicle (YAML) instead of the paper pairs")
    p.add_argument("--gravity-term", action="store_true",
                   help="add ms·g·φ to the longitudinal equation (off by default: "
                        f"{field_default(BrakingOptions, 'gravity_term')}; see docs/BRAKING.md)")
    p.set_defaults(func=run)
    return p


def brake_program(args: argparse.Namespace) -> BrakeActuation:
    """The BrakeActuation of the parsed brake options; ParameterError naming the bad option."""
    values = {}
    for opt, name in BRAKE_OPTIONS.items():
        try:
            values[name] = check_param(_BRAKE_SPECS[name], getattr(args, name))
        except ParameterError as exc:
            raise ParameterError(f"{opt}: {exc}") from None
    return actuation_from_values(values)


def run(args: argparse.Namespace) -> int:
    """Run the study for the parsed ``args``; print rows; 0 on success (errors raise)."""
    try:  # the study's speed range: a NaN stop time from 1e9 km/h is not a result
        speed = check_speed_kmh(float(args.speed_kmh))
    except ParameterError as exc:
        raise UsageError(f"--speed-kmh: {exc}") from None
    actuation = brake_program(args)
    options = BrakingOptions(gravity_term=bool(args.gravity_term))
    if args.vehicle:
        if args.config or args.tuning:
            raise UsageError("--vehicle cannot be combined with --config/--tuning")
        vehicles = [load_yaml(args.vehicle)]
    else:
        vehicles = braking_study.study_vehicles([args.config] if args.config else None,
                                                [args.tuning] if args.tuning else None)
    if args.plot:
        if os.path.exists(args.plot) and not os.path.isdir(args.plot):
            raise UsageError(f"--plot {args.plot!r} exists and is not a directory")
        try:
            os.makedirs(args.plot, exist_ok=True)
        except OSError as exc:
            raise UsageError(f"--plot {args.plot!r}: cannot create the directory ({exc.strerror})") from None
    rows, hists = braking_study.run_study(vehicles, actuation, options, speed / 3.6,
                                          keep_histories=bool(args.plot))
    title = (f"Braking from {speed:g} km/h, {actuation.target_pressure_kpa:g} kPa"
             + (" (gravity term on)" if options.gravity_term else ""))
    emit(rows, args.format, title=title)
    if args.plot:
        for path in (plotting_braking.plot_histories(hists, os.path.join(args.plot, "braking_histories.png")),
                     plotting_braking.plot_fig12(rows, os.path.join(args.plot, "braking_fig12.png"))):
            print(f"pitch-study: wrote {path}", file=sys.stderr)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Stand-alone entry (``python -m pitch_sim_pkg.cli.braking_cmd``), same errors as study.py."""
    parser = argparse.ArgumentParser(prog="pitch-study")
    add_parser(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (UsageError, ParameterError) as exc:
        print(f"pitch-study: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
