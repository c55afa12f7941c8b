"""Pictures of one run: the learning curve (``learning.png``) and the path (``trajectory.png``).

They read the run's ``steps.csv``, so they draw runs from the simulator and from a real brick alike
(a real brick's log has no pose: its trajectory cannot be drawn).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from nxtsim.atomic import save_figure
from nxtsim.runner.steps_csv import read_columns

__all__ = [
    "plot_learning",
    "plot_trajectory",
    "learning_figure",
    "trajectory_figure",
    "draw_arena",
    "write_run_plots",
]


def write_run_plots(out: Path, summary: dict, arena, learning: bool) -> list[Path]:
    """``learning.png`` (a learning run) and ``trajectory.png`` (``arena`` known) in ``out``;
    returns the files written."""
    written = []
    if learning:
        written.append(plot_learning(out / "steps.csv", out / "learning.png", summary))
    if arena is not None:
        written.append(plot_trajectory(out / "steps.csv", arena, out / "trajectory.png"))
    return written


LIMIT_SHOWN_WITHIN_V = 1.0  # a battery limit is drawn once the readings come this close (V)


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_learning(steps_csv: str | Path, out: str | Path, summary: dict | None = None) -> Path:
    """Reward per 100 steps, the steps where the greedy policy changed, the learned step, and
    below it the battery voltage the brick reported (a long run drains the batteries)."""
    plt = _pyplot()
    fig = learning_figure(steps_csv, summary)
    try:
        return save_figure(fig, out)
    finally:
        plt.close(fig)


def learning_figure(steps_csv: str | Path, summary: dict | None = None):
    """The figure :func:`plot_learning` saves (matplotlib Figure)."""
    plt = _pyplot()
    cols = read_columns(steps_csv, "step", "reward", "battery_mv")
    rewards = np.array([float(r) for r in cols["reward"]])
    n = len(rewards)
    block = 100
    k = max(1, n // block)
    sums = [rewards[i * block : (i + 1) * block].sum() for i in range(k)]
    fig, (ax, bat) = plt.subplots(
        2, 1, figsize=(8, 5.6), dpi=100, sharex=True, gridspec_kw={"height_ratios": [3, 1]}
    )
    edges = [i * block for i in range(k)] + [min(n, k * block)]
    ax.step(edges, sums + sums[-1:], where="post", color="tab:blue", label="reward per 100 steps")
    ax.set_xlim(0, max(n, 1))
    summary = summary or {}
    for i, (step, _) in enumerate(summary.get("policy_changes", [])):
        ax.axvline(
            step, color="0.7", lw=0.8, ls=":", label="greedy policy changed" if i == 0 else None
        )
    learned = summary.get("learned_at_step")
    if learned:
        ax.axvline(learned, color="tab:green", lw=2, label=f"learned at step {learned}")
    ax.set_ylabel("reward per 100 steps")
    title = f"{summary.get('task', '')} in arena {summary.get('arena', '')}, seed {summary.get('seed', '')}"
    ax.set_title(title.strip())
    # above the plot, never over the bins
    ax.legend(loc="lower left", bbox_to_anchor=(0, 1.08), ncol=3, fontsize=8, frameon=False)
    ax.grid(alpha=0.3)
    volts = np.array([float(v) / 1000.0 if v else np.nan for v in cols["battery_mv"]])
    if len(volts) and np.isfinite(volts).any():
        # per 100 steps: the mean, and the range the load's sag spreads the readings over
        kb = max(1, -(-len(volts) // block))
        blocks = [volts[i * block : (i + 1) * block] for i in range(kb)]
        mids = [i * block + len(b) / 2 for i, b in enumerate(blocks)]
        bat.fill_between(mids, [np.nanmin(b) for b in blocks], [np.nanmax(b) for b in blocks],
                         color="tab:orange", alpha=0.25, lw=0, label="range")  # fmt: skip
        bat.plot(mids, [np.nanmean(b) for b in blocks], color="tab:orange", lw=1.5, label="mean")
        _battery_limits(bat, summary)
        # below the axis, never over the curve
        bat.legend(loc="upper left", bbox_to_anchor=(0, -0.42), fontsize=7, ncol=4, frameon=False)
    bat.set_ylabel("battery (V)\nper 100 steps", fontsize=9)
    bat.set_xlabel("step")
    bat.grid(alpha=0.3)
    # fixed margins for the fixed figure size: tight_layout would draw the figure once more
    fig.subplots_adjust(left=0.1, right=0.98, top=0.86, bottom=0.16, hspace=0.12)
    return fig


def _battery_limits(bat, summary: dict) -> None:
    """The empty cells' voltage and the one below which the motors stop, as lines, and the steps
    the battery first read below them; a limit the battery never came within
    ``LIMIT_SHOWN_WITHIN_V`` of is left out (it would only squash the curve)."""
    for key, at_key, colour, text in (
        ("battery_empty_v", "battery_empty_at_step", "tab:red", "cells empty"),
        ("motor_stall_battery_v", "motor_stall_at_step", "black", "motors stop"),
    ):
        volts = summary.get(key)
        if volts is None or summary.get("battery_min_v", volts) > volts + LIMIT_SHOWN_WITHIN_V:
            continue
        at = summary.get(at_key)
        label = f"{text} below {volts:.1f} V" + (f" (from step {at})" if at else "")
        bat.axhline(volts, color=colour, lw=1, ls="--", label=label)
        if at:
            bat.axvline(at, color=colour, lw=1, ls=":")


def draw_arena(ax, arena) -> None:
    """The enclosure, walls and obstacles of ``arena`` on a matplotlib axis (cm)."""
    from matplotlib.patches import Polygon

    ax.add_patch(Polygon(arena.enclosure, closed=True, fill=False, lw=2, color="black"))
    for poly in arena.solid_polygons():
        ax.add_patch(Polygon(poly, closed=True, color="0.4"))
    x0, y0, x1, y1 = arena.bounds
    ax.set_xlim(x0 - 5, x1 + 5)
    ax.set_ylim(y0 - 5, y1 + 5)
    ax.set_aspect("equal")
    ax.set_xlabel("x (cm)")
    ax.set_ylabel("y (cm)")


def plot_trajectory(steps_csv: str | Path, arena, out: str | Path) -> Path:
    """The path of the robot's axle centre over the arena, coloured by step, from the log.

    A thin line coloured by time rather than one dot per step, so that a run of 15,000 steps
    still shows where the robot went, and when.
    """
    plt = _pyplot()
    fig = trajectory_figure(steps_csv, arena)
    try:
        return save_figure(fig, out)
    finally:
        plt.close(fig)


def trajectory_figure(steps_csv: str | Path, arena):
    """The figure :func:`plot_trajectory` saves (matplotlib Figure)."""
    cols = read_columns(steps_csv, "x_cm", "y_cm")
    xy = [(float(x), float(y)) for x, y in zip(cols["x_cm"], cols["y_cm"], strict=True) if x and y]
    return path_figure(xy, arena)


def plot_path(xy, arena, out: str | Path, unit: str = "steps") -> Path:
    """:func:`plot_trajectory` of poses already read (``xy``: (x_cm, y_cm) pairs, e.g. a brick
    program's trace read in bounded memory); ``unit`` names what one pose is."""
    plt = _pyplot()
    fig = path_figure(xy, arena, unit)
    try:
        return save_figure(fig, out)
    finally:
        plt.close(fig)


def path_figure(xy, arena, unit: str = "steps"):
    """The path of (x_cm, y_cm) poses over the arena, coloured by their order (a Figure)."""
    from matplotlib.collections import LineCollection

    plt = _pyplot()
    xy = np.array(xy, dtype=float).reshape(-1, 2)
    fig, ax = plt.subplots(figsize=(6, 6 * arena.size[1] / max(arena.size[0], 1)), dpi=100)
    draw_arena(ax, arena)
    if len(xy) > 1:
        segments = np.stack([xy[:-1], xy[1:]], axis=1)
        long_run = len(xy) > 3000
        path = LineCollection(
            segments,
            cmap="viridis",
            linewidths=0.4 if long_run else 1.0,
            alpha=0.6 if long_run else 0.9,
            zorder=2,
        )
        path.set_array(np.arange(1, len(xy)))
        ax.add_collection(path)
        fig.colorbar(path, ax=ax, label=unit.removesuffix("s"), shrink=0.8)
    if len(xy):
        ax.plot(xy[0, 0], xy[0, 1], "o", color="tab:red", label="start", zorder=3)
        ax.plot(xy[-1, 0], xy[-1, 1], "s", color="black", label="end", zorder=3)
        ax.legend(loc="lower left", bbox_to_anchor=(0, 1.0), ncol=2, fontsize=8, frameon=False)
    ax.set_title(f"arena {arena.name}: path of the axle centre, {len(xy)} {unit}", pad=18)
    fig.subplots_adjust(left=0.12, right=0.95, top=0.88, bottom=0.1)  # (see learning_figure)
    return fig
