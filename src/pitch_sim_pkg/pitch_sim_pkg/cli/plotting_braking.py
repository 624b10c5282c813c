"""Plots of the braking study: stop time histories and the Fig. 12 panels (matplotlib, Agg).

matplotlib is imported when a plot is drawn (cli/plotting.py ``pyplot``), so importing this
module (or the CLI) costs nothing until then.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from pitch_sim_pkg.cli.plotting import pyplot
from pitch_sim_pkg.core.braking_study import fig12_view


def plot_histories(histories: Sequence, path: str) -> str:
    """Speed, treadle pressure, pitch, suspension deflections and wheel slip vs time for each
    :class:`~pitch_sim_pkg.core.braking_sim.BrakingHistory`; one line per stop. Returns ``path``."""
    plt = pyplot()
    fig, axes = plt.subplots(5, 1, figsize=(9, 12), sharex=True)
    many = len(histories) > 5
    for h in histories:
        label = f"{h.params.config} {h.params.tuning}"
        lw = 0.8 if many else 1.2
        axes[0].plot(h.t, h.speed * 3.6, lw=lw, label=label)
        axes[1].plot(h.t, h.pressure, lw=lw, label=label)
        axes[2].plot(h.t, h.pitch * 1e3, lw=lw, label=label)
        line, = axes[3].plot(h.t, h.deflection_front * 1e3, lw=lw, label=f"{label} front")
        axes[3].plot(h.t, h.deflection_rear * 1e3, lw=lw, ls="--", color=line.get_color(),
                     label=f"{label} rear")
        line, = axes[4].plot(h.t, h.slip_front * 100, lw=lw, label=f"{label} front")
        axes[4].plot(h.t, h.slip_rear * 100, lw=lw, ls="--", color=line.get_color(), label=f"{label} rear")
    axes[0].set_ylabel("speed (km/h)")
    axes[1].set_ylabel("treadle pressure (kPa)")
    axes[2].set_ylabel("pitch, nose-down + (mrad)")
    axes[3].set_ylabel("susp. compression (mm)\nfront —, rear --")
    axes[4].set_ylabel("wheel slip (%)\nfront —, rear --")
    axes[4].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[2].legend(fontsize=6 if many else 8, ncol=3 if many else 1, loc="lower right")
    fig.suptitle("Braking stops (time histories)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_fig12(rows: Sequence[dict], path: str) -> str:
    """The Fig. 12 panels: (a) peak pitch and (b) peak suspension travel per configuration and
    tuning (bars, as the paper draws them), and both against PSR (lines). Returns ``path``."""
    plt = pyplot()
    view = fig12_view(rows)
    configs = list(view)
    tunings = list(dict.fromkeys(r["tuning"] for r in rows))
    fig, axes = plt.subplots(2, 2, figsize=(11, 8))
    width = 0.8 / max(len(tunings), 1)
    for col, (key, scale, ylabel) in enumerate((("peak_pitch", 1.0, "peak pitch angle (rad)"),
                                                ("peak_travel", 1.0, "peak susp. travel (m)"))):
        ax = axes[0, col]
        for j, tun in enumerate(tunings):
            vals = [next((r[key] * scale for r in rows if r["config"] == c and r["tuning"] == tun), np.nan)
                    for c in configs]
            ax.bar(np.arange(len(configs)) + (j - (len(tunings) - 1) / 2) * width, vals, width, label=tun)
        ax.set_xticks(np.arange(len(configs)), [f"config. {c}" for c in configs])
        ax.set_ylabel(ylabel)
        ax.set_title(f"({'ab'[col]}) {ylabel.split(' (')[0]}")
        ax.legend(fontsize=8, ncol=len(tunings))
        ax = axes[1, col]
        for c in configs:
            v = view[c]
            ax.plot(v["psr"], v[key] * scale, "o-", label=f"config. {c}")
            for x, y, t in zip(v["psr"], v[key] * scale, v["tuning"]):
                ax.annotate(str(t), (x, y), fontsize=7, xytext=(3, 3), textcoords="offset points")
        ax.set_xlabel("PSR (-)")
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Fig. 12: braking from 100 km/h — peak responses vs suspension tuning")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
