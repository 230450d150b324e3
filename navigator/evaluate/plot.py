"""The trial's picture: every corner's trajectory over the field, as the paper's figure."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from navigator.evaluate.trial import CornerRecord, row_polyline

CORNER_COLOURS = {"S1": "#d62728", "S2": "#1f77b4", "S3": "#9467bd", "S4": "#ff7f0e"}


def plot_trial(f, records: list[CornerRecord], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cfg = f.config
    width = cfg.row_length + 2 * cfg.headland
    height = (f.rows - 1) * cfg.row_spacing + 2 * (cfg.verge + cfg.row_spacing)
    scale = 8.0 / max(width, height)
    fig, ax = plt.subplots(figsize=(width * scale + 1.6, max(2.5, height * scale + 1.0)), dpi=130)
    plants = f.plant_positions()
    ax.scatter(plants[:, 0], plants[:, 1], s=3, c="#3c8c3c", alpha=0.6, linewidths=0, label="plants")
    for i in range(f.rows):
        if not f.sown[i]:  # a tramline: the tyre track where the row would be
            ax.plot([0.0, cfg.row_length], [float(f.row_y(i, 0.0))] * 2, color="#8a6d4a", lw=0.8, ls=":", zorder=1)
            continue
        p = row_polyline(f, i)
        ax.plot(p[:, 0], p[:, 1], color="#9fd49f", lw=0.6, zorder=1)
    ax.axvline(0.0, color="#b08c60", lw=0.8, ls="--")
    ax.axvline(cfg.row_length, color="#b08c60", lw=0.8, ls="--")
    for r in records:
        x, y = np.array(r.log["x"]), np.array(r.log["y"])
        if x.size == 0:
            continue
        colour = CORNER_COLOURS.get(r.corner, "k")
        ax.plot(x, y, color=colour, lw=0.9, label=f"{r.corner}: {r.outcome}", zorder=3)
        ax.plot(x[0], y[0], "o", color=colour, ms=6, zorder=4)
        ax.annotate(r.corner, (x[0], y[0]), textcoords="offset points", xytext=(-14, 6), fontsize=8, weight="bold")
        if r.outcome != "done":
            ax.plot(x[-1], y[-1], "x", color="k", ms=7, zorder=5)
    ax.set_aspect("equal")
    ax.set_xlabel("x along the rows (m)")
    ax.set_ylabel("y across the rows (m)")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), framealpha=0.85)
    ax.set_xlim(-cfg.headland, cfg.row_length + cfg.headland)
    y_lo = float(f.row_y(0, 0.0)) - cfg.verge - cfg.row_spacing
    y_hi = float(f.row_y(f.rows - 1, 0.0)) + cfg.verge + cfg.row_spacing
    ax.set_ylim(y_lo, y_hi)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
