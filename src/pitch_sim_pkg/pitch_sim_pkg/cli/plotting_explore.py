"""Figures of ``pitch-study explore`` (matplotlib via plotting's lazy Agg import): they only draw
the rows core/explore.py returned. Each function writes PNGs into a directory, returns the paths.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from pitch_sim_pkg.cli.plotting import _save, pyplot


def plot_explore(rows: Sequence[dict], front: Sequence[int], recommended: int,
                 objectives: Sequence[str], outdir: str, marks: Sequence[dict] = ()) -> list[str]:
    """``explore_front.png``: the first two objectives of every point (grey) and of the front
    (coloured by PM), the recommended point starred; ``explore_vs_pm.png``: every objective
    against PM, front points ringed, ``marks`` (rows with pm and label, e.g. the paper's S1–S5)
    as vertical lines."""
    plt = pyplot()
    paths = []
    pm = np.array([r["pm"] for r in rows])
    fr = np.array(front, dtype=int)
    kx, ky = (objectives[0], objectives[1]) if len(objectives) > 1 else ("pm", objectives[0])
    x = np.array([r[kx] for r in rows])
    y = np.array([r[ky] for r in rows])
    fig, ax = plt.subplots(figsize=(6.5, 5), layout="constrained")
    ax.scatter(x, y, s=8, color="0.75", label="evaluated")
    if fr.size:
        sc = ax.scatter(x[fr], y[fr], s=24, c=pm[fr], cmap="viridis", label="Pareto front")
        fig.colorbar(sc, ax=ax, label="pitch margin PM")
    if recommended >= 0:
        ax.scatter([x[recommended]], [y[recommended]], marker="*", s=220, color="tab:red",
                   edgecolor="k", label="recommended")
    ax.set_xlabel(kx)
    ax.set_ylabel(ky)
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title(f"{len(rows)} designs, {len(fr)} on the front")
    paths.append(_save(fig, outdir, "explore_front.png"))

    fig, axes = plt.subplots(len(objectives), 1, figsize=(7, 2.4 * len(objectives)), sharex=True,
                             squeeze=False, layout="constrained")
    for ax, k in zip(axes[:, 0], objectives):
        v = np.array([r[k] for r in rows])
        ax.scatter(pm, v, s=6, color="0.6")
        if fr.size:
            ax.scatter(pm[fr], v[fr], s=26, facecolor="none", edgecolor="tab:blue")
        if recommended >= 0:
            ax.scatter([pm[recommended]], [v[recommended]], marker="*", s=160, color="tab:red")
        for m in marks:
            ax.axvline(m["pm"], color="gray", lw=0.7, ls=":")
            ax.text(m["pm"], ax.get_ylim()[1], m.get("label", ""), ha="center", va="bottom", fontsize=7)
        ax.set_ylabel(k)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("pitch margin PM (nominal vehicle)")
    paths.append(_save(fig, outdir, "explore_vs_pm.png"))
    return paths
