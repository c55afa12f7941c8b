"""Figures of the off-line study (matplotlib, Agg backend: files only, no window needed).

* ``heatmap_success.png``, ``heatmap_steps.png``: success rate and mean learned_at_step over
  alpha x gamma (one panel per epsilon), the paper's section 4.4.3 question. The titles name the
  model (or controller and arena), the seeds and the steps; the steps map averages over the
  successful learners only, and each cell says how many they are;
* ``learning_curves.png``: fraction of states with an optimal action against the step for the
  best grid points, one small panel each: mean and 10-90 % band over the seeds.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from nxtsim.atomic import save_figure

__all__ = [
    "plot_sweep",
    "heatmaps",
    "heatmap_figure",
    "learning_curves",
    "learning_curves_figure",
    "sweep_subject",
    "text_colour",
    "SUCCESS_TITLE",
    "STEPS_TITLE",
]

CELL_FONT = 10  # pt: the numbers in the heat-map cells
SUCCESS_TITLE = "success rate: share of learners whose final policy is optimal"
STEPS_TITLE = "mean steps to learn, over the successful learners only (n = how many)"


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def sweep_subject(units: Sequence[dict]) -> str:
    """What a sweep studied, for titles: ``model w1.npz`` or ``wander-1 in arena A``."""
    if not units:
        return ""
    u = units[0]
    if u.get("kind") == "model":
        return f"model {os.path.basename(str(u.get('model')))}"
    return f"{u.get('controller')} in arena {u.get('arena')}"


def text_colour(rgba: Sequence[float]) -> str:
    """Black or white, whichever reads better on a cell of colour ``rgba`` (relative luminance)."""
    r, g, b = (c / 12.92 if c <= 0.03928 else ((c + 0.055) / 1.055) ** 2.4 for c in rgba[:3])
    return "black" if 0.2126 * r + 0.7152 * g + 0.0722 * b > 0.179 else "white"


def _cell_text(field: str, row: dict) -> str:
    v = float(row[field])
    if field == "learned_mean":
        return f"{v:.0f}\nn={row.get('learned_count', '?')}"
    return f"{v:.2f}" if v < 10 else f"{v:.0f}"


def heatmaps(
    rows: Sequence[dict],
    outdir: Path,
    field: str,
    title: str,
    fname: str,
    subject: str = "",
    bar_label: str = "",
) -> Path:
    """One alpha x gamma heat map of ``field`` per epsilon, numbers in the cells; saved."""
    plt = _plt()
    fig = heatmap_figure(rows, field, title, subject, bar_label)
    path = outdir / fname
    try:
        return save_figure(fig, path, dpi=100)
    finally:
        plt.close(fig)


def heatmap_figure(rows: Sequence[dict], field: str, title: str, subject: str = "",
                   bar_label: str = ""):  # fmt: skip
    """The figure :func:`heatmaps` saves (matplotlib Figure)."""
    plt = _plt()
    alphas = sorted({r["alpha"] for r in rows})
    gammas = sorted({r["gamma"] for r in rows})
    epss = sorted({r["epsilon"] for r in rows})
    width = 2.0 + (1.0 * len(alphas) + 1.6) * len(epss)
    fig, axes = plt.subplots(
        1, len(epss), figsize=(max(width, 6.0), 1.8 + 0.6 * len(gammas) + 1.2), squeeze=False
    )
    values = [float(r[field]) for r in rows if r.get(field) is not None]
    if field == "success_rate":
        vmin, vmax = 0.0, 1.0  # a rate: the same scale in every figure
    else:  # one scale for all panels, so that a colour means the same number everywhere
        vmin, vmax = (min(values), max(values)) if values else (0.0, 1.0)
    for ax, eps in zip(axes[0], epss, strict=True):
        grid = np.full((len(gammas), len(alphas)), np.nan)
        cells: dict[tuple[int, int], dict] = {}
        for r in rows:
            if r["epsilon"] == eps and r.get(field) is not None:
                i, j = gammas.index(r["gamma"]), alphas.index(r["alpha"])
                grid[i, j] = float(r[field])
                cells[i, j] = r
        im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis", vmin=vmin, vmax=vmax)
        ax.set_xticks(range(len(alphas)), [f"{a:g}" for a in alphas], rotation=45)
        ax.set_yticks(range(len(gammas)), [f"{g:g}" for g in gammas])
        ax.set_xlabel("alpha (learning rate)")
        ax.set_ylabel("gamma (discount)")
        ax.set_title(f"epsilon {eps:g}", fontsize=10)
        for (i, j), r in cells.items():
            ax.text(j, i, _cell_text(field, r), ha="center", va="center", fontsize=CELL_FONT,
                    color=text_colour(im.cmap(im.norm(grid[i, j]))))  # fmt: skip
        fig.colorbar(im, ax=ax, label=bar_label or title)
    seeds = sorted({r.get("seeds") for r in rows} - {None})
    steps = sorted({r.get("steps") for r in rows} - {None})
    context = ", ".join(
        x
        for x in (
            subject,
            f"{'/'.join(map(str, seeds))} seeds per cell" if seeds else "",
            f"{'/'.join(map(str, steps))} steps" if steps else "",
        )
        if x
    )
    fig.suptitle(f"{title}\n{context}", fontsize=11)
    fig.tight_layout()
    return fig


def learning_curves(
    curves: Sequence[dict], rows: Sequence[dict], outdir: Path, top: int = 6, subject: str = ""
) -> Path:
    """Small multiples: one panel per best grid point, mean and 10-90 % band; saved."""
    plt = _plt()
    fig = learning_curves_figure(curves, rows, top, subject)
    path = outdir / "learning_curves.png"
    try:
        return save_figure(fig, path, dpi=100)
    finally:
        plt.close(fig)


def learning_curves_figure(curves: Sequence[dict], rows: Sequence[dict], top: int = 6,
                           subject: str = ""):  # fmt: skip
    """The figure :func:`learning_curves` saves (matplotlib Figure)."""
    plt = _plt()
    by_key = {r["key"]: r for r in rows}
    ranked = sorted(
        curves,
        key=lambda c: (-(by_key.get(c["key"], {}).get("success_rate") or 0.0),
                       by_key.get(c["key"], {}).get("learned_mean") or 1e18),
    )[:top]  # fmt: skip
    ncols = min(3, len(ranked))
    nrows = math.ceil(len(ranked) / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.3 * ncols + 0.6, 2.5 * nrows + 0.9),
                             sharex=True, sharey=True, squeeze=False)  # fmt: skip
    for ax, c in zip(axes.flat, ranked, strict=False):
        cv = c["curve"]
        steps = np.asarray(cv["steps"])
        ax.fill_between(steps, cv["p10"], cv["p90"], color="tab:blue", alpha=0.25, lw=0,
                        label="10-90 % of seeds")  # fmt: skip
        ax.plot(steps, cv["mean"], color="tab:blue", lw=1.5, label="mean")
        rate = by_key.get(c["key"], {}).get("success_rate")
        ax.set_title(f"alpha {c['alpha']:g}, gamma {c['gamma']:g}, eps {c['epsilon']:g}"
                     + (f"\nsuccess {rate:.2f}" if rate is not None else ""), fontsize=9)  # fmt: skip
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
    for ax in axes.flat[len(ranked) :]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("step")
    for ax in axes[:, 0]:
        ax.set_ylabel("states optimal (fraction)")
    axes.flat[0].legend(fontsize=7, loc="lower right")
    fig.suptitle(f"learning curves of the {len(ranked)} best grid points"
                 + (f": {subject}" if subject else ""), fontsize=11)  # fmt: skip
    fig.tight_layout()
    return fig


def plot_sweep(
    rows: Sequence[dict], curves: Sequence[dict], outdir: Path, subject: str = ""
) -> list[Path]:
    """Write the sweep's PNGs into ``outdir``; ``subject`` names the model; returns the paths."""
    outdir = Path(outdir)
    paths = [
        heatmaps(
            rows,
            outdir,
            "success_rate",
            SUCCESS_TITLE,
            "heatmap_success.png",
            subject,
            "success rate",
        ),
        heatmaps(
            rows,
            outdir,
            "learned_mean",
            STEPS_TITLE,
            "heatmap_steps.png",
            subject,
            "mean learned_at_step",
        ),
    ]
    if curves:
        paths.append(learning_curves(curves, rows, outdir, subject=subject))
    return paths
