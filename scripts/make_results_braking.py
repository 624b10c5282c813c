#!/usr/bin/env python3
"""Generate the braking section of docs/RESULTS.md (after its ``<!-- BRAKING -->`` marker) and its figures (docs/figures/braking_*.png).

    source setup.sh && python scripts/make_results_braking.py

Everything in the page is computed here (about 30 s on the 2-core machine): the 15-pair Fig. 12
table, the paper-trend check, and the verification of the fixed-step integrator against scipy's
Radau on plain Eq. 20 (which also measures what the low-speed slip floor changes).
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

from pitch_sim_pkg.cli import plotting_braking
from pitch_sim_pkg.core.braking_model import BrakingOptions
from pitch_sim_pkg.core.braking_sim import braking_metrics, reference_stop, simulate_stop
from pitch_sim_pkg.output import render
from pitch_sim_pkg.core.braking_study import fig12_view, run_study, trend_violations
from pitch_sim_pkg.core.params import all_paper_vehicles
from pitch_sim_pkg.provenance import provenance

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

DOC = os.path.join(ROOT, "docs", "RESULTS.md")
MARK = "<!-- BRAKING -->"  # scripts/make_results.py writes everything above it
FIG_DIR = os.path.join(ROOT, "docs", "figures")
KEYS = ("peak_pitch", "peak_travel", "stop_time", "stop_distance", "max_decel")


def ref_metrics(p, **kw):
    r = reference_stop(p, **kw)
    return braking_metrics(r["t"], r["speed"], r["distance"], r["pitch"], r["deflection_front"],
                           r["deflection_rear"], r["accel_x"], 0.0, p)


#: The ranges of the paper's Fig. 12 axes (peak pitch rad, peak travel m), as printed.
PAPER_PITCH_AXIS = (0.006, 0.018)
PAPER_TRAVEL_AXIS = (0.0, 0.08)


def _against(values: np.ndarray, axis: tuple[float, float]) -> str:
    """Where ``values`` lie against an axis range, computed: "all within the axis", "all above
    it", "all below it" or "partly above it" / "partly below it"."""
    lo, hi = axis
    if values.min() >= lo and values.max() <= hi:
        return "all within the axis"
    if values.min() > hi:
        return "all above it"
    if values.max() < lo:
        return "all below it"
    return "partly above it" if values.max() > hi else "partly below it"


def _equal_psr_sentence(rows, tol: float = 1e-3) -> str:
    """The pairs of tunings with equal PSR (within ``tol``) in a configuration and how far their
    peaks differ, computed (the paper's PSR argument says they should be close)."""
    pairs = [(a, b) for i, a in enumerate(rows) for b in rows[i + 1:]
             if a["config"] == b["config"] and abs(a["psr"] - b["psr"]) < tol]
    if not pairs:
        return "- No two tunings of a configuration have equal PSR."
    names = ", ".join(f"{a['config']} {a['tuning']}/{b['tuning']}" for a, b in pairs)
    worst = {k: max(abs(a[k] / b[k] - 1) for a, b in pairs) * 100 for k in ("peak_pitch", "peak_travel")}
    return (f"- Tunings of equal PSR ({names}): peak pitch differs by at most {worst['peak_pitch']:.1f} %, "
            f"peak travel by at most {worst['peak_travel']:.1f} %.")


def fmt_rows(rows, digits=4):
    out = []
    for r in rows:
        out.append({k: (round(v, digits) if isinstance(v, float) and abs(v) >= 1 else
                        (float(f"{v:.{digits}g}") if isinstance(v, float) else v)) for k, v in r.items()})
    return out


def main() -> int:
    t_start = time.perf_counter()
    os.makedirs(FIG_DIR, exist_ok=True)
    rows, hists = run_study(keep_histories=True)
    plotting_braking.plot_fig12(rows, os.path.join(FIG_DIR, "braking_fig12.png"))
    plotting_braking.plot_histories(hists, os.path.join(FIG_DIR, "braking_histories.png"))
    floors = sorted({round(h.slip_floor_mps, 2) for h in hists})
    # When the peaks happen: the latest peak (pitch or travel) and the lowest speed at a peak.
    t_peak, v_peak = 0.0, np.inf
    for h in hists:
        for col in (h.pitch, np.abs(h.deflection_front), np.abs(h.deflection_rear)):
            i = int(np.argmax(col))
            t_peak, v_peak = max(t_peak, float(h.t[i])), min(v_peak, float(h.speed[i]))
    del hists

    # Verification: fixed step (slip floor) vs Radau on plain Eq. 20, and Radau with the same
    # floor (isolates what the floor changes from what the fixed step changes).
    ver = []
    for p in all_paper_vehicles():
        fixed = simulate_stop(p)
        m_fixed = fixed.metrics()
        m_plain = ref_metrics(p, method="Radau", rtol=1e-8, atol=1e-10)
        m_floor = ref_metrics(p, method="Radau", rtol=1e-8, atol=1e-10, slip_floor_mps=fixed.slip_floor_mps)
        row = {"config": p.config, "tuning": p.tuning}
        for k in ("peak_pitch", "peak_travel", "stop_time"):
            row[f"{k} fixed vs Radau (%)"] = 100 * (m_fixed[k] / m_plain[k] - 1)
        row["stop_time: floor effect (%)"] = 100 * (m_floor["stop_time"] / m_plain["stop_time"] - 1)
        row["stop_time: 1 ms step effect (%)"] = 100 * (m_fixed["stop_time"] / m_floor["stop_time"] - 1)
        ver.append(row)
    worst = {k: max(abs(r[k]) for r in ver) for k in ver[0] if k not in ("config", "tuning")}

    # Gravity-term option, and a finer step, on configuration I S1.
    p1 = all_paper_vehicles()[0]
    base = simulate_stop(p1).metrics()
    grav = simulate_stop(p1, options=BrakingOptions(gravity_term=True)).metrics()
    fine = simulate_stop(p1, dt_s=5e-4).metrics()

    view = fig12_view(rows)
    lines = [
        "## Braking results (Fig. 12)",
        "",
        f"Generated by `scripts/make_results_braking.py` ({provenance(ROOT).stamp()}); do not edit by "
        "hand. Model and choices: "
        "[BRAKING.md](BRAKING.md).",
        "",
        "All 15 configuration/tuning pairs braked from 100 km/h with the paper's program (0.75 s "
        "reaction + lag, 0.25 s rise to 172 kPa, 98.2 N m/kPa, split by static axle load), flat road, "
        "1 ms RK4, stop at V < 1 m/s. Angles in rad, travel in m (largest change of suspension "
        "compression of the axle over the stop), deceleration in m/s², time from the brake demand "
        "in s, distance in m. `quasi_static_pitch` is the model's steady pitch Fx·h/kp with the tire "
        "and arm corrections, `quasi_static_pitch_rigid` MODEL.md's rigid-tire Fx·h/kp.",
        "",
        render(fmt_rows(rows), "markdown"),
        "",
        "![Fig. 12 reproduction](figures/braking_fig12.png)",
        "",
        "Time histories of the 15 stops: [figures/braking_histories.png](figures/braking_histories.png).",
        "",
        "### Paper trend",
        "",
        "The paper (Sec. 6): \"an increase in suspension PSR would yield considerably lower peak pitch "
        "angle and suspension travel responses under braking inputs\". Checked for every pair of "
        "tunings within a configuration whose PSR differs by at least 0.05:",
        "",
        f"- peak pitch: {len(trend_violations(rows, 'peak_pitch'))} violations; "
        f"peak travel: {len(trend_violations(rows, 'peak_travel'))} violations.",
    ]
    for cfg, v in view.items():
        order = ", ".join(f"{t} ({s:.3f}: {pp * 1e3:.1f} mrad, {tr * 1e3:.0f} mm)"
                          for t, s, pp, tr in zip(v["tuning"], v["psr"], v["peak_pitch"], v["peak_travel"]))
        lines.append(f"- configuration {cfg}, by rising PSR: {order}.")
    pp = np.array([r["peak_pitch"] for r in rows])
    tt = np.array([r["peak_travel"] for r in rows])
    lines += [
        f"- Magnitudes: peak pitch {pp.min():.4f}–{pp.max():.4f} rad and peak travel "
        f"{tt.min():.3f}–{tt.max():.3f} m here; the paper's Fig. 12 axes span {PAPER_PITCH_AXIS[0]:g}–"
        f"{PAPER_PITCH_AXIS[1]:g} rad and {PAPER_TRAVEL_AXIS[0]:g}–{PAPER_TRAVEL_AXIS[1]:g} m (ours: peak "
        f"pitch {_against(pp, PAPER_PITCH_AXIS)}, peak travel {_against(tt, PAPER_TRAVEL_AXIS)}). The level "
        "depends on values the paper does not give (c.g. height 1.5 m, wheelbase 5.5 m, tire "
        "stiffness, damping ratio 0.2 per axle share: MODEL.md).",
        _equal_psr_sentence(rows),
        f"- Peak/quasi-static pitch ratio (dynamic overshoot): "
        f"{min(r['peak_pitch'] / r['quasi_static_pitch'] for r in rows):.2f}–"
        f"{max(r['peak_pitch'] / r['quasi_static_pitch'] for r in rows):.2f}.",
        "",
        "### Verification of the fixed-step integrator and of the low-speed remedy",
        "",
        "Reference: scipy `solve_ivp(method='Radau', rtol=1e-8, atol=1e-10)` on plain Eq. 20 "
        "(no slip floor), integrated piecewise between the kinks of the pressure program, stop "
        "event at V = 1 m/s. \"floor effect\" compares Radau with and without the slip floor "
        f"(floor speeds used: {', '.join(f'{f:g}' for f in floors)} m/s); \"1 ms step effect\" the "
        "fixed step with Radau on the same floored model.",
        "",
        render([{k: (f"{v:+.4f}" if isinstance(v, float) else v) for k, v in r.items()} for r in ver],
               "markdown"),
        "",
        "Largest |difference| over the 15 pairs (%): " + "; ".join(f"{k}: {v:.4f}" for k, v in worst.items()) + ".",
        "Above the floor speed the regularized and plain equations are identical (bit-identical "
        "stepper histories, `test_regularization_changes_nothing_above_the_floor`); every peak "
        f"(pitch, front and rear travel) of the 15 stops occurs by t = {t_peak:.2f} s at V >= "
        f"{v_peak * 3.6:.0f} km/h, "
        + ("above every floor speed, so the floor cannot affect them." if v_peak > max(floors)
           else f"NOT above every floor speed (largest {max(floors):g} m/s): the floor can affect them."),
        "",
        "### Options (configuration I S1)",
        "",
        f"- Gravity term ms·g·φ on: stop time {base['stop_time']:.3f} → {grav['stop_time']:.3f} s "
        f"({100 * (grav['stop_time'] / base['stop_time'] - 1):+.2f} %), stop distance "
        f"{100 * (grav['stop_distance'] / base['stop_distance'] - 1):+.2f} %, peak pitch "
        f"{100 * (grav['peak_pitch'] / base['peak_pitch'] - 1):+.3f} %, peak travel "
        f"{100 * (grav['peak_travel'] / base['peak_travel'] - 1):+.3f} %. Off by default (MODEL.md).",
        f"- Step 0.5 ms instead of 1 ms: peak pitch {100 * (fine['peak_pitch'] / base['peak_pitch'] - 1):+.5f} %, "
        f"peak travel {100 * (fine['peak_travel'] / base['peak_travel'] - 1):+.5f} %, stop time "
        f"{100 * (fine['stop_time'] / base['stop_time'] - 1):+.5f} % (the 0.5 ms run has a lower "
        "automatic slip floor).",
        "",
        f"_Generated in {time.perf_counter() - t_start:.0f} s._",
        "",
    ]
    head = "# Results\n\n"
    if os.path.exists(DOC):
        head = open(DOC, encoding="utf-8").read().split(MARK)[0]
    with open(DOC, "w", encoding="utf-8") as fh:
        fh.write(head + MARK + "\n" + "\n".join(lines))
    print(f"wrote {DOC}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
