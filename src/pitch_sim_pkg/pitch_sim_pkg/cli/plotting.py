"""Figures of the ride study (matplotlib, Agg backend, imported lazily): computing lives in
``core``; these functions only draw rows (lists of flat dicts) that the core returned.

Every ``plot_*`` function writes PNG files and returns the paths written (a list; one path for a
single figure). :func:`pyplot` is the one place matplotlib is imported (cli/plotting_braking.py
uses it too).
"""

from __future__ import annotations

import os
from typing import Sequence

import numpy as np

_TUNING_STYLE = {"S1": ("k", "o"), "S2": ("tab:blue", "s"), "S3": ("tab:cyan", "^"),
                 "S4": ("tab:red", "v"), "S5": ("tab:orange", "D")}


def pyplot():
    """matplotlib.pyplot on the Agg backend (no display)."""
    # lazy: matplotlib costs ~0.5 s to import, and only --plot needs it
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, outdir: str, name: str) -> str:
    os.makedirs(outdir, exist_ok=True)
    path = os.path.join(outdir, name)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    pyplot().close(fig)
    return path


def _plot_tunings(ax, rows, config: str, road: str, tunings, key: str) -> None:
    """One line per tuning: ``key`` against speed for a configuration and road."""
    for t in tunings:
        x, y = _series(rows, config, road, t, key)
        if x:
            col, mk = _TUNING_STYLE.get(t, (None, "."))
            ax.plot(x, y, marker=mk, color=col, label=t)


def _series(rows, config, road, tuning, key):
    pts = sorted((r["speed_kmh"], r[key]) for r in rows
                 if r["config"] == config and r["road"] == road and r["tuning"] == tuning)
    return [p[0] for p in pts], [p[1] for p in pts]


def plot_ride(rows: Sequence[dict], outdir: str, method: str = "freq") -> list[str]:
    """rms vs speed per road and tuning (the paper's Figs. 6–10): per configuration, vertical and
    pitch acceleration (2 × roads panels); and DLC and suspension travel per axle and configuration."""
    plt = pyplot()
    paths = []
    configs = list(dict.fromkeys(r["config"] for r in rows))
    roads = list(dict.fromkeys(r["road"] for r in rows))
    tunings = list(dict.fromkeys(r["tuning"] for r in rows))
    for c in configs:
        fig, axes = plt.subplots(2, len(roads), figsize=(4.2 * len(roads), 6.5), squeeze=False, layout="constrained")
        for j, road in enumerate(roads):
            for i, (key, label) in enumerate((("rms_vertical", "rms vertical acc. (m/s²)"),
                                              ("rms_pitch_accel", "rms pitch acc. (rad/s²)"))):
                ax = axes[i, j]
                _plot_tunings(ax, rows, c, road, tunings, key)
                ax.set_xlabel("speed (km/h)")
                ax.set_ylabel(label)
                ax.set_title(f"configuration {c}, {road} road")
                ax.grid(alpha=0.3)
        axes[0, 0].legend(fontsize=8)
        fig.suptitle(f"Ride accelerations ({method} method)")
        paths.append(_save(fig, outdir, f"ride_accel_config_{c}.png"))
    for key_f, key_r, label, name in (("dlc_front", "dlc_rear", "DLC (-)", "ride_dlc.png"),
                                      ("travel_front", "travel_rear", "rms suspension travel (m)",
                                       "ride_travel.png")):
        road = "medium" if "medium" in roads else roads[0]
        fig, axes = plt.subplots(2, len(configs), figsize=(4.2 * len(configs), 6.5), squeeze=False, layout="constrained")
        for j, c in enumerate(configs):
            for i, (key, axle) in enumerate(((key_f, "front"), (key_r, "rear"))):
                ax = axes[i, j]
                _plot_tunings(ax, rows, c, road, tunings, key)
                ax.set_title(f"configuration {c}, {axle} axle, {road} road")
                ax.set_xlabel("speed (km/h)")
                ax.set_ylabel(label)
                ax.grid(alpha=0.3)
        axes[0, 0].legend(fontsize=8)
        paths.append(_save(fig, outdir, name))
    return paths


def plot_measures(rows: Sequence[dict], curves: dict, outdir: str) -> list[str]:
    """Fig. 5: PM vs β, PSR and CPSR vs PM per configuration (curves) with Tables 1–3 (points).
    ``curves``: config → dict of arrays beta, pm, psr, cpsr."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    for c, cv in curves.items():
        line, = axes[0].plot(cv["beta"], cv["pm"], label=f"configuration {c}")
        axes[1].plot(cv["pm"], cv["psr"], color=line.get_color())
        axes[2].plot(cv["pm"], cv["cpsr"], color=line.get_color())
        pts = [r for r in rows if r["config"] == c]
        axes[0].plot([r["beta"] for r in pts], [r["pm"] for r in pts], "o", color=line.get_color())
        axes[1].plot([r["pm"] for r in pts], [r["psr"] for r in pts], "o", color=line.get_color())
        axes[2].plot([r["pm"] for r in pts], [r["cpsr"] for r in pts], "o", color=line.get_color())
    for ax, (xl, yl) in zip(axes, (("β (rad)", "PM"), ("PM", "PSR"), ("PM", "CPSR"))):
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("Suspension measures (Fig. 5); points: tunings S1–S5 of Tables 1–3")
    return [_save(fig, outdir, "measures_fig5.png")]


def plot_tables(rows: Sequence[dict], outdir: str, method: str = "freq") -> list[str]:
    """Tables 4–6 recomputed (filled) vs the paper's (open) as functions of PM per configuration."""
    plt = pyplot()
    keys = (("nca_vertical", "vertical NCA"), ("nca_pitch", "pitch NCA"), ("ncd", "NCD"), ("ncst", "NCST"))
    fig, axes = plt.subplots(1, 4, figsize=(16, 4))
    for c in dict.fromkeys(r["config"] for r in rows):
        pts = sorted((r for r in rows if r["config"] == c), key=lambda r: r["pm"])
        for ax, (k, label) in zip(axes, keys):
            line, = ax.plot([r["pm"] for r in pts], [r[k] for r in pts], "o-", label=f"{c} ({method})")
            if "paper_" + k in pts[0]:
                ax.plot([r["pm"] for r in pts], [r["paper_" + k] for r in pts], "o--", mfc="none",
                        color=line.get_color(), label=f"{c} paper")
            ax.set_xlabel("PM")
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle("Tables 4–6: recomputed (filled) and printed (open)")
    return [_save(fig, outdir, f"tables_4_6_{method}.png")]


def plot_sweep(rows: Sequence[dict], outdir: str, marks: Sequence[dict] = (), name: str | None = None) -> list[str]:
    """The PM sweep: NCA vertical/pitch, NCD, NCST vs PM (top) and PSR, CPSR vs PM (bottom).
    ``marks``: rows with pm and a label (e.g. the paper's tunings) drawn as vertical lines."""
    plt = pyplot()
    pm = np.array([r["pm"] for r in rows])
    config = rows[0].get("config", "") if rows else ""
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(7.5, 7.5), sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    for key, label in (("nca_vertical", "vertical NCA"), ("nca_pitch", "pitch NCA"), ("ncd", "NCD"),
                       ("ncst", "NCST")):
        ax.plot(pm, [r[key] for r in rows], label=label)
    ax.axhline(1.0, color="k", lw=0.7)
    ax.set_ylabel("normalized by PM = 0 (S1)")
    ax.grid(alpha=0.3)
    ax.legend()
    ax2.plot(pm, [r["psr"] for r in rows], label="PSR")
    ax2.plot(pm, [r["cpsr"] for r in rows], label="CPSR")
    ax2.set_xlabel("pitch margin PM")
    ax2.grid(alpha=0.3)
    ax2.legend()
    for m in marks:
        for a in (ax, ax2):
            a.axvline(m["pm"], color="gray", lw=0.6, ls=":")
        ax.text(m["pm"], ax.get_ylim()[1], m.get("label", ""), ha="center", va="bottom", fontsize=7)
    fig.suptitle(f"PM sweep, configuration {config} (frequency domain, 3 roads × 5 speeds)")
    return [_save(fig, outdir, name or f"sweep_config_{config}.png")]


def plot_ride_vs_speed(rows: Sequence[dict], path: str) -> str:
    """rms vertical and pitch acceleration vs speed per (config, tuning, road), e.g. of the rows
    pitch-tables read from bags. Returns ``path``."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault((r["config"], r["tuning"], r["road"]), []).append(r)
    for (c, t, road), rs in groups.items():
        rs = sorted(rs, key=lambda r: r["speed_kmh"])
        v = [r["speed_kmh"] for r in rs]
        axes[0].plot(v, [r["rms_vertical"] for r in rs], "o-", label=f"{c} {t} {road}")
        axes[1].plot(v, [r["rms_pitch_accel"] for r in rs], "o-", label=f"{c} {t} {road}")
    axes[0].set(xlabel="speed (km/h)", ylabel="rms vertical acceleration (m/s²)")
    axes[1].set(xlabel="speed (km/h)", ylabel="rms pitch acceleration (rad/s²)")
    axes[1].legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
