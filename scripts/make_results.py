#!/usr/bin/env python3
"""Write the ride sections of docs/RESULTS.md and their figures (docs/figures/) from the code.

    source setup.sh && python scripts/make_results.py

Every number below is computed here; nothing is typed by hand. The braking engineer's Fig. 12
section is merged at the ``<!-- BRAKING -->`` marker (kept if present in the existing file).
"""

from __future__ import annotations

import datetime
import os
import sys

import numpy as np

from pitch_sim_pkg.cli import plotting
from pitch_sim_pkg.core import paper, study
from pitch_sim_pkg.core.measures import cpsr_from_pm, pitch_margin, pm_bounds, psr_from_pm, suspension_measures
from pitch_sim_pkg.core.params import CONFIG_NAMES, CONFIGURATIONS, TUNING_NAMES, TUNINGS, vehicle
from pitch_sim_pkg.core.ride_model import natural_frequencies
from pitch_sim_pkg.provenance import provenance

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))

DOCS = os.path.join(ROOT, "docs")
FIG = os.path.join(DOCS, "figures")
MARK = "<!-- BRAKING -->"


def fmt(x, nd=3):
    return f"{x:.{nd}f}"


def table_md(header, rows):
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


def _ranges(values: np.ndarray, grid: np.ndarray) -> str:
    """Contiguous runs of grid points in ``values`` as "[a, b]" intervals (grid resolution)."""
    inside = np.isin(grid, values)
    runs, start = [], None
    for i, flag in enumerate(inside):
        if flag and start is None:
            start = i
        if start is not None and (not flag or i == len(inside) - 1):
            end = i if flag else i - 1
            runs.append(f"[{grid[start]:+.2f}, {grid[end]:+.2f}]")
            start = None
    return " ∪ ".join(runs)


def main() -> int:
    os.makedirs(FIG, exist_ok=True)
    made_from = provenance(ROOT).stamp()
    lines = ["# Results", "",
             f"Ride sections written by `scripts/make_results.py` on "
             f"{datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC ({made_from}); "
             "do not edit them by hand. Assumptions (MODEL.md defaults, `docs/RIDE.md`): wheelbase 5.5 m, "
             "unsprung masses 700/1100 kg, tire rates 1.8/3.5 MN/m, damping ratio 0.2 per axle, "
             "smooth/medium/rough = ISO 8608 classes A/B/C (Gd(n0) = 16/64/256e-6 m³, w = 2, band "
             "0.011–2.83 cycle/m).", ""]

    # --- Tables 1–3 ------------------------------------------------------------------------
    lines += ["## Tables 1–3: suspension measures", "",
              "Recomputed from the printed spring rates; printed value in brackets. ✗ marks a value that "
              "does not round to the printed one.", ""]
    n_bad = 0
    for c in CONFIG_NAMES:
        rows = []
        for t in TUNING_NAMES:
            s = suspension_measures(vehicle(c, t))
            cells = [t, f"{s['ksf'] / 1e3:g}", f"{s['ksr'] / 1e3:g}"]
            for col in ("beta", "pm", "psr", "cpsr"):
                pr = paper.table_1_3_value(c, t, col)
                ok = paper.matches_printed(s[col], pr)
                n_bad += not ok
                cells.append(f"{s[col]:.4f} [{pr}]" + ("" if ok else " ✗"))
            f = natural_frequencies(vehicle(c, t))
            cells.append(" / ".join(f"{x:.2f}" for x in f))
            rows.append(cells)
        lines += [f"**Configuration {c}** (D = {CONFIGURATIONS[c].D:g}, kb = {CONFIGURATIONS[c].kb / 1e3:g} kN/m)", "",
                  table_md(["tuning", "ksf kN/m", "ksr kN/m", "β rad", "PM", "PSR", "CPSR", "undamped modes Hz"], rows), ""]
    bad = {(c, t, col) for c in CONFIG_NAMES for t in TUNING_NAMES for col in ("beta", "pm", "psr", "cpsr")
           if not paper.matches_printed(suspension_measures(vehicle(c, t))[col], paper.table_1_3_value(c, t, col))}
    lines += [f"{n_bad} of 60 printed values differ from the recomputed ones at the printed rounding"
              + ("; they are exactly the two misprints MODEL.md names:" if bad == set(paper.MISPRINTS)
                 else f": {sorted(bad)}; known misprints:"), ""]
    lines += [f"- configuration {c} {t} {col}: {why}" for (c, t, col), why in paper.MISPRINTS.items()]
    if bad == set(paper.MISPRINTS):
        lines += ["", "Every other β, PM, PSR and CPSR matches (test: `test_paper.py`)."]
    lines += [""]
    curves = {}
    for c, cfg in CONFIGURATIONS.items():
        lo, hi = (float(b) for b in pm_bounds(cfg.D))
        pm = np.linspace(lo, hi, 201)
        curves[c] = {"pm": pm, "beta": 0.5 * np.arccos(np.clip(2 * pm + cfg.D, -1, 1)),
                     "psr": psr_from_pm(pm, cfg.D), "cpsr": cpsr_from_pm(pm, cfg.D)}
    mrows = [dict(config=c, tuning=t, **{k: suspension_measures(vehicle(c, t))[k] for k in ("beta", "pm", "psr", "cpsr")})
             for c in CONFIG_NAMES for t in TUNING_NAMES]
    plotting.plot_measures(mrows, curves, FIG)
    lines += ["![Fig. 5 recomputed](figures/measures_fig5.png)", ""]

    # --- Tables 4–6 by both methods --------------------------------------------------------
    freq_rows, freq_tab = study.run_tables("freq")
    time_rows, time_tab = study.run_tables("time")
    plotting.plot_ride(freq_rows, FIG, "freq")
    plotting.plot_tables(freq_tab, FIG, "freq")
    plotting.plot_tables(time_tab, FIG, "time")
    keyed_t = {(r["config"], r["tuning"]): r for r in time_tab}
    lines += ["## Tables 4–6: NCA, NCD, NCST", "",
              "Sums over 3 roads × 5 speeds (and both axles for NCD, NCST), normalized by S1 of the same "
              "configuration. `freq`: exact frequency-domain rms; `time`: 1 ms FOH simulation, 120 s "
              "recorded per case after 5 s of settling, on roads whose period is the record "
              f"(`study.py`, seed {study.DEFAULT_SEED}). Paper's printed value in brackets.", ""]
    for c in CONFIG_NAMES:
        rows = []
        for r in (x for x in freq_tab if x["config"] == c):
            t = keyed_t[(c, r["tuning"])]
            cells = [r["tuning"], fmt(r["pm"]), fmt(r["psr"]), fmt(r["cpsr"])]
            for k in ("nca_vertical", "nca_pitch", "ncd", "ncst"):
                cells.append(f"{r[k]:.3f} / {t[k]:.3f} [{r['paper_' + k]:g}]")
            rows.append(cells)
        lines += [f"**Configuration {c}** (freq / time [paper])", "",
                  table_md(["tuning", "PM", "PSR", "CPSR", "vertical NCA", "pitch NCA", "NCD", "NCST"], rows), ""]
    # Agreement of trends: same side of 1 as the paper, and rank correlation over the 4 non-S1 tunings.
    lines += ["### How close to the paper", "",
              "Exact agreement is not expected: the paper does not give the wheelbase, unsprung masses, "
              "tire rates, road coefficients or its damping rule, and its dynamic index differs from ours. "
              "Per measure: how many of the 12 non-S1 entries lie on the same side of 1 as the paper's, "
              "the mean |ours − paper|, and the largest difference (frequency method).", ""]
    rows = []
    same_side = {}
    for k, name in (("nca_vertical", "vertical NCA"), ("nca_pitch", "pitch NCA"), ("ncd", "NCD"), ("ncst", "NCST")):
        ours = np.array([r[k] for r in freq_tab if r["tuning"] != "S1"])
        pap = np.array([r["paper_" + k] for r in freq_tab if r["tuning"] != "S1"])
        same = same_side[name] = int(np.sum(np.sign(ours - 1) == np.sign(pap - 1)))
        per_cfg = []
        for c in CONFIG_NAMES:
            o = np.array([r[k] for r in freq_tab if r["config"] == c and r["tuning"] != "S1"])
            p_ = np.array([r["paper_" + k] for r in freq_tab if r["config"] == c and r["tuning"] != "S1"])
            per_cfg.append(f"{c}: {int(np.sum(np.sign(o - 1) == np.sign(p_ - 1)))}/4")
        rows.append([name, f"{same}/12", ", ".join(per_cfg), f"{np.mean(np.abs(ours - pap)):.3f}",
                     f"{np.max(np.abs(ours - pap)):.3f}"])
    lines += [table_md(["measure", "same side of 1", "per configuration", "mean |diff|", "max |diff|"], rows), ""]
    pitch_pos = [r for r in freq_tab if r["pm"] > 0.05]
    n_low = sum(r["nca_pitch"] < 1 for r in pitch_pos)
    lines += [f"- The paper's main claim, a positive PM lowers the pitch NCA: {n_low} of {len(pitch_pos)} "
              "positive-PM tunings here (configurations "
              + ", ".join(sorted({r['config'] for r in pitch_pos if r['nca_pitch'] < 1})) + "); the paper: "
              f"{sum(r['paper_nca_pitch'] < 1 for r in pitch_pos)} of {len(pitch_pos)}."]
    mean_cfg = {c: np.mean([abs(r[k] - r["paper_" + k]) for r in freq_tab if r["config"] == c and r["tuning"] != "S1"
                            for k in ("nca_vertical", "nca_pitch", "ncd", "ncst")]) for c in CONFIG_NAMES}
    lines += ["- Mean |ours − paper| over the 16 non-trivial entries of each configuration: "
              + ", ".join(f"{c} {v:.3f}" for c, v in mean_cfg.items())
              + ". Likely causes of the differences: the assumed tire and unsprung properties and the "
              "wheelbase filtering of the assumed 5.5 m wheelbase. Most often on the paper's side of 1: "
              + ", ".join(f"{n} ({v}/12)" for n, v in same_side.items() if v == max(same_side.values()))
              + ".", ""]
    # time vs freq
    keys = study.RIDE_KEYS
    F = np.array([[r[k] for k in keys] for r in freq_rows])
    T = np.array([[r[k] for k in keys] for r in time_rows])
    rel = np.abs(T / F - 1)
    lines += ["### Time domain against frequency domain", "",
              "Largest relative difference over the 225 cases, per measure (time vs freq):", "",
              table_md(list(keys), [[f"{x * 100:.2f} %" for x in rel.max(axis=0)]]), "",
              f"Largest difference of any table entry (Tables 4–6) between the two methods: "
              f"{max(abs(keyed_t[(r['config'], r['tuning'])][k] - r[k]) for r in freq_tab for k in ('nca_vertical', 'nca_pitch', 'ncd', 'ncst')):.4f}.",
              "",
              "![Tables 4–6 vs PM](figures/tables_4_6_freq.png)", "",
              "![Ride accelerations, configuration I](figures/ride_accel_config_I.png)", "",
              "![DLC, medium road](figures/ride_dlc.png)", "",
              "![Suspension travel, medium road](figures/ride_travel.png)", ""]

    # --- PM sweep -------------------------------------------------------------------------
    lines += ["## Beyond the paper: a continuous PM sweep", "",
              "For each configuration, kb and D fixed, the spring rates follow PM through the inverse "
              "ksf = kb(1 − D − 2PM)/2, ksr = kb(1 + D + 2PM)/2 at 61 PMs inside the open interval "
              "−(1 + D)/2 < PM < (1 − D)/2; damping follows the springs (ratio 0.2). Frequency domain, "
              "3 roads × 5 speeds, normalized by PM = 0 (S1).", ""]
    rows = []
    sweeps = {}
    for c in CONFIG_NAMES:
        base = vehicle(c, "S1")
        sw = sweeps[c] = study.pm_sweep(base, 61)
        marks = [{"pm": float(pitch_margin(*TUNINGS[c][t], base.D)), "label": t} for t in TUNING_NAMES]
        plotting.plot_sweep(sw, FIG, marks)
        pm = np.array([r["pm"] for r in sw])
        for k, name in (("nca_vertical", "vertical NCA"), ("nca_pitch", "pitch NCA"), ("ncd", "NCD"), ("ncst", "NCST")):
            v = np.array([r[k] for r in sw])
            i = int(np.argmin(v))
            rows.append([c, name, f"{pm[i]:+.3f}", f"{v[i]:.3f}", f"{v[0]:.3f}", f"{v[-1]:.3f}"])
    lines += [table_md(["config", "measure", "PM at minimum", "minimum", "at lowest PM", "at highest PM"], rows), ""]
    lines += [f"![PM sweep, configuration {c}](figures/sweep_config_{c}.png)" for c in CONFIG_NAMES] + [""]
    lines += ["Where each measure is better than S1 (below 1), read from the sweep:", ""]
    for c in CONFIG_NAMES:
        pm = np.array([r["pm"] for r in sweeps[c]])
        parts = []
        for k, name in (("nca_vertical", "vertical NCA"), ("nca_pitch", "pitch NCA"), ("ncd", "NCD"), ("ncst", "NCST")):
            below = pm[np.array([r[k] for r in sweeps[c]]) < 1.0]
            parts.append(f"{name} for PM in {_ranges(below, pm)}" if below.size else f"{name} nowhere")
        lines.append(f"- configuration {c}: " + "; ".join(parts) + ".")
    lines += ["", "Where the vertical and pitch windows overlap, both rides improve on S1 at once; the "
              "wheel-load and travel costs grow towards either bound, where one spring becomes very soft. "
              "The windows depend on the assumed unsprung and tire data (RIDE.md).", ""]

    # --- keep the braking section ----------------------------------------------------------
    path = os.path.join(DOCS, "RESULTS.md")
    tail = MARK + "\n"
    if os.path.exists(path):
        old = open(path, encoding="utf-8").read()
        if MARK in old:
            tail = old[old.index(MARK):]
    text = "\n".join(lines) + "\n" + tail
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(text)
    print(f"wrote {path}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
