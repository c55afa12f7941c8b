"""Figures of the off-line study (matplotlib, Agg backend: files only, no window needed).

* ``heatmap_success.png``, ``heatmap_steps.png``: success rate and mean learned_at_step over
  alpha x gamma (one panel per epsilon), the paper's section 4.4.3 question;
* ``learning_curves.png``: fraction of states with an optimal action against the step, mean
  and 10-90 % band over the seeds, for the best grid points.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

__all__ = ["plot_sweep", "heatmaps", "learning_curves"]


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def heatmaps(rows: Sequence[dict], outdir: Path, field: str, title: str, fname: str) -> Path:
    plt = _plt()
    alphas = sorted({r["alpha"] for r in rows})
    gammas = sorted({r["gamma"] for r in rows})
    epss = sorted({r["epsilon"] for r in rows})
    fig, axes = plt.subplots(1, len(epss), figsize=(1.2 + 0.9 * len(alphas) * len(epss) + 1.5, 4),
                             squeeze=False)  # fmt: skip
    for ax, eps in zip(axes[0], epss, strict=True):
        grid = np.full((len(gammas), len(alphas)), np.nan)
        for r in rows:
            if r["epsilon"] == eps and r.get(field) is not None:
                grid[gammas.index(r["gamma"]), alphas.index(r["alpha"])] = float(r[field])
        im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
        ax.set_xticks(range(len(alphas)), [f"{a:g}" for a in alphas], rotation=45)
        ax.set_yticks(range(len(gammas)), [f"{g:g}" for g in gammas])
        ax.set_xlabel("alpha")
        ax.set_ylabel("gamma")
        ax.set_title(f"{title}, epsilon {eps:g}")
        for (i, j), v in np.ndenumerate(grid):
            if np.isfinite(v):
                ax.text(j, i, f"{v:.2g}" if v < 10 else f"{v:.0f}", ha="center", va="center",
                        color="w", fontsize=7)  # fmt: skip
        fig.colorbar(im, ax=ax)
    fig.tight_layout()
    path = outdir / fname
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def learning_curves(curves: Sequence[dict], rows: Sequence[dict], outdir: Path, top: int = 6):
    plt = _plt()
    by_key = {r["key"]: r for r in rows}
    ranked = sorted(
        curves,
        key=lambda c: (-(by_key.get(c["key"], {}).get("success_rate") or 0.0),
                       by_key.get(c["key"], {}).get("learned_mean") or 1e18),
    )[:top]  # fmt: skip
    fig, ax = plt.subplots(figsize=(7, 4))
    for c in ranked:
        cv = c["curve"]
        steps = np.asarray(cv["steps"])
        label = f"alpha {c['alpha']:g}, gamma {c['gamma']:g}, eps {c['epsilon']:g}"
        (line,) = ax.plot(steps, cv["mean"], label=label)
        ax.fill_between(steps, cv["p10"], cv["p90"], color=line.get_color(), alpha=0.15)
    ax.set_xlabel("step")
    ax.set_ylabel("fraction of states with an optimal action")
    ax.set_ylim(0, 1.02)
    ax.legend(fontsize=7)
    ax.set_title("learning curves: mean and 10-90 % band over seeds")
    fig.tight_layout()
    path = outdir / "learning_curves.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_sweep(rows: Sequence[dict], curves: Sequence[dict], outdir: Path) -> list[Path]:
    """Write the sweep's PNGs into ``outdir``; returns their paths."""
    outdir = Path(outdir)
    paths = [
        heatmaps(rows, outdir, "success_rate", "success rate", "heatmap_success.png"),
        heatmaps(rows, outdir, "learned_mean", "mean steps to learn", "heatmap_steps.png"),
    ]
    if curves:
        paths.append(learning_curves(curves, rows, outdir))
    return paths
