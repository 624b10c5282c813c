"""The paper's braking study (Sec. 6, Fig. 12): 15 configuration/tuning pairs braked from 100 km/h.

Each pair is stopped with the treadle program of :class:`BrakeActuation` (0.75 s reaction + lag,
0.25 s rise to 172 kPa, 98.2 N m/kPa) by :func:`braking_sim.simulate_stop` and reduced by
:func:`braking_sim.braking_metrics`. The suspension measures PM (pitch margin) and PSR (pitch
stiffness ratio) come from :mod:`pitch_sim_pkg.core.measures`. Fig. 12 plots the peak pitch and
the peak suspension travel per configuration and tuning; its finding is that both fall as PSR
rises (:func:`trend_violations` checks it).
"""

from __future__ import annotations

from typing import Callable, Iterable, Sequence

import numpy as np

from pitch_sim_pkg.core import measures
from pitch_sim_pkg.core.brake_actuation import BrakeActuation
from pitch_sim_pkg.core.braking_model import BrakingOptions
from pitch_sim_pkg.core.braking_sim import BrakingHistory, simulate_stop
from pitch_sim_pkg.core.params import CONFIG_NAMES, TUNING_NAMES, ParameterError, VehicleParams, vehicle

#: Row keys, in output order (all SI: rad, m, m/s², s; psr and pm dimensionless).
ROW_KEYS: tuple[str, ...] = (
    "config", "tuning", "psr", "pm", "peak_pitch", "quasi_static_pitch", "quasi_static_pitch_rigid",
    "peak_travel", "travel_front", "travel_rear", "max_decel", "stop_time", "stop_distance")


def braking_row(params: VehicleParams, actuation: BrakeActuation = BrakeActuation(),
                options: BrakingOptions = BrakingOptions(), initial_speed_mps: float = 100.0 / 3.6,
                dt_s: float = 1e-3) -> tuple[dict, BrakingHistory]:
    """One stop of ``params``: (row with :data:`ROW_KEYS`, the full history)."""
    hist = simulate_stop(params, actuation, options, initial_speed_mps, dt_s=dt_s)
    m = hist.metrics()
    row = {"config": params.config, "tuning": params.tuning,
           "psr": float(measures.psr(params.ksf, params.ksr)),
           "pm": float(measures.pitch_margin(params.ksf, params.ksr, params.D))}
    row.update({k: m[k] for k in ROW_KEYS[4:]})
    return row, hist


def study_vehicles(configs: Iterable[str] | None = None, tunings: Iterable[str] | None = None) -> list[VehicleParams]:
    """The paper vehicles for the given configurations and tunings (default: all 15)."""
    configs = list(CONFIG_NAMES if configs is None else configs)
    tunings = list(TUNING_NAMES if tunings is None else tunings)
    return [vehicle(c, t) for c in configs for t in tunings]


def run_study(vehicles: Sequence[VehicleParams] | None = None,
              actuation: BrakeActuation = BrakeActuation(),
              options: BrakingOptions = BrakingOptions(), initial_speed_mps: float = 100.0 / 3.6,
              dt_s: float = 1e-3, keep_histories: bool = False,
              progress: Callable[[int, int], None] | None = None) -> tuple[list[dict], list[BrakingHistory]]:
    """Brake every vehicle (default: the 15 paper pairs): (rows, histories if ``keep_histories``)."""
    vehicles = study_vehicles() if vehicles is None else list(vehicles)
    if not vehicles:
        raise ParameterError("no vehicle to brake (empty selection)")
    rows, hists = [], []
    for i, p in enumerate(vehicles):
        row, hist = braking_row(p, actuation, options, initial_speed_mps, dt_s)
        rows.append(row)
        if keep_histories:
            hists.append(hist)
        if progress is not None:
            progress(i + 1, len(vehicles))
    return rows, hists


def fig12_view(rows: Sequence[dict]) -> dict[str, dict[str, np.ndarray]]:
    """Fig. 12 data per configuration, sorted by PSR: arrays ``tuning``, ``psr``, ``pm``,
    ``peak_pitch`` (rad), ``peak_travel`` (m)."""
    out: dict[str, dict[str, np.ndarray]] = {}
    for cfg in dict.fromkeys(r["config"] for r in rows):
        sel = sorted((r for r in rows if r["config"] == cfg), key=lambda r: r["psr"])
        out[cfg] = {k: np.array([r[k] for r in sel]) for k in ("tuning", "psr", "pm", "peak_pitch", "peak_travel")}
    return out


def trend_violations(rows: Sequence[dict], key: str = "peak_pitch", min_psr_gap: float = 0.05) -> list[tuple]:
    """Pairs of tunings within a configuration whose PSR differs by >= ``min_psr_gap`` but whose
    ``key`` does not fall with PSR: [(config, tuning_low_psr, tuning_high_psr), ...]; empty
    when Fig. 12's trend holds."""
    bad = []
    for i, a in enumerate(rows):
        for b in rows[i + 1:]:
            if a["config"] != b["config"] or abs(a["psr"] - b["psr"]) < min_psr_gap:
                continue
            lo, hi = (a, b) if a["psr"] < b["psr"] else (b, a)
            if not hi[key] < lo[key]:
                bad.append((a["config"], lo["tuning"], hi["tuning"]))
    return bad
