"""The pictures a student reads: heat maps, learning curves, learning.png and trajectory.png."""

from __future__ import annotations

import json

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")
from matplotlib import colors as mcolors  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402

from nxtsim.analysis.examples import illustrative_wander1_model  # noqa: E402
from nxtsim.analysis.plots import (  # noqa: E402
    STEPS_TITLE,
    heatmap_figure,
    learning_curves_figure,
    sweep_subject,
    text_colour,
)
from nxtsim.analysis.sweep import make_units, run_sweep  # noqa: E402
from nxtsim.arena.model import Arena  # noqa: E402
from nxtsim.runner.plots import learning_figure, trajectory_figure  # noqa: E402
from nxtsim.runner.run import RunOptions, run_controller  # noqa: E402


def _luminance(rgb) -> float:
    r, g, b = (c / 12.92 if c <= 0.03928 else ((c + 0.055) / 1.055) ** 2.4 for c in rgb[:3])
    return 0.2126 * r + 0.7152 * g + 0.0722 * b


def _contrast(a, b) -> float:
    hi, lo = sorted((_luminance(a), _luminance(b)), reverse=True)
    return (hi + 0.05) / (lo + 0.05)


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    d = tmp_path_factory.mktemp("sw")
    model = illustrative_wander1_model().save(d / "w1.npz")
    units = make_units("model", alphas=[0.01, 0.05, 0.2], gammas=[0.8, 0.95], epsilons=[0.1, 0.3],
                       seeds=10, steps=400, model=str(model), record_every=40)  # fmt: skip
    rows = run_sweep(units, d / "out", plots=True)
    curves = [json.loads(x) for x in (d / "out" / "curves.jsonl").read_text().splitlines()]
    return units, rows, curves, d / "out"


def test_cell_text_is_black_on_light_and_white_on_dark_colours():
    cmap = matplotlib.colormaps["viridis"]
    assert text_colour(cmap(1.0)) == "black" and text_colour(cmap(0.0)) == "white"
    for v in np.linspace(0, 1, 21):
        colour = cmap(v)
        assert _contrast(colour, mcolors.to_rgb(text_colour(colour))) >= 4.5


@pytest.mark.slow
@pytest.mark.parametrize("field", ["success_rate", "learned_mean"])
def test_heat_maps_name_the_model_seeds_steps_and_label_the_colour_bar(sweep, field):
    units, rows, _, _ = sweep
    fig = heatmap_figure(rows, field, "T", sweep_subject(units), bar_label="the bar")
    title = fig._suptitle.get_text()
    assert "model w1.npz" in title and "10 seeds per cell" in title and "400 steps" in title
    bars = [ax for ax in fig.axes if ax.get_ylabel() == "the bar"]
    assert len(bars) == 2  # one colour bar per epsilon panel, labelled
    for ax in fig.axes:
        for image in ax.get_images():
            for text in ax.texts:
                j, i = (round(c) for c in text.get_position())
                cell = image.cmap(image.norm(image.get_array()[i, j]))
                assert text.get_fontsize() >= 9
                assert _contrast(cell, mcolors.to_rgb(text.get_color())) >= 4.5


@pytest.mark.slow
def test_the_steps_map_says_it_covers_successful_learners_only(sweep):
    _, rows, _, out = sweep
    fig = heatmap_figure(rows, "learned_mean", STEPS_TITLE, "m")
    assert "successful learners only" in fig._suptitle.get_text()
    cells = [t.get_text() for ax in fig.axes for t in ax.texts]
    assert cells and all("\nn=" in c for c in cells)  # how many learners each mean covers
    assert (out / "heatmap_steps.png").stat().st_size > 10_000


@pytest.mark.slow
def test_learning_curves_are_small_multiples(sweep):
    units, rows, curves, _ = sweep
    fig = learning_curves_figure(curves, rows, top=6, subject=sweep_subject(units))
    panels = [ax for ax in fig.axes if ax.get_visible()]
    assert len(panels) == 6
    assert all(len(ax.lines) == 1 for ax in panels)  # one curve (and its band) per panel


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "w1"
    result = run_controller(
        RunOptions(controller="wander-1", steps=600, seed=0, out=str(out)), plots=False
    )
    return out, result.summary


@pytest.mark.slow
def test_learning_png_shows_the_battery_and_keeps_the_legend_off_the_bins(run_dir):
    out, summary = run_dir
    fig = learning_figure(out / "steps.csv", summary)
    reward, battery = fig.axes[:2]
    assert "battery" in battery.get_ylabel()
    volts = battery.lines[0].get_ydata()
    assert 7.0 < np.min(volts) <= np.max(volts) < 9.5
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    legend = reward.get_legend().get_window_extent(renderer)
    plot_area = reward.get_window_extent(renderer)
    assert legend.y0 >= plot_area.y1  # above the axes, never over a bin


@pytest.mark.slow
def test_trajectory_says_axle_centre_and_draws_one_thin_line(run_dir):
    out, _ = run_dir
    fig = trajectory_figure(out / "steps.csv", Arena.load("A"))
    ax = fig.axes[0]
    assert "axle centre" in ax.get_title()
    paths = [c for c in ax.collections if isinstance(c, LineCollection)]
    assert len(paths) == 1 and len(paths[0].get_segments()) == 600 - 1
    assert not any(c.__class__.__name__ == "PathCollection" for c in ax.collections)  # no dots
